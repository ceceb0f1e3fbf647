//! Image samples: replicate-padded patches read from a borrowed frame and
//! resized with `resize_auto` (spec 5), without copying the frame.

use super::frame::Frame;
use super::resize::{Resizer, RowSource};

/// A patch of a frame given by its (clamped, 0-based) row and column tables.
struct Patch<'a, 'f> {
    frame: &'a Frame<'f>,
    rows: &'a [usize],
    cols: &'a [usize],
    channels: usize,
    /// The first column when the columns are one run (the patch lies
    /// inside the image) and the frame's pixels can be copied as they are.
    run: Option<usize>,
}

impl RowSource for Patch<'_, '_> {
    fn rows(&self) -> usize {
        self.rows.len()
    }
    fn cols(&self) -> usize {
        self.cols.len()
    }
    fn channels(&self) -> usize {
        self.channels
    }
    fn read_row(&self, r: usize, out: &mut [u8]) {
        match self.run {
            Some(first) => self.frame.copy_run(self.rows[r], first, out),
            None => self
                .frame
                .gather_row(self.rows[r], self.cols, self.channels, out),
        }
    }
}

/// Extracts and resizes patches; owns its tables and resize buffers.
#[derive(Debug, Default)]
pub struct Sampler {
    rows: Vec<usize>,
    cols: Vec<usize>,
    resizer: Resizer,
}

/// 0-based indices `centre + k - floor(len/2) - 1`, k = 1..=len, of a
/// 1-based centre, clamped into the image (replicate padding).
fn axis(out: &mut Vec<usize>, centre: i64, len: usize, size: usize) {
    out.clear();
    let first = centre.saturating_sub((len / 2) as i64);
    out.extend(
        (1..=len as i64).map(|k| first.saturating_add(k).clamp(1, size as i64) as usize - 1),
    );
}

impl Sampler {
    /// The `patch_rows x patch_cols` patch whose 1-based integer centre is
    /// `centre` (row, col), resized to `out_rows x out_cols` into `out`
    /// (interleaved, `channels` 3 or 1).
    #[allow(clippy::too_many_arguments)]
    pub fn sample(
        &mut self,
        frame: &Frame<'_>,
        centre: [i64; 2],
        patch: [usize; 2],
        out_size: [usize; 2],
        channels: usize,
        out: &mut Vec<u8>,
    ) {
        axis(&mut self.rows, centre[0], patch[0], frame.height());
        axis(&mut self.cols, centre[1], patch[1], frame.width());
        let is_run = self.cols.windows(2).all(|w| w[1] == w[0] + 1);
        let src = Patch {
            frame,
            rows: &self.rows,
            cols: &self.cols,
            channels,
            run: (self.cols.first().copied()).filter(|_| is_run && frame.copies_as_is(channels)),
        };
        self.resizer.resize(&src, out_size[0], out_size[1], out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn patch_rows_follow_the_spec_and_replicate_at_borders() {
        let mut v = Vec::new();
        // S0601 frame 1: centre row 137, side 109 -> rows 84..=192 (1-based).
        axis(&mut v, 137, 109, 540);
        assert_eq!((v[0], v[108]), (83, 191));
        // The centre lands on 0-based index floor(n/2) - 1, odd and even n.
        assert_eq!(v[109 / 2 - 1], 136);
        axis(&mut v, 10, 8, 540);
        assert_eq!(v[8 / 2 - 1], 9);
        axis(&mut v, 2, 6, 5);
        assert_eq!(v, [0, 0, 1, 2, 3, 4]);
        axis(&mut v, 5, 6, 5);
        assert_eq!(v, [2, 3, 4, 4, 4, 4]);
    }
}
