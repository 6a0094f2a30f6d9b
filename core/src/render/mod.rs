//! Ground-truth clips: the video a known camera motion, lens and rolling shutter
//! would record, with the telemetry of the same truth beside it.
//!
//! Each output pixel is made as the camera made it. Its line (row, or column
//! for horizontal readout) is read at the spec's instant
//! `start + r/(N−1)·readout` (r in readout order, the readout direction
//! respected) and exposed over the `exposure_us` before it, integrated by
//! `exposure_samples` sub-samples. At each sub-sample's time the stabilizers are
//! undone by the spec's formula `uv_source = uv_output + ois + ibis` (IBIS roll
//! turns the content about the principal point: the sensor turns by +β about
//! +z, counterclockwise seen from the lens, so content turns by −β), the
//! resulting point goes back through the lens to a ray, the ray is turned into
//! the world by the camera's orientation at that time, and the scene is sampled
//! there. Sensor noise (Gaussian, in levels of 0–255) and vignetting are added
//! last. The environment is at infinity; planar targets show parallax when the
//! camera moves.
//!
//! Telemetry comes from [`crate::synth`] with the same [`Truth`], so the
//! pixels and a fault-free file agree exactly; [`record::TruthRecord`] writes
//! down every true value and every planted fault.

pub mod encode;
pub mod output;
pub mod record;
pub mod scene;
pub mod still;
pub mod suite;
pub mod target;

use nalgebra::{Matrix3, Vector3};

use crate::images::rgba::RgbaImage;
use crate::lens::Lens;
use crate::synth::SynthConfig;
use crate::synth::truth::Truth;
use scene::{Scene, SceneConfig};

/// Everything a ground-truth clip is rendered from.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderConfig {
    /// The camera, its motion, lens, stabilizers, telemetry and faults.
    pub synth: SynthConfig,
    /// What the camera sees.
    pub scene: SceneConfig,
    /// Sub-samples per exposure (1: no motion blur).
    pub exposure_samples: u32,
    /// Sensor noise, σ in levels of 0–255 (0: none).
    pub noise_sigma: f64,
    /// Brightness lost in the image corners, 0–1 (falls off with the squared
    /// distance from the principal point).
    pub vignetting: f64,
    /// Worker threads.
    pub threads: usize,
}

impl Default for RenderConfig {
    fn default() -> Self {
        Self {
            synth: SynthConfig::default(),
            scene: SceneConfig::default(),
            exposure_samples: 1,
            noise_sigma: 0.0,
            vignetting: 0.0,
            threads: std::thread::available_parallelism().map_or(2, |n| n.get()),
        }
    }
}

/// Rays of every pixel of a lens, with a margin for stabilizer shifts.
struct RayTable {
    lens: Lens,
    margin: i32,
    stride: usize,
    rows: usize,
    /// Unit ray (camera axes) and level of detail; NaN outside the lens's field of view.
    rays: Vec<[f32; 4]>,
}

/// Level-0 texels per typical pixel: level 0 is used wherever pixels are that fine.
const TEXTURE_OVERSAMPLING: f64 = 1.0;

/// Pixels of margin around the frame in the ray table (stabilizer shifts beyond it clamp).
const MARGIN_PX: i32 = 48;

impl RayTable {
    fn new(lens: &Lens, threads: usize) -> Self {
        let margin = MARGIN_PX;
        let stride = lens.width as usize + 2 * margin as usize;
        let rows = lens.height as usize + 2 * margin as usize;
        let mut rays = vec![[f32::NAN; 4]; stride * rows];
        let per_band = rows.div_ceil(threads.max(1)).max(1);
        std::thread::scope(|scope| {
            for (band, chunk) in rays.chunks_mut(per_band * stride).enumerate() {
                scope.spawn(move || {
                    for (r, row) in chunk.chunks_mut(stride).enumerate() {
                        let y = (band * per_band + r) as f64 - f64::from(margin);
                        for (i, out) in row.iter_mut().enumerate() {
                            let x = i as f64 - f64::from(margin);
                            if let Some(ray) = lens.unproject_px([x, y]) {
                                let n =
                                    (ray[0] * ray[0] + ray[1] * ray[1] + ray[2] * ray[2]).sqrt();
                                *out = [
                                    (ray[0] / n) as f32,
                                    (ray[1] / n) as f32,
                                    (ray[2] / n) as f32,
                                    0.0,
                                ];
                            }
                        }
                    }
                });
            }
        });
        // Each pixel's angular size: the larger angle to its right and lower neighbours.
        for y in 0..rows {
            for x in 0..stride {
                let here = rays[y * stride + x];
                let angle = |o: [f32; 4]| {
                    let dot = here[0] * o[0] + here[1] * o[1] + here[2] * o[2];
                    if dot.is_nan() {
                        0.0
                    } else {
                        dot.clamp(-1.0, 1.0).acos()
                    }
                };
                let right = if x + 1 < stride {
                    angle(rays[y * stride + x + 1])
                } else {
                    0.0
                };
                let down = if y + 1 < rows {
                    angle(rays[(y + 1) * stride + x])
                } else {
                    0.0
                };
                rays[y * stride + x][3] = right.max(down);
            }
        }
        Self {
            lens: lens.clone(),
            margin,
            stride,
            rows,
            rays,
        }
    }

    /// The median angular pixel size inside the frame, rad.
    fn typical_pixel_rad(&self) -> f64 {
        let m = self.margin as usize;
        let mut sizes: Vec<f32> = (m..self.rows - m)
            .step_by(4)
            .flat_map(|y| (m..self.stride - m).step_by(4).map(move |x| (x, y)))
            .map(|(x, y)| self.rays[y * self.stride + x][3])
            .filter(|s| *s > 0.0)
            .collect();
        if sizes.is_empty() {
            return 1e-3;
        }
        let mid = sizes.len() / 2;
        let (_, median, _) = sizes.select_nth_unstable_by(mid, f32::total_cmp);
        f64::from(*median)
    }

    /// Turns the stored pixel sizes into levels of detail for level-0 texels of
    /// `texel_rad`: level 0 for the typical pixel, one level more per doubling.
    fn set_levels(&mut self, texel_rad: f64) {
        let inv = (1.0 / (texel_rad * TEXTURE_OVERSAMPLING)) as f32;
        for r in &mut self.rays {
            r[3] = if r[3] > 0.0 {
                (r[3] * inv).log2().max(0.0)
            } else {
                0.0
            };
        }
    }

    fn at(&self, x: i32, y: i32) -> [f32; 4] {
        let xi = (x + self.margin).clamp(0, self.stride as i32 - 1) as usize;
        let yi = (y + self.margin).clamp(0, self.rows as i32 - 1) as usize;
        self.rays[yi * self.stride + xi]
    }

    /// The ray at a fractional pixel (bilinear; not of unit length, which neither
    /// the cube map nor a plane intersection needs).
    fn bilinear(&self, x: f32, y: f32) -> [f32; 4] {
        // Offset by the margin so that truncation is ⌊·⌋ (no libm call), and read
        // the four neighbours from one base index.
        let m = self.margin as f32;
        let (xm, ym) = ((x + m).max(0.0), (y + m).max(0.0));
        let (xi, yi) = (
            (xm as usize).min(self.stride - 2),
            (ym as usize).min(self.rows - 2),
        );
        let (tx, ty) = (xm - xi as f32, ym - yi as f32);
        let i = yi * self.stride + xi;
        let (a, b) = (self.rays[i], self.rays[i + 1]);
        let (c, d) = (self.rays[i + self.stride], self.rays[i + self.stride + 1]);
        let mut out = [0.0; 4];
        for k in 0..3 {
            let top = a[k] + tx * (b[k] - a[k]);
            let bottom = c[k] + tx * (d[k] - c[k]);
            out[k] = top + ty * (bottom - top);
        }
        // The level of detail varies slowly: the nearest entry's will do.
        out[3] = a[3];
        out
    }
}

/// The state of one line at one exposure sub-sample.
#[derive(Clone, Copy)]
struct LineSample {
    rotation: Matrix3<f32>,
    position: Vector3<f64>,
    /// OIS + IBIS content displacement, px.
    shift: [f32; 2],
    /// cos and sin of the IBIS roll.
    roll: [f32; 2],
}

/// Renders the frames of a ground-truth clip one at a time.
pub struct Renderer {
    config: RenderConfig,
    truth: Truth,
    scene: Scene,
    rays: RayTable,
}

/// A counter-based hash (SplitMix64 finalizer).
fn hash(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A standard normal variate from 64 hashed bits: four 16-bit uniforms summed
/// (Irwin–Hall, variance 1/3) and scaled to unit variance.
fn gaussian(bits: u64) -> f32 {
    let sum: u32 = (0..4).map(|k| ((bits >> (16 * k)) & 0xFFFF) as u32).sum();
    (sum as f32 / 65536.0 - 2.0) * 3f32.sqrt()
}

impl Renderer {
    /// Prepares the truth, the ray table of the lens and the scene's textures.
    pub fn new(config: &RenderConfig) -> Self {
        let truth = Truth::new(&config.synth);
        let threads = config.threads.max(1);
        // The texture resolves the typical pixel of the most zoomed-in frame (level
        // 0 there; finer pixels in a fisheye's corners see it slightly soft).
        let zoomed = (0..config.synth.frames.max(1))
            .map(|i| truth.lens_at(i))
            .max_by(|a, b| a.k.fx.total_cmp(&b.k.fx))
            .unwrap_or_else(|| truth.base_lens().clone());
        let first = RayTable::new(&truth.lens_at(0), threads);
        let typical = if zoomed == first.lens {
            first.typical_pixel_rad()
        } else {
            RayTable::new(&zoomed, threads).typical_pixel_rad()
        };
        let scene = Scene::new(&config.scene, typical / TEXTURE_OVERSAMPLING, threads);
        let mut rays = first;
        rays.set_levels(scene.texel_rad());
        Self {
            config: config.clone(),
            truth,
            scene,
            rays,
        }
    }

    /// The truth the frames are rendered from.
    pub fn truth(&self) -> &Truth {
        &self.truth
    }

    /// The scene.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// The configuration.
    pub fn config(&self) -> &RenderConfig {
        &self.config
    }

    fn line_samples(&self, frame: usize) -> Vec<LineSample> {
        let lines = self.truth.lines() as usize;
        let k = self.config.exposure_samples.max(1) as usize;
        let e = self.config.synth.exposure_us;
        let blank = LineSample {
            rotation: Matrix3::identity(),
            position: Vector3::zeros(),
            shift: [0.0; 2],
            roll: [1.0, 0.0],
        };
        let mut out = vec![blank; lines * k];
        let threads = self.config.threads.max(1);
        let per_thread = lines.div_ceil(threads).max(1);
        let truth = &self.truth;
        std::thread::scope(|scope| {
            for (chunk_index, chunk) in out.chunks_mut(per_thread * k).enumerate() {
                scope.spawn(move || {
                    for (j, sample) in chunk.iter_mut().enumerate() {
                        let (r, s) = (chunk_index * per_thread + j / k, j % k);
                        let t_read = truth.readout_instant_us(frame, r as f64);
                        let t = t_read - e + (s as f64 + 0.5) / k as f64 * e;
                        let ois = truth.ois_px(t);
                        let ibis = truth.ibis_px(t);
                        let roll = truth.ibis_roll_deg(t).to_radians();
                        *sample = LineSample {
                            rotation: truth.camera_to_world(t).matrix().cast::<f32>(),
                            position: truth.position_m(t),
                            shift: [(ois[0] + ibis[0]) as f32, (ois[1] + ibis[1]) as f32],
                            roll: [roll.cos() as f32, roll.sin() as f32],
                        };
                    }
                });
            }
        });
        out
    }

    /// Renders frame `frame` (0-based).
    pub fn render_frame(&mut self, frame: usize) -> RgbaImage {
        let lens = self.truth.lens_at(frame);
        if lens != self.rays.lens {
            self.rays = RayTable::new(&lens, self.config.threads);
            self.rays.set_levels(self.scene.texel_rad());
        }
        let samples = self.line_samples(frame);
        let (w, h) = (self.config.synth.width, self.config.synth.height);
        let mut image = RgbaImage::new(w, h);
        let k = self.config.exposure_samples.max(1) as usize;
        let (cx, cy) = (lens.k.cx as f32, lens.k.cy as f32);
        let corner2 = [
            (0.0, 0.0),
            (w as f32, 0.0),
            (0.0, h as f32),
            (w as f32, h as f32),
        ]
        .iter()
        .map(|&(x, y)| (x - cx).powi(2) + (y - cy).powi(2))
        .fold(1.0f32, f32::max);
        let vignetting = self.config.vignetting as f32;
        let sigma = self.config.noise_sigma as f32;
        let seed = hash(self.config.synth.seed ^ 0xC0FF_EE00 ^ ((frame as u64) << 40));
        let (rays, scene, truth) = (&self.rays, &self.scene, &self.truth);
        image.fill_rows(self.config.threads, |y, row| {
            for x in 0..w {
                let line = truth.readout_line(x, y) as usize;
                let mut acc = [0f32; 3];
                for s in &samples[line * k..(line + 1) * k] {
                    let c = Self::sample(rays, scene, s, (x, y), [cx, cy]);
                    for ch in 0..3 {
                        acc[ch] += c[ch];
                    }
                }
                let r2 = (x as f32 - cx).powi(2) + (y as f32 - cy).powi(2);
                let gain = (1.0 - vignetting * r2 / corner2) / k as f32;
                let px = &mut row[x as usize * 4..x as usize * 4 + 4];
                let index = u64::from(y) * u64::from(w) + u64::from(x);
                for ch in 0..3 {
                    let noise = if sigma > 0.0 {
                        sigma * gaussian(hash(seed ^ (index * 3 + ch as u64)))
                    } else {
                        0.0
                    };
                    px[ch] = ((acc[ch] * gain * 255.0 + noise).clamp(0.0, 255.0) + 0.5) as u8;
                }
                px[3] = 255;
            }
        });
        image
    }

    /// The scene's colour (0–1) seen by pixel (x, y) at one line sample.
    fn sample(
        rays: &RayTable,
        scene: &Scene,
        s: &LineSample,
        (x, y): (u32, u32),
        centre: [f32; 2],
    ) -> [f32; 3] {
        let (xi, yi) = (x as i32, y as i32);
        let still = s.shift == [0.0; 2] && s.roll[1] == 0.0;
        let (px, py) = if still {
            (x as f32, y as f32)
        } else {
            // uv_source = uv_output + shift, and the content turned by −β about the centre.
            let (dx, dy) = (
                x as f32 - s.shift[0] - centre[0],
                y as f32 - s.shift[1] - centre[1],
            );
            (
                s.roll[0] * dx - s.roll[1] * dy + centre[0],
                s.roll[1] * dx + s.roll[0] * dy + centre[1],
            )
        };
        let ray = if still {
            rays.at(xi, yi)
        } else {
            rays.bilinear(px, py)
        };
        if ray[0].is_nan() {
            return [0.0; 3];
        }
        let d = s.rotation * Vector3::new(ray[0], ray[1], ray[2]);
        let environment = || scene.environment([d.x, d.y, d.z], ray[3]);
        if !scene.has_targets() {
            return environment();
        }
        let (bx, by) = (px as i32, py as i32);
        let world = |r: [f32; 4]| (s.rotation * Vector3::new(r[0], r[1], r[2])).cast::<f64>();
        let d64 = d.cast::<f64>();
        let neighbours = || {
            let here = world(rays.at(bx, by));
            (
                world(rays.at(bx + 1, by)) - here + d64,
                world(rays.at(bx, by + 1)) - here + d64,
            )
        };
        match scene.target(s.position, d64, neighbours) {
            // A pixel the target covers whole does not see the environment.
            Some((value, cover)) if cover >= 1.0 => [value; 3],
            Some((value, cover)) => environment().map(|e| e + cover * (value - e)),
            None => environment(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_noise_generator_has_unit_variance_and_no_mean() {
        let n = 200_000;
        let v: Vec<f64> = (0..n).map(|i| f64::from(gaussian(hash(i)))).collect();
        let mean = v.iter().sum::<f64>() / n as f64;
        let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        assert!(
            mean.abs() < 0.01 && (var - 1.0).abs() < 0.01,
            "{mean} {var}"
        );
    }
}
