//! The scene of a ground-truth clip: an environment at infinity around the camera
//! (a cube map of procedural texture with detail at every scale: octaves of
//! gradient noise, straight edges along great circles, small dark marks at known
//! directions), and planar targets at known poses (a chessboard, a dot grid).
//!
//! Directions and positions are in the world of [`crate::synth::motion`] (camera-style
//! axes: x right, y down, z forward at the start). The cube map is stored at three
//! levels of detail, each band-limited to its own texel size (octaves finer than
//! three texels are left out, marks widened), so sampling at a pixel's footprint
//! does not alias. Targets are shaded analytically with a box filter the size of
//! the pixel's footprint on the plane, so their edges and corners are unbiased.

use std::f64::consts::PI;

use nalgebra::{Rotation3, Vector3};

use crate::synth::Noise;

/// What the scene holds.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SceneConfig {
    /// Seed of the texture and the marks.
    pub seed: u64,
    /// Whether the environment is textured (otherwise flat grey, marks only).
    pub texture: bool,
    /// Number of dark marks spread evenly over the sphere.
    pub marks: usize,
    /// Gaussian radius (σ) of a mark, deg.
    pub mark_sigma_deg: f64,
    /// Planar targets.
    pub targets: Vec<Target>,
}

impl Default for SceneConfig {
    fn default() -> Self {
        Self {
            seed: 7,
            texture: true,
            marks: 400,
            mark_sigma_deg: 0.25,
            targets: Vec::new(),
        }
    }
}

/// A planar target's pattern.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum TargetPattern {
    /// A chessboard with `inner` corners (columns × rows, as OpenCV counts them),
    /// squares of `square_m`, black in the top-left square, and a white margin one square wide.
    Chessboard {
        /// Inner corners, columns × rows.
        inner: [u32; 2],
        /// Square size, m.
        square_m: f64,
    },
    /// Black dots on white: `dots` columns × rows at `spacing_m`, each of `radius_m`.
    DotGrid {
        /// Dots, columns × rows.
        dots: [u32; 2],
        /// Centre-to-centre spacing, m.
        spacing_m: f64,
        /// Dot radius, m.
        radius_m: f64,
    },
}

/// A planar target centred on the start's line of sight, turned by yaw and pitch about its centre.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Target {
    /// The pattern.
    pub pattern: TargetPattern,
    /// Distance of its centre from the camera's start, m.
    pub distance_m: f64,
    /// Turn about the vertical axis, deg.
    pub yaw_deg: f64,
    /// Tilt about the horizontal axis, deg.
    pub pitch_deg: f64,
}

/// Why a target description is not understood.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "target {0:?}: use chessboard:COLSxROWS:SQUARE_MM[:DISTANCE_M[:YAW_DEG[:PITCH_DEG]]] (inner corners) or dots:COLSxROWS:SPACING_MM[:DISTANCE_M[:YAW_DEG[:PITCH_DEG]]]"
)]
pub struct BadTarget(pub String);

impl Target {
    /// Parses `chessboard:9x6:25mm[:0.6[:20[:-10]]]` or `dots:7x5:30mm[:…]`.
    pub fn parse(s: &str) -> Result<Self, BadTarget> {
        let err = || BadTarget(s.to_string());
        let parts: Vec<&str> = s.split(':').collect();
        if parts.len() < 3 || parts.len() > 6 {
            return Err(err());
        }
        let (c, r) = parts[1].split_once(['x', '×']).ok_or_else(err)?;
        let count = |t: &str| t.parse::<u32>().ok().filter(|&n| (2..=200).contains(&n));
        let grid = [count(c).ok_or_else(err)?, count(r).ok_or_else(err)?];
        let size_m = parts[2]
            .trim_end_matches("mm")
            .parse::<f64>()
            .ok()
            .filter(|v| *v > 0.0 && v.is_finite())
            .ok_or_else(err)?
            / 1000.0;
        let num = |i: usize, default: f64| -> Result<f64, BadTarget> {
            parts.get(i).map_or(Ok(default), |t| {
                t.trim_end_matches('m')
                    .parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(err)
            })
        };
        let pattern = match parts[0] {
            "chessboard" => TargetPattern::Chessboard {
                inner: grid,
                square_m: size_m,
            },
            "dots" => TargetPattern::DotGrid {
                dots: grid,
                spacing_m: size_m,
                radius_m: size_m * 0.3,
            },
            _ => return Err(err()),
        };
        // By default the board fills about half a 90° view; a distance given
        // must put it in front of the camera.
        let distance_m = match parts.get(3) {
            Some(_) => Some(num(3, 0.0)?).filter(|d| *d > 0.0).ok_or_else(err)?,
            None => pattern.width_m().max(pattern.height_m()) * 1.2,
        };
        let target = Target {
            pattern,
            distance_m,
            yaw_deg: num(4, 0.0)?,
            pitch_deg: num(5, 0.0)?,
        };
        Ok(target)
    }

    /// The target-to-world rotation (its x along the columns, y along the rows, z its back).
    pub fn rotation(&self) -> Rotation3<f64> {
        Rotation3::from_axis_angle(&Vector3::y_axis(), self.yaw_deg.to_radians())
            * Rotation3::from_axis_angle(&Vector3::x_axis(), self.pitch_deg.to_radians())
    }

    /// The target's centre in the world, m.
    pub fn centre(&self) -> Vector3<f64> {
        Vector3::new(0.0, 0.0, self.distance_m)
    }

    /// World position of an inner corner (chessboard) or dot centre (dot grid) `(i, j)`.
    pub fn point(&self, i: u32, j: u32) -> Vector3<f64> {
        let (n, step) = self.pattern.grid();
        let a = (f64::from(i) - f64::from(n[0] - 1) / 2.0) * step;
        let b = (f64::from(j) - f64::from(n[1] - 1) / 2.0) * step;
        self.centre() + self.rotation() * Vector3::new(a, b, 0.0)
    }
}

impl TargetPattern {
    /// Grid counts (columns × rows) and spacing (m) of the pattern's points.
    pub fn grid(&self) -> ([u32; 2], f64) {
        match *self {
            TargetPattern::Chessboard { inner, square_m } => (inner, square_m),
            TargetPattern::DotGrid {
                dots, spacing_m, ..
            } => (dots, spacing_m),
        }
    }

    /// Width of the whole board with its margin, m.
    pub fn width_m(&self) -> f64 {
        let (n, s) = self.grid();
        f64::from(n[0] + 3) * s
    }

    /// Height of the whole board with its margin, m.
    pub fn height_m(&self) -> f64 {
        let (n, s) = self.grid();
        f64::from(n[1] + 3) * s
    }
}

/// Brightness of a target's black and white.
const TARGET_BLACK: f32 = 0.08;
const TARGET_WHITE: f32 = 0.92;
/// Brightness of a mark's centre and of the untextured environment.
const MARK_LEVEL: f32 = 0.05;
const FLAT_LEVEL: f32 = 0.5;
/// Texels each side of a face beyond its edge, so that bilinear sampling never leaves the face.
const BORDER: usize = 2;
/// Levels of detail.
const LEVELS: usize = 3;

/// ⌊x⌋ without a call into libm (x86-64's baseline has no rounding instruction).
fn fast_floor(x: f64) -> f64 {
    let t = x as i64 as f64;
    if t > x { t - 1.0 } else { t }
}

/// Improved gradient noise (Perlin 2002) with a seeded permutation.
struct Perlin {
    perm: [u8; 512],
}

impl Perlin {
    fn new(noise: &mut Noise) -> Self {
        let mut p: Vec<u8> = (0..=255).collect();
        for i in (1..256).rev() {
            let j = ((noise.next_unit() * 0.5 + 0.5) * (i + 1) as f64) as usize % (i + 1);
            p.swap(i, j);
        }
        let mut perm = [0u8; 512];
        for i in 0..512 {
            perm[i] = p[i % 256];
        }
        Self { perm }
    }

    fn at(&self, x: f64, y: f64, z: f64) -> f64 {
        fn fade(t: f64) -> f64 {
            t * t * t * (t * (t * 6.0 - 15.0) + 10.0)
        }
        fn grad(h: u8, x: f64, y: f64, z: f64) -> f64 {
            let h = h & 15;
            let u = if h < 8 { x } else { y };
            let v = if h < 4 {
                y
            } else if h == 12 || h == 14 {
                x
            } else {
                z
            };
            (if h & 1 == 0 { u } else { -u }) + (if h & 2 == 0 { v } else { -v })
        }
        let (fx, fy, fz) = (fast_floor(x), fast_floor(y), fast_floor(z));
        let (xi, yi, zi) = (
            (fx as i64 & 255) as usize,
            (fy as i64 & 255) as usize,
            (fz as i64 & 255) as usize,
        );
        let (x, y, z) = (x - fx, y - fy, z - fz);
        let (u, v, w) = (fade(x), fade(y), fade(z));
        let p = &self.perm;
        let a = p[xi] as usize + yi;
        let (aa, ab) = (p[a] as usize + zi, p[a + 1] as usize + zi);
        let b = p[xi + 1] as usize + yi;
        let (ba, bb) = (p[b] as usize + zi, p[b + 1] as usize + zi);
        let lerp = |t: f64, a: f64, b: f64| a + t * (b - a);
        lerp(
            w,
            lerp(
                v,
                lerp(u, grad(p[aa], x, y, z), grad(p[ba], x - 1.0, y, z)),
                lerp(
                    u,
                    grad(p[ab], x, y - 1.0, z),
                    grad(p[bb], x - 1.0, y - 1.0, z),
                ),
            ),
            lerp(
                v,
                lerp(
                    u,
                    grad(p[aa + 1], x, y, z - 1.0),
                    grad(p[ba + 1], x - 1.0, y, z - 1.0),
                ),
                lerp(
                    u,
                    grad(p[ab + 1], x, y - 1.0, z - 1.0),
                    grad(p[bb + 1], x - 1.0, y - 1.0, z - 1.0),
                ),
            ),
        )
    }
}

/// The procedural environment: noise octaves, great-circle edges, a hue field.
struct Texture {
    perlin: Perlin,
    /// Great circles (normals) and the brightness step across each.
    edges: Vec<([f64; 3], f64)>,
}

/// Frequencies of the noise octaves (cycles per radian) and their amplitudes.
const OCTAVES: usize = 10;

impl Texture {
    fn new(seed: u64) -> Self {
        let mut noise = Noise(seed);
        let perlin = Perlin::new(&mut noise);
        let edges = (0..16)
            .map(|_| {
                let n = Vector3::new(noise.next_unit(), noise.next_unit(), noise.next_unit())
                    .try_normalize(1e-9)
                    .unwrap_or_else(Vector3::x);
                let step =
                    (0.05 + 0.07 * (noise.next_unit() * 0.5 + 0.5)) * noise.next_unit().signum();
                ([n.x, n.y, n.z], step)
            })
            .collect();
        Self { perlin, edges }
    }

    /// Linear RGB at direction `d` for a texel of `texel_rad` radians.
    fn colour(&self, d: [f64; 3], texel_rad: f64) -> [f32; 3] {
        let mut l = 0.5;
        let mut freq = 4.0;
        let mut amp = 0.4;
        for o in 0..OCTAVES {
            // Keep an octave only where its features span at least three texels.
            let texels_per_feature = 1.0 / (freq * texel_rad);
            let weight = ((texels_per_feature - 3.0) / 3.0).clamp(0.0, 1.0);
            if weight > 0.0 {
                let off = 17.3 * o as f64;
                l += amp
                    * weight
                    * self.perlin.at(
                        d[0] * freq + off,
                        d[1] * freq - off,
                        d[2] * freq + 0.5 * off,
                    );
            }
            freq *= 2.0;
            amp *= 0.85;
        }
        for &(n, step) in &self.edges {
            let s = (n[0] * d[0] + n[1] * d[1] + n[2] * d[2]) / texel_rad.max(1e-6);
            l += step * s.clamp(-1.0, 1.0);
        }
        let hue = self
            .perlin
            .at(d[0] * 1.5 + 91.0, d[1] * 1.5 + 37.0, d[2] * 1.5 - 53.0);
        let l = l.clamp(0.04, 0.96);
        [
            (l * (1.0 + 0.3 * hue)) as f32,
            (l * (1.0 - 0.05 * hue)) as f32,
            (l * (1.0 - 0.3 * hue)) as f32,
        ]
    }
}

/// One face of one level: (n + 2·BORDER)² RGBA texels (the alpha only aligns them).
struct Face {
    n: usize,
    texels: Vec<[u8; 4]>,
}

/// The axes spanning a face whose major axis is `a`.
const FACE_AXES: [(usize, usize); 3] = [(1, 2), (0, 2), (0, 1)];

/// Face index, and (u, v) in [−1, 1], of a direction.
fn face_of(d: [f32; 3]) -> (usize, f32, f32) {
    let ad = d.map(f32::abs);
    let a = if ad[0] >= ad[1] && ad[0] >= ad[2] {
        0
    } else if ad[1] >= ad[2] {
        1
    } else {
        2
    };
    let (ua, va) = FACE_AXES[a];
    let inv = 1.0 / ad[a];
    (2 * a + usize::from(d[a] < 0.0), d[ua] * inv, d[va] * inv)
}

/// Direction of face `f`'s texel at face coordinates (u, v).
fn direction_of(f: usize, u: f64, v: f64) -> [f64; 3] {
    let a = f / 2;
    let (ua, va) = FACE_AXES[a];
    let mut d = [0.0; 3];
    d[a] = if f.is_multiple_of(2) { 1.0 } else { -1.0 };
    d[ua] = u;
    d[va] = v;
    let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    d.map(|c| c / n)
}

impl Face {
    fn bilinear(&self, u: f32, v: f32) -> [f32; 3] {
        let size = self.n + 2 * BORDER;
        let scale = self.n as f32 * 0.5;
        // u, v ∈ [−1, 1] put x, y at least BORDER − ½ inside: truncation is ⌊·⌋
        // (and no call into libm, which x86-64's baseline would need for floor).
        let x = (u + 1.0) * scale - 0.5 + BORDER as f32;
        let y = (v + 1.0) * scale - 0.5 + BORDER as f32;
        let (x0, y0) = ((x as usize).min(size - 2), (y as usize).min(size - 2));
        let (tx, ty) = (x - x0 as f32, y - y0 as f32);
        let i = y0 * size + x0;
        let t = &self.texels;
        let (a, b, c, d) = (t[i], t[i + 1], t[i + size], t[i + size + 1]);
        std::array::from_fn(|k| {
            let top = f32::from(a[k]) + tx * (f32::from(b[k]) - f32::from(a[k]));
            let bottom = f32::from(c[k]) + tx * (f32::from(d[k]) - f32::from(c[k]));
            (top + ty * (bottom - top)) * (1.0 / 255.0)
        })
    }
}

/// The scene, ready to be sampled.
pub struct Scene {
    config: SceneConfig,
    /// levels × 6 faces.
    levels: Vec<[Face; 6]>,
    marks: Vec<[f64; 3]>,
    planes: Vec<Plane>,
    /// Angle of one texel at the centre of a level-0 face, rad.
    texel_rad: f64,
}

/// Directions spread evenly over the sphere (a Fibonacci lattice).
fn fibonacci_directions(count: usize) -> Vec<[f64; 3]> {
    let golden = PI * (3.0 - 5f64.sqrt());
    (0..count)
        .map(|i| {
            let y = 1.0 - 2.0 * (i as f64 + 0.5) / count as f64;
            let r = (1.0 - y * y).sqrt();
            let phi = golden * i as f64;
            [r * phi.cos(), y, r * phi.sin()]
        })
        .collect()
}

impl Scene {
    /// Builds the scene with level-0 texels about `texel_rad` radians wide at a
    /// face's centre (the face size is capped at 2048 texels), on `threads` threads.
    pub fn new(config: &SceneConfig, texel_rad: f64, threads: usize) -> Self {
        let n0 = ((PI / 2.0) / texel_rad.max(1e-6))
            .ceil()
            .clamp(64.0, 2048.0) as usize;
        let n0 = n0.div_ceil(4) * 4;
        let texture = Texture::new(config.seed);
        let marks = fibonacci_directions(config.marks);
        let levels = (0..LEVELS)
            .map(|level| {
                let n = n0 >> level;
                std::array::from_fn(|f| Self::face(config, &texture, &marks, f, n, threads))
            })
            .collect();
        Self {
            config: config.clone(),
            levels,
            marks,
            planes: config.targets.iter().map(Plane::of).collect(),
            texel_rad: (PI / 2.0) / n0 as f64,
        }
    }

    fn face(
        config: &SceneConfig,
        texture: &Texture,
        marks: &[[f64; 3]],
        f: usize,
        n: usize,
        threads: usize,
    ) -> Face {
        let size = n + 2 * BORDER;
        let texel_rad = (PI / 2.0) / n as f64;
        let coord = |i: usize| ((i as f64 - BORDER as f64) + 0.5) * 2.0 / n as f64 - 1.0;
        let mut texels = vec![[0u8; 4]; size * size];
        let sigma = (config.mark_sigma_deg.to_radians().powi(2) + (0.5 * texel_rad).powi(2)).sqrt();
        let cells = MarkCells::new(marks, f, n, 5.0 * sigma);
        let rows_per_band = size.div_ceil(threads.max(1));
        std::thread::scope(|scope| {
            for (band, chunk) in texels.chunks_mut(rows_per_band * size).enumerate() {
                let cells = &cells;
                scope.spawn(move || {
                    for (r, row) in chunk.chunks_mut(size).enumerate() {
                        let j = band * rows_per_band + r;
                        for (i, texel) in row.iter_mut().enumerate() {
                            let d = direction_of(f, coord(i), coord(j));
                            let mut c = if config.texture {
                                texture.colour(d, texel_rad)
                            } else {
                                [FLAT_LEVEL; 3]
                            };
                            // Marks: blend towards dark by a Gaussian of the angle.
                            for &m in cells.at(i, j) {
                                let m = &marks[m];
                                let cos = d[0] * m[0] + d[1] * m[1] + d[2] * m[2];
                                // The chord 2·sin(θ/2) = √(2 − 2 cos θ): symmetric about the mark.
                                let chord2 = (2.0 - 2.0 * cos).max(0.0);
                                let alpha = (-chord2 / (2.0 * sigma * sigma)).exp() as f32;
                                c = c.map(|v| v + alpha * (MARK_LEVEL - v));
                            }
                            let [r, g, b] = c.map(|v| ((v * 255.0).clamp(0.0, 255.0) + 0.5) as u8);
                            *texel = [r, g, b, 255];
                        }
                    }
                });
            }
        });
        Face { n, texels }
    }

    /// The configuration.
    pub fn config(&self) -> &SceneConfig {
        &self.config
    }

    /// Directions of the marks (unit vectors in the world).
    pub fn marks(&self) -> &[[f64; 3]] {
        &self.marks
    }

    /// Angle of a level-0 texel at a face centre, rad.
    pub fn texel_rad(&self) -> f64 {
        self.texel_rad
    }

    /// The environment's linear RGB (0–1) in world direction `d` (unit), at level of detail `lod` (0–2).
    pub fn environment(&self, d: [f32; 3], lod: f32) -> [f32; 3] {
        let (f, u, v) = face_of(d);
        let lod = lod.clamp(0.0, (LEVELS - 1) as f32);
        // lod ≥ 0: truncation is ⌊·⌋.
        let l0 = (lod as usize).min(LEVELS - 2);
        let t = lod - l0 as f32;
        // Within 1/16 of a level, one level is as good as the blend (and half the work).
        if t < 1.0 / 16.0 {
            return self.levels[l0][f].bilinear(u, v);
        }
        if t > 15.0 / 16.0 {
            return self.levels[l0 + 1][f].bilinear(u, v);
        }
        let a = self.levels[l0][f].bilinear(u, v);
        let b = self.levels[l0 + 1][f].bilinear(u, v);
        std::array::from_fn(|k| a[k] + t * (b[k] - a[k]))
    }

    /// Whether the scene has targets.
    pub fn has_targets(&self) -> bool {
        !self.config.targets.is_empty()
    }

    /// A target's colour and coverage along a ray from `origin` in direction `d`
    /// (any length). `neighbours()` gives the directions of the rays one pixel
    /// right and one pixel down (world), asked for only when a target is hit.
    /// `None` when no target is hit.
    pub fn target(
        &self,
        origin: Vector3<f64>,
        d: Vector3<f64>,
        neighbours: impl Fn() -> (Vector3<f64>, Vector3<f64>),
    ) -> Option<(f32, f32)> {
        let mut best: Option<(f64, f32, f32)> = None;
        for t in &self.planes {
            let hit = |ray: &Vector3<f64>| -> Option<(f64, f64, f64)> {
                let denom = t.normal.dot(ray);
                if denom.abs() < 1e-12 {
                    return None;
                }
                let lambda = t.normal.dot(&(t.centre - origin)) / denom;
                (lambda > 0.0).then(|| {
                    let q = origin + ray * lambda - t.centre;
                    (lambda, q.dot(&t.x_axis), q.dot(&t.y_axis))
                })
            };
            let Some((lambda, a, b)) = hit(&d) else {
                continue;
            };
            let (hw, hh) = t.half_size;
            if a.abs() > hw * 1.1 || b.abs() > hh * 1.1 || best.is_some_and(|(l, ..)| l <= lambda) {
                continue;
            }
            // The pixel's footprint on the plane: half the extent of its parallelogram.
            let (dx, dy) = neighbours();
            let (ax, bx) = hit(&dx).map_or((0.0, 0.0), |(_, a2, b2)| (a2 - a, b2 - b));
            let (ay, by) = hit(&dy).map_or((0.0, 0.0), |(_, a2, b2)| (a2 - a, b2 - b));
            let wa = (0.5 * (ax.abs() + ay.abs())).max(1e-9);
            let wb = (0.5 * (bx.abs() + by.abs())).max(1e-9);
            let board = coverage(a, wa, -hw, hw) * coverage(b, wb, -hh, hh);
            if board <= 0.0 {
                continue;
            }
            let value = shade(&t.pattern, a, b, wa, wb);
            best = Some((lambda, value as f32, board as f32));
        }
        best.map(|(_, v, c)| (v, c))
    }
}

/// A target's plane in the world, computed once.
struct Plane {
    pattern: TargetPattern,
    centre: Vector3<f64>,
    x_axis: Vector3<f64>,
    y_axis: Vector3<f64>,
    normal: Vector3<f64>,
    /// Half width and half height with the margin, m.
    half_size: (f64, f64),
}

impl Plane {
    fn of(target: &Target) -> Self {
        let r = target.rotation();
        Self {
            pattern: target.pattern,
            centre: target.centre(),
            x_axis: r * Vector3::x(),
            y_axis: r * Vector3::y(),
            normal: r * Vector3::z(),
            half_size: (
                target.pattern.width_m() / 2.0,
                target.pattern.height_m() / 2.0,
            ),
        }
    }
}

/// The marks that can reach each cell of a face's texel grid.
struct MarkCells {
    /// Cells per side.
    grid: usize,
    /// Texels per side of the face including its border.
    size: usize,
    cells: Vec<Vec<usize>>,
}

impl MarkCells {
    fn new(marks: &[[f64; 3]], f: usize, n: usize, reach_rad: f64) -> Self {
        let size = n + 2 * BORDER;
        let grid = size.div_ceil(16).max(1);
        let mut cells = vec![Vec::new(); grid * grid];
        let a = f / 2;
        let sign = if f.is_multiple_of(2) { 1.0 } else { -1.0 };
        let (ua, va) = FACE_AXES[a];
        for (k, m) in marks.iter().enumerate() {
            if m[a] * sign < 0.3 {
                continue;
            }
            let (u, v) = (m[ua] / (m[a] * sign), m[va] / (m[a] * sign));
            let half = n as f64 / 2.0;
            let (x, y) = (
                (u + 1.0) * half - 0.5 + BORDER as f64,
                (v + 1.0) * half - 0.5 + BORDER as f64,
            );
            // du/dθ ≤ 1 + u² + v² on a cube face.
            let reach = reach_rad * half * (1.0 + u * u + v * v) + 2.0;
            let to_cell = |t: f64| ((t / 16.0).floor().max(0.0) as usize).min(grid - 1);
            if x + reach < 0.0
                || y + reach < 0.0
                || x - reach > size as f64
                || y - reach > size as f64
            {
                continue;
            }
            for cy in to_cell(y - reach)..=to_cell(y + reach) {
                for cx in to_cell(x - reach)..=to_cell(x + reach) {
                    cells[cy * grid + cx].push(k);
                }
            }
        }
        Self { grid, size, cells }
    }

    fn at(&self, i: usize, j: usize) -> &[usize] {
        let (cx, cy) = ((i / 16).min(self.grid - 1), (j / 16).min(self.grid - 1));
        debug_assert!(i < self.size && j < self.size);
        &self.cells[cy * self.grid + cx]
    }
}

/// The fraction of the box [x − w, x + w] inside [lo, hi].
fn coverage(x: f64, w: f64, lo: f64, hi: f64) -> f64 {
    ((x + w).min(hi) - (x - w).max(lo)).max(0.0) / (2.0 * w)
}

/// ∫₀ˣ of the ±1 square wave of half-period `s` (+1 on [0, s)): a triangle wave.
fn square_wave_integral(x: f64, s: f64) -> f64 {
    // x mod 2s, without fmod's call into libm.
    let p = x - 2.0 * s * fast_floor(x / (2.0 * s));
    if p < s { p } else { 2.0 * s - p }
}

/// The square wave of half-period `s` averaged over [x − w, x + w].
fn filtered_square_wave(x: f64, w: f64, s: f64) -> f64 {
    (square_wave_integral(x + w, s) - square_wave_integral(x - w, s)) / (2.0 * w)
}

/// A target's brightness at plane coordinates (a, b) (m from its centre), box-filtered over ±(wa, wb).
fn shade(pattern: &TargetPattern, a: f64, b: f64, wa: f64, wb: f64) -> f64 {
    let (black, white) = (f64::from(TARGET_BLACK), f64::from(TARGET_WHITE));
    match *pattern {
        TargetPattern::Chessboard { inner, square_m: s } => {
            // Squares from the top-left one's corner: (inner + 1) squares each way.
            let (cols, rows) = (f64::from(inner[0] + 1), f64::from(inner[1] + 1));
            let (a, b) = (a + cols * s / 2.0, b + rows * s / 2.0);
            let inside = coverage(a, wa, 0.0, cols * s) * coverage(b, wb, 0.0, rows * s);
            // +1 where the square is black: the top-left square, then alternating.
            let product = filtered_square_wave(a, wa, s) * filtered_square_wave(b, wb, s);
            let checker = white + (black - white) * (0.5 + 0.5 * product);
            // Outside the squares the board is white; the checker's own integral
            // there is meaningless, so mix by the inside coverage.
            inside * checker + (1.0 - inside) * white
        }
        TargetPattern::DotGrid {
            dots,
            spacing_m,
            radius_m,
        } => {
            let (hx, hy) = (
                f64::from(dots[0] - 1) / 2.0 * spacing_m,
                f64::from(dots[1] - 1) / 2.0 * spacing_m,
            );
            let (ca, cb) = (
                ((a + hx) / spacing_m)
                    .round()
                    .clamp(0.0, f64::from(dots[0] - 1))
                    * spacing_m
                    - hx,
                ((b + hy) / spacing_m)
                    .round()
                    .clamp(0.0, f64::from(dots[1] - 1))
                    * spacing_m
                    - hy,
            );
            let dist = (a - ca).hypot(b - cb);
            let w = 0.5 * (wa + wb);
            let dot = (0.5 - (dist - radius_m) / (2.0 * w)).clamp(0.0, 1.0);
            white + (black - white) * dot
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn faces_and_directions_are_inverse() {
        for d in fibonacci_directions(200) {
            let df = d.map(|v| v as f32);
            let (f, u, v) = face_of(df);
            let back = direction_of(f, f64::from(u), f64::from(v));
            for k in 0..3 {
                assert!((back[k] - d[k]).abs() < 1e-5, "{d:?} → {back:?}");
            }
        }
    }

    #[test]
    fn a_box_filtered_square_wave_averages_its_values() {
        // Exactly ±1 away from the edges, the mean across one, linear in between.
        assert!((filtered_square_wave(0.5, 0.2, 1.0) - 1.0).abs() < 1e-12);
        assert!((filtered_square_wave(1.5, 0.2, 1.0) + 1.0).abs() < 1e-12);
        assert!(filtered_square_wave(1.0, 0.3, 1.0).abs() < 1e-12);
        assert!((filtered_square_wave(1.1, 0.2, 1.0) + 0.5).abs() < 1e-12);
    }

    #[test]
    fn a_chessboard_is_black_in_its_top_left_square_and_grey_at_a_corner() {
        let p = TargetPattern::Chessboard {
            inner: [3, 2],
            square_m: 0.1,
        };
        // 4 × 3 squares from (−0.2, −0.15).
        let top_left = shade(&p, -0.15, -0.1, 1e-4, 1e-4);
        assert!((top_left - f64::from(TARGET_BLACK)).abs() < 1e-9);
        let next = shade(&p, -0.05, -0.1, 1e-4, 1e-4);
        assert!((next - f64::from(TARGET_WHITE)).abs() < 1e-9);
        let corner = shade(&p, -0.1, -0.05, 0.01, 0.01);
        let grey = f64::from(TARGET_BLACK + TARGET_WHITE) / 2.0;
        assert!((corner - grey).abs() < 1e-6, "{corner}");
    }

    #[test]
    fn targets_parse_with_defaults() {
        let t = Target::parse("chessboard:9x6:25mm").unwrap();
        assert_eq!(
            t.pattern,
            TargetPattern::Chessboard {
                inner: [9, 6],
                square_m: 0.025
            }
        );
        assert!(t.distance_m > 0.3);
        let t = Target::parse("dots:7x5:30:1.5:20:-10").unwrap();
        assert_eq!((t.distance_m, t.yaw_deg, t.pitch_deg), (1.5, 20.0, -10.0));
        for bad in [
            "chessboard",
            "chessboard:9:25",
            "disc:3x3:10",
            "dots:1x5:10",
            "chessboard:9x6:-1",
            "chessboard:9x6:25mm:0",
            "chessboard:9x6:25mm:-1m",
        ] {
            assert!(Target::parse(bad).is_err(), "{bad}");
        }
        // The centre corner of an odd board sits on the line of sight.
        let t = Target::parse("chessboard:5x3:40:2").unwrap();
        assert!((t.point(2, 1) - Vector3::new(0.0, 0.0, 2.0)).norm() < 1e-12);
    }

    #[test]
    fn the_untextured_environment_is_flat_but_for_its_marks() {
        let scene = Scene::new(
            &SceneConfig {
                texture: false,
                marks: 50,
                ..SceneConfig::default()
            },
            0.01,
            2,
        );
        let m = scene.marks()[7].map(|v| v as f32);
        assert!(scene.environment(m, 0.0)[0] < 0.2);
        let away = [m[1], -m[0], m[2]];
        let n = (away[0] * away[0] + away[1] * away[1] + away[2] * away[2]).sqrt();
        let e = scene.environment(away.map(|v| v / n), 0.0);
        if scene.marks().iter().all(|k| {
            (k[0] as f32 * away[0] + k[1] as f32 * away[1] + k[2] as f32 * away[2]) / n < 0.99
        }) {
            assert!((e[0] - FLAT_LEVEL).abs() < 0.01, "{e:?}");
        }
    }
}
