//! Borrowed views of camera frames.
//!
//! The tracker never copies a frame: it reads only the pixels its samples
//! need, straight from the caller's buffer (which may be shared memory).

use ibri_proto::PixelFormat;
use thiserror::Error;

/// A frame that does not describe valid memory.
#[derive(Debug, Error, PartialEq, Eq)]
pub enum FrameError {
    #[error("frame has zero width or height ({width}x{height})")]
    Empty { width: usize, height: usize },
    #[error("row stride {stride} bytes is shorter than a row of {row} bytes")]
    StrideTooSmall { stride: usize, row: usize },
    #[error("frame needs {needed} bytes but the buffer holds {len}")]
    BufferTooSmall { needed: usize, len: usize },
}

/// A borrowed 8-bit frame: pixels, size, row stride in bytes, pixel format.
#[derive(Debug, Clone, Copy)]
pub struct Frame<'a> {
    data: &'a [u8],
    width: usize,
    height: usize,
    stride: usize,
    format: PixelFormat,
}

impl<'a> Frame<'a> {
    /// Checks that the buffer holds `height` rows of `stride` bytes (the last
    /// row only needs its pixels).
    pub fn new(
        data: &'a [u8],
        width: usize,
        height: usize,
        stride: usize,
        format: PixelFormat,
    ) -> Result<Frame<'a>, FrameError> {
        if width == 0 || height == 0 {
            return Err(FrameError::Empty { width, height });
        }
        let row =
            width
                .checked_mul(format.bytes_per_pixel())
                .ok_or(FrameError::BufferTooSmall {
                    needed: usize::MAX,
                    len: data.len(),
                })?;
        if stride < row {
            return Err(FrameError::StrideTooSmall { stride, row });
        }
        let needed = (height - 1)
            .checked_mul(stride)
            .and_then(|n| n.checked_add(row))
            .unwrap_or(usize::MAX);
        if data.len() < needed {
            return Err(FrameError::BufferTooSmall {
                needed,
                len: data.len(),
            });
        }
        Ok(Frame {
            data,
            width,
            height,
            stride,
            format,
        })
    }

    /// A tightly packed frame (stride = width x bytes per pixel).
    pub fn packed(
        data: &'a [u8],
        width: usize,
        height: usize,
        format: PixelFormat,
    ) -> Result<Frame<'a>, FrameError> {
        Frame::new(
            data,
            width,
            height,
            width * format.bytes_per_pixel(),
            format,
        )
    }

    pub fn width(&self) -> usize {
        self.width
    }

    pub fn height(&self) -> usize {
        self.height
    }

    pub fn format(&self) -> PixelFormat {
        self.format
    }

    /// The spec's colour test (section 4): three colour channels and red
    /// differing from green in at least one pixel.
    pub fn is_colour(&self) -> bool {
        if self.format == PixelFormat::Gray8 {
            return false;
        }
        let [r, g, _] = self.format.rgb_offsets();
        let bpp = self.format.bytes_per_pixel();
        (0..self.height).any(|y| {
            let row = &self.data[y * self.stride..][..self.width * bpp];
            row.chunks_exact(bpp).any(|p| p[r] != p[g])
        })
    }

    /// Whether rows can be read with [`Self::copy_run`] in `channels`.
    pub(crate) fn copies_as_is(&self, channels: usize) -> bool {
        (channels == 3 && self.format == PixelFormat::Rgb8)
            || (channels == 1 && self.format == PixelFormat::Gray8)
    }

    /// Copies pixels `first..first + out.len() / channels` of image row
    /// `row` as they are; only for formats where [`Self::copies_as_is`].
    pub(crate) fn copy_run(&self, row: usize, first: usize, out: &mut [u8]) {
        let bpp = self.format.bytes_per_pixel();
        out.copy_from_slice(&self.data[row * self.stride + first * bpp..][..out.len()]);
    }

    /// Copies pixels `cols` of image row `row` (0-based) into `out` as RGB
    /// triples (`channels == 3`) or as the red channel alone (`channels ==
    /// 1`, the spec's grayscale handling). `out.len() == cols.len() *
    /// channels`.
    pub(crate) fn gather_row(&self, row: usize, cols: &[usize], channels: usize, out: &mut [u8]) {
        let bpp = self.format.bytes_per_pixel();
        let line = &self.data[row * self.stride..][..self.width * bpp];
        let [r, g, b] = self.format.rgb_offsets();
        if channels == 3 {
            for (o, &c) in out.chunks_exact_mut(3).zip(cols) {
                let p = &line[c * bpp..][..bpp];
                o[0] = p[r];
                o[1] = p[g];
                o[2] = p[b];
            }
        } else {
            for (o, &c) in out.iter_mut().zip(cols) {
                *o = line[c * bpp + r];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_inconsistent_geometry() {
        let buf = [0u8; 12];
        assert!(matches!(
            Frame::new(&buf, 0, 1, 3, PixelFormat::Rgb8),
            Err(FrameError::Empty { .. })
        ));
        assert!(matches!(
            Frame::new(&buf, 2, 2, 5, PixelFormat::Rgb8),
            Err(FrameError::StrideTooSmall { .. })
        ));
        assert!(matches!(
            Frame::new(&buf, 2, 3, 6, PixelFormat::Rgb8),
            Err(FrameError::BufferTooSmall {
                needed: 18,
                len: 12
            })
        ));
        // The last row needs only its pixels, not a whole stride.
        assert!(Frame::new(&[0u8; 13], 2, 2, 7, PixelFormat::Rgb8).is_ok());
    }

    #[test]
    fn gathers_rgb_from_every_format() {
        let bgra = [30u8, 20, 10, 255, 60, 50, 40, 255];
        let f = Frame::packed(&bgra, 2, 1, PixelFormat::Bgra8).unwrap();
        let mut out = [0u8; 6];
        f.gather_row(0, &[1, 0], 3, &mut out);
        assert_eq!(out, [40, 50, 60, 10, 20, 30]);
        let mut red = [0u8; 2];
        f.gather_row(0, &[0, 1], 1, &mut red);
        assert_eq!(red, [10, 40]);
        assert!(f.is_colour());
        // A run of columns copied as is equals the gathered columns.
        let rgb: Vec<u8> = (0..30).collect();
        let f = Frame::packed(&rgb, 10, 1, PixelFormat::Rgb8).unwrap();
        assert!(f.copies_as_is(3) && !f.copies_as_is(1));
        let (mut run, mut gathered) = ([0u8; 9], [0u8; 9]);
        f.copy_run(0, 4, &mut run);
        f.gather_row(0, &[4, 5, 6], 3, &mut gathered);
        assert_eq!(run, gathered);
        assert_eq!(run, [12, 13, 14, 15, 16, 17, 18, 19, 20]);
        let gray = [7u8, 7, 7, 9, 9, 9];
        assert!(!Frame::packed(&gray, 2, 1, PixelFormat::Rgb8)
            .unwrap()
            .is_colour());
    }
}
