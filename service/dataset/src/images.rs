//! Decoding sequence frames. JPEG goes through libjpeg-turbo's decoder (the
//! `mozjpeg` crate builds it), the decoder the tracker's checkpoints (docs/algorithm.md, 17)
//! were made with; other decoders differ by a grey level in many pixels.

use std::path::Path;

use ibri_proto::PixelFormat;
use thiserror::Error;

#[derive(Debug, Error)]
pub enum ImageError {
    #[error("{path}: {message}")]
    Decode { path: String, message: String },
    #[error("{path}: unsupported image type (JPEG or PNG expected)")]
    Unsupported { path: String },
}

/// A decoded 8-bit image, tightly packed.
#[derive(Debug, Clone)]
pub struct Image {
    pub data: Vec<u8>,
    pub width: usize,
    pub height: usize,
    pub format: PixelFormat,
}

fn extension(path: &Path) -> String {
    path.extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default()
}

/// Whether `path` names a frame file this module decodes.
pub fn is_image(path: &Path) -> bool {
    matches!(extension(path).as_str(), "jpg" | "jpeg" | "png")
}

/// Decodes a JPEG or PNG file to RGB8 (colour) or Gray8.
pub fn decode(path: &Path) -> Result<Image, ImageError> {
    let name = path.display().to_string();
    let err = |m: String| ImageError::Decode {
        path: name.clone(),
        message: m,
    };
    let bytes = std::fs::read(path).map_err(|e| err(e.to_string()))?;
    match extension(path).as_str() {
        "jpg" | "jpeg" => decode_jpeg(&bytes).map_err(err),
        "png" => {
            let img = image::load_from_memory_with_format(&bytes, image::ImageFormat::Png)
                .map_err(|e| err(e.to_string()))?;
            let (width, height) = (img.width() as usize, img.height() as usize);
            Ok(if img.color().has_color() {
                Image {
                    data: img.into_rgb8().into_raw(),
                    width,
                    height,
                    format: PixelFormat::Rgb8,
                }
            } else {
                Image {
                    data: img.into_luma8().into_raw(),
                    width,
                    height,
                    format: PixelFormat::Gray8,
                }
            })
        }
        _ => Err(ImageError::Unsupported { path: name }),
    }
}

fn decode_jpeg(bytes: &[u8]) -> Result<Image, String> {
    // mozjpeg reports fatal libjpeg errors by unwinding; keep them errors.
    std::panic::catch_unwind(|| -> Result<Image, String> {
        let d = mozjpeg::Decompress::new_mem(bytes).map_err(|e| e.to_string())?;
        let gray = d.color_space() == mozjpeg::ColorSpace::JCS_GRAYSCALE;
        let (width, height) = (d.width(), d.height());
        if gray {
            let mut s = d.grayscale().map_err(|e| e.to_string())?;
            let data: Vec<u8> = s.read_scanlines().map_err(|e| e.to_string())?;
            s.finish().map_err(|e| e.to_string())?;
            Ok(Image {
                data,
                width,
                height,
                format: PixelFormat::Gray8,
            })
        } else {
            let mut s = d.rgb().map_err(|e| e.to_string())?;
            let px: Vec<[u8; 3]> = s.read_scanlines().map_err(|e| e.to_string())?;
            s.finish().map_err(|e| e.to_string())?;
            Ok(Image {
                data: px.concat(),
                width,
                height,
                format: PixelFormat::Rgb8,
            })
        }
    })
    .unwrap_or_else(|_| Err("corrupt JPEG data".into()))
}

/// Writes a Gray8 or RGB8 image as PNG.
pub fn write_png(path: &Path, img: &Image) -> Result<(), ImageError> {
    let err = |m: String| ImageError::Decode {
        path: path.display().to_string(),
        message: m,
    };
    let color = match img.format {
        PixelFormat::Gray8 => image::ExtendedColorType::L8,
        PixelFormat::Rgb8 => image::ExtendedColorType::Rgb8,
        other => return Err(err(format!("cannot write {other:?} as PNG"))),
    };
    image::save_buffer_with_format(
        path,
        &img.data,
        img.width as u32,
        img.height as u32,
        color,
        image::ImageFormat::Png,
    )
    .map_err(|e| err(e.to_string()))
}
