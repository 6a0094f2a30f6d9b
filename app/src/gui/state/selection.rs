//! What the user has selected in the open file: the frame every view shows,
//! the field the inspector highlights, and a time marked on the timelines.
//! Views read it; only commands change it.

/// The selection.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Selection {
    /// Selected frame, 0-based.
    pub frame: usize,
    /// The inspector's target field (canonical-JSON path).
    pub target: Option<Vec<String>>,
    /// A time marked on the timelines (a finding's time), µs.
    pub marked_us: Option<f64>,
}

/// A proto field path (`frame.imu[3].sample_timestamp_us`) as canonical-JSON keys.
pub fn json_path(field: &str) -> Vec<String> {
    let camel = |s: &str| {
        let mut out = String::new();
        let mut up = false;
        for c in s.chars() {
            if c == '_' {
                up = true;
            } else if up {
                out.extend(c.to_uppercase());
                up = false;
            } else {
                out.push(c);
            }
        }
        out
    };
    let mut path = Vec::new();
    for part in field.split('.').skip_while(|p| *p == "frame") {
        match part.split_once('[') {
            Some((name, rest)) => {
                path.push(camel(name));
                path.push(rest.trim_end_matches(']').to_owned());
            }
            None => path.push(camel(part)),
        }
    }
    path
}
