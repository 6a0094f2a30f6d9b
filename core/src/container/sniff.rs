//! What a file that is no movie is: empty, cut short (a recording that lost
//! power before its `moov` index was written), or another kind of file,
//! recognized by its first bytes, so the message says what the user has.

use crate::source::ByteSource;

use super::tree::BoxTree;

/// Box types a recording's top level holds, for telling a cut recording
/// from bytes that only happen to parse as box headers.
const RECORDING_BOXES: [&[u8; 4]; 6] = [b"ftyp", b"mdat", b"free", b"skip", b"wide", b"uuid"];

/// Other kinds of file by their first bytes.
const SIGNATURES: [(&[u8], &str); 10] = [
    (b"\xff\xd8\xff", "a JPEG image"),
    (b"\x89PNG\r\n\x1a\n", "a PNG image"),
    (b"GIF8", "a GIF image"),
    (
        b"\x1a\x45\xdf\xa3",
        "a Matroska/WebM video (gyrolens reads MP4/MOV)",
    ),
    (b"RIFF", "a RIFF file (AVI or WAV; gyrolens reads MP4/MOV)"),
    (b"PK\x03\x04", "a ZIP archive"),
    (b"%PDF", "a PDF document"),
    (b"ID3", "an MP3 audio file"),
    (b"\x7fELF", "a program (ELF executable)"),
    (b"\xef\xbb\xbf", "a text file"),
];

/// Why `file_name`, whose tree is `tree`, has no movie, in words.
pub fn why_not_a_movie(file_name: &str, source: &dyn ByteSource, tree: &BoxTree) -> String {
    if tree.file_size == 0 {
        return format!("{file_name}: the file is empty (0 bytes)");
    }
    let head = source
        .read_range(0, tree.file_size.min(512))
        .unwrap_or_default();
    if let Some((_, kind)) = SIGNATURES.iter().find(|(magic, _)| head.starts_with(magic)) {
        return format!("{file_name}: this looks like {kind}, not an MP4/MOV movie");
    }
    if head.len() >= 188 * 2 && head[0] == 0x47 && head[188] == 0x47 {
        return format!(
            "{file_name}: this looks like an MPEG transport stream (.ts), not an MP4/MOV movie"
        );
    }
    let recording = !tree.boxes.is_empty()
        && tree
            .boxes
            .iter()
            .all(|b| RECORDING_BOXES.contains(&&b.fourcc.0));
    if recording {
        let cut = tree
            .boxes
            .iter()
            .find(|b| b.size > tree.file_size - b.offset.min(tree.file_size));
        return match cut {
            Some(b) => format!(
                "{file_name}: the file looks cut short: its {} box at byte {} claims {} bytes but only {} remain, and there is no moov box (the index a camera writes last); the recording was probably interrupted",
                b.fourcc,
                b.offset,
                b.size,
                tree.file_size - b.offset
            ),
            None => format!(
                "{file_name}: there is no moov box (the index a camera writes last), only {}: the recording was probably interrupted before it was finished",
                census(&tree.boxes)
            ),
        };
    }
    let text = head
        .iter()
        .all(|&c| c.is_ascii_graphic() || c.is_ascii_whitespace() || c >= 0x80);
    if text && std::str::from_utf8(&head).is_ok() {
        return format!("{file_name}: this looks like a text file, not an MP4/MOV movie");
    }
    let listed: Vec<String> = tree
        .boxes
        .iter()
        .take(5)
        .map(|b| b.fourcc.to_string())
        .collect();
    format!(
        "{file_name}: no moov box, so this is not a readable MP4/MOV movie (it does not start like one: {} top-level box{} {})",
        tree.boxes.len(),
        if tree.boxes.len() == 1 { "" } else { "es" },
        if listed.is_empty() {
            String::new()
        } else {
            format!("({})", listed.join(", "))
        }
    )
}

/// The kinds of box in `boxes`, in order of first appearance, with a count for
/// repeated ones and at most six kinds ("ftyp, mdat ×40000").
fn census(boxes: &[super::tree::BoxNode]) -> String {
    let mut kinds: Vec<(super::tree::FourCc, usize)> = Vec::new();
    for b in boxes {
        match kinds.iter_mut().find(|(f, _)| *f == b.fourcc) {
            Some((_, n)) => *n += 1,
            None => kinds.push((b.fourcc, 1)),
        }
    }
    let more = kinds.len().saturating_sub(6);
    let mut words: Vec<String> = kinds
        .iter()
        .take(6)
        .map(|(f, n)| {
            if *n > 1 {
                format!("{f} ×{n}")
            } else {
                f.to_string()
            }
        })
        .collect();
    if more > 0 {
        words.push(format!("and {more} more kinds"));
    }
    words.join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::container::{SampleTiming, telemetry_only_mp4};
    use crate::synth::{SynthConfig, synthesize};

    fn why(bytes: &[u8]) -> String {
        let tree = BoxTree::read(&bytes);
        why_not_a_movie("f", &bytes, &tree)
    }

    #[test]
    fn other_kinds_of_file_are_named() {
        assert_eq!(why(b""), "f: the file is empty (0 bytes)");
        let jpeg = [&b"\xff\xd8\xff\xe0\x00\x10JFIF\x00"[..], &[0u8; 100]].concat();
        assert_eq!(
            why(&jpeg),
            "f: this looks like a JPEG image, not an MP4/MOV movie"
        );
        assert!(why(b"\x89PNG\r\n\x1a\n....").contains("a PNG image"));
        assert!(why(b"root:x:0:0:root:/root:/bin/bash\n").contains("a text file"));
        let garbage: Vec<u8> = (0..600u32).map(|i| (i * 7919 % 251) as u8).collect();
        assert!(why(&garbage).contains("no moov box"), "{}", why(&garbage));
    }

    #[test]
    fn a_recording_without_its_index_is_called_cut_short() {
        let messages = synthesize(&SynthConfig {
            frames: 4,
            ..SynthConfig::default()
        });
        let file = telemetry_only_mp4(&messages, &SampleTiming::constant_rate(30.0, 4)).unwrap();
        let tree = BoxTree::read(&&file[..]);
        let mdat = tree.boxes.iter().find(|b| &b.fourcc.0 == b"mdat").unwrap();
        // Cut in the middle of the mdat, before any moov that follows it.
        let cut = &file[..(mdat.offset + mdat.size / 2) as usize];
        let text = why(cut);
        assert!(
            text.starts_with("f: the file looks cut short: its mdat box at byte"),
            "{text}"
        );
        assert!(text.contains("no moov box"), "{text}");
    }

    #[test]
    fn many_boxes_are_counted_not_listed() {
        let file: Vec<u8> = (0..40_000).flat_map(|_| *b"\x00\x00\x00\x08mdat").collect();
        assert_eq!(
            why(&file),
            "f: there is no moov box (the index a camera writes last), only mdat ×40000: the recording was probably interrupted before it was finished"
        );
    }
}
