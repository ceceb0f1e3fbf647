//! Disruptor-aware bucketing (spec 11): the response map is split into
//! alpha x alpha buckets, and every bucket whose strongest regional maximum
//! comes close to the global maximum is attenuated, so that distractors are
//! not learnt as part of the interval history.

use std::ops::Range;

/// Bucket layout and scratch for one map size.
#[derive(Debug)]
pub(crate) struct Buckets {
    n: usize,
    /// Start and length of each bucket range (same on both axes).
    ranges: Vec<(usize, usize)>,
    threshold: f32,
    factor: f32,
    regional: Vec<bool>,
    visited: Vec<bool>,
    stack: Vec<usize>,
    plateau: Vec<usize>,
}

/// The ranges of `alpha` buckets on an axis of length `n`: all `n / alpha`
/// long except the middle one, which takes the remainder too.
pub(crate) fn bucket_ranges(n: usize, alpha: usize) -> Vec<(usize, usize)> {
    let (q, rem) = (n / alpha, n % alpha);
    // MATLAB round(alpha / 2) - 1, 0-based.
    let middle = (alpha as f64 / 2.0).round() as usize - 1;
    let mut start = 0;
    (0..alpha)
        .map(|i| {
            let len = if i == middle { q + rem } else { q };
            let r = (start, len);
            start += len;
            r
        })
        .collect()
}

impl Buckets {
    pub(crate) fn new(n: usize, alpha: usize, threshold: f64, factor: f64) -> Buckets {
        Buckets {
            n,
            ranges: bucket_ranges(n, alpha),
            threshold: threshold as f32,
            factor: factor as f32,
            regional: vec![false; n * n],
            visited: vec![false; n * n],
            stack: Vec::with_capacity(n * n),
            plateau: Vec::with_capacity(n * n),
        }
    }

    /// Masks the fftshifted map `m` in place.
    pub(crate) fn apply(&mut self, m: &mut [f32]) {
        let m_max = m.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        // Also catches NaN maps: nothing is masked then.
        if m_max.is_nan() || m_max <= 0.0 {
            return;
        }
        self.regional_maxima(m);
        let n = self.n;
        for &(r0, rl) in &self.ranges {
            for &(c0, cl) in &self.ranges {
                let cells =
                    || (r0..r0 + rl).flat_map(move |r| (c0..c0 + cl).map(move |c| r * n + c));
                let bucket_max = cells().map(|i| m[i]).fold(f32::NEG_INFINITY, f32::max);
                if rl == 0 || cl == 0 || bucket_max == m_max {
                    continue;
                }
                let peak = cells()
                    .filter(|&i| self.regional[i])
                    .map(|i| m[i])
                    .fold(None, |a: Option<f32>, v| Some(a.map_or(v, |a| a.max(v))));
                let Some(m_b) = peak else { continue };
                if m_b > self.threshold * m_max {
                    let theta = m_b / m_max;
                    let kappa = 1.0 / (self.factor * theta);
                    cells().for_each(|i| m[i] *= kappa);
                }
            }
        }
    }

    /// MATLAB's `imregionalmax` with 8-connectivity: plateaus of equal value
    /// with no larger 8-neighbour. A cell without an equal neighbour (nearly
    /// every cell of a response) is a plateau of its own, judged by its
    /// neighbours alone; only real plateaus are flooded.
    fn regional_maxima(&mut self, m: &[f32]) {
        let n = self.n;
        self.visited.fill(false);
        self.regional.fill(false);
        for (r, c) in (0..n).flat_map(|r| (0..n).map(move |c| (r, c))) {
            let start = r * n + c;
            if self.visited[start] {
                continue;
            }
            let v = m[start];
            let (mut larger, mut equal) = (false, false);
            let (rows, cols) = block(n, r, c);
            for (rr, cc) in rows.flat_map(|rr| cols.clone().map(move |cc| (rr, cc))) {
                let w = m[rr * n + cc];
                if (rr, cc) != (r, c) {
                    (larger, equal) = (larger || w > v, equal || w == v);
                }
            }
            if equal {
                self.flood_plateau(m, start);
            } else {
                self.regional[start] = !larger;
            }
        }
    }

    /// The plateau of `m[start]`'s value around `start`: all of it marked
    /// visited, and regional maxima if no 8-neighbour is larger.
    fn flood_plateau(&mut self, m: &[f32], start: usize) {
        let n = self.n;
        let v = m[start];
        let mut is_max = true;
        self.stack.clear();
        self.plateau.clear();
        self.stack.push(start);
        self.visited[start] = true;
        while let Some(i) = self.stack.pop() {
            self.plateau.push(i);
            let (r, c) = (i / n, i % n);
            let (rows, cols) = block(n, r, c);
            for (rr, cc) in rows.flat_map(|rr| cols.clone().map(move |cc| (rr, cc))) {
                let j = rr * n + cc;
                if (rr, cc) == (r, c) {
                    continue;
                }
                if m[j] > v {
                    is_max = false;
                } else if m[j] == v && !self.visited[j] {
                    self.visited[j] = true;
                    self.stack.push(j);
                }
            }
        }
        if is_max {
            for &i in &self.plateau {
                self.regional[i] = true;
            }
        }
    }
}

/// The rows and the columns of the 3 x 3 block around cell `(r, c)` that
/// lie inside an `n x n` grid.
fn block(n: usize, r: usize, c: usize) -> (Range<usize>, Range<usize>) {
    (
        r.saturating_sub(1)..(r + 2).min(n),
        c.saturating_sub(1)..(c + 2).min(n),
    )
}

#[cfg(test)]
#[allow(clippy::excessive_precision)]
mod tests {
    use super::*;

    #[test]
    fn uneven_layout_puts_the_remainder_in_the_middle() {
        let r = bucket_ranges(38, 11);
        let lens: Vec<usize> = r.iter().map(|x| x.1).collect();
        let starts: Vec<usize> = r.iter().map(|x| x.0).collect();
        assert_eq!(lens, [3, 3, 3, 3, 3, 8, 3, 3, 3, 3, 3]);
        assert_eq!(starts, [0, 3, 6, 9, 12, 15, 23, 26, 29, 32, 35]);
        // The zero-displacement cell (19, 19) after fftshift is in bucket 5.
        assert!((15..23).contains(&19));
    }

    /// Spec 17.3's hand-made map.
    #[test]
    fn masks_disruptors_judged_by_regional_maxima() {
        let n = 38;
        let mut m = vec![0.0f32; n * n];
        m[19 * n + 19] = 1.0;
        m[5 * n + 30] = 0.6;
        m[30 * n + 5] = 0.4;
        m[22 * n + 10] = 0.7;
        m[23 * n + 10] = 0.55;
        let mut b = Buckets::new(n, 11, 0.47, 2.94);
        b.regional_maxima(&m);
        let rm: Vec<(usize, usize)> = (0..n * n)
            .filter(|&i| b.regional[i] && m[i] > 0.0)
            .map(|i| (i / n, i % n))
            .collect();
        assert_eq!(rm, [(5, 30), (19, 19), (22, 10), (30, 5)]);
        // Two buckets masked.
        b.apply(&mut m);
        assert!((m[5 * n + 30] - 0.3401360544217687).abs() < 1e-6);
        assert!((m[22 * n + 10] - 0.3401360544217687).abs() < 1e-6);
        // (6, 3) holds 0.55 but no regional maximum; (10, 1) is below pi;
        // (5, 5) holds the global maximum.
        assert_eq!(m[23 * n + 10], 0.55);
        assert_eq!(m[30 * n + 5], 0.4);
        assert_eq!(m[19 * n + 19], 1.0);
    }

    #[test]
    fn plateaus_and_ties_follow_imregionalmax() {
        let n = 38;
        let mut m = vec![0.0f32; n * n];
        // Two equal global maxima in different buckets: both exempt.
        m[0] = 1.0;
        m[37 * n + 37] = 1.0;
        // A flat plateau of two cells is one regional maximum.
        m[10 * n + 30] = 0.8;
        m[10 * n + 31] = 0.8;
        let mut b = Buckets::new(n, 11, 0.47, 2.94);
        b.apply(&mut m);
        assert_eq!((m[0], m[37 * n + 37]), (1.0, 1.0));
        let k = 1.0 / (2.94f32 * 0.8);
        assert!((m[10 * n + 30] - 0.8 * k).abs() < 1e-6 && (m[10 * n + 31] - 0.8 * k).abs() < 1e-6);
        // A non-positive maximum masks nothing.
        let mut neg = vec![-1.0f32; n * n];
        neg[3] = -0.5;
        let before = neg.clone();
        b.apply(&mut neg);
        assert_eq!(neg, before);
    }

    /// Judging cells without an equal neighbour on their own marks the
    /// cells that flooding every plateau marks, on maps with many ties.
    #[test]
    fn single_cells_are_judged_as_their_flooded_plateaus() {
        for (n, levels, seed) in [(38, 4, 1), (13, 2, 2), (50, 20, 3), (7, 1000, 4)] {
            let bytes = crate::simd::noise_bytes(n * n, seed);
            let m: Vec<f32> = bytes
                .iter()
                .map(|&b| (b as usize % levels) as f32)
                .collect();
            let mut b = Buckets::new(n, 11, 0.47, 2.94);
            b.regional_maxima(&m);
            let fast = b.regional.clone();
            b.visited.fill(false);
            b.regional.fill(false);
            for start in 0..n * n {
                if !b.visited[start] {
                    b.flood_plateau(&m, start);
                }
            }
            assert_eq!(fast, b.regional, "n = {n}, {levels} levels");
        }
    }
}
