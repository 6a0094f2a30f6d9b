//! Still images from files: PNG or JPEG, told apart by their signature.

use std::path::Path;

use super::error::PictureError;
use crate::images::rgba::{ImageError, RgbaImage};

/// Reads a still image, PNG or JPEG (by its signature).
pub fn read_still(path: &Path) -> Result<RgbaImage, PictureError> {
    let name = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|error| ImageError::Io {
        path: name.clone(),
        error,
    })?;
    decode_still(&bytes, &name)
}

/// Decodes PNG or JPEG bytes.
pub fn decode_still(bytes: &[u8], name: &str) -> Result<RgbaImage, PictureError> {
    if bytes.starts_with(&[0xFF, 0xD8, 0xFF]) {
        return Ok(decode_jpeg(bytes, name)?);
    }
    Ok(RgbaImage::decode_png(bytes, name)?)
}

/// Decodes JPEG bytes into RGBA.
fn decode_jpeg(bytes: &[u8], name: &str) -> Result<RgbaImage, ImageError> {
    use zune_jpeg::zune_core::bytestream::ZCursor;
    use zune_jpeg::zune_core::colorspace::ColorSpace;
    use zune_jpeg::zune_core::options::DecoderOptions;
    let options = DecoderOptions::default().jpeg_set_out_colorspace(ColorSpace::RGBA);
    let mut decoder = zune_jpeg::JpegDecoder::new_with_options(ZCursor::new(bytes), options);
    let err = |message: String| ImageError::Png {
        path: name.to_owned(),
        message,
    };
    let data = decoder.decode().map_err(|e| err(format!("JPEG: {e:?}")))?;
    let (w, h) = decoder
        .dimensions()
        .ok_or_else(|| err("JPEG without dimensions".into()))?;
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jpeg_and_png_are_told_apart_and_garbage_is_an_error() {
        let e = decode_still(&[0xFF, 0xD8, 0xFF, 0, 0], "x.jpg").unwrap_err();
        assert!(e.to_string().contains("x.jpg"), "{e}");
        let png = RgbaImage::new(3, 2).encode_png();
        assert_eq!(decode_still(&png, "x.png").unwrap().width, 3);
        assert!(decode_still(b"not an image", "y").is_err());
    }
}
