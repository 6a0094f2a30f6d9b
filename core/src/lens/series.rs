//! Every model's forward projection in the few shapes a GPU shader evaluates:
//! a power series in θ, a power series in tan θ, or OpenCV's full standard map.
//! The preview's shader receives exactly these numbers.

use super::{Model, Standard};

/// A model's forward projection in a shape a shader can evaluate.
#[derive(Debug, Clone, PartialEq)]
pub enum ShaderModel {
    /// ρ(θ) = Σ cᵢ θ^(i+1) (OpenCVFisheye, GenericPolynomial).
    AngleSeries(Vec<f64>),
    /// ρ(θ) = Σ cᵢ r^(i+1) with r = tan θ (NoDistortion and the Lensfun models).
    TangentSeries(Vec<f64>),
    /// OpenCVStandard with all of its terms.
    Standard {
        /// k₁..k₆.
        k: [f64; 6],
        /// p₁, p₂.
        p: [f64; 2],
        /// s₁..s₄.
        s: [f64; 4],
        /// The tilt projection matrix (row-major), identity without τ.
        tilt: [[f64; 3]; 3],
    },
}

impl ShaderModel {
    /// The shader form of `model`.
    pub fn of(model: &Model) -> Self {
        match model {
            Model::Pinhole(_) => ShaderModel::TangentSeries(vec![1.0]),
            Model::Fisheye(m) => {
                let [k1, k2, k3, k4] = m.k;
                ShaderModel::AngleSeries(vec![1.0, 0.0, k1, 0.0, k2, 0.0, k3, 0.0, k4])
            }
            Model::Generic(m) => ShaderModel::AngleSeries(m.c.clone()),
            Model::Poly3(m) => ShaderModel::TangentSeries(vec![1.0, 0.0, m.k1]),
            Model::Poly5(m) => ShaderModel::TangentSeries(vec![1.0, 0.0, m.k[0], 0.0, m.k[1]]),
            Model::PtLens(m) => {
                let [a, b, c] = m.abc;
                ShaderModel::TangentSeries(vec![1.0, c, b, a])
            }
            Model::Standard(m) => standard(m),
        }
    }

    /// The series coefficients (empty for the standard model).
    pub fn series(&self) -> &[f64] {
        match self {
            ShaderModel::AngleSeries(c) | ShaderModel::TangentSeries(c) => c,
            ShaderModel::Standard { .. } => &[],
        }
    }
}

fn standard(m: &Standard) -> ShaderModel {
    ShaderModel::Standard {
        k: m.k,
        p: m.p,
        s: m.s,
        tilt: m.tilt(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn models() -> Vec<Model> {
        vec![
            Model::from_parts("pinhole", &[]).unwrap(),
            Model::from_parts("opencv_fisheye", &[0.05, -0.01, 0.004, -0.001]).unwrap(),
            Model::from_parts("generic_polynomial", &[1.0, 0.01, -0.05, 0.002]).unwrap(),
            Model::from_parts("poly3", &[-0.07]).unwrap(),
            Model::from_parts("poly5", &[-0.1, 0.02]).unwrap(),
            Model::from_parts("ptlens", &[0.01, -0.03, 0.02]).unwrap(),
        ]
    }

    #[test]
    fn series_reproduce_every_radial_profile() {
        for model in models() {
            let p = model.projection();
            let form = ShaderModel::of(&model);
            for i in 1..40 {
                let theta = 0.02 * f64::from(i);
                let x = match form {
                    ShaderModel::AngleSeries(_) => theta,
                    _ => theta.tan(),
                };
                let want = p.radius(theta);
                // Σ cᵢ x^(i+1) is GenericPolynomial's radius with x in place of θ.
                let got = crate::lens::generic::radius(form.series(), x);
                assert!(
                    (got - want).abs() < 1e-12 * want.max(1.0),
                    "{} at {theta}: {got} vs {want}",
                    p.name()
                );
            }
        }
    }

    #[test]
    fn the_standard_form_keeps_every_term() {
        let c = [
            -0.2, 0.05, 1e-3, -2e-3, 0.01, 0.1, 0.02, 0.003, 1e-4, 2e-4, 3e-4, 4e-4, 0.01, -0.02,
        ];
        let model = Model::from_parts("opencv_standard", &c).unwrap();
        let ShaderModel::Standard { k, p, s, tilt } = ShaderModel::of(&model) else {
            panic!("not the standard form")
        };
        assert_eq!(k, [-0.2, 0.05, 0.01, 0.1, 0.02, 0.003]);
        assert_eq!(p, [1e-3, -2e-3]);
        assert_eq!(s, [1e-4, 2e-4, 3e-4, 4e-4]);
        // The matrix maps a distorted point as the model does.
        let Model::Standard(m) = &model else {
            unreachable!()
        };
        let [xd, yd] = m.distort(0.3, -0.2, false);
        let plain = Standard::new(&c[..12]).unwrap().distort(0.3, -0.2, false);
        let w = tilt[2][0] * plain[0] + tilt[2][1] * plain[1] + tilt[2][2];
        let x = (tilt[0][0] * plain[0] + tilt[0][1] * plain[1] + tilt[0][2]) / w;
        let y = (tilt[1][0] * plain[0] + tilt[1][1] * plain[1] + tilt[1][2]) / w;
        assert!(
            (x - xd).abs() < 1e-15 && (y - yd).abs() < 1e-15,
            "{x} {y} vs {xd} {yd}"
        );
    }
}
