//! Floats in the proto3 JSON mapping: a finite value as a number, NaN and
//! the infinities as the strings "NaN", "Infinity" and "-Infinity" (JSON has
//! no numbers for them, and `null` would read back as no value). The
//! generated serializers write every float and double field through these.

use serde::ser::{Serialize, SerializeSeq, Serializer};

/// A float or double written as proto3's JSON writes it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Float<T>(pub T);

/// A repeated float or double field written as proto3's JSON writes it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Floats<'a, T>(pub &'a [T]);

/// The string proto3's JSON writes for a value that is not finite.
fn non_finite(v: f64) -> &'static str {
    if v.is_nan() {
        "NaN"
    } else if v > 0.0 {
        "Infinity"
    } else {
        "-Infinity"
    }
}

impl Serialize for Float<f32> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        if self.0.is_finite() {
            s.serialize_f32(self.0)
        } else {
            s.serialize_str(non_finite(f64::from(self.0)))
        }
    }
}

impl Serialize for Float<f64> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        if self.0.is_finite() {
            s.serialize_f64(self.0)
        } else {
            s.serialize_str(non_finite(self.0))
        }
    }
}

impl<T: Copy> Serialize for Floats<'_, T>
where
    Float<T>: Serialize,
{
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut seq = s.serialize_seq(Some(self.0.len()))?;
        for &v in self.0 {
            seq.serialize_element(&Float(v))?;
        }
        seq.end()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn non_finite_values_are_strings_and_read_back() {
        let text = serde_json::to_string(&Floats(&[
            1.5f32,
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
        ]))
        .unwrap();
        assert_eq!(text, r#"[1.5,"NaN","Infinity","-Infinity"]"#);
        assert_eq!(serde_json::to_string(&Float(-2.25f64)).unwrap(), "-2.25");
        for (word, value) in [
            ("NaN", f64::NAN),
            ("Infinity", f64::INFINITY),
            ("-Infinity", f64::NEG_INFINITY),
        ] {
            let read: f64 = word.parse().unwrap();
            assert!(read == value || (read.is_nan() && value.is_nan()), "{word}");
        }
    }
}
