//! The translation features: grayscale, fHOG and Color Names on 4x4 cells
//! (spec 6), stacked channel-major as `[gray, fHOG (31), CN (10)]`.

use std::sync::Arc;

pub mod colornames;
pub mod fhog;

pub use colornames::ColorNames;
pub use fhog::{Fhog, HOG_CHANNELS};

use colornames::CN_CHANNELS;

/// MATLAB's `rgb2gray` weights (the first row of the inverse NTSC matrix,
/// at the precision MATLAB prints them).
#[allow(clippy::excessive_precision)]
const GRAY_WEIGHTS: [f32; 3] = [0.298936021293775, 0.587043074451121, 0.114020904255103];
const CELL: usize = 4;

/// Which feature channels a tracker computes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FeatureSet {
    pub gray: bool,
    pub hog: bool,
    /// Color Names (used only on colour input).
    pub colornames: bool,
}

impl FeatureSet {
    /// Channel count for an input with `colour` true or false.
    pub fn channels(&self) -> usize {
        self.gray as usize
            + self.hog as usize * HOG_CHANNELS
            + self.colornames as usize * CN_CHANNELS
    }
}

/// Computes the feature stack of an `S x S` patch.
#[derive(Debug)]
pub struct Extractor {
    set: FeatureSet,
    fhog: Fhog,
    colornames: Option<Arc<ColorNames>>,
    /// `v / 255` for every byte value `v`, the gray channel's per-pixel
    /// levels (the same f32 values as dividing, without a division per
    /// pixel and channel).
    levels: [f32; 256],
}

impl Extractor {
    /// `set.colornames` requires `colornames`; the caller checks.
    pub fn new(set: FeatureSet, colornames: Option<Arc<ColorNames>>) -> Extractor {
        Extractor {
            set,
            fhog: Fhog::default(),
            colornames,
            levels: std::array::from_fn(|v| v as f32 / 255.0),
        }
    }

    pub fn channels(&self) -> usize {
        self.set.channels()
    }

    simd_dispatch! {
        /// Writes the features of `patch` (`side x side x channels`, interleaved
        /// 8-bit, channels 3 or 1) into `out`, channel-major `D x n x n` with
        /// `n = side / 4`.
        pub fn compute / compute_avx512 / compute_avx2 / compute_any
            (&mut self, patch: &[u8], side: usize, channels: usize, out: &mut [f32]) {
            let n = side / CELL;
            let plane = n * n;
            assert_eq!(out.len(), self.channels() * plane);
            let mut next = 0;
            if self.set.gray {
                let (l, w) = (&self.levels, GRAY_WEIGHTS);
                cell_average(patch, side, channels, &mut out[..plane], 1, |p, o| {
                    let g = if channels == 3 {
                        let v = l[p[0] as usize] * w[0]
                            + l[p[1] as usize] * w[1]
                            + l[p[2] as usize] * w[2];
                        v.clamp(0.0, 1.0)
                    } else {
                        l[p[0] as usize]
                    };
                    o[0] += g - 0.5;
                });
                next += plane;
            }
            if self.set.hog {
                let hog = &mut out[next..next + HOG_CHANNELS * plane];
                self.fhog.compute(patch, side, side, channels, hog);
                next += HOG_CHANNELS * plane;
            }
            if self.set.colornames {
                let table = self
                    .colornames
                    .as_ref()
                    .expect("Color Names table checked at start-up");
                cell_average(
                    patch,
                    side,
                    channels,
                    &mut out[next..],
                    CN_CHANNELS,
                    |p, o| {
                        for (acc, v) in o.iter_mut().zip(table.lookup(p[0], p[1], p[2])) {
                            *acc += v;
                        }
                    },
                );
            }
        }
    }
}

/// Averages a per-pixel feature of `k` channels over 4x4 cells into the
/// channel-major `out` (`k x n x n`). `f(pixel, acc)` adds a pixel's values.
#[inline(always)]
fn cell_average(
    patch: &[u8],
    side: usize,
    channels: usize,
    out: &mut [f32],
    k: usize,
    f: impl Fn(&[u8], &mut [f32]),
) {
    let n = side / CELL;
    let mut acc = [0.0f32; CN_CHANNELS];
    for cy in 0..n {
        for cx in 0..n {
            let acc = &mut acc[..k];
            acc.fill(0.0);
            for y in cy * CELL..(cy + 1) * CELL {
                let row = &patch[(y * side + cx * CELL) * channels..][..CELL * channels];
                for pixel in row.chunks_exact(channels) {
                    f(pixel, acc);
                }
            }
            for (c, v) in acc.iter().enumerate() {
                out[(c * n + cy) * n + cx] = v / (CELL * CELL) as f32;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::simd;

    /// A vector copy of `compute`.
    #[cfg(target_arch = "x86_64")]
    type Copy = unsafe fn(&mut Extractor, &[u8], usize, usize, &mut [f32]);

    /// `copy` (gray and Color Names cell averages, fHOG) gives the
    /// baseline's bits.
    #[cfg(target_arch = "x86_64")]
    fn computes_the_baseline_bits(copy: Copy) {
        // Any table of the right size: the lookups are what is compared.
        let table = simd::noise_bytes(colornames::CN_TABLE_BYTES, 3)
            .chunks_exact(4)
            .flat_map(|b| (b[0] as f32 / 255.0).to_le_bytes())
            .collect::<Vec<u8>>();
        let table = Arc::new(ColorNames::from_bytes(&table).unwrap());
        let set = FeatureSet {
            gray: true,
            hog: true,
            colornames: true,
        };
        let side = 48;
        let patch = simd::noise_bytes(side * side * 3, 8);
        let len = set.channels() * (side / CELL) * (side / CELL);
        let (mut base, mut vector) = (vec![0.0f32; len], vec![1.0f32; len]);
        Extractor::new(set, Some(table.clone())).compute_any(&patch, side, 3, &mut base);
        // SAFETY: the CPU has the copy's instruction sets (the callers are
        // ignored elsewhere).
        unsafe {
            copy(
                &mut Extractor::new(set, Some(table)),
                &patch,
                side,
                3,
                &mut vector,
            )
        };
        assert_eq!(simd::bits(&base), simd::bits(&vector));
    }

    vector_copy_tests! {
        computes_the_baseline_bits:
            avx2_copy_computes_the_same_bits(Extractor::compute_avx2),
            avx512_copy_computes_the_same_bits(Extractor::compute_avx512)
    }
}
