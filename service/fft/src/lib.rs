//! FFT plans for the tracker. rustfft's algorithms are generic, so their
//! code is compiled in the crate that plans them: planning here, behind
//! functions that are not generic and return trait objects, compiles them
//! once, where in the tracker they were most of its build and were built
//! again for its unit tests. The plans are rustfft's own, so are their
//! results.

use std::sync::Arc;

use rustfft::{Fft, FftDirection, FftPlanner};

/// A plan for single-precision transforms of `len` points.
pub fn plan_f32(len: usize, direction: FftDirection) -> Arc<dyn Fft<f32>> {
    FftPlanner::new().plan_fft(len, direction)
}

/// A plan for double-precision transforms of `len` points.
pub fn plan_f64(len: usize, direction: FftDirection) -> Arc<dyn Fft<f64>> {
    FftPlanner::new().plan_fft(len, direction)
}
