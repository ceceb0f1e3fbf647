//! The camera side: frame loans as NumPy arrays over the shared memory
//! itself, and a one-copy publish of an array held elsewhere.

use std::borrow::Cow;

use ibri_proto::PixelFormat;
use numpy::ndarray::{ArrayViewMut3, ShapeBuilder};
use numpy::{PyArray3, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::IntoPyDict;

use crate::errors::{to_py, FrameError};

/// One camera's frame stream.
#[pyclass(unsendable, module = "ibri")]
#[derive(Debug)]
pub struct Camera {
    camera: ibri_client::Camera,
}

impl Camera {
    pub fn open(
        connection: &ibri_client::Connection,
        name: &str,
        initial_frame_bytes: usize,
    ) -> PyResult<Camera> {
        let camera = connection
            .camera(name, initial_frame_bytes)
            .map_err(to_py)?;
        Ok(Camera { camera })
    }
}

fn format_named(name: &str) -> PyResult<PixelFormat> {
    PixelFormat::from_name(name).ok_or_else(|| {
        let known: Vec<&str> = PixelFormat::ALL.iter().map(|f| f.name()).collect();
        FrameError::new_err(format!(
            "unknown pixel format {name:?} (one of {})",
            known.join(", ")
        ))
    })
}

#[pymethods]
impl Camera {
    #[getter]
    fn name(&self) -> String {
        self.camera.name().as_str().to_string()
    }

    /// Readers connected to the stream (the daemon's workers among them).
    fn subscribers(&self) -> usize {
        self.camera.subscribers()
    }

    /// Connects readers that subscribed since the last frame, so that the
    /// next frame reaches them.
    fn connect_readers(&self) -> PyResult<()> {
        self.camera.connect_readers().map_err(to_py)
    }

    /// Loans a buffer in shared memory for one `width` x `height` frame of
    /// `format` ("rgb8", "bgr8", "rgba8", "bgra8" or "gray8"), rows
    /// `stride` bytes apart (a row's bytes if not given). Write the pixels
    /// into the loan's `array`, then `publish()` it. A camera holds one
    /// loan at a time.
    #[pyo3(signature = (width, height, format = "rgb8", stride = None))]
    fn loan(
        slf: Bound<'_, Self>,
        width: u32,
        height: u32,
        format: &str,
        stride: Option<u32>,
    ) -> PyResult<FrameLoan> {
        let format = format_named(format)?;
        let row = width as u64 * format.bytes_per_pixel() as u64;
        let stride = stride.unwrap_or(row.min(u32::MAX as u64) as u32);
        let loan = slf
            .borrow_mut()
            .camera
            .loan(width, height, stride, format)
            .map_err(to_py)?;
        Ok(FrameLoan {
            camera: slf.unbind(),
            loan: Some(loan),
            array: None,
            width,
            height,
            stride,
            format,
        })
    }

    /// Publishes `pixels` (H x W x C, or H x W for grey, uint8) by copying
    /// it once into a loan; returns the frame's sequence number. `format`
    /// defaults to "gray8", "rgb8" or "rgba8" by the channel count; the
    /// capture time to now (`ibri.monotonic_ns()`).
    #[pyo3(signature = (pixels, format = None, capture_ns = None))]
    fn publish_array(
        &mut self,
        pixels: PyReadonlyArrayDyn<'_, u8>,
        format: Option<&str>,
        capture_ns: Option<u64>,
    ) -> PyResult<u64> {
        let pixels = Pixels::of(&pixels)?;
        let format = pixels.format(format)?;
        let capture = capture_ns.unwrap_or_else(ibri_proto::clock::monotonic_ns);
        let loan = self
            .camera
            .loan_copy(
                &pixels.bytes,
                pixels.width,
                pixels.height,
                pixels.stride as u32,
                format,
            )
            .map_err(to_py)?;
        self.camera.publish(loan, capture).map_err(to_py)
    }

    fn __repr__(&self) -> String {
        format!("Camera(name={:?})", self.name())
    }
}

/// A NumPy frame's bytes as the client copies them: rows of contiguous
/// pixels `stride` bytes apart.
struct Pixels<'a> {
    bytes: Cow<'a, [u8]>,
    stride: usize,
    width: u32,
    height: u32,
    channels: usize,
}

impl<'a> Pixels<'a> {
    /// An H x W or H x W x C uint8 array. Rows of contiguous pixels at any
    /// positive row stride are read in place; any other layout is made
    /// contiguous first.
    fn of(pixels: &'a PyReadonlyArrayDyn<'_, u8>) -> PyResult<Pixels<'a>> {
        let shape = pixels.shape();
        let (height, width, channels) = match *shape {
            [h, w] => (h, w, 1),
            [h, w, c] => (h, w, c),
            _ => {
                return Err(FrameError::new_err(format!(
                    "a frame is H x W or H x W x C, not of shape {shape:?}"
                )))
            }
        };
        if width == 0 || height == 0 {
            return Err(FrameError::new_err(format!(
                "empty frame of shape {shape:?}"
            )));
        }
        let dims = |n: usize| u32::try_from(n).map_err(|_| FrameError::new_err("frame too large"));
        let row = width * channels;
        let strides = pixels.strides();
        let row_stride = usize::try_from(strides[0]).unwrap_or(0);
        let packed_rows = strides[strides.len() - 1] == 1
            && (strides.len() == 2 || strides[1] == channels as isize)
            && row_stride >= row;
        let (bytes, stride) = if packed_rows {
            let len = (height - 1) * row_stride + row;
            // SAFETY: the array's rows start `row_stride` bytes apart from
            // its data pointer and each holds `row` contiguous bytes, so the
            // `len` bytes from that pointer are the array's memory.
            let view = unsafe { std::slice::from_raw_parts(pixels.data().cast_const(), len) };
            (Cow::Borrowed(view), row_stride)
        } else {
            let owned = pixels.as_array().as_standard_layout().into_owned();
            (Cow::Owned(owned.into_raw_vec_and_offset().0), row)
        };
        Ok(Pixels {
            bytes,
            stride,
            width: dims(width)?,
            height: dims(height)?,
            channels,
        })
    }

    /// The format named, or the one its channel count implies (gray8,
    /// rgb8, rgba8); refused if the two disagree.
    fn format(&self, name: Option<&str>) -> PyResult<PixelFormat> {
        let format = match name {
            Some(name) => format_named(name)?,
            None => match self.channels {
                1 => PixelFormat::Gray8,
                3 => PixelFormat::Rgb8,
                4 => PixelFormat::Rgba8,
                c => return Err(FrameError::new_err(format!("{c} channels: 1, 3 or 4"))),
            },
        };
        if format.bytes_per_pixel() != self.channels {
            return Err(FrameError::new_err(format!(
                "{} channels for a {} frame",
                self.channels,
                format.name()
            )));
        }
        Ok(format)
    }
}

/// A frame buffer loaned from a camera's shared memory. Its `array` is
/// that memory, not a copy: what is written into it is what the daemon
/// reads once the loan is published. Until written, the array holds
/// whatever an earlier frame left there.
///
/// After `publish()` (or `discard()`, or when the loan is collected) the
/// array becomes read-only: the buffer goes back to the camera's pool and
/// belongs to a later frame, so the array must not be kept for use.
#[pyclass(unsendable, module = "ibri")]
#[derive(Debug)]
pub struct FrameLoan {
    camera: Py<Camera>,
    loan: Option<ibri_client::FrameLoan>,
    array: Option<Py<PyArray3<u8>>>,
    #[pyo3(get)]
    width: u32,
    #[pyo3(get)]
    height: u32,
    /// Bytes from one row's start to the next's.
    #[pyo3(get)]
    stride: u32,
    format: PixelFormat,
}

impl FrameLoan {
    fn live(&mut self) -> PyResult<&mut ibri_client::FrameLoan> {
        self.loan
            .as_mut()
            .ok_or_else(|| FrameError::new_err("this loan was already published or discarded"))
    }

    /// Makes the array read-only: the buffer is no longer this loan's.
    fn seal(&mut self, py: Python<'_>) -> PyResult<()> {
        if let Some(array) = self.array.take() {
            let write = [("write", false)].into_py_dict(py)?;
            array.bind(py).call_method("setflags", (), Some(&write))?;
        }
        Ok(())
    }
}

#[pymethods]
impl FrameLoan {
    /// The frame's pixels in shared memory: H x W x C uint8, rows `stride`
    /// bytes apart. Writing into it writes the frame.
    #[getter]
    fn array<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray3<u8>>> {
        if let Some(a) = &self.array {
            return Ok(a.bind(py).clone());
        }
        let (h, w) = (self.height as usize, self.width as usize);
        let (c, stride) = (self.format.bytes_per_pixel(), self.stride as usize);
        let pixels = self.live()?.pixels_mut();
        // SAFETY: the loan's payload is `(h - 1) * stride + w * c` bytes
        // (FrameHeader::frame_bytes), which this shape and these strides
        // cover exactly.
        let view = unsafe {
            ArrayViewMut3::from_shape_ptr(
                (h, w, c).strides((stride, c, 1)),
                pixels.as_mut_ptr().cast::<u8>(),
            )
        };
        let camera = self.camera.bind(py).clone().into_any();
        // SAFETY: the array's memory is the loan's buffer in the camera's
        // shared-memory segment, mapped while the camera (the array's base
        // object) lives; the buffer is never moved.
        let array = unsafe { PyArray3::borrow_from_array(&view, camera) };
        // From here on the caller may write through the array: a publish
        // takes its bytes as written.
        // SAFETY: every byte the daemon reads is one Python wrote or one an
        // earlier frame left in the (always initialised) shared memory.
        unsafe { self.live()?.assume_written() };
        self.array = Some(array.clone().unbind());
        Ok(array)
    }

    /// Copies `pixels` (H x W x C, or H x W for grey, uint8, the loan's
    /// size) into the loan with streaming stores, which leave the caches to
    /// the daemon (docs/service.md): the way to fill a loan from a frame
    /// held elsewhere ahead of its publish time.
    fn write(&mut self, pixels: PyReadonlyArrayDyn<'_, u8>) -> PyResult<()> {
        let pixels = Pixels::of(&pixels)?;
        let format = pixels.format(Some(self.format.name()))?;
        if (pixels.width, pixels.height) != (self.width, self.height) {
            return Err(FrameError::new_err(format!(
                "a {}x{} frame for a {}x{} {} loan",
                pixels.width,
                pixels.height,
                self.width,
                self.height,
                format.name()
            )));
        }
        self.live()?
            .write_rows(&pixels.bytes, pixels.stride)
            .map_err(to_py)
    }

    /// The pixel format's name.
    #[getter]
    fn format(&self) -> &'static str {
        self.format.name()
    }

    /// Publishes the frame with its capture time (CLOCK_MONOTONIC ns; now
    /// if not given) and wakes the daemon; returns its sequence number. A
    /// loan whose `array` was never taken has nothing written and is
    /// refused.
    #[pyo3(signature = (capture_ns = None))]
    fn publish(&mut self, py: Python<'_>, capture_ns: Option<u64>) -> PyResult<u64> {
        self.live()?;
        let loan = self.loan.take().expect("checked live");
        self.seal(py)?;
        let capture = capture_ns.unwrap_or_else(ibri_proto::clock::monotonic_ns);
        let mut camera = self.camera.bind(py).try_borrow_mut()?;
        camera.camera.publish(loan, capture).map_err(to_py)
    }

    /// Gives the buffer back unpublished.
    fn discard(&mut self, py: Python<'_>) -> PyResult<()> {
        self.loan = None;
        self.seal(py)
    }

    fn __repr__(&self) -> String {
        format!(
            "FrameLoan({}x{} {}, stride {}{})",
            self.width,
            self.height,
            self.format.name(),
            self.stride,
            if self.loan.is_some() { "" } else { ", done" }
        )
    }
}

impl Drop for FrameLoan {
    fn drop(&mut self) {
        if self.array.is_some() {
            // Dropped by Python's collector, which holds the GIL; at
            // interpreter shutdown nothing can use the view any more.
            Python::try_attach(|py| {
                let _ = self.seal(py);
            });
        }
    }
}
