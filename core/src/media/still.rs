//! Still images from files: PNG or JPEG, told apart by their signature.

use std::path::Path;

use super::error::PictureError;
use crate::images::limits::PixelLimit;
use crate::images::rgba::{ImageError, RgbaImage};

/// Reads a still image, PNG or JPEG (by its signature), refusing one over `limit`.
pub fn read_still(path: &Path, limit: PixelLimit) -> Result<RgbaImage, PictureError> {
    let name = path.display().to_string();
    let bytes = crate::source::require_regular_file(path)
        .and_then(|()| std::fs::read(path))
        .map_err(|error| ImageError::Io {
            path: name.clone(),
            error,
        })?;
    decode_still(&bytes, &name, limit)
}

/// Decodes PNG or JPEG bytes, refusing a picture over `limit` from its header.
pub fn decode_still(
    bytes: &[u8],
    name: &str,
    limit: PixelLimit,
) -> Result<RgbaImage, PictureError> {
    if bytes.starts_with(&[0xFF, 0xD8, 0xFF]) {
        return Ok(decode_jpeg(bytes, name, limit)?);
    }
    Ok(RgbaImage::decode_png(bytes, name, limit)?)
}

/// Decodes JPEG bytes into RGBA. A JPEG whose picture data ends early (a
/// truncated file) is an error: the decoder would fill the missing rows with
/// grey and say nothing.
fn decode_jpeg(bytes: &[u8], name: &str, limit: PixelLimit) -> Result<RgbaImage, ImageError> {
    use zune_jpeg::zune_core::bytestream::ZCursor;
    use zune_jpeg::zune_core::colorspace::ColorSpace;
    use zune_jpeg::zune_core::options::DecoderOptions;
    let err = |message: String| ImageError::Png {
        path: name.to_owned(),
        message,
    };
    let options = DecoderOptions::default()
        .jpeg_set_out_colorspace(ColorSpace::RGBA)
        .set_max_width(usize::from(u16::MAX))
        .set_max_height(usize::from(u16::MAX));
    let mut decoder = zune_jpeg::JpegDecoder::new_with_options(ZCursor::new(bytes), options);
    decoder
        .decode_headers()
        .map_err(|e| err(format!("JPEG: {e:?}")))?;
    let (w, h) = decoder
        .dimensions()
        .ok_or_else(|| err("JPEG without dimensions".into()))?;
    limit
        .check(w as u64, h as u64)
        .map_err(|message| ImageError::TooLarge {
            path: name.to_owned(),
            message,
        })?;
    if !ends_whole(bytes) {
        return Err(err(
            "JPEG: the file ends before the picture does (no end-of-image marker after its data): it is truncated".into(),
        ));
    }
    let data = decoder.decode().map_err(|e| err(format!("JPEG: {e:?}")))?;
    if data.len() != w * h * 4 {
        return Err(err(format!(
            "JPEG decoded to {} bytes, not {w}×{h}×4",
            data.len()
        )));
    }
    Ok(RgbaImage {
        width: w as u32,
        height: h as u32,
        data,
    })
}

/// Whether a JPEG's last scan is followed by its end-of-image marker. Inside
/// the entropy-coded data a 0xFF byte is always followed by 0x00 or a restart
/// marker, so the last start-of-scan found is the picture's own (a thumbnail's
/// markers come before it), and a whole file has an end-of-image after it.
fn ends_whole(bytes: &[u8]) -> bool {
    let last = |marker: &[u8]| memchr::memmem::rfind(bytes, marker);
    matches!((last(&[0xFF, 0xDA]), last(&[0xFF, 0xD9])), (Some(scan), Some(end)) if end > scan)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jpeg_and_png_are_told_apart_and_garbage_is_an_error() {
        let limit = PixelLimit::default();
        let e = decode_still(&[0xFF, 0xD8, 0xFF, 0, 0], "x.jpg", limit).unwrap_err();
        assert!(e.to_string().contains("x.jpg"), "{e}");
        let png = RgbaImage::new(3, 2).encode_png();
        assert_eq!(decode_still(&png, "x.png", limit).unwrap().width, 3);
        assert!(decode_still(b"not an image", "y", limit).is_err());
    }
}
