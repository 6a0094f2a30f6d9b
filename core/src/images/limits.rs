//! The largest picture gyrolens decodes: checked from a picture's header
//! (PNG, JPEG, an H.264 sequence parameter set, ffmpeg's frame header)
//! before any pixel is decoded, so a small file claiming a huge picture is
//! refused instead of taking gigabytes.

/// Megapixels decoded unless a larger limit is asked for: room for 8K video
/// (33 MP), 360° rigs (56 MP) and 100 MP stills.
pub const DEFAULT_MAX_MEGAPIXELS: f64 = 100.0;

/// A cap on a picture's pixel count.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PixelLimit {
    /// Most pixels a picture may have.
    pub max_pixels: u64,
}

impl Default for PixelLimit {
    fn default() -> Self {
        Self::megapixels(DEFAULT_MAX_MEGAPIXELS)
    }
}

impl PixelLimit {
    /// A limit of `megapixels` million pixels (at least one pixel).
    pub fn megapixels(megapixels: f64) -> Self {
        let pixels = (megapixels * 1e6).clamp(1.0, u64::MAX as f64);
        Self {
            max_pixels: pixels as u64,
        }
    }

    /// Why a `width`×`height` picture is refused, or `Ok` when it is within the limit.
    pub fn check(&self, width: u64, height: u64) -> Result<(), String> {
        let pixels = width.saturating_mul(height);
        if width == 0 || height == 0 {
            return Err(format!(
                "the picture is {width}×{height} px: it has no pixels"
            ));
        }
        if pixels > self.max_pixels {
            return Err(format!(
                "the picture is {width}×{height} px ({:.1} megapixels), over the limit of {:.1} megapixels (--max-pixels raises it)",
                pixels as f64 / 1e6,
                self.max_pixels as f64 / 1e6
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pictures_over_the_limit_or_without_pixels_are_refused() {
        let limit = PixelLimit::default();
        assert!(limit.check(7680, 4320).is_ok());
        let e = limit.check(20_000, 20_000).unwrap_err();
        assert!(e.contains("400.0 megapixels"), "{e}");
        assert!(limit.check(0, 10).is_err());
        assert!(limit.check(u64::MAX, u64::MAX).is_err());
        assert!(PixelLimit::megapixels(500.0).check(20_000, 20_000).is_ok());
    }
}
