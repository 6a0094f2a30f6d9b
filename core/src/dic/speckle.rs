//! A synthetic speckle pattern that is a continuous function (Gaussian grains at
//! random places), so an image of it moved by any sub-pixel amount is exact, not
//! interpolated: the known-shift target for testing and measuring matchers.

use crate::images::gray::GrayImage;

/// A deterministic generator (SplitMix64) of uniform and normal numbers.
#[derive(Debug, Clone)]
pub struct NoiseSource(u64);

impl NoiseSource {
    /// A generator from `seed`.
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Standard normal (Box–Muller).
    pub fn normal(&mut self) -> f64 {
        let (u1, u2) = (self.uniform().max(1e-300), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}

/// Gaussian grains of radius `grain` px over a square, about one per 2·grain² px².
#[derive(Debug, Clone)]
pub struct Speckle {
    grains: Vec<(f64, f64, f64)>,
    grain: f64,
}

/// Mean grain overlap, which the levels are centred on.
const MEAN_OVERLAP: f64 = 3.1;

impl Speckle {
    /// A pattern over a `size`-px square.
    pub fn new(noise: &mut NoiseSource, size: f64, grain: f64) -> Self {
        let count = (size * size / (2.0 * grain * grain)) as usize;
        let grains = (0..count)
            .map(|_| {
                (
                    noise.uniform() * size,
                    noise.uniform() * size,
                    0.5 + noise.uniform(),
                )
            })
            .collect();
        Self { grains, grain }
    }

    /// The `size × size` image of the pattern moved by `shift` (content at x appears
    /// at x + shift), blurred by a Gaussian of `blur` px (σ), with sensor noise
    /// `sigma` (levels), rounded to whole levels. Its contrast is about 45 levels σ around 128.
    pub fn image(
        &self,
        size: usize,
        shift: [f64; 2],
        sigma: f64,
        blur: f64,
        noise: &mut NoiseSource,
    ) -> GrayImage {
        // A Gaussian grain blurred by a Gaussian is a wider Gaussian of the same mass.
        let g = (self.grain * self.grain + blur * blur).sqrt();
        let amp = self.grain * self.grain / (g * g);
        let s2 = 2.0 * g * g;
        let mut img = GrayImage::from_fn(size, size, |x, y| {
            let (px, py) = (x as f64 - shift[0], y as f64 - shift[1]);
            let v: f64 = self
                .grains
                .iter()
                .filter(|q| (q.0 - px).abs() < 4.0 * g && (q.1 - py).abs() < 4.0 * g)
                .map(|q| q.2 * amp * (-((q.0 - px).powi(2) + (q.1 - py).powi(2)) / s2).exp())
                .sum();
            (128.0 + 35.0 * (v - MEAN_OVERLAP)) as f32
        });
        for v in &mut img.data {
            *v = (*v + (sigma * noise.normal()) as f32)
                .round()
                .clamp(0.0, 255.0);
        }
        img
    }
}
