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

    /// Encodes as an RGBA8 PNG.
    pub fn encode_png(&self) -> Vec<u8> {
        let mut out = Vec::new();
        {
            let mut encoder = png::Encoder::new(BufWriter::new(&mut out), self.width, self.height);
            encoder.set_color(png::ColorType::Rgba);
            encoder.set_depth(png::BitDepth::Eight);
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
        // One slice, checked once, holds the four neighbours.
        let block = &self.data[i..i + dy + dx + 4];
        // Written out: an array `map` here is a call per texel, not inlined.
        let texel = |at: usize| -> [f32; 4] {
            [
                f32::from(block[at]),
                f32::from(block[at + 1]),
                f32::from(block[at + 2]),
                f32::from(block[at + 3]),
            ]
        };
        let (a, b, c, d) = (texel(0), texel(dx), texel(dy), texel(dy + dx));
        let mut out = [0u8; 4];
        for k in 0..4 {
            let top = a[k] + (b[k] - a[k]) * tx;
            let bottom = c[k] + (d[k] - c[k]) * tx;
            // A weighted mean of levels in 0..=255: half up is `round`.
            out[k] = (top + (bottom - top) * ty + 0.5) as u8;
        }
        Some(out)
    }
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
}
