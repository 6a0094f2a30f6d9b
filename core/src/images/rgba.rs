//! RGBA8 images: PNG reading and writing, bilinear sampling, and the colour
//! map of heat maps.

use std::io::{BufReader, BufWriter, Cursor};
use std::path::Path;

use super::limits::PixelLimit;

/// An 8-bit RGBA image, rows top to bottom.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RgbaImage {
    /// Width, px.
    pub width: u32,
    /// Height, px.
    pub height: u32,
    /// `width · height · 4` bytes.
    pub data: Vec<u8>,
}

/// Why an image could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum ImageError {
    /// File I/O.
    #[error("{path}: {error}")]
    Io {
        /// The file.
        path: String,
        /// The error.
        error: std::io::Error,
    },
    /// The picture's header claims more pixels than the limit allows.
    #[error("{path}: {message}")]
    TooLarge {
        /// The file.
        path: String,
        /// The size and the limit, in words.
        message: String,
    },
    /// Not a PNG, or a PNG this reader does not handle.
    #[error("{path}: not a readable PNG: {message}")]
    Png {
        /// The file.
        path: String,
        /// The decoder's message.
        message: String,
    },
}

impl RgbaImage {
    /// A transparent image.
    pub fn new(width: u32, height: u32) -> Self {
        Self {
            width,
            height,
            data: vec![0; width as usize * height as usize * 4],
        }
    }

    /// Decodes PNG bytes of any colour type and depth into RGBA8, refusing a
    /// picture over `limit` from its header.
    pub fn decode_png(bytes: &[u8], name: &str, limit: PixelLimit) -> Result<Self, ImageError> {
        let err = |e: png::DecodingError| ImageError::Png {
            path: name.to_owned(),
            message: e.to_string(),
        };
        let mut decoder = png::Decoder::new(BufReader::new(Cursor::new(bytes)));
        decoder.set_transformations(png::Transformations::normalize_to_color8());
        let mut reader = decoder.read_info().map_err(err)?;
        let (width, height) = reader.info().size();
        limit
            .check(u64::from(width), u64::from(height))
            .map_err(|message| ImageError::TooLarge {
                path: name.to_owned(),
                message,
            })?;
        let size = reader.output_buffer_size().ok_or_else(|| ImageError::Png {
            path: name.to_owned(),
            message: "image too large".into(),
        })?;
        let mut buf = vec![0; size];
        let info = reader.next_frame(&mut buf).map_err(err)?;
        let (w, h) = (info.width as usize, info.height as usize);
        let channels = match info.color_type {
            png::ColorType::Grayscale => 1,
            png::ColorType::GrayscaleAlpha => 2,
            png::ColorType::Rgb => 3,
            png::ColorType::Rgba => 4,
            png::ColorType::Indexed => {
                return Err(ImageError::Png {
                    path: name.to_owned(),
                    message: "indexed colour was not expanded".into(),
                });
            }
        };
        let mut data = Vec::with_capacity(w * h * 4);
        for y in 0..h {
            let row = &buf[y * info.line_size..y * info.line_size + w * channels];
            for px in row.chunks_exact(channels) {
                data.extend_from_slice(&match channels {
                    1 => [px[0], px[0], px[0], 255],
                    2 => [px[0], px[0], px[0], px[1]],
                    3 => [px[0], px[1], px[2], 255],
                    _ => [px[0], px[1], px[2], px[3]],
                });
            }
        }
        Ok(Self {
            width: info.width,
            height: info.height,
            data,
        })
    }

    /// Reads a PNG file (within the default pixel limit).
    pub fn read_png(path: &Path) -> Result<Self, ImageError> {
        let bytes = std::fs::read(path).map_err(|error| ImageError::Io {
            path: path.display().to_string(),
            error,
        })?;
        Self::decode_png(&bytes, &path.display().to_string(), PixelLimit::default())
    }

    /// Encodes as an RGBA8 PNG, with the `png` crate's fast DEFLATE: a
    /// rendered 720p frame in 25 ms where its default level took 433 ms,
    /// for a file 40 % larger (docs/benchmarks.md).
    pub fn encode_png(&self) -> Vec<u8> {
        let mut out = Vec::new();
        {
            let mut encoder = png::Encoder::new(BufWriter::new(&mut out), self.width, self.height);
            encoder.set_color(png::ColorType::Rgba);
            encoder.set_depth(png::BitDepth::Eight);
            encoder.set_compression(png::Compression::Fast);
            // Writing into memory cannot fail once the header is valid.
            if let Ok(mut writer) = encoder.write_header() {
                let _ = writer.write_image_data(&self.data);
            }
        }
        out
    }

    /// Writes a PNG file.
    pub fn write_png(&self, path: &Path) -> Result<(), ImageError> {
        std::fs::write(path, self.encode_png()).map_err(|error| ImageError::Io {
            path: path.display().to_string(),
            error,
        })
    }

    /// Fills the image on `threads` threads, a band of rows each: `fill(y, row)`
    /// gets row y's RGBA bytes.
    pub fn fill_rows(&mut self, threads: usize, fill: impl Fn(u32, &mut [u8]) + Sync) {
        let row_bytes = self.width as usize * 4;
        if row_bytes == 0 {
            return;
        }
        let rows_per_band = (self.height as usize).div_ceil(threads.max(1)).max(1);
        std::thread::scope(|scope| {
            for (band, chunk) in self.data.chunks_mut(rows_per_band * row_bytes).enumerate() {
                let fill = &fill;
                scope.spawn(move || {
                    for (r, row) in chunk.chunks_mut(row_bytes).enumerate() {
                        fill((band * rows_per_band + r) as u32, row);
                    }
                });
            }
        });
    }

    /// The pixel at (x, y).
    pub fn pixel(&self, x: u32, y: u32) -> [u8; 4] {
        let i = (y as usize * self.width as usize + x as usize) * 4;
        [
            self.data[i],
            self.data[i + 1],
            self.data[i + 2],
            self.data[i + 3],
        ]
    }

    /// Sets the pixel at (x, y); nothing outside the image.
    pub fn put(&mut self, x: u32, y: u32, color: [u8; 4]) {
        if x < self.width && y < self.height {
            let i = (y as usize * self.width as usize + x as usize) * 4;
            self.data[i..i + 4].copy_from_slice(&color);
        }
    }

    /// Bilinear sample in OpenCV's pixel convention (pixel (i, j)'s centre is at
    /// (i, j)); `None` more than half a pixel outside the image.
    #[inline]
    pub fn sample_bilinear(&self, x: f64, y: f64) -> Option<[u8; 4]> {
        let (fx, fy) = (x, y);
        let (w, h) = (f64::from(self.width), f64::from(self.height));
        if !(fx >= -0.5 && fy >= -0.5 && fx <= w - 0.5 && fy <= h - 0.5) {
            return None;
        }
        // Truncation is the floor here: below 0 (down to −0.5) both clamp
        // to 0. (`floor` and `round` are library calls on baseline x86-64,
        // and this runs for every pixel of a remap.)
        let x0 = (fx as i64 as f64).clamp(0.0, w - 1.0);
        let y0 = (fy as i64 as f64).clamp(0.0, h - 1.0);
        // Single precision from here: the weights' rounding is under 1e-7 of
        // a level, far below the half level the result is rounded to.
        let (tx, ty) = (
            (fx - x0).clamp(0.0, 1.0) as f32,
            (fy - y0).clamp(0.0, 1.0) as f32,
        );
        let (x0, y0) = (x0 as usize, y0 as usize);
        let row = self.width as usize * 4;
        let (dx, dy) = (
            if x0 + 1 < self.width as usize { 4 } else { 0 },
            if y0 + 1 < self.height as usize {
                row
            } else {
                0
            },
        );
        let i = y0 * row + x0 * 4;
        let texel = |at: usize| -> [u8; 4] {
            let mut t = [0; 4];
            t.copy_from_slice(&self.data[at..at + 4]);
            t
        };
        Some(blend(
            [texel(i), texel(i + dx)],
            [texel(i + dy), texel(i + dy + dx)],
            tx,
            ty,
        ))
    }

    /// The points `start + k · step` (k = 0, 1, …) sampled into `out`, one
    /// RGBA pixel each, as [`sample_bilinear`](Self::sample_bilinear) gives
    /// them to within a level (the positions stepped in 32.32 fixed point,
    /// the weights 14-bit integers: [`blend_fixed`]): the remap's fast path
    /// for a stretch of row whose positions lie on a line. `false`, with
    /// nothing written, unless both ends' four neighbours lie inside the
    /// picture (then every point's do).
    pub fn sample_line_inside(&self, start: [f64; 2], step: [f64; 2], out: &mut [u8]) -> bool {
        const ONE: f64 = 4_294_967_296.0;
        let n = out.len() / 4;
        let (w, h) = (f64::from(self.width), f64::from(self.height));
        let last = [
            start[0] + step[0] * n.saturating_sub(1) as f64,
            start[1] + step[1] * n.saturating_sub(1) as f64,
        ];
        // A margin far above the fixed point's drift keeps every point's
        // right and lower neighbours inside.
        let inside = |p: [f64; 2]| {
            p[0] >= 0.0 && p[1] >= 0.0 && p[0] < w - 1.0 - 1e-6 && p[1] < h - 1.0 - 1e-6
        };
        if !(inside(start) && inside(last) && step[0].abs() < w && step[1].abs() < h) {
            return false;
        }
        let (mut x, mut y) = ((start[0] * ONE) as i64, (start[1] * ONE) as i64);
        let (dx, dy) = ((step[0] * ONE) as i64, (step[1] * ONE) as i64);
        let row = self.width as usize * 4;
        // Two texels side by side, each read as one little-endian word.
        let pair = |at: usize| -> Option<[u32; 2]> {
            let bytes = self.data.get(at..at + 8)?;
            let word =
                |k: usize| u32::from_le_bytes([bytes[k], bytes[k + 1], bytes[k + 2], bytes[k + 3]]);
            Some([word(0), word(4)])
        };
        for pixel in out.chunks_exact_mut(4) {
            // Both are ≥ 0: the shift is the floor, the low word the fraction.
            let i = (y >> 32) as usize * row + (x >> 32) as usize * 4;
            let color = match (pair(i), pair(i + row)) {
                (Some(top), Some(bottom)) => blend_fixed(top, bottom, x as u32, y as u32),
                _ => [0; 4],
            };
            pixel.copy_from_slice(&color);
            x += dx;
            y += dy;
        }
        true
    }
}

/// Bits of [`blend_fixed`]'s weights.
const WEIGHT_BITS: u32 = 14;

/// The bilinear mix of RGBA texels (little-endian words: red in the low
/// byte) `top` (left, right) and `bottom`, at fractions `fx`, `fy` of 2³² px
/// across and down, in integers: the four weights are 14-bit and sum to
/// 2¹⁴ exactly, so the result is within 0.03 of a level of the real mix
/// before its rounding half up, and never above 255. The channels are
/// worked two at a time, in the 32-bit halves of a 64-bit word (red and
/// blue, green and alpha), where no sum can overflow (255 · 2¹⁴ < 2²²).
#[inline]
fn blend_fixed(top: [u32; 2], bottom: [u32; 2], fx: u32, fy: u32) -> [u8; 4] {
    const ONE: u64 = 1 << WEIGHT_BITS;
    let (fx, fy) = (
        u64::from(fx >> (32 - WEIGHT_BITS)),
        u64::from(fy >> (32 - WEIGHT_BITS)),
    );
    let w11 = (fx * fy + ONE / 2) >> WEIGHT_BITS;
    let (w01, w10) = (fx - w11, fy - w11);
    // (1 − fx)(1 − fy) ≥ 0, in this order so no step goes below 0.
    let w00 = ONE + w11 - fx - fy;
    // Red and blue, and green and alpha, 32 bits apart.
    let (red_blue, green_alpha) = (
        |p: u32| {
            let p = u64::from(p);
            (p & 0xff) | ((p & 0x00ff_0000) << 16)
        },
        |p: u32| {
            let p = u64::from(p);
            ((p >> 8) & 0xff) | ((p & 0xff00_0000) << 8)
        },
    );
    let half = (ONE / 2) | ((ONE / 2) << 32);
    let rb = (red_blue(top[0]) * w00
        + red_blue(top[1]) * w01
        + red_blue(bottom[0]) * w10
        + red_blue(bottom[1]) * w11
        + half)
        >> WEIGHT_BITS;
    let ga = (green_alpha(top[0]) * w00
        + green_alpha(top[1]) * w01
        + green_alpha(bottom[0]) * w10
        + green_alpha(bottom[1]) * w11
        + half)
        >> WEIGHT_BITS;
    [rb as u8, ga as u8, (rb >> 32) as u8, (ga >> 32) as u8]
}

/// The bilinear mix of two texels above (`top`, left and right) and two
/// below (`bottom`), weights `tx` across and `ty` down in 0..=1, rounded
/// half up.
#[inline]
fn blend(top: [[u8; 4]; 2], bottom: [[u8; 4]; 2], tx: f32, ty: f32) -> [u8; 4] {
    let mut out = [0u8; 4];
    for k in 0..4 {
        let [a, b] = [f32::from(top[0][k]), f32::from(top[1][k])];
        let [c, d] = [f32::from(bottom[0][k]), f32::from(bottom[1][k])];
        let upper = a + (b - a) * tx;
        let lower = c + (d - c) * tx;
        // A weighted mean of levels in 0..=255: half up is `round`.
        out[k] = (upper + (lower - upper) * ty + 0.5) as u8;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bilinear_sampling_rounds_half_up_and_holds_the_edge_half_a_pixel_out() {
        let mut image = RgbaImage::new(3, 2);
        image.put(0, 0, [0, 10, 255, 1]);
        image.put(1, 0, [255, 11, 0, 2]);
        image.put(0, 1, [255, 20, 255, 3]);
        // Halfway between 0 and 255 is 127.5: up to 128, as `round` has it.
        assert_eq!(image.sample_bilinear(0.5, 0.0), Some([128, 11, 128, 2]));
        // A quarter of the way: 63.75 → 64; 10.25 → 10.
        assert_eq!(image.sample_bilinear(0.25, 0.0).unwrap()[..2], [64, 10]);
        // Within half a pixel outside, the edge pixel; beyond, nothing.
        assert_eq!(image.sample_bilinear(-0.4, -0.5), Some([0, 10, 255, 1]));
        assert_eq!(image.sample_bilinear(2.5, 1.5), Some([0, 0, 0, 0]));
        assert_eq!(image.sample_bilinear(-0.51, 0.0), None);
        assert_eq!(image.sample_bilinear(0.0, 1.6), None);
        assert_eq!(image.sample_bilinear(f64::NAN, 0.0), None);
        assert_eq!(image.sample_bilinear(1e300, 0.0), None);
        // Exactly on a pixel, its own value.
        assert_eq!(image.sample_bilinear(0.0, 1.0), Some([255, 20, 255, 3]));
    }

    #[test]
    fn a_line_of_samples_is_the_bilinear_sample_within_a_level_and_refuses_the_edge() {
        // Random texels, every channel its own (Knuth's MMIX generator).
        let mut state = 1u64;
        let mut next = || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            state >> 11
        };
        let (w, h) = (37, 23);
        let mut image = RgbaImage::new(w, h);
        for byte in &mut image.data {
            *byte = next() as u8;
        }
        let (mut worst, mut total, mut count) = (0i32, 0i64, 0i64);
        for _ in 0..400 {
            let unit = |r: u64| r as f64 / (1u64 << 53) as f64;
            let start = [unit(next()) * 35.0, unit(next()) * 21.0];
            let step = [unit(next()) * 0.6 - 0.3, unit(next()) * 0.6 - 0.3];
            let n = 1 + (next() % 12) as usize;
            let mut out = vec![7; n * 4];
            let last = [
                start[0] + step[0] * (n - 1) as f64,
                start[1] + step[1] * (n - 1) as f64,
            ];
            let inside = last[0] >= 0.0 && last[1] >= 0.0 && last[0] < 35.99 && last[1] < 21.99;
            if !image.sample_line_inside(start, step, &mut out) {
                // Refused only for an end off the inside, and untouched.
                assert!(!inside, "{start:?} {step:?} {n}");
                assert!(out.iter().all(|&b| b == 7));
                continue;
            }
            for (k, got) in out.chunks_exact(4).enumerate() {
                let p = [start[0] + step[0] * k as f64, start[1] + step[1] * k as f64];
                let want = image.sample_bilinear(p[0], p[1]).unwrap();
                for (g, r) in got.iter().zip(want) {
                    let d = i32::from(*g) - i32::from(r);
                    worst = worst.max(d.abs());
                    total += i64::from(d.abs());
                    count += 1;
                }
            }
        }
        assert!(count > 4000, "{count} channels compared");
        assert!(worst <= 1, "a channel {worst} levels off");
        let mean = total as f64 / count as f64;
        // 0.0034 here: a flip only where the mix lies within 0.03 of a half.
        assert!(mean < 0.01, "mean difference {mean} levels");
        // An end at the last column or row (its right or lower neighbour
        // outside) is refused, as is a NaN.
        let mut out = [0; 8];
        assert!(image.sample_line_inside([35.5, 3.0], [0.2, 0.0], &mut out));
        assert!(!image.sample_line_inside([35.5, 3.0], [0.5, 0.0], &mut out));
        assert!(!image.sample_line_inside([3.0, 22.0], [0.0, 0.0], &mut out));
        assert!(!image.sample_line_inside([-0.1, 3.0], [0.2, 0.0], &mut out));
        assert!(!image.sample_line_inside([f64::NAN, 3.0], [0.2, 0.0], &mut out));
        assert!(!image.sample_line_inside([3.0, 3.0], [f64::INFINITY, 0.0], &mut out));
    }
}
