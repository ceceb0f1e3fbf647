//! Frame-header validation on arbitrary headers and payload lengths: never
//! panics, and every layout it accepts can be read row by row from the
//! payload exactly as the worker reads it.
#![no_main]

use arbitrary::Arbitrary;
use ibri_proto::frame::FrameHeader;
use libfuzzer_sys::fuzz_target;

#[derive(Debug, Arbitrary)]
struct Input {
    protocol_version: u32,
    pixel_format: u32,
    width: u32,
    height: u32,
    stride: u32,
    /// Kept small so accepted frames are cheap to walk.
    payload_len: u16,
    max_frame_bytes: u64,
}

fuzz_target!(|input: Input| {
    let header = FrameHeader {
        protocol_version: input.protocol_version,
        pixel_format: input.pixel_format,
        width: input.width,
        height: input.height,
        stride: input.stride,
        ..FrameHeader::default()
    };
    let payload = vec![0u8; input.payload_len as usize];
    if let Ok(layout) = header.validate(payload.len(), input.max_frame_bytes) {
        let row = layout.width * layout.format.bytes_per_pixel();
        assert!(row <= layout.stride);
        let mut sum = 0u64;
        for y in 0..layout.height {
            sum += payload[y * layout.stride..y * layout.stride + row].len() as u64;
        }
        assert!(sum <= input.max_frame_bytes);
    }
});
