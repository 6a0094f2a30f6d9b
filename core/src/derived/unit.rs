//! The unit of a derived series' expression, worked out from its series'
//! units where it is defined: sums and differences of like units, scaling by
//! numbers, products, quotients and whole powers, square roots of squares,
//! `NAME_integral` (× s) and `NAME_derivative` (/ s). Where it is not
//! (`deg/s + m/s²`, `sin(deg)`), there is no unit, and the caller says so.
//!
//! The expression is parsed by exmex, as [`derive`](super::derive) parses it,
//! with operators that act on units instead of numbers.

use std::collections::BTreeMap;
use std::fmt;
use std::str::FromStr;

use exmex::prelude::*;
use exmex::{BinOp, MakeOperators, Operator};

use super::expand_norms;

/// A unit as powers of named base units (`deg/s²` is deg¹ s⁻²); no powers at
/// all is a pure number.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Unit(BTreeMap<String, i32>);

impl Unit {
    /// Reads a series' unit as the app writes it: `deg/s`, `m/s²`, `nm·s`,
    /// `µT`; a name with spaces (`sensor px`) is one base unit of its own;
    /// `ratio` and `component` are pure numbers.
    pub fn parse(text: &str) -> Unit {
        let text = text.trim();
        if text.is_empty() || text == "ratio" || text == "component" {
            return Unit::default();
        }
        if text.contains(' ') {
            return Unit::base(text);
        }
        let mut unit = Unit::default();
        for (k, part) in text.split('/').enumerate() {
            let sign = if k == 0 { 1 } else { -1 };
            for factor in part.split('·').filter(|f| !f.is_empty()) {
                let (name, power) = match factor.strip_suffix('²') {
                    Some(n) => (n, 2),
                    None => match factor.strip_suffix('³') {
                        Some(n) => (n, 3),
                        None => (factor, 1),
                    },
                };
                unit = unit.times(&Unit::base(name).power(power * sign));
            }
        }
        unit
    }

    fn base(name: &str) -> Unit {
        Unit(BTreeMap::from([(name.to_owned(), 1)]))
    }

    /// Seconds, the unit integrals multiply by and derivatives divide by.
    pub fn second() -> Unit {
        Unit::base("s")
    }

    /// Whether this is a pure number.
    pub fn is_number(&self) -> bool {
        self.0.is_empty()
    }

    /// This unit times `other`.
    pub fn times(&self, other: &Unit) -> Unit {
        let mut out = self.0.clone();
        for (name, p) in &other.0 {
            *out.entry(name.clone()).or_insert(0) += p;
        }
        out.retain(|_, p| *p != 0);
        Unit(out)
    }

    /// This unit to the whole power `n`.
    pub fn power(&self, n: i32) -> Unit {
        let mut out: BTreeMap<String, i32> =
            self.0.iter().map(|(k, p)| (k.clone(), p * n)).collect();
        out.retain(|_, p| *p != 0);
        Unit(out)
    }

    /// The square root, when every power is even.
    fn root(&self) -> Option<Unit> {
        self.0
            .values()
            .all(|p| p % 2 == 0)
            .then(|| Unit(self.0.iter().map(|(k, p)| (k.clone(), p / 2)).collect()))
    }
}

impl fmt::Display for Unit {
    /// `deg/s²`, `nm·s`, `1/s`; a pure number is empty.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let write = |parts: Vec<(&String, i32)>| -> String {
            parts
                .into_iter()
                .map(|(name, p)| match p {
                    1 => name.clone(),
                    2 => format!("{name}²"),
                    3 => format!("{name}³"),
                    p => format!("{name}^{p}"),
                })
                .collect::<Vec<_>>()
                .join("·")
        };
        let up: Vec<_> = self
            .0
            .iter()
            .filter(|(_, p)| **p > 0)
            .map(|(n, p)| (n, *p))
            .collect();
        let down: Vec<_> = self
            .0
            .iter()
            .filter(|(_, p)| **p < 0)
            .map(|(n, p)| (n, -*p))
            .collect();
        match (up.is_empty(), down.is_empty()) {
            (true, true) => Ok(()),
            (false, true) => f.write_str(&write(up)),
            (true, false) => write!(f, "1/{}", write(down)),
            (false, false) => write!(f, "{}/{}", write(up), write(down)),
        }
    }
}

/// What the operators carry: the unit (`None` once it is undefined), and
/// the value when the operand is a number written in the expression (an
/// exponent must be one).
#[derive(Debug, Clone, Default)]
struct Dim {
    unit: Option<Unit>,
    number: Option<f64>,
}

impl Dim {
    fn number(v: f64) -> Dim {
        Dim {
            unit: Some(Unit::default()),
            number: Some(v),
        }
    }

    fn of(unit: Option<Unit>) -> Dim {
        Dim { unit, number: None }
    }
}

impl FromStr for Dim {
    type Err = std::num::ParseFloatError;

    /// A literal in the expression: a pure number.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        s.parse::<f64>().map(Dim::number)
    }
}

/// A sum or difference: like units; a number written in the expression
/// takes the other side's unit (an offset, `gyro_x + 1`).
fn like(a: Dim, b: Dim, value: fn(f64, f64) -> f64) -> Dim {
    let number = a.number.zip(b.number).map(|(x, y)| value(x, y));
    let unit = match (&a, &b) {
        (
            Dim {
                number: Some(_), ..
            },
            _,
        ) => b.unit,
        (
            _,
            Dim {
                number: Some(_), ..
            },
        ) => a.unit,
        _ => a.unit.filter(|u| b.unit.as_ref() == Some(u)),
    };
    Dim { unit, number }
}

/// A function defined on pure numbers only (`sin`, `exp`, `ln`): a pure number
/// of a pure number, else undefined.
fn of_number(a: Dim) -> Dim {
    Dim::of(a.unit.filter(Unit::is_number))
}

/// The same unit (`abs`, `-`, `round`).
fn same(a: Dim) -> Dim {
    Dim::of(a.unit)
}

#[derive(Clone, Debug)]
struct UnitOps;

impl MakeOperators<Dim> for UnitOps {
    fn make<'a>() -> Vec<Operator<'a, Dim>> {
        let bin = |apply: fn(Dim, Dim) -> Dim, prio, is_commutative| BinOp {
            apply,
            prio,
            is_commutative,
        };
        let mut ops = vec![
            Operator::make_bin(
                "^",
                bin(
                    |a, b| {
                        let n = b.number.filter(|n| n.fract() == 0.0 && n.abs() <= 16.0);
                        let unit = n.and_then(|n| a.unit.as_ref().map(|u| u.power(n as i32)));
                        let number = a.number.zip(b.number).map(|(x, y)| x.powf(y));
                        Dim { unit, number }
                    },
                    4,
                    false,
                ),
            ),
            Operator::make_bin(
                "*",
                bin(
                    |a, b| Dim {
                        unit: a.unit.zip(b.unit).map(|(x, y)| x.times(&y)),
                        number: a.number.zip(b.number).map(|(x, y)| x * y),
                    },
                    2,
                    true,
                ),
            ),
            Operator::make_bin(
                "/",
                bin(
                    |a, b| Dim {
                        unit: a.unit.zip(b.unit).map(|(x, y)| x.times(&y.power(-1))),
                        number: a.number.zip(b.number).map(|(x, y)| x / y),
                    },
                    3,
                    false,
                ),
            ),
            Operator::make_bin_unary("+", bin(|a, b| like(a, b, |x, y| x + y), 0, true), |a| a),
            Operator::make_bin_unary("-", bin(|a, b| like(a, b, |x, y| x - y), 1, false), |a| {
                Dim {
                    number: a.number.map(|x| -x),
                    unit: a.unit,
                }
            }),
            Operator::make_bin("min", bin(|a, b| like(a, b, f64::min), 0, false)),
            Operator::make_bin("max", bin(|a, b| like(a, b, f64::max), 0, false)),
            Operator::make_bin(
                "atan2",
                bin(
                    |y, x| {
                        Dim::of(
                            y.unit
                                .filter(|u| x.unit.as_ref() == Some(u))
                                .map(|_| Unit::default()),
                        )
                    },
                    0,
                    false,
                ),
            ),
            Operator::make_unary("sqrt", |a| Dim::of(a.unit.and_then(|u| u.root()))),
        ];
        for name in ["abs", "signum", "floor", "round", "ceil", "trunc", "fract"] {
            ops.push(Operator::make_unary(name, same));
        }
        for name in [
            "sin", "cos", "tan", "asin", "acos", "atan", "sinh", "cosh", "tanh", "asinh", "acosh",
            "atanh", "exp", "cbrt", "ln", "log2", "log10", "log",
        ] {
            ops.push(Operator::make_unary(name, of_number));
        }
        for (name, v) in [
            ("PI", std::f64::consts::PI),
            ("π", std::f64::consts::PI),
            ("E", std::f64::consts::E),
            ("e", std::f64::consts::E),
            ("TAU", std::f64::consts::TAU),
            ("τ", std::f64::consts::TAU),
        ] {
            ops.push(Operator::make_constant(name, Dim::number(v)));
        }
        ops
    }
}

/// The unit of `expression` given each series' unit (`unit_of` gives a
/// name's unit as the app writes it, `None` for no such series), with the
/// `_integral` and `_derivative` suffixes and `norm(NAME)` understood as
/// [`derive`](super::derive) understands them. `None` when the expression's
/// unit is undefined (unlike units added, a unit under `sin`) or it cannot
/// be read; `Some` of a pure number (empty) for a ratio of like units.
pub fn unit_of_expression(
    expression: &str,
    unit_of: &dyn Fn(&str) -> Option<String>,
) -> Option<Unit> {
    let series_unit = |name: &str| -> Option<Unit> {
        if let Some(u) = unit_of(name) {
            return Some(Unit::parse(&u));
        }
        if let Some(base) = name.strip_suffix("_integral") {
            return unit_of(base).map(|u| Unit::parse(&u).times(&Unit::second()));
        }
        let base = name.strip_suffix("_derivative")?;
        unit_of(base).map(|u| Unit::parse(&u).times(&Unit::second().power(-1)))
    };
    let text = expand_norms(expression.trim(), &|n| series_unit(n).is_some()).ok()?;
    let parsed = FlatEx::<Dim, UnitOps>::parse(&text).ok()?;
    let inputs: Vec<Dim> = parsed
        .var_names()
        .iter()
        .map(|n| series_unit(n).map(|u| Dim::of(Some(u))))
        .collect::<Option<_>>()?;
    parsed.eval(&inputs).ok()?.unit
}

#[cfg(test)]
mod tests {
    use super::*;

    fn units(name: &str) -> Option<String> {
        match name {
            "gyro_x" | "gyro_y" | "gyro_z" => Some("deg/s".into()),
            "accel_x" | "accel_y" => Some("m/s²".into()),
            "euler_roll" => Some("deg".into()),
            "ois_x" => Some("nm".into()),
            "iso" => Some("ISO".into()),
            "zoom" => Some("ratio".into()),
            "sensor" => Some("sensor px".into()),
            _ => None,
        }
    }

    fn unit(e: &str) -> Option<String> {
        unit_of_expression(e, &units).map(|u| u.to_string())
    }

    #[test]
    fn units_read_and_write_back() {
        for text in ["deg/s", "m/s²", "nm·s", "µT", "deg/s³", "1/s", "ISO"] {
            assert_eq!(Unit::parse(text).to_string(), text);
        }
        assert!(Unit::parse("ratio").is_number());
        assert_eq!(Unit::parse("sensor px").to_string(), "sensor px");
        assert_eq!(
            Unit::parse("deg/s").times(&Unit::second()).to_string(),
            "deg"
        );
    }

    #[test]
    fn like_units_sum_and_scaled_units_scale() {
        // The expression: the integrated gyro less the Euler angle.
        assert_eq!(unit("gyro_x_integral - euler_roll").as_deref(), Some("deg"));
        assert_eq!(unit("2.5 * ois_x").as_deref(), Some("nm"));
        assert_eq!(unit("ois_x / 1000").as_deref(), Some("nm"));
        assert_eq!(unit("gyro_x + 1").as_deref(), Some("deg/s"));
        assert_eq!(unit("gyro_x_derivative").as_deref(), Some("deg/s²"));
        assert_eq!(unit("accel_x_integral").as_deref(), Some("m/s"));
        assert_eq!(unit("norm(gyro)").as_deref(), Some("deg/s"));
        assert_eq!(unit("sqrt(gyro_x^2 + gyro_y^2)").as_deref(), Some("deg/s"));
        assert_eq!(unit("gyro_x * gyro_y").as_deref(), Some("deg²/s²"));
        assert_eq!(unit("abs(-euler_roll)").as_deref(), Some("deg"));
        assert_eq!(unit("min(gyro_x, gyro_y)").as_deref(), Some("deg/s"));
        // A ratio of like units is a pure number, and so is a function of one.
        assert_eq!(unit("gyro_x / gyro_y").as_deref(), Some(""));
        assert_eq!(unit("sin(zoom)").as_deref(), Some(""));
    }

    #[test]
    fn where_no_unit_is_defined_there_is_none() {
        assert_eq!(unit("gyro_x + accel_x"), None);
        assert_eq!(unit("sin(euler_roll)"), None);
        assert_eq!(unit("sqrt(gyro_x)"), None);
        assert_eq!(unit("gyro_x ^ euler_roll"), None);
        assert_eq!(unit("gyro_q"), None);
        assert_eq!(unit("gyro_x +* ("), None);
    }
}
