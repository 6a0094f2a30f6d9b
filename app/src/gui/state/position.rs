//! The toolbar's position box: a frame number, or a time with its unit.

/// Where the position box asks to go.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Position {
    /// A frame, 0-based.
    Frame(usize),
    /// A time, µs since the first frame's start.
    Time(f64),
}

/// The units a time may be typed in, and their size in µs.
const UNITS: [(&str, f64); 5] = [
    ("ms", 1e3),
    ("µs", 1.0),
    ("us", 1.0),
    ("s", 1e6),
    ("min", 60e6),
];

/// Reads `text` as a frame number (counted from 1) or a time with its unit
/// (`1.5s`, `1500 ms`, `1500000 µs`), for a clip of `frames` frames lasting
/// `duration_us` from its first frame's start; says why when it cannot go
/// there.
pub fn parse_position(text: &str, frames: usize, duration_us: f64) -> Result<Position, String> {
    let text = text.trim();
    let hint = "a frame number or a time such as 1.5 s, 1500 ms or 1500000 µs";
    if text.is_empty() {
        return Err(format!("type {hint}"));
    }
    if let Ok(n) = text.parse::<i64>() {
        return match usize::try_from(n) {
            Ok(0) | Err(_) => Err(format!("frames count from 1 (to {frames})")),
            Ok(n) if n > frames => Err(format!("frame {n} is past the last frame, {frames}")),
            Ok(n) => Ok(Position::Frame(n - 1)),
        };
    }
    // The longest unit that ends the text ("ms" before "s").
    let unit = UNITS
        .iter()
        .filter(|(u, _)| text.ends_with(u))
        .max_by_key(|(u, _)| u.len());
    let Some(&(unit, scale)) = unit else {
        return Err(format!("\"{text}\" is neither {hint}"));
    };
    let Ok(value) = text[..text.len() - unit.len()].trim().parse::<f64>() else {
        return Err(format!("\"{text}\" is neither {hint}"));
    };
    let us = value * scale;
    if !us.is_finite() || us < 0.0 {
        return Err(format!("{text} is before the clip's start (0 s)"));
    }
    if us > duration_us {
        return Err(format!(
            "{text} is past the clip's end ({:.3} s)",
            duration_us * 1e-6
        ));
    }
    Ok(Position::Time(us))
}

#[cfg(test)]
mod tests {
    use super::*;

    const FRAMES: usize = 90;
    const DURATION_US: f64 = 3e6;

    fn parse(text: &str) -> Result<Position, String> {
        parse_position(text, FRAMES, DURATION_US)
    }

    #[test]
    fn numbers_are_frames_counted_from_one() {
        assert_eq!(parse("1"), Ok(Position::Frame(0)));
        assert_eq!(parse(" 90 "), Ok(Position::Frame(89)));
        assert_eq!(
            parse("999"),
            Err("frame 999 is past the last frame, 90".into())
        );
        assert_eq!(parse("0"), Err("frames count from 1 (to 90)".into()));
        assert_eq!(parse("-3"), Err("frames count from 1 (to 90)".into()));
    }

    #[test]
    fn times_take_their_unit() {
        assert_eq!(parse("1.5s"), Ok(Position::Time(1.5e6)));
        assert_eq!(parse("1500ms"), Ok(Position::Time(1.5e6)));
        assert_eq!(parse("1500 ms"), Ok(Position::Time(1.5e6)));
        assert_eq!(parse("1500000 µs"), Ok(Position::Time(1.5e6)));
        assert_eq!(parse("1500000us"), Ok(Position::Time(1.5e6)));
        let Ok(Position::Time(t)) = parse("0.025 min") else {
            panic!("minutes not read");
        };
        assert!((t - 1.5e6).abs() < 1e-6, "{t}");
    }

    #[test]
    fn what_cannot_be_reached_says_why() {
        assert_eq!(
            parse("5 s"),
            Err("5 s is past the clip's end (3.000 s)".into())
        );
        assert_eq!(
            parse("-1s"),
            Err("-1s is before the clip's start (0 s)".into())
        );
        assert!(parse("1.5").unwrap_err().contains("is neither"));
        assert!(parse("abc").unwrap_err().contains("\"abc\" is neither"));
        assert!(parse("").unwrap_err().starts_with("type a frame number"));
    }
}
