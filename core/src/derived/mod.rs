//! Derived series: an expression over named series (`gyro_x_integral -
//! euler_roll`, `2.5 * ois_x`, `norm(accel)`), evaluated on the densest
//! input's sample times over the span every input covers, the others read
//! by linear interpolation. `NAME_integral` and `NAME_derivative` name a
//! series' running integral (over s) and derivative (per s); `norm(NAME)` is
//! the length of `NAME_x`, `NAME_y` and (if there is one) `NAME_z`. The
//! expression's unit is worked out in [`unit`].

pub mod unit;

use exmex::prelude::*;

use crate::timeline::{derivative_per_s, integral_s};

/// A series of samples: times in µs and values.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Sampled {
    /// Sample times, µs, non-decreasing.
    pub time_us: Vec<f64>,
    /// The value at each time (NaN where there is none).
    pub values: Vec<f32>,
}

/// Why an expression gives no series.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum DeriveError {
    /// The text is not an expression.
    #[error("not an expression: {0}")]
    Syntax(String),
    /// A name is no series; `known` lists the names there are.
    #[error("no series is called {name:?}; the series are {known}")]
    Unknown {
        /// The unknown name.
        name: String,
        /// Every known name, joined.
        known: String,
    },
    /// `norm(NAME)` names no NAME_x and NAME_y.
    #[error("norm({0}) needs {0}_x and {0}_y")]
    NoComponents(String),
    /// The expression names no series.
    #[error("the expression names no series")]
    Constant,
    /// The inputs share no time.
    #[error("the series share no time span")]
    NoOverlap,
}

/// A transform of a series' values, given its sample times (µs).
type SeriesTransform = fn(&[f64], &[f32]) -> Vec<f32>;

/// The suffixes that transform a named series, and the transform.
const TRANSFORMS: [(&str, SeriesTransform); 2] =
    [("_integral", integral_s), ("_derivative", derivative_per_s)];

/// The series `name` means: one of `lookup`'s, or a transform of one.
fn resolve(name: &str, lookup: &dyn Fn(&str) -> Option<Sampled>) -> Option<Sampled> {
    if let Some(s) = lookup(name) {
        return Some(s);
    }
    TRANSFORMS.iter().find_map(|(suffix, transform)| {
        let base = lookup(name.strip_suffix(suffix)?)?;
        let values = transform(&base.time_us, &base.values);
        Some(Sampled {
            time_us: base.time_us,
            values,
        })
    })
}

/// `expression` with every `norm(NAME)` written out as the square root of
/// its components' squares.
fn expand_norms(expression: &str, exists: &dyn Fn(&str) -> bool) -> Result<String, DeriveError> {
    let mut out = String::with_capacity(expression.len());
    let mut rest = expression;
    while let Some(at) = rest.find("norm(") {
        // A longer name ending in "norm" (e.g. "my_norm(") is not the function.
        let before = rest[..at].chars().next_back();
        if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
            out.push_str(&rest[..at + 5]);
            rest = &rest[at + 5..];
            continue;
        }
        out.push_str(&rest[..at]);
        let inside = &rest[at + 5..];
        let close = inside
            .find(')')
            .ok_or_else(|| DeriveError::Syntax(format!("norm( is not closed in {expression:?}")))?;
        let name = inside[..close].trim();
        let parts: Vec<String> = ["x", "y", "z"]
            .iter()
            .map(|axis| format!("{name}_{axis}"))
            .filter(|n| exists(n))
            .collect();
        if parts.len() < 2 {
            return Err(DeriveError::NoComponents(name.to_owned()));
        }
        let squares: Vec<String> = parts.iter().map(|p| format!("{p}^2")).collect();
        out.push_str(&format!("sqrt({})", squares.join("+")));
        rest = &inside[close + 1..];
    }
    out.push_str(rest);
    Ok(out)
}

/// Reads a series at increasing times by linear interpolation, walking
/// forward (so a whole series is read in one pass, not a search per time).
struct Reader<'a> {
    series: &'a Sampled,
    next: usize,
}

impl<'a> Reader<'a> {
    fn new(series: &'a Sampled) -> Self {
        Self { series, next: 0 }
    }

    /// The value at `t` µs, not before the last time asked (NaN outside the
    /// series, or next to a NaN sample).
    fn at(&mut self, t: f64) -> f64 {
        let s = self.series;
        let n = s.time_us.len().min(s.values.len());
        while self.next < n && s.time_us[self.next] < t {
            self.next += 1;
        }
        let i = self.next;
        if i < n && s.time_us[i] == t {
            return f64::from(s.values[i]);
        }
        if i == 0 || i >= n {
            return f64::NAN;
        }
        let (t0, t1) = (s.time_us[i - 1], s.time_us[i]);
        let (v0, v1) = (f64::from(s.values[i - 1]), f64::from(s.values[i]));
        v0 + (v1 - v0) * (t - t0) / (t1 - t0)
    }
}

/// Evaluates `expression` over the series `lookup` names (`known` lists
/// them, for the error a wrong name gets).
pub fn derive(
    expression: &str,
    lookup: &dyn Fn(&str) -> Option<Sampled>,
    known: &[String],
) -> Result<Sampled, DeriveError> {
    let text = expand_norms(expression.trim(), &|n| resolve(n, lookup).is_some())?;
    let parsed = FlatEx::<f64>::parse(&text).map_err(|e| DeriveError::Syntax(e.to_string()))?;
    let inputs: Vec<Sampled> = parsed
        .var_names()
        .iter()
        .map(|name| {
            resolve(name, lookup).ok_or_else(|| DeriveError::Unknown {
                name: name.clone(),
                known: known.join(", "),
            })
        })
        .collect::<Result<_, _>>()?;
    let Some(densest) = inputs.iter().max_by_key(|s| s.time_us.len()) else {
        return Err(DeriveError::Constant);
    };
    let span = |s: &Sampled| (s.time_us.first().copied(), s.time_us.last().copied());
    let (mut start, mut end) = (f64::NEG_INFINITY, f64::INFINITY);
    for s in &inputs {
        let (Some(a), Some(b)) = span(s) else {
            return Err(DeriveError::NoOverlap);
        };
        start = start.max(a);
        end = end.min(b);
    }
    if start > end {
        return Err(DeriveError::NoOverlap);
    }
    let mut values = vec![0.0; inputs.len()];
    let mut readers: Vec<Reader> = inputs.iter().map(Reader::new).collect();
    let mut out = Sampled::default();
    for &t in densest
        .time_us
        .iter()
        .filter(|t| (start..=end).contains(*t))
    {
        for (v, r) in values.iter_mut().zip(&mut readers) {
            *v = r.at(t);
        }
        let y = parsed.eval(&values).unwrap_or(f64::NAN);
        out.time_us.push(t);
        out.values.push(y as f32);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn series(times: &[f64], values: &[f32]) -> Sampled {
        Sampled {
            time_us: times.to_vec(),
            values: values.to_vec(),
        }
    }

    /// gyro_x: 1 000 µs apart, value = t in s; euler_roll: 3 000 µs apart, 10.
    fn lookup(name: &str) -> Option<Sampled> {
        let t: Vec<f64> = (0..=10).map(|i| f64::from(i) * 1000.0).collect();
        match name {
            "gyro_x" => Some(series(
                &t,
                &t.iter().map(|t| (t * 1e-6) as f32).collect::<Vec<_>>(),
            )),
            "gyro_y" => Some(series(&t, &[3.0; 11])),
            "gyro_z" => Some(series(&t, &[4.0; 11])),
            "euler_roll" => Some(series(&[1000.0, 4000.0, 7000.0], &[10.0, 10.0, 10.0])),
            _ => None,
        }
    }

    fn known() -> Vec<String> {
        ["gyro_x", "gyro_y", "gyro_z", "euler_roll"]
            .map(String::from)
            .to_vec()
    }

    #[test]
    fn a_difference_runs_on_the_densest_times_where_both_exist() {
        let d = derive("gyro_x - euler_roll", &lookup, &known()).unwrap();
        // gyro_x's times within euler_roll's span, 1 000–7 000 µs.
        assert_eq!(
            d.time_us,
            [1000.0, 2000.0, 3000.0, 4000.0, 5000.0, 6000.0, 7000.0]
        );
        for (t, v) in d.time_us.iter().zip(&d.values) {
            assert!((f64::from(*v) - (t * 1e-6 - 10.0)).abs() < 1e-6, "{t}: {v}");
        }
    }

    #[test]
    fn scale_norm_and_transforms_are_what_they_say() {
        let d = derive("2.5 * gyro_y", &lookup, &known()).unwrap();
        assert!(d.values.iter().all(|v| *v == 7.5));
        // norm of (t, 3, 4) at t = 0 is 5.
        let n = derive("norm(gyro)", &lookup, &known()).unwrap();
        assert_eq!(n.values[0], 5.0);
        // ∫ t dt = t²/2 (the trapezoid rule is exact for a line), d/dt t = 1.
        let i = derive("gyro_x_integral", &lookup, &known()).unwrap();
        assert!((f64::from(i.values[10]) - 0.01f64.powi(2) / 2.0).abs() < 1e-9);
        let dt = derive("gyro_x_derivative", &lookup, &known()).unwrap();
        assert!(
            dt.values.iter().all(|v| (v - 1.0).abs() < 1e-4),
            "{:?}",
            dt.values
        );
    }

    #[test]
    fn interpolation_is_linear_between_samples() {
        let s = series(&[0.0, 10.0, 20.0], &[1.0, 3.0, f32::NAN]);
        let mut r = Reader::new(&s);
        assert!(r.at(-1.0).is_nan());
        assert_eq!(r.at(5.0), 2.0);
        assert_eq!(r.at(10.0), 3.0);
        assert!(r.at(15.0).is_nan(), "next to a NaN sample");
        assert!(r.at(21.0).is_nan());
    }

    #[test]
    fn what_cannot_be_evaluated_says_why() {
        let unknown = derive("gyro_q + 1", &lookup, &known()).unwrap_err();
        assert!(
            matches!(&unknown, DeriveError::Unknown { name, known } if name == "gyro_q" && known.contains("gyro_x")),
            "{unknown:?}"
        );
        assert!(matches!(
            derive("gyro_x +* (", &lookup, &known()),
            Err(DeriveError::Syntax(_))
        ));
        assert_eq!(
            derive("2 + 3", &lookup, &known()),
            Err(DeriveError::Constant)
        );
        assert_eq!(
            derive("norm(euler)", &lookup, &known()),
            Err(DeriveError::NoComponents("euler".into()))
        );
        assert!(matches!(
            derive("norm(gyro", &lookup, &known()),
            Err(DeriveError::Syntax(_))
        ));
    }
}
