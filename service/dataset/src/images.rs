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

/// What the warning for a [`Image::truncated`] image says, after naming it.
pub const TRUNCATED: &str = "the JPEG data ends early; its missing rows were decoded grey";

/// A decoded 8-bit image, tightly packed.
#[derive(Debug, Clone)]
pub struct Image {
    pub data: Vec<u8>,
    pub width: usize,
    pub height: usize,
    pub format: PixelFormat,
    /// The JPEG data ended before its end-of-image marker, as in a file cut
    /// short: the decoder fills the rows it lacks with grey.
    pub truncated: bool,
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
    decode_as(path, false)
}

/// Decodes a JPEG or PNG file to Gray8, as a monochrome camera would see
/// the scene: a colour JPEG's luma plane (the decoder skips the colour
/// conversion), a colour PNG's pixels weighted as JPEG's luma is (ITU-R
/// BT.601).
pub fn decode_gray(path: &Path) -> Result<Image, ImageError> {
    decode_as(path, true)
}

fn decode_as(path: &Path, gray: bool) -> Result<Image, ImageError> {
    let name = path.display().to_string();
    let err = |m: String| ImageError::Decode {
        path: name.clone(),
        message: m,
    };
    let bytes = std::fs::read(path).map_err(|e| err(e.to_string()))?;
    match extension(path).as_str() {
        "jpg" | "jpeg" => decode_jpeg(&bytes, gray).map_err(err),
        "png" => {
            let img = image::load_from_memory_with_format(&bytes, image::ImageFormat::Png)
                .map_err(|e| err(e.to_string()))?;
            let (width, height) = (img.width() as usize, img.height() as usize);
            let (data, format) = match (img.color().has_color(), gray) {
                (true, true) => (luma(img.into_rgb8().as_raw()), PixelFormat::Gray8),
                (true, false) => (img.into_rgb8().into_raw(), PixelFormat::Rgb8),
                (false, _) => (img.into_luma8().into_raw(), PixelFormat::Gray8),
            };
            Ok(Image {
                data,
                width,
                height,
                format,
                truncated: false,
            })
        }
        _ => Err(ImageError::Unsupported { path: name }),
    }
}

/// Gray levels of RGB pixels with the weights and rounding of libjpeg's
/// RGB to luma conversion (`jccolor.c`: 16-bit fixed point, half added).
fn luma(rgb: &[u8]) -> Vec<u8> {
    rgb.chunks_exact(3)
        .map(|p| {
            let y = 19595 * p[0] as u32 + 38470 * p[1] as u32 + 7471 * p[2] as u32;
            ((y + 32768) >> 16) as u8
        })
        .collect()
}

fn decode_jpeg(bytes: &[u8], gray: bool) -> Result<Image, String> {
    // mozjpeg reports fatal libjpeg errors by unwinding; keep them errors.
    std::panic::catch_unwind(|| -> Result<Image, String> {
        let d = mozjpeg::Decompress::new_mem(bytes).map_err(|e| e.to_string())?;
        let (width, height) = (d.width(), d.height());
        let (s, format) = if gray || d.color_space() == mozjpeg::ColorSpace::JCS_GRAYSCALE {
            (d.grayscale(), PixelFormat::Gray8)
        } else {
            (d.rgb(), PixelFormat::Rgb8)
        };
        let mut s = s.map_err(|e| e.to_string())?;
        // Bytes straight into the image: pixels as `[u8; 3]` would need a
        // copy to flatten them.
        let data: Vec<u8> = s.read_scanlines().map_err(|e| e.to_string())?;
        s.finish().map_err(|e| e.to_string())?;
        Ok(Image {
            data,
            width,
            height,
            format,
            truncated: !ends_its_image(bytes),
        })
    })
    .unwrap_or_else(|_| Err("corrupt JPEG data".into()))
}

/// Whether JPEG `bytes` hold an end-of-image marker after their last scan.
/// libjpeg decodes a stream cut inside its scans with a warning that the
/// `mozjpeg` crate silences. Entropy-coded data never holds a marker (an
/// 0xFF byte there is followed by 0x00 or a restart marker), so the last
/// end-of-image marker, found from the end, closes the image unless a
/// start-of-scan follows it (the end of an embedded thumbnail, say).
fn ends_its_image(bytes: &[u8]) -> bool {
    const EOI: [u8; 2] = [0xFF, 0xD9];
    const SOS: [u8; 2] = [0xFF, 0xDA];
    match bytes.windows(2).rposition(|w| w == EOI) {
        Some(end) => !bytes[end..].windows(2).any(|w| w == SOS),
        None => false,
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A smooth gradient encoded at the highest quality, so that decoding
    /// must give back nearly the pixels it was made from.
    fn encoded(color: mozjpeg::ColorSpace, channels: usize) -> (Vec<u8>, Vec<u8>) {
        let (w, h) = (37, 21);
        let pixels: Vec<u8> = (0..w * h * channels)
            .map(|i| {
                let (x, y, c) = (i / channels % w, i / channels / w, i % channels);
                (40 + 2 * x + 3 * y + 20 * c) as u8
            })
            .collect();
        let mut c = mozjpeg::Compress::new(color);
        c.set_size(w, h);
        c.set_quality(100.0);
        let mut started = c.start_compress(Vec::new()).unwrap();
        started.write_scanlines(&pixels).unwrap();
        (pixels, started.finish().unwrap())
    }

    fn assert_round_trip(color: mozjpeg::ColorSpace, channels: usize, format: PixelFormat) {
        let (pixels, jpeg) = encoded(color, channels);
        let img = decode_jpeg(&jpeg, false).unwrap();
        assert_eq!((img.width, img.height, img.format), (37, 21, format));
        assert_eq!(img.data.len(), pixels.len());
        let worst = pixels
            .iter()
            .zip(&img.data)
            .map(|(&a, &b)| a.abs_diff(b))
            .max()
            .unwrap();
        assert!(worst <= 4, "a pixel is off by {worst} grey levels");
    }

    #[test]
    fn colour_jpeg_decodes_to_packed_rgb() {
        assert_round_trip(mozjpeg::ColorSpace::JCS_RGB, 3, PixelFormat::Rgb8);
    }

    #[test]
    fn grey_jpeg_decodes_to_gray8() {
        assert_round_trip(mozjpeg::ColorSpace::JCS_GRAYSCALE, 1, PixelFormat::Gray8);
    }

    #[test]
    fn colour_jpeg_decodes_to_its_luma_when_asked_for_gray() {
        let (pixels, jpeg) = encoded(mozjpeg::ColorSpace::JCS_RGB, 3);
        let img = decode_jpeg(&jpeg, true).unwrap();
        assert_eq!(
            (img.width, img.height, img.format),
            (37, 21, PixelFormat::Gray8)
        );
        let want = luma(&pixels);
        assert_eq!(img.data.len(), want.len());
        let worst = want
            .iter()
            .zip(&img.data)
            .map(|(&a, &b)| a.abs_diff(b))
            .max();
        assert!(
            worst.unwrap() <= 4,
            "a pixel is off by {worst:?} grey levels"
        );
    }

    #[test]
    fn colour_png_decodes_to_its_luma_when_asked_for_gray() {
        let (w, h) = (5, 3);
        let rgb: Vec<u8> = (0..w * h * 3).map(|i| (i * 17 % 256) as u8).collect();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("frame.png");
        let img = Image {
            data: rgb.clone(),
            width: w,
            height: h,
            format: PixelFormat::Rgb8,
            truncated: false,
        };
        write_png(&path, &img).unwrap();
        assert_eq!(decode(&path).unwrap().data, rgb);
        let gray = decode_gray(&path).unwrap();
        assert_eq!(
            (gray.width, gray.height, gray.format),
            (w, h, PixelFormat::Gray8)
        );
        assert_eq!(gray.data, luma(&rgb));
    }

    #[test]
    fn luma_weighs_the_channels_as_bt601() {
        let rgb = [
            0, 0, 0, 255, 255, 255, 255, 0, 0, 0, 255, 0, 0, 0, 255, 10, 200, 30,
        ];
        // 0.299, 0.587 and 0.114 of 255, and of the last pixel 3.0 + 117.4 + 3.4.
        assert_eq!(luma(&rgb), [0, 255, 76, 150, 29, 124]);
    }

    #[test]
    fn a_jpeg_cut_in_its_scan_decodes_and_says_so() {
        let (pixels, jpeg) = encoded(mozjpeg::ColorSpace::JCS_RGB, 3);
        assert!(!decode_jpeg(&jpeg, false).unwrap().truncated);
        let cut = decode_jpeg(&jpeg[..jpeg.len() * 3 / 4], false).unwrap();
        assert!(cut.truncated);
        assert_eq!(cut.data.len(), pixels.len());
        // Bytes after the end-of-image marker are not a cut.
        let padded = [&jpeg[..], &[0; 16]].concat();
        assert!(!decode_jpeg(&padded, false).unwrap().truncated);
    }

    #[test]
    fn a_jpeg_cut_before_its_image_is_an_error_not_a_panic() {
        // libjpeg fails on a stream cut in its headers; one cut inside the
        // scan data decodes, the missing rows grey, as its warning says.
        let (_, jpeg) = encoded(mozjpeg::ColorSpace::JCS_RGB, 3);
        assert!(decode_jpeg(&jpeg[..40], false).is_err());
        assert!(decode_jpeg(b"not a jpeg", false).is_err());
    }
}
