//! JSONL: one canonical-JSON `Main` per line, written and read back (with
//! where a bad line is wrong), and what `inject` requires of the messages.

use std::io::{self, Write};

use crate::schema::Main;

/// Writes one canonical-JSON `Main` per line.
pub fn write_jsonl<'a>(
    messages: impl IntoIterator<Item = &'a Main>,
    out: &mut dyn Write,
) -> io::Result<()> {
    for message in messages {
        serde_json::to_writer(&mut *out, message)?;
        out.write_all(b"\n")?;
    }
    Ok(())
}

/// A JSONL line that is not a `Main` message (or a file that is not text).
#[derive(Debug, thiserror::Error)]
#[error("line {line}{}{}: {message}", column.map_or_else(String::new, |c| format!(", column {c}")), if path.is_empty() || path == "." { String::new() } else { format!(" (at {path})") })]
pub struct JsonlError {
    /// 1-based line number.
    pub line: usize,
    /// 1-based column in that line, when known.
    pub column: Option<usize>,
    /// The field path where it went wrong (`frame.imu[3].gyroscope_x`), or "".
    pub path: String,
    /// What is wrong, without the position.
    pub message: String,
}

/// `bytes` as text, or where the first byte that is not UTF-8 is.
pub fn utf8_text(bytes: &[u8]) -> Result<&str, JsonlError> {
    std::str::from_utf8(bytes).map_err(|e| {
        let valid = &bytes[..e.valid_up_to()];
        let line_start = valid.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
        JsonlError {
            line: valid.iter().filter(|&&b| b == b'\n').count() + 1,
            column: Some(
                std::str::from_utf8(&valid[line_start..]).map_or(0, |t| t.chars().count()) + 1,
            ),
            path: String::new(),
            message: format!("not UTF-8 text (byte {} of the file)", e.valid_up_to()),
        }
    })
}

/// Parses JSONL telemetry: one `Main` per non-blank line (a UTF-8
/// byte-order mark before the first is allowed).
pub fn read_jsonl(text: &str) -> Result<Vec<Main>, JsonlError> {
    Ok(read_jsonl_numbered(text)?
        .into_iter()
        .map(|(_, m)| m)
        .collect())
}

/// What a message needs before `inject` writes it, as the checker would
/// require: the magic string, protocol version 1, a header in the first
/// message, and frame metadata with ordered timestamps in every one.
pub fn validate_for_inject(messages: &[(usize, Main)]) -> Result<(), JsonlError> {
    let fail = |line: usize, path: &str, message: String| JsonlError {
        line,
        column: None,
        path: path.to_owned(),
        message,
    };
    for (k, (line, m)) in messages.iter().enumerate() {
        if m.magic_string != crate::schema::MAGIC_STRING {
            return Err(fail(
                *line,
                "magic_string",
                format!(
                    "the magic string is {:?}, not \"GyroflowProtobuf\" (readers find telemetry by it)",
                    m.magic_string
                ),
            ));
        }
        if m.protocol_version != crate::schema::PROTOCOL_VERSION {
            return Err(fail(
                *line,
                "protocol_version",
                format!("protocol version {}, not 1", m.protocol_version),
            ));
        }
        if k == 0 && m.header.is_none() {
            return Err(fail(
                *line,
                "header",
                "the first message has no header (the spec puts camera and clip metadata in the first sample)".into(),
            ));
        }
        let Some(frame) = &m.frame else {
            return Err(fail(*line, "frame", "no frame metadata".into()));
        };
        let (start, end) = (frame.start_timestamp_us, frame.end_timestamp_us);
        if !(start.is_finite() && end.is_finite() && end >= start) {
            return Err(fail(
                *line,
                "frame.end_timestamp_us",
                format!("the frame's timestamps are not ordered: start {start} µs, end {end} µs"),
            ));
        }
    }
    Ok(())
}

/// [`read_jsonl`], with each message's 1-based line number.
pub fn read_jsonl_numbered(text: &str) -> Result<Vec<(usize, Main)>, JsonlError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| {
            let located = |error: serde_json::Error, path: String| {
                let position = format!(" at line {} column {}", error.line(), error.column());
                let text = error.to_string();
                JsonlError {
                    line: i + 1,
                    column: (error.column() > 0).then_some(error.column()),
                    path,
                    message: text.strip_suffix(&position).unwrap_or(&text).to_owned(),
                }
            };
            let mut de = serde_json::Deserializer::from_str(l);
            let message: Main = serde_path_to_error::deserialize(&mut de).map_err(|e| {
                let path = e.path().to_string();
                located(e.into_inner(), path)
            })?;
            de.end().map_err(|e| located(e, String::new()))?;
            Ok((i + 1, message))
        })
        .collect()
}
