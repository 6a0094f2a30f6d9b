//! The camera body frame and the 48 IMU axis mappings.
//!
//! The spec says only that `imu_orientation` "XYZ" means the IMU axes match the
//! camera body. Gyroflow, the format's consumer, reads the body frame as
//! **X up, Y left, Z toward the back of the camera**: its integrators turn a gyro
//! sample g into (−g_y, g_x, g_z) and its renderer conjugates the result by
//! diag(1, −1, −1) (gyroflow `src/core/imu_integration`,
//! `src/core/stabilization/frame_transform.rs`). In OpenCV camera axes (x right,
//! y down, z forward, the axes the lens models use) a body vector b is therefore
//! the camera vector c = (−b_y, −b_x, −b_z). A still, level camera's
//! accelerometer reads (+9.81, 0, 0). gyrolens renders and writes telemetry in
//! this frame.
//!
//! An orientation string names, for each body axis in turn, the raw IMU axis it
//! comes from (`X`, `Y`, `Z`) and its sign (capital positive, lower case
//! negated): body\[i\] = ±raw\[axis of character i\], as Gyroflow applies it.
//! The 48 strings are the 24 rotations and the 24 mirror images.

use std::fmt;

/// Standard gravity, m/s²: what a still camera's accelerometer reads.
pub const GRAVITY_MPS2: f64 = 9.80665;

/// Camera (OpenCV axes) vector of a body-frame vector: (−b_y, −b_x, −b_z).
pub fn camera_from_body(b: [f64; 3]) -> [f64; 3] {
    [-b[1], -b[0], -b[2]]
}

/// Body-frame vector of a camera (OpenCV axes) vector; the map is its own inverse.
pub fn body_from_camera(c: [f64; 3]) -> [f64; 3] {
    [-c[1], -c[0], -c[2]]
}

/// The body axis that points up on a level camera (+X).
pub const BODY_UP: [f64; 3] = [1.0, 0.0, 0.0];

/// One of the 48 signed axis permutations an `imu_orientation` string names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct AxisMapping {
    /// For each output (body) axis, the raw axis it takes (0 = X, 1 = Y, 2 = Z).
    source: [u8; 3],
    /// For each output axis, whether the raw value is negated.
    negate: [bool; 3],
}

/// Why a string is not an orientation.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "{0:?} is not an IMU orientation: it takes three of X, Y, Z (each once; lower case negates), e.g. \"XYZ\" or \"yXz\""
)]
pub struct NotAnOrientation(pub String);

impl AxisMapping {
    /// The identity, "XYZ".
    pub const IDENTITY: AxisMapping = AxisMapping {
        source: [0, 1, 2],
        negate: [false; 3],
    };

    /// Parses an orientation string such as `"XYZ"` or `"yXz"`.
    pub fn parse(s: &str) -> Result<Self, NotAnOrientation> {
        let bytes = s.as_bytes();
        let err = || NotAnOrientation(s.to_string());
        if bytes.len() != 3 {
            return Err(err());
        }
        let mut source = [0u8; 3];
        let mut negate = [false; 3];
        for (i, &b) in bytes.iter().enumerate() {
            let (axis, neg) = match b {
                b'X' => (0, false),
                b'Y' => (1, false),
                b'Z' => (2, false),
                b'x' => (0, true),
                b'y' => (1, true),
                b'z' => (2, true),
                _ => return Err(err()),
            };
            source[i] = axis;
            negate[i] = neg;
        }
        let mut seen = [false; 3];
        for &a in &source {
            if std::mem::replace(&mut seen[usize::from(a)], true) {
                return Err(err());
            }
        }
        Ok(Self { source, negate })
    }

    /// All 48 mappings: the 24 rotations first (identity leading), then the 24 mirrored.
    pub fn all() -> Vec<AxisMapping> {
        const PERMUTATIONS: [[u8; 3]; 6] = [
            [0, 1, 2],
            [0, 2, 1],
            [1, 0, 2],
            [1, 2, 0],
            [2, 0, 1],
            [2, 1, 0],
        ];
        let mut all: Vec<AxisMapping> = PERMUTATIONS
            .iter()
            .flat_map(|&source| {
                (0..8u8).map(move |bits| AxisMapping {
                    source,
                    negate: [bits & 1 != 0, bits & 2 != 0, bits & 4 != 0],
                })
            })
            .collect();
        all.sort_by_key(|m| (!m.is_rotation(), *m != Self::IDENTITY));
        all
    }

    /// Body vector of a raw IMU vector (what a consumer computes from the string).
    pub fn apply(&self, raw: [f64; 3]) -> [f64; 3] {
        std::array::from_fn(|i| {
            let v = raw[usize::from(self.source[i])];
            if self.negate[i] { -v } else { v }
        })
    }

    /// The mapping that undoes this one: `inverse().apply(apply(v)) == v`.
    pub fn inverse(&self) -> AxisMapping {
        let mut source = [0u8; 3];
        let mut negate = [false; 3];
        for i in 0..3 {
            let j = usize::from(self.source[i]);
            source[j] = i as u8;
            negate[j] = self.negate[i];
        }
        AxisMapping { source, negate }
    }

    /// The 3×3 matrix M with body = M · raw, row-major.
    pub fn matrix(&self) -> [[f64; 3]; 3] {
        std::array::from_fn(|i| {
            std::array::from_fn(|j| {
                if usize::from(self.source[i]) == j {
                    if self.negate[i] { -1.0 } else { 1.0 }
                } else {
                    0.0
                }
            })
        })
    }

    /// Whether the mapping is a proper rotation (determinant +1) rather than a mirror image.
    pub fn is_rotation(&self) -> bool {
        let m = self.matrix();
        let det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
        det > 0.0
    }
}

impl fmt::Display for AxisMapping {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for i in 0..3 {
            let c = [b'X', b'Y', b'Z'][usize::from(self.source[i])];
            let c = if self.negate[i] {
                c.to_ascii_lowercase()
            } else {
                c
            };
            write!(f, "{}", c as char)?;
        }
        Ok(())
    }
}

/// The mapping the header declares (`XYZ` when it declares none or one that is no mapping).
pub fn declared_mapping(clip: &crate::clip::Clip) -> AxisMapping {
    clip.header()
        .and_then(|h| h.camera.as_ref())
        .and_then(|c| c.imu_orientation.as_deref())
        .and_then(|s| AxisMapping::parse(s).ok())
        .unwrap_or_else(|| AxisMapping::parse("XYZ").expect("XYZ is a mapping"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn there_are_48_distinct_mappings_half_of_them_rotations() {
        let all = AxisMapping::all();
        assert_eq!(all.len(), 48);
        let names: std::collections::BTreeSet<String> = all.iter().map(|m| m.to_string()).collect();
        assert_eq!(names.len(), 48);
        assert_eq!(all.iter().filter(|m| m.is_rotation()).count(), 24);
        assert_eq!(all[0], AxisMapping::IDENTITY);
        assert!(all[..24].iter().all(AxisMapping::is_rotation));
    }

    #[test]
    fn strings_round_trip_and_apply_as_gyroflow_does() {
        for m in AxisMapping::all() {
            assert_eq!(AxisMapping::parse(&m.to_string()), Ok(m));
        }
        // Gyroflow's orient(): output i takes ±input[char i].
        let m = AxisMapping::parse("yXz").unwrap();
        assert_eq!(m.apply([1.0, 2.0, 3.0]), [-2.0, 1.0, -3.0]);
        assert!(!m.is_rotation(), "one swap and two flips: a mirror image");
        assert!(
            AxisMapping::parse("yXZ").unwrap().is_rotation(),
            "a quarter turn about Z"
        );
    }

    #[test]
    fn the_inverse_undoes_the_mapping() {
        let v = [0.3, -1.7, 2.9];
        for m in AxisMapping::all() {
            assert_eq!(m.inverse().apply(m.apply(v)), v, "{m}");
            assert_eq!(m.apply(m.inverse().apply(v)), v, "{m}");
        }
    }

    #[test]
    fn bad_strings_are_refused() {
        for s in ["", "XY", "XYZX", "XXZ", "xXZ", "ABC", "XY1"] {
            assert!(AxisMapping::parse(s).is_err(), "{s}");
        }
    }

    #[test]
    fn the_body_frame_is_x_up_y_left_z_back() {
        // OpenCV camera: up is −y, left is −x, back is −z.
        assert_eq!(camera_from_body([1.0, 0.0, 0.0]), [-0.0, -1.0, -0.0]);
        assert_eq!(camera_from_body([0.0, 1.0, 0.0]), [-1.0, -0.0, -0.0]);
        assert_eq!(camera_from_body([0.0, 0.0, 1.0]), [-0.0, -0.0, -1.0]);
        // Gyroflow: v = (−g_y, g_x, g_z), then conjugation by diag(1, −1, −1).
        let g = [0.4, -1.1, 2.5];
        let v = [-g[1], g[0], g[2]];
        assert_eq!(camera_from_body(g), [v[0], -v[1], -v[2]]);
        assert_eq!(body_from_camera(camera_from_body(g)), g);
    }
}
