//! The frame stream: one publish-subscribe service per camera whose payload
//! is the pixel bytes, preceded by this user header.

#[cfg(feature = "iceoryx2")]
use iceoryx2::prelude::ZeroCopySend;
use thiserror::Error;

use crate::PixelFormat;

/// Version of the frame header layout; bumped on any change.
pub const FRAME_PROTOCOL_VERSION: u32 = 1;

/// User header of every frame sample.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(
    feature = "iceoryx2",
    derive(ZeroCopySend),
    type_name("ibri::FrameHeaderV1")
)]
#[repr(C)]
pub struct FrameHeader {
    /// [`FRAME_PROTOCOL_VERSION`] of the writer.
    pub protocol_version: u32,
    /// [`PixelFormat::code`].
    pub pixel_format: u32,
    pub width: u32,
    pub height: u32,
    /// Bytes from the start of one row to the next.
    pub stride: u32,
    pub reserved: u32,
    /// Per-camera frame counter, increasing by one per published frame.
    pub sequence: u64,
    /// When the camera captured the frame (CLOCK_MONOTONIC ns).
    pub capture_ns: u64,
    /// When the camera published it (CLOCK_MONOTONIC ns).
    pub publish_ns: u64,
}

/// A frame header that does not describe its payload.
#[derive(Debug, Error, Clone, PartialEq, Eq)]
pub enum HeaderError {
    #[error("protocol version {got}, this build speaks {FRAME_PROTOCOL_VERSION}")]
    Version { got: u32 },
    #[error("unknown pixel format code {0}")]
    PixelFormat(u32),
    #[error("zero or absurd size {width}x{height} (each side 1..={MAX_SIDE})")]
    Size { width: u32, height: u32 },
    #[error("row stride {stride} is shorter than a row of {row} bytes")]
    Stride { stride: u32, row: u64 },
    #[error("frame needs {needed} bytes but the payload holds {len}")]
    Payload { needed: u64, len: usize },
    #[error("frame of {bytes} bytes exceeds the limit of {limit}")]
    TooLarge { bytes: u64, limit: u64 },
}

/// Largest accepted frame side in pixels.
pub const MAX_SIDE: u32 = 16384;

/// A validated frame layout.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FrameLayout {
    pub width: usize,
    pub height: usize,
    pub stride: usize,
    pub format: PixelFormat,
}

impl FrameHeader {
    /// Bytes a frame of this layout occupies (the last row needs only its pixels).
    pub fn frame_bytes(width: u32, height: u32, stride: u32, format: PixelFormat) -> u64 {
        let row = width as u64 * format.bytes_per_pixel() as u64;
        (height as u64).saturating_sub(1) * stride as u64 + row
    }

    /// Checks every field against the payload length and the size limit.
    pub fn validate(
        &self,
        payload_len: usize,
        max_frame_bytes: u64,
    ) -> Result<FrameLayout, HeaderError> {
        if self.protocol_version != FRAME_PROTOCOL_VERSION {
            return Err(HeaderError::Version {
                got: self.protocol_version,
            });
        }
        let format = PixelFormat::from_code(self.pixel_format)
            .ok_or(HeaderError::PixelFormat(self.pixel_format))?;
        let (width, height) = (self.width, self.height);
        if width == 0 || height == 0 || width > MAX_SIDE || height > MAX_SIDE {
            return Err(HeaderError::Size { width, height });
        }
        let row = width as u64 * format.bytes_per_pixel() as u64;
        if (self.stride as u64) < row {
            return Err(HeaderError::Stride {
                stride: self.stride,
                row,
            });
        }
        let needed = Self::frame_bytes(width, height, self.stride, format);
        if needed > max_frame_bytes {
            return Err(HeaderError::TooLarge {
                bytes: needed,
                limit: max_frame_bytes,
            });
        }
        if needed > payload_len as u64 {
            return Err(HeaderError::Payload {
                needed,
                len: payload_len,
            });
        }
        Ok(FrameLayout {
            width: width as usize,
            height: height as usize,
            stride: self.stride as usize,
            format,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header() -> FrameHeader {
        FrameHeader {
            protocol_version: FRAME_PROTOCOL_VERSION,
            pixel_format: PixelFormat::Rgb8.code(),
            width: 4,
            height: 2,
            stride: 12,
            ..FrameHeader::default()
        }
    }

    #[test]
    fn accepts_consistent_headers_and_names_each_fault() {
        assert!(header().validate(24, 1 << 20).is_ok());
        assert_eq!(
            header().validate(23, 1 << 20),
            Err(HeaderError::Payload {
                needed: 24,
                len: 23
            })
        );
        assert_eq!(
            header().validate(24, 20),
            Err(HeaderError::TooLarge {
                bytes: 24,
                limit: 20
            })
        );
        let h = FrameHeader {
            protocol_version: 9,
            ..header()
        };
        assert_eq!(
            h.validate(24, 1 << 20),
            Err(HeaderError::Version { got: 9 })
        );
        let h = FrameHeader {
            pixel_format: 77,
            ..header()
        };
        assert_eq!(h.validate(24, 1 << 20), Err(HeaderError::PixelFormat(77)));
        let h = FrameHeader {
            width: 0,
            ..header()
        };
        assert!(matches!(
            h.validate(24, 1 << 20),
            Err(HeaderError::Size { .. })
        ));
        let h = FrameHeader {
            width: u32::MAX,
            height: u32::MAX,
            stride: u32::MAX,
            ..header()
        };
        assert!(matches!(
            h.validate(24, u64::MAX),
            Err(HeaderError::Size { .. })
        ));
        let h = FrameHeader {
            stride: 11,
            ..header()
        };
        assert_eq!(
            h.validate(24, 1 << 20),
            Err(HeaderError::Stride {
                stride: 11,
                row: 12
            })
        );
    }
}

#[cfg(test)]
mod properties {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// Validation never panics, and whatever it accepts fits the payload
        /// and the limit.
        #[test]
        fn accepted_headers_describe_their_payload(
            version in prop_oneof![Just(FRAME_PROTOCOL_VERSION), any::<u32>()],
            format in 0u32..8,
            width in prop_oneof![0u32..4096, any::<u32>()],
            height in prop_oneof![0u32..4096, any::<u32>()],
            stride in prop_oneof![0u32..20000, any::<u32>()],
            len in 0usize..1 << 26,
            limit in prop_oneof![Just(u64::MAX), 0u64..1 << 26],
        ) {
            let h = FrameHeader { protocol_version: version, pixel_format: format, width, height, stride, ..FrameHeader::default() };
            if let Ok(l) = h.validate(len, limit) {
                let row = l.width * l.format.bytes_per_pixel();
                prop_assert!(l.stride >= row);
                let needed = (l.height - 1) * l.stride + row;
                prop_assert!(needed <= len);
                prop_assert!(needed as u64 <= limit);
            }
        }
    }
}
