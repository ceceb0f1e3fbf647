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
    _node: Node<ipc::Service>,
}

impl std::fmt::Debug for Camera {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Camera")
            .field("name", &self.name)
            .field("sequence", &self.sequence)
            .finish()
    }
}

/// A frame buffer loaned from shared memory. Write the pixels through
/// [`FrameLoan::pixels_mut`], then [`FrameLoan::publish`].
pub struct FrameLoan<'c> {
    camera: &'c mut Camera,
    sample: SampleMutUninit<ipc::Service, [MaybeUninit<u8>], FrameHeader>,
    header: FrameHeader,
}

impl std::fmt::Debug for FrameLoan<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FrameLoan")
            .field("header", &self.header)
            .finish()
    }
}

impl Camera {
    /// Opens (or creates) the stream of camera `name`. `initial_frame_bytes`
    /// sizes the first shared-memory segment; larger frames grow it.
    pub fn open(
        instance: &Instance,
        name: &str,
        initial_frame_bytes: usize,
    ) -> Result<Camera, ClientError> {
        let name = CameraName::new(name)?;
        let node = crate::node(instance)?;
        let service = services::frames(&node, instance, &name, Open::OrCreate)?;
        let publisher = service
            .publisher_builder()
            .initial_max_slice_len(initial_frame_bytes.max(1))
            .allocation_strategy(AllocationStrategy::PowerOfTwo)
            .max_loaned_samples(1)
            .create()
            .map_err(|e| ClientError::Transport(format!("frame publisher of {name}: {e:?}")))?;
        let event = services::event(&node, &instance.frames_event(&name))?;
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
            _node: node,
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
    ) -> Result<FrameLoan<'_>, ClientError> {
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
            camera: self,
            sample,
            header,
        })
    }

    /// Loans a buffer and copies a frame held elsewhere into it, once;
    /// [`FrameLoan::publish`] then hands it over. Copying ahead of the
    /// frame's due time keeps the copy away from the moment its readers
    /// wake (see `ibri camera`).
    pub fn loan_copy(
        &mut self,
        pixels: &[u8],
        width: u32,
        height: u32,
        stride: u32,
        format: PixelFormat,
    ) -> Result<FrameLoan<'_>, ClientError> {
        let mut loan = self.loan(width, height, stride, format)?;
        let dst = loan.pixels_mut();
        if pixels.len() < dst.len() {
            return Err(ClientError::Frame(format!(
                "{} pixel bytes for a frame of {}",
                pixels.len(),
                dst.len()
            )));
        }
        copy_uncached(dst, &pixels[..dst.len()]);
        Ok(loan)
    }
}

/// Copies a frame into shared memory without pulling it, or its source,
/// into the caches. The daemon reads only the few patches its trackers
/// sample, so a cached copy buys nothing and evicts everything else: a 4K
/// frame is three times the 8 MiB last-level cache of the machine this was
/// measured on, where with a plain copy the daemon's wake-up took 50 us
/// longer for a 4K frame than for a 640x480 one (README "Measured latency").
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

impl FrameLoan<'_> {
    /// The frame's bytes in shared memory (`(height - 1) * stride + row`).
    pub fn pixels_mut(&mut self) -> &mut [MaybeUninit<u8>] {
        self.sample.payload_mut()
    }

    /// Publishes the frame with its capture time (CLOCK_MONOTONIC ns) and
    /// wakes the readers; returns its sequence number. Bytes not written
    /// keep whatever the segment held (zero-filled at creation, then earlier
    /// frames): stale, never undefined.
    pub fn publish(self, capture_ns: u64) -> Result<u64, ClientError> {
        let FrameLoan {
            camera,
            sample,
            mut header,
        } = self;
        camera.sequence += 1;
        header.sequence = camera.sequence;
        header.capture_ns = capture_ns;
        // SAFETY: the payload lies in a shared-memory segment that the OS
        // zero-fills when it is created and that only ever holds written
        // frames afterwards, so every byte is initialised.
        let mut sample = unsafe { sample.assume_init() };
        header.publish_ns = clock::monotonic_ns();
        *sample.user_header_mut() = header;
        sample
            .send()
            .map_err(|e| ClientError::Transport(format!("sending on {}: {e:?}", camera.name)))?;
        camera
            .notifier
            .notify()
            .map_err(|e| ClientError::Transport(format!("notifying on {}: {e:?}", camera.name)))?;
        Ok(header.sequence)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
