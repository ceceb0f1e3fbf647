//! The interval history (spec 12): the last F response maps, kept
//! fftshifted and aligned to the current peak, which enter training as the
//! response-inconsistency term G.

use rustfft::num_complex::Complex32;

use super::fft::Fft2;
use super::params::{HistoryShift, HistoryTerm};

/// `out[k] = map[(k - shift) mod n]` on both axes of an `n x n` map.
pub(crate) fn circshift(map: &[f32], out: &mut [f32], n: usize, shift: [i64; 2]) {
    let n_i = n as i64;
    for r in 0..n {
        let sr = (r as i64 - shift[0]).rem_euclid(n_i) as usize;
        for c in 0..n {
            let sc = (c as i64 - shift[1]).rem_euclid(n_i) as usize;
            out[r * n + c] = map[sr * n + sc];
        }
    }
}

/// `fftshift` of an `n x n` map: element 0 moves to `(n/2, n/2)`.
pub(crate) fn fftshift(map: &[f32], out: &mut [f32], n: usize) {
    let h = (n / 2) as i64;
    circshift(map, out, n, [h, h]);
}

/// The F stored maps, their recorded peaks and weights.
#[derive(Debug)]
pub(crate) struct History {
    n: usize,
    maps: Vec<Vec<f32>>,
    peaks: Vec<(usize, usize)>,
    gammas: Vec<f64>,
    shift: HistoryShift,
    term: HistoryTerm,
    scratch: Vec<f32>,
}

impl History {
    pub(crate) fn new(
        n: usize,
        gammas: Vec<f64>,
        shift: HistoryShift,
        term: HistoryTerm,
    ) -> History {
        History {
            n,
            maps: vec![vec![0.0; n * n]; gammas.len()],
            peaks: vec![(0, 0); gammas.len()],
            gammas,
            shift,
            term,
            scratch: vec![0.0; n * n],
        }
    }

    /// `c = 1 + sum gamma_f` (empty slots included, spec 15.6).
    pub(crate) fn c(&self) -> f64 {
        1.0 + self.gammas.iter().sum::<f64>()
    }

    /// After frame-1 training: slot 1 holds the frame-1 map, every recorded
    /// peak is its first maximum.
    pub(crate) fn start(&mut self, map: &[f32], peak: (usize, usize)) {
        for (i, m) in self.maps.iter_mut().enumerate() {
            if i == 0 {
                m.copy_from_slice(map);
            } else {
                m.fill(0.0);
            }
        }
        self.peaks.fill(peak);
    }

    /// Moves every stored map so that its recorded peak lands on `p`.
    pub(crate) fn align(&mut self, p: (usize, usize)) {
        for (map, q) in self.maps.iter_mut().zip(self.peaks.iter_mut()) {
            let shift = [p.0 as i64 - q.0 as i64, p.1 as i64 - q.1 as i64];
            if shift != [0, 0] {
                circshift(map, &mut self.scratch, self.n, shift);
                map.copy_from_slice(&self.scratch);
            }
            if self.shift == HistoryShift::ToPeak {
                *q = p;
            }
        }
    }

    /// The history term G of the g-step (spec 8.3) into `g`.
    pub(crate) fn term(&mut self, g: &mut [Complex32], fft: &mut Fft2) {
        let n = self.n;
        self.scratch.fill(0.0);
        for (map, &gamma) in self.maps.iter().zip(&self.gammas) {
            let gamma = gamma as f32;
            for (s, v) in self.scratch.iter_mut().zip(map) {
                *s += gamma * v;
            }
        }
        match self.term {
            HistoryTerm::Spatial => {
                for (o, &v) in g.iter_mut().zip(&self.scratch) {
                    *o = Complex32::new(v, 0.0);
                }
            }
            HistoryTerm::Spectrum => {
                // ifftshift back to an origin-centred map, then DFT / T.
                let h = (n / 2) as i64;
                let inv_t = 1.0 / (n * n) as f32;
                for r in 0..n {
                    for c in 0..n {
                        let sr = (r as i64 + h).rem_euclid(n as i64) as usize;
                        let sc = (c as i64 + h).rem_euclid(n as i64) as usize;
                        g[r * n + c] = Complex32::new(self.scratch[sr * n + sc] * inv_t, 0.0);
                    }
                }
                fft.forward(g);
            }
        }
    }

    /// After training in frame k: the new (masked) map becomes slot 1.
    pub(crate) fn push(&mut self, map: &[f32], peak: (usize, usize)) {
        if self.maps.is_empty() {
            return;
        }
        self.maps.rotate_right(1);
        self.peaks.rotate_right(1);
        self.maps[0].copy_from_slice(map);
        self.peaks[0] = peak;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map_with_peak(n: usize, at: (usize, usize)) -> Vec<f32> {
        let mut m = vec![0.0; n * n];
        m[at.0 * n + at.1] = 1.0;
        m
    }

    #[test]
    fn shifts_accumulate_in_the_code_and_not_in_the_paper() {
        let n = 8;
        for (rule, want) in [
            (HistoryShift::Accumulate, (6, 4)),
            (HistoryShift::ToPeak, (5, 4)),
        ] {
            let mut h = History::new(n, vec![0.5], rule, HistoryTerm::Spatial);
            h.start(&map_with_peak(n, (4, 4)), (4, 4));
            h.align((5, 4));
            h.align((5, 4));
            let at = h.maps[0].iter().position(|&v| v == 1.0).unwrap();
            assert_eq!((at / n, at % n), want, "{rule:?}");
        }
    }

    #[test]
    fn spectrum_term_is_the_scaled_dft_of_the_origin_centred_maps() {
        let n = 6;
        let mut h = History::new(
            n,
            vec![0.5, 0.25],
            HistoryShift::ToPeak,
            HistoryTerm::Spectrum,
        );
        // A map peaked at the fftshifted origin is a delta at (0, 0): flat spectrum.
        h.start(&map_with_peak(n, (3, 3)), (3, 3));
        let mut g = vec![Complex32::default(); n * n];
        h.term(&mut g, &mut Fft2::new(n));
        for v in &g {
            assert!((v.re - 0.5 / 36.0).abs() < 1e-7 && v.im.abs() < 1e-7);
        }
        assert!((h.c() - 1.75).abs() < 1e-12);
    }

    #[test]
    fn push_keeps_the_newest_first() {
        let n = 4;
        let mut h = History::new(
            n,
            vec![1.0, 1.0, 1.0],
            HistoryShift::Accumulate,
            HistoryTerm::Spatial,
        );
        h.start(&map_with_peak(n, (0, 0)), (0, 0));
        h.push(&map_with_peak(n, (1, 1)), (1, 1));
        assert_eq!(h.peaks, [(1, 1), (0, 0), (0, 0)]);
        assert_eq!(h.maps[1][0], 1.0);
        assert!(h.maps[2].iter().all(|&v| v == 0.0));
    }
}
