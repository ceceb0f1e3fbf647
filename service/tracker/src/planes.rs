//! Complex arrays as separate real and imaginary planes: the layout the
//! per-frequency loops of the filter maths vectorise on (interleaved
//! `Complex32` arrays do not). Products are spelled out with the same
//! operations, in the same order, as `Complex32`'s.

use rustfft::num_complex::Complex32;

#[derive(Debug, Clone, Default)]
pub(crate) struct Planes {
    pub re: Vec<f32>,
    pub im: Vec<f32>,
}

impl Planes {
    pub(crate) fn zeros(len: usize) -> Planes {
        Planes {
            re: vec![0.0; len],
            im: vec![0.0; len],
        }
    }

    pub(crate) fn from_iter(values: impl Iterator<Item = Complex32>) -> Planes {
        let (re, im) = values.map(|z| (z.re, z.im)).unzip();
        Planes { re, im }
    }

    pub(crate) fn clear(&mut self) {
        self.re.fill(0.0);
        self.im.fill(0.0);
    }

    /// Both planes of a range.
    pub(crate) fn range(&self, r: std::ops::Range<usize>) -> (&[f32], &[f32]) {
        (&self.re[r.clone()], &self.im[r])
    }

    /// Both planes of a range, to write.
    pub(crate) fn range_mut(&mut self, r: std::ops::Range<usize>) -> (&mut [f32], &mut [f32]) {
        (&mut self.re[r.clone()], &mut self.im[r])
    }

    /// Both planes whole.
    pub(crate) fn all(&self) -> (&[f32], &[f32]) {
        (&self.re, &self.im)
    }

    pub(crate) fn all_mut(&mut self) -> (&mut [f32], &mut [f32]) {
        (&mut self.re, &mut self.im)
    }

    /// Copies interleaved values in.
    pub(crate) fn load(&mut self, values: &[Complex32]) {
        for ((r, i), z) in self.re.iter_mut().zip(self.im.iter_mut()).zip(values) {
            (*r, *i) = (z.re, z.im);
        }
    }

    /// Copies the values out, interleaved.
    pub(crate) fn store(&self, out: &mut [Complex32]) {
        for ((&r, &i), z) in self.re.iter().zip(&self.im).zip(out) {
            *z = Complex32::new(r, i);
        }
    }
}
