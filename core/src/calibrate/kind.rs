//! The lens models a calibration fits, named as people type them and as
//! Gyroflow writes them, with the coefficients each frees.

use serde::Serialize;

use crate::lens::Model;

/// The lens models a calibration fits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Kind {
    /// `OpenCVFisheye`: k₁..k₄.
    Fisheye,
    /// `OpenCVStandard`: k₁, k₂, p₁, p₂, k₃.
    Standard,
    /// `GenericPolynomial` with `terms` coefficients, c₀ = 1 (normalized).
    Generic {
        /// Coefficients in all, c₀ included (2–12).
        terms: usize,
    },
}

/// Why a model name is not understood.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "unknown model {0:?}: use fisheye (opencv_fisheye), standard (opencv_standard) or generic[:TERMS] (generic_polynomial, 2–12 coefficients with c0 = 1, default 5)"
)]
pub struct UnknownKind(pub String);

impl Kind {
    /// Parses `fisheye`, `standard`, `generic[:TERMS]` or Gyroflow's ids
    /// (`opencv_fisheye`, `opencv_standard`, `generic_polynomial[:TERMS]`).
    pub fn parse(s: &str) -> Result<Self, UnknownKind> {
        let unknown = || UnknownKind(s.to_owned());
        let (name, terms) = match s.split_once(':') {
            Some((n, t)) => (n, Some(t)),
            None => (s, None),
        };
        match (name.to_ascii_lowercase().as_str(), terms) {
            ("fisheye" | "opencv_fisheye", None) => Ok(Kind::Fisheye),
            ("standard" | "opencv_standard", None) => Ok(Kind::Standard),
            ("generic" | "generic_polynomial", terms) => {
                let terms = match terms {
                    None => 5,
                    Some(t) => t.parse::<usize>().map_err(|_| unknown())?,
                };
                (2..=12)
                    .contains(&terms)
                    .then_some(Kind::Generic { terms })
                    .ok_or_else(unknown)
            }
            _ => Err(unknown()),
        }
    }

    /// The model's name for people: "OpenCVFisheye", "GenericPolynomial (5 coefficients)".
    pub fn name(self) -> String {
        match self {
            Kind::Fisheye => "OpenCVFisheye".into(),
            Kind::Standard => "OpenCVStandard".into(),
            Kind::Generic { terms } => format!("GenericPolynomial ({terms} coefficients)"),
        }
    }

    /// The names of the coefficients the model has, in order.
    pub fn coefficient_names(self) -> Vec<String> {
        match self {
            Kind::Fisheye => ["k1", "k2", "k3", "k4"].map(String::from).to_vec(),
            Kind::Standard => ["k1", "k2", "p1", "p2", "k3"].map(String::from).to_vec(),
            Kind::Generic { terms } => (0..terms.clamp(2, 12)).map(|k| format!("c{k}")).collect(),
        }
    }

    /// Gyroflow's model id.
    pub fn id(self) -> &'static str {
        match self {
            Kind::Fisheye => "opencv_fisheye",
            Kind::Standard => "opencv_standard",
            Kind::Generic { .. } => "generic_polynomial",
        }
    }

    /// How many coefficients the fit varies.
    pub(super) fn free(self) -> usize {
        match self {
            Kind::Fisheye => 4,
            Kind::Standard => 5,
            Kind::Generic { terms } => terms.clamp(2, 12) - 1,
        }
    }

    /// The model's coefficients from the varied ones.
    pub(super) fn coefficients(self, free: &[f64]) -> Vec<f64> {
        match self {
            Kind::Generic { .. } => std::iter::once(1.0).chain(free.iter().copied()).collect(),
            _ => free.to_vec(),
        }
    }

    /// The model with the varied coefficients `free`.
    pub(super) fn model(self, free: &[f64]) -> Option<Model> {
        Model::from_parts(self.id(), &self.coefficients(free)).ok()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn model_names_parse_as_people_and_gyroflow_write_them() {
        assert_eq!(Kind::parse("fisheye"), Ok(Kind::Fisheye));
        assert_eq!(Kind::parse("OpenCV_Fisheye"), Ok(Kind::Fisheye));
        assert_eq!(Kind::parse("opencv_standard"), Ok(Kind::Standard));
        assert_eq!(Kind::parse("generic"), Ok(Kind::Generic { terms: 5 }));
        assert_eq!(
            Kind::parse("generic_polynomial:8"),
            Ok(Kind::Generic { terms: 8 })
        );
        for bad in [
            "generic:1",
            "generic:13",
            "generic:x",
            "fisheye:4",
            "poly",
            "",
        ] {
            assert!(Kind::parse(bad).is_err(), "{bad}");
        }
        assert_eq!(
            Kind::Generic { terms: 3 }.coefficient_names(),
            ["c0", "c1", "c2"]
        );
    }
}
