//! Two renders of one picture set side by side (the GPU's against the CPU's).

use gyrolens_core::images::rgba::RgbaImage;

/// How two same-sized renders agree.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Agreement {
    /// The mean difference of the colour channels where both cover, levels.
    pub mean: f64,
    /// Pixels both cover (alpha above 0 in each).
    pub both: usize,
    /// Pixels only one covers (the coverage edge).
    pub one: usize,
}

/// How `a` and `b` (the same size) agree.
pub fn agreement(a: &RgbaImage, b: &RgbaImage) -> Agreement {
    assert_eq!(
        (a.width, a.height),
        (b.width, b.height),
        "renders of one size"
    );
    let (mut sum, mut both, mut one) = (0u64, 0usize, 0usize);
    for (p, q) in a.data.chunks_exact(4).zip(b.data.chunks_exact(4)) {
        match (p[3] > 0, q[3] > 0) {
            (true, true) => {
                both += 1;
                sum += (0..3).map(|k| u64::from(p[k].abs_diff(q[k]))).sum::<u64>();
            }
            (false, false) => {}
            _ => one += 1,
        }
    }
    Agreement {
        mean: sum as f64 / (3.0 * both.max(1) as f64),
        both,
        one,
    }
}
