//! The camera side: publish frames into a camera's shared-memory stream.

use std::mem::MaybeUninit;

use ibri_proto::services::{self, FrameService, Open};
use ibri_proto::{clock, CameraName, FrameHeader, Instance, PixelFormat, FRAME_PROTOCOL_VERSION};
use iceoryx2::node::Node;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::prelude::{ipc, AllocationStrategy, PortFactory};
use iceoryx2::sample_mut_uninit::SampleMutUninit;

use crate::ClientError;

/// A camera's publisher and its wake-up notifier.
pub struct Camera {
    name: CameraName,
    sequence: u64,
    notifier: Notifier<ipc::Service>,
    publisher: Publisher<ipc::Service, [u8], FrameHeader>,
    service: FrameService,
}

impl std::fmt::Debug for Camera {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Camera")
            .field("name", &self.name)
            .field("sequence", &self.sequence)
            .finish()
    }
}

/// A frame buffer loaned from a camera's shared memory. Write the pixels
/// with [`FrameLoan::write_rows`] (or through [`FrameLoan::pixels_mut`],
/// then [`FrameLoan::assume_written`]), then hand it to
/// [`Camera::publish`]. The loan owns its buffer, so a binding can keep it
/// beside its camera; a camera holds one loan at a time.
pub struct FrameLoan {
    /// The camera that loaned it: only that one publishes it.
    camera: CameraName,
    sample: SampleMutUninit<ipc::Service, [MaybeUninit<u8>], FrameHeader>,
    header: FrameHeader,
    /// Bytes of pixels in a row.
    row: usize,
    written: bool,
}

impl std::fmt::Debug for FrameLoan {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FrameLoan")
            .field("header", &self.header)
            .field("written", &self.written)
            .finish()
    }
}

impl Camera {
    pub(crate) fn open(
        node: &Node<ipc::Service>,
        instance: &Instance,
        name: &str,
        initial_frame_bytes: usize,
    ) -> Result<Camera, ClientError> {
        let name = CameraName::new(name)?;
        let service = services::frames(node, instance, &name, Open::OrCreate)?;
        let publisher = service
            .publisher_builder()
            .initial_max_slice_len(initial_frame_bytes.max(1))
            .allocation_strategy(AllocationStrategy::PowerOfTwo)
            .max_loaned_samples(1)
            .create()
            .map_err(|e| ClientError::Transport(format!("frame publisher of {name}: {e:?}")))?;
        let event = services::event(node, &instance.frames_event(&name))?;
        let notifier = event
            .notifier_builder()
            .create()
            .map_err(|e| ClientError::Transport(format!("frame notifier of {name}: {e:?}")))?;
        Ok(Camera {
            name,
            sequence: 0,
            notifier,
            publisher,
            service,
        })
    }

    pub fn name(&self) -> &CameraName {
        &self.name
    }

    /// Readers currently connected to the stream (the daemon's workers among them).
    pub fn subscribers(&self) -> usize {
        self.service.dynamic_config().number_of_subscribers()
    }

    /// Connects readers that subscribed since the last frame, so the next
    /// frame reaches them.
    pub fn connect_readers(&self) -> Result<(), ClientError> {
        use iceoryx2::port::update_connections::UpdateConnections;
        self.publisher
            .update_connections()
            .map_err(|e| ClientError::Transport(format!("{e:?}")))
    }

    /// Loans a buffer for one frame of the given layout.
    pub fn loan(
        &mut self,
        width: u32,
        height: u32,
        stride: u32,
        format: PixelFormat,
    ) -> Result<FrameLoan, ClientError> {
        let row = width as u64 * format.bytes_per_pixel() as u64;
        if width == 0 || height == 0 || (stride as u64) < row {
            return Err(ClientError::Frame(format!(
                "bad layout {width}x{height}, stride {stride}, {format:?}"
            )));
        }
        let bytes = FrameHeader::frame_bytes(width, height, stride, format) as usize;
        let sample = self.publisher.loan_slice_uninit(bytes).map_err(|e| {
            ClientError::Transport(format!("loaning {bytes} bytes on {}: {e:?}", self.name))
        })?;
        let header = FrameHeader {
            protocol_version: FRAME_PROTOCOL_VERSION,
            pixel_format: format.code(),
            width,
            height,
            stride,
            ..FrameHeader::default()
        };
        Ok(FrameLoan {
            camera: self.name,
            sample,
            header,
            row: row as usize,
            written: false,
        })
    }

    /// Loans a buffer and copies a frame held elsewhere into it, once;
    /// [`Camera::publish`] then hands it over. Copying ahead of the
    /// frame's due time keeps the copy away from the moment its readers
    /// wake (see `ibri camera`).
    pub fn loan_copy(
        &mut self,
        pixels: &[u8],
        width: u32,
        height: u32,
        stride: u32,
        format: PixelFormat,
    ) -> Result<FrameLoan, ClientError> {
        let mut loan = self.loan(width, height, stride, format)?;
        loan.write_rows(pixels, stride as usize)?;
        Ok(loan)
    }

    /// Publishes a loan of this camera's with its capture time
    /// (CLOCK_MONOTONIC ns) and wakes the readers; returns the frame's
    /// sequence number. A loan whose bytes were not written, or that
    /// another camera loaned, is refused (and returned to its pool).
    pub fn publish(&mut self, loan: FrameLoan, capture_ns: u64) -> Result<u64, ClientError> {
        let FrameLoan {
            camera,
            sample,
            mut header,
            written,
            ..
        } = loan;
        if camera != self.name {
            return Err(ClientError::Frame(format!(
                "a frame loaned by {camera} published on {}",
                self.name
            )));
        }
        if !written {
            return Err(ClientError::Frame(format!(
                "frame on {} published before its pixels were written",
                self.name
            )));
        }
        self.sequence += 1;
        header.sequence = self.sequence;
        header.capture_ns = capture_ns;
        // SAFETY: `written` is set only once every payload byte was written
        // (`write_rows`) or the caller vouched for it (`assume_written`).
        let mut sample = unsafe { sample.assume_init() };
        header.publish_ns = clock::monotonic_ns();
        *sample.user_header_mut() = header;
        sample
            .send()
            .map_err(|e| ClientError::Transport(format!("sending on {}: {e:?}", self.name)))?;
        self.notifier
            .notify()
            .map_err(|e| ClientError::Transport(format!("notifying on {}: {e:?}", self.name)))?;
        Ok(header.sequence)
    }
}

/// Copies a frame into shared memory without pulling it, or its source,
/// into the caches. The daemon reads only the few patches its trackers
/// sample, so a cached copy buys nothing and evicts everything else: a 4K
/// frame is three times the 8 MiB last-level cache of the machine this was
/// measured on, where with a plain copy the daemon's wake-up took 50 us
/// longer for a 4K frame than for a 640x480 one (docs/service.md).
fn copy_uncached(dst: &mut [MaybeUninit<u8>], src: &[u8]) {
    debug_assert_eq!(dst.len(), src.len());
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{
            __m128i, _mm_loadu_si128, _mm_prefetch, _mm_sfence, _mm_stream_si128, _MM_HINT_NTA,
        };
        const LINE: usize = 64;
        // Streaming stores need aligned destinations: copy the unaligned
        // head and the tail plainly, the cache lines between streaming.
        let head = dst.as_ptr().align_offset(LINE).min(dst.len());
        let body = (dst.len() - head) / LINE * LINE;
        let (d_head, rest) = dst.split_at_mut(head);
        let (d_body, d_tail) = rest.split_at_mut(body);
        let (s_head, rest) = src.split_at(head);
        let (s_body, s_tail) = rest.split_at(body);
        copy_cached(d_head, s_head);
        for (d, s) in d_body.chunks_exact_mut(LINE).zip(s_body.chunks_exact(LINE)) {
            // SAFETY: SSE2 is part of x86-64. `d` is one 64-byte aligned
            // line of the destination and `s` 64 readable bytes (unaligned
            // loads); a prefetch never faults, even past the end.
            unsafe {
                _mm_prefetch::<_MM_HINT_NTA>(s.as_ptr().wrapping_add(16 * LINE).cast());
                for k in (0..LINE).step_by(16) {
                    let v = _mm_loadu_si128(s.as_ptr().add(k).cast::<__m128i>());
                    _mm_stream_si128(d.as_mut_ptr().add(k).cast::<__m128i>(), v);
                }
            }
        }
        // SAFETY: SSE2. Orders the streaming stores before the publish that
        // hands the frame to its readers.
        unsafe { _mm_sfence() };
        copy_cached(d_tail, s_tail);
    }
    #[cfg(not(target_arch = "x86_64"))]
    copy_cached(dst, src);
}

fn copy_cached(dst: &mut [MaybeUninit<u8>], src: &[u8]) {
    for (d, s) in dst.iter_mut().zip(src) {
        d.write(*s);
    }
}

impl FrameLoan {
    /// Copies the frame's rows from `pixels`, whose rows lie `stride` bytes
    /// apart (the loan's own stride or any other at least a row long); the
    /// loan's padding bytes between rows are zeroed.
    pub fn write_rows(&mut self, pixels: &[u8], stride: usize) -> Result<(), ClientError> {
        let (rows, own, row) = (
            self.header.height as usize,
            self.header.stride as usize,
            self.row,
        );
        let needed = (rows - 1) * stride + row;
        if stride < row || pixels.len() < needed {
            return Err(ClientError::Frame(format!(
                "{} pixel bytes at stride {stride} for {rows} rows of {row}",
                pixels.len()
            )));
        }
        let dst = self.sample.payload_mut();
        if stride == own {
            copy_uncached(dst, &pixels[..dst.len()]);
        } else {
            for (r, line) in dst.chunks_mut(own).enumerate() {
                let (pixels_part, padding) = line.split_at_mut(row.min(line.len()));
                copy_uncached(pixels_part, &pixels[r * stride..][..pixels_part.len()]);
                padding.iter_mut().for_each(|b| {
                    b.write(0);
                });
            }
        }
        self.written = true;
        Ok(())
    }

    /// The frame's bytes in shared memory (`(height - 1) * stride + row`),
    /// for a camera driver that writes them in place.
    pub fn pixels_mut(&mut self) -> &mut [MaybeUninit<u8>] {
        self.sample.payload_mut()
    }

    /// Declares the bytes written through [`FrameLoan::pixels_mut`].
    ///
    /// # Safety
    /// Every byte of [`FrameLoan::pixels_mut`] must have been written.
    pub unsafe fn assume_written(&mut self) {
        self.written = true;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Connection;

    #[test]
    fn rows_are_copied_at_any_source_stride_and_an_unwritten_loan_is_refused() {
        let instance = Instance::new(&format!("client-rows-{}", std::process::id())).unwrap();
        {
            let connection = Connection::open(&instance).unwrap();
            let mut camera = connection.camera("rows", 1024).unwrap();
            let (w, h, stride) = (5u32, 3u32, 8u32);
            // Source rows 7 bytes apart: 5 pixels, 2 bytes of its own padding.
            let src: Vec<u8> = (0..7 * 2 + 5).map(|i| i as u8 + 1).collect();
            let mut loan = camera.loan(w, h, stride, PixelFormat::Gray8).unwrap();
            assert!(loan.write_rows(&src[..src.len() - 1], 7).is_err());
            loan.write_rows(&src, 7).unwrap();
            // SAFETY: write_rows wrote every byte.
            let got: Vec<u8> = loan
                .pixels_mut()
                .iter()
                .map(|b| unsafe { b.assume_init() })
                .collect();
            let want = [
                1, 2, 3, 4, 5, 0, 0, 0, // row 0 and the loan's padding
                8, 9, 10, 11, 12, 0, 0, 0, // row 1
                15, 16, 17, 18, 19, // row 2: pixels only
            ];
            assert_eq!(got, want);
            assert_eq!(camera.publish(loan, 1).unwrap(), 1);
            let loan = camera.loan(w, h, stride, PixelFormat::Gray8).unwrap();
            assert!(matches!(
                camera.publish(loan, 2),
                Err(ClientError::Frame(_))
            ));
            let mut other = connection.camera("other", 1024).unwrap();
            let mut loan = camera.loan(w, h, stride, PixelFormat::Gray8).unwrap();
            loan.write_rows(&src, 7).unwrap();
            assert!(matches!(other.publish(loan, 3), Err(ClientError::Frame(_))));
        }
        instance.remove_leftovers();
    }

    #[test]
    fn the_uncached_copy_is_a_copy_at_every_length_and_alignment() {
        let src: Vec<u8> = (0..4096u32).map(|i| (i * 7 + i / 251) as u8).collect();
        let mut buf = vec![MaybeUninit::<u8>::uninit(); 4096 + 64];
        for offset in [0, 1, 15, 16, 33, 63] {
            for len in [0, 1, 63, 64, 65, 127, 128, 1000, 4096 - 64] {
                let dst = &mut buf[offset..offset + len];
                copy_uncached(dst, &src[..len]);
                // SAFETY: copy_uncached wrote all `len` bytes.
                let got: Vec<u8> = dst.iter().map(|b| unsafe { b.assume_init() }).collect();
                assert_eq!(got, src[..len], "offset {offset}, length {len}");
            }
        }
    }
}
