//! Square 2-D DFTs with plans made once and caller-owned scratch, in the
//! spec's convention (unnormalised forward, 1/(N*N) inverse). The feature
//! samples' forward transforms, the bulk of the work, are `real_dft`'s.

use std::sync::Arc;

use rustfft::num_complex::Complex32;
use rustfft::{Fft, FftDirection};

/// Forward and inverse DFT of `n x n` row-major complex arrays.
pub struct Fft2 {
    n: usize,
    forward: Arc<dyn Fft<f32>>,
    inverse: Arc<dyn Fft<f32>>,
    scratch: Vec<Complex32>,
    transposed: Vec<Complex32>,
}

impl std::fmt::Debug for Fft2 {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Fft2").field("n", &self.n).finish()
    }
}

impl Fft2 {
    pub fn new(n: usize) -> Fft2 {
        let forward = ibri_fft::plan_f32(n, FftDirection::Forward);
        let inverse = ibri_fft::plan_f32(n, FftDirection::Inverse);
        let len = forward
            .get_inplace_scratch_len()
            .max(inverse.get_inplace_scratch_len());
        Fft2 {
            n,
            forward,
            inverse,
            scratch: vec![Complex32::default(); len],
            transposed: vec![Complex32::default(); n * n],
        }
    }

    /// In-place forward DFT of one `n x n` array.
    pub fn forward(&mut self, a: &mut [Complex32]) {
        let plan = self.forward.clone();
        self.both_axes(&*plan, a);
    }

    /// In-place inverse DFT of one `n x n` array, including the 1/(n*n).
    pub fn inverse(&mut self, a: &mut [Complex32]) {
        let plan = self.inverse.clone();
        self.both_axes(&*plan, a);
        let k = 1.0 / (self.n * self.n) as f32;
        a.iter_mut().for_each(|v| *v *= k);
    }

    fn both_axes(&mut self, plan: &dyn Fft<f32>, a: &mut [Complex32]) {
        let n = self.n;
        assert_eq!(a.len(), n * n);
        plan.process_with_scratch(a, &mut self.scratch);
        transpose(a, &mut self.transposed, n);
        plan.process_with_scratch(&mut self.transposed, &mut self.scratch);
        transpose(&self.transposed, a, n);
    }
}

fn transpose(src: &[Complex32], dst: &mut [Complex32], n: usize) {
    // Row c of dst is column c of src; iterators rather than indices keep
    // the bounds checks out of the loop (they were most of its time).
    for (c, row) in dst.chunks_exact_mut(n).enumerate() {
        for (d, &s) in row.iter_mut().zip(src[c..].iter().step_by(n)) {
            *d = s;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn naive_dft(a: &[Complex32], n: usize, sign: f64) -> Vec<Complex32> {
        let mut out = vec![Complex32::default(); n * n];
        for u in 0..n {
            for v in 0..n {
                let mut s = rustfft::num_complex::Complex64::default();
                for r in 0..n {
                    for c in 0..n {
                        let ang =
                            sign * 2.0 * std::f64::consts::PI * ((u * r + v * c) as f64) / n as f64;
                        let x = a[r * n + c];
                        s += rustfft::num_complex::Complex64::new(x.re as f64, x.im as f64)
                            * rustfft::num_complex::Complex64::from_polar(1.0, ang);
                    }
                }
                out[u * n + v] = Complex32::new(s.re as f32, s.im as f32);
            }
        }
        out
    }

    #[test]
    fn matches_naive_dft_and_inverts() {
        let n = 7;
        let a: Vec<Complex32> = (0..n * n)
            .map(|i| Complex32::new((i as f32 * 0.37).sin(), (i as f32 * 0.11).cos()))
            .collect();
        let mut fft = Fft2::new(n);
        let mut b = a.clone();
        fft.forward(&mut b);
        for (x, y) in b.iter().zip(naive_dft(&a, n, -1.0)) {
            assert!((x - y).norm() < 1e-4);
        }
        fft.inverse(&mut b);
        for (x, y) in b.iter().zip(&a) {
            assert!((x - y).norm() < 1e-5);
        }
    }
}
