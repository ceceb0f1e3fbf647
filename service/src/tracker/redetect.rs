//! Knowing when the target is lost, and finding it again (not in the paper;
//! preset parameter `redetect`).
//!
//! The paper's tracker learns whatever the filter points at, so a long full
//! occlusion teaches it the occluder. Here every frame is judged from its
//! response: *tracking* (learn as the paper does), *uncertain* (follow the
//! peak, learn nothing) or *lost* (learn nothing, hold a constant-velocity
//! prediction, and evaluate the frozen filter on a few extra windows around
//! it, in rings that grow while the loss lasts). A lost target is tracked
//! again when a window's response passes the recovery thresholds, which are
//! stricter than the loss thresholds so that the state does not flicker.

use ibri_proto::TrackStatus;

use super::params::Params;

/// What one evaluation of the filter found.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Candidate {
    /// Target centre it points at (1-based row, col).
    pub(crate) pos: [f64; 2],
    /// Response maximum and peak-to-sidelobe ratio.
    pub(crate) peak: f64,
    pub(crate) psr: f32,
    /// Strongest disruptor relative to the peak (0 when not computed).
    pub(crate) disruptor: f32,
    /// Whether the box it implies lies wholly inside the image. Only such a
    /// candidate can end a loss: beyond the border the sample repeats the
    /// edge pixels, whose streaks match the filter now and then.
    pub(crate) in_view: bool,
}

/// The loss state of one tracker and its search pattern.
#[derive(Debug)]
pub(crate) struct Watch {
    status: TrackStatus,
    /// Running mean of the response peak over tracking frames.
    peak_mean: Option<f64>,
    /// Running mean displacement per tracking frame (rows, cols).
    velocity: [f64; 2],
    lost_frames: u32,
    /// Window offsets, ring by ring, and the next one to evaluate.
    offsets: Vec<[i32; 2]>,
    cursor: usize,
}

impl Watch {
    pub(crate) fn new(p: &Params) -> Watch {
        let r = p.redetect_max_rings as i32;
        let mut offsets: Vec<[i32; 2]> = (-r..=r)
            .flat_map(|i| (-r..=r).map(move |j| [i, j]))
            .filter(|&o| o != [0, 0])
            .collect();
        // Nearest rings first; within a ring, a fixed order.
        offsets.sort_by_key(|o| o[0].abs().max(o[1].abs()));
        Watch {
            status: TrackStatus::Tracking,
            peak_mean: None,
            velocity: [0.0; 2],
            lost_frames: 0,
            offsets,
            cursor: 0,
        }
    }

    pub(crate) fn status(&self) -> TrackStatus {
        self.status
    }

    /// `c`'s peak relative to the running mean (1 before any history).
    fn peak_ratio(&self, c: &Candidate) -> f64 {
        match self.peak_mean {
            Some(m) if m > 0.0 => c.peak / m,
            _ => 1.0,
        }
    }

    /// Whether a lost target is found again at `c`.
    pub(crate) fn recovers(&self, p: &Params, c: &Candidate) -> bool {
        c.in_view && c.psr as f64 >= p.recover_psr && self.peak_ratio(c) >= p.recover_peak_ratio
    }

    /// The state the detection `c` at the expected position implies.
    pub(crate) fn judge(&self, p: &Params, c: &Candidate) -> TrackStatus {
        let (psr, ratio) = (c.psr as f64, self.peak_ratio(c));
        // NaN responses fail every comparison below, so they end up lost.
        if self.status == TrackStatus::Lost {
            if self.recovers(p, c) {
                TrackStatus::Tracking
            } else {
                TrackStatus::Lost
            }
        } else if !(psr >= p.lost_psr || ratio >= p.lost_peak_ratio) {
            TrackStatus::Lost
        } else if psr < p.uncertain_psr
            || ratio < p.uncertain_peak_ratio
            || c.disruptor as f64 >= p.uncertain_disruptor
        {
            TrackStatus::Uncertain
        } else {
            TrackStatus::Tracking
        }
    }

    /// Records the frame's final state; on a tracking frame, `c` moved the
    /// target from `from` (not motion on the frame that ends a loss, so the
    /// velocity is kept then).
    pub(crate) fn record(
        &mut self,
        p: &Params,
        status: TrackStatus,
        from: [f64; 2],
        c: &Candidate,
    ) {
        let a = p.confidence_rate;
        match self.peak_mean {
            // The first frame sets the reference whatever its state.
            None if c.peak.is_finite() => self.peak_mean = Some(c.peak),
            Some(m) if status == TrackStatus::Tracking => {
                self.peak_mean = Some(m * (1.0 - a) + c.peak * a)
            }
            _ => {}
        }
        if status == TrackStatus::Tracking && self.status != TrackStatus::Lost {
            for ((v, &to), &at) in self.velocity.iter_mut().zip(&c.pos).zip(&from) {
                *v = *v * (1.0 - a) + (to - at) * a;
            }
        }
        self.lost_frames = if status == TrackStatus::Lost {
            self.lost_frames.saturating_add(1)
        } else {
            0
        };
        if status != TrackStatus::Lost {
            self.cursor = 0;
        }
        self.status = status;
    }

    /// The constant-velocity prediction one frame on from `pos`, kept inside
    /// the `rows x cols` image.
    pub(crate) fn predict(&self, pos: [f64; 2], rows: usize, cols: usize) -> [f64; 2] {
        [
            (pos[0] + self.velocity[0]).clamp(1.0, rows as f64),
            (pos[1] + self.velocity[1]).clamp(1.0, cols as f64),
        ]
    }

    /// The next search window, in turn over the rings searched so far: its
    /// offset in window steps. The caller skips windows outside the image
    /// (they do not count against `redetect_windows`) and tries at most
    /// [`Watch::windows`] of them per frame.
    pub(crate) fn next_window(&mut self, p: &Params) -> [i32; 2] {
        let i = self.cursor % self.windows(p);
        self.cursor = i + 1;
        self.offsets[i]
    }

    /// How many windows the rings searched so far hold.
    pub(crate) fn windows(&self, p: &Params) -> usize {
        let rings =
            (1 + (self.lost_frames / p.redetect_grow_frames) as usize).min(p.redetect_max_rings);
        (2 * rings + 1).pow(2) - 1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> Params {
        crate::presets::load("ibri-reference", &["redetect=true".into()]).unwrap()
    }

    fn cand(peak: f64, psr: f32, disruptor: f32) -> Candidate {
        Candidate {
            pos: [50.0, 60.0],
            peak,
            psr,
            disruptor,
            in_view: true,
        }
    }

    #[test]
    fn states_follow_the_thresholds_with_hysteresis() {
        let p = params();
        let mut w = Watch::new(&p);
        let good = cand(1.0, 20.0, 0.0);
        assert_eq!(w.judge(&p, &good), TrackStatus::Tracking);
        w.record(&p, TrackStatus::Tracking, [50.0, 58.0], &good);
        // A low PSR alone is uncertain, so is a strong disruptor.
        assert_eq!(w.judge(&p, &cand(1.0, 5.0, 0.0)), TrackStatus::Uncertain);
        assert_eq!(w.judge(&p, &cand(1.0, 20.0, 0.95)), TrackStatus::Uncertain);
        assert_eq!(w.judge(&p, &cand(0.4, 20.0, 0.0)), TrackStatus::Uncertain);
        // Low PSR and a low peak together are lost; so is NaN.
        let weak = cand(0.4, 8.0, 0.0);
        assert_eq!(w.judge(&p, &weak), TrackStatus::Lost);
        assert_eq!(
            w.judge(&p, &cand(f64::NAN, f32::NAN, 0.0)),
            TrackStatus::Lost
        );
        w.record(&p, TrackStatus::Lost, good.pos, &weak);
        // Once lost, a response that would merely be uncertain stays lost;
        // recovery needs the stricter thresholds.
        assert_eq!(w.judge(&p, &cand(0.9, 11.0, 0.0)), TrackStatus::Lost);
        assert_eq!(w.judge(&p, &cand(0.9, 13.0, 0.0)), TrackStatus::Tracking);
        // Not when the box would reach beyond the image.
        let cut = Candidate {
            in_view: false,
            ..cand(0.9, 13.0, 0.0)
        };
        assert_eq!(w.judge(&p, &cut), TrackStatus::Lost);
    }

    #[test]
    fn the_frame_that_ends_a_loss_does_not_move_the_velocity() {
        let p = params();
        let mut w = Watch::new(&p);
        let at = |pos: [f64; 2]| Candidate {
            pos,
            ..cand(1.0, 20.0, 0.0)
        };
        w.record(&p, TrackStatus::Tracking, [50.0, 50.0], &at([51.0, 50.0]));
        let v = w.predict([100.0, 100.0], 480, 640);
        w.record(&p, TrackStatus::Lost, [51.0, 50.0], &cand(0.1, 1.0, 0.0));
        // Found again 300 px away: a jump, not motion.
        w.record(&p, TrackStatus::Tracking, [52.0, 50.0], &at([352.0, 50.0]));
        assert_eq!(w.predict([100.0, 100.0], 480, 640), v);
    }

    #[test]
    fn the_prediction_moves_at_the_tracked_velocity_and_stays_inside() {
        let p = params();
        let mut w = Watch::new(&p);
        let mut pos = [50.0, 50.0];
        for _ in 0..200 {
            let c = Candidate {
                pos: [pos[0] + 1.0, pos[1] - 2.0],
                ..cand(1.0, 20.0, 0.0)
            };
            w.record(&p, TrackStatus::Tracking, pos, &c);
            pos = c.pos;
        }
        let next = w.predict([100.0, 100.0], 480, 640);
        assert!((next[0] - 101.0).abs() < 1e-3 && (next[1] - 98.0).abs() < 1e-3);
        assert_eq!(w.predict([480.0, 1.5], 480, 640), [480.0, 1.0]);
    }

    #[test]
    fn the_search_grows_ring_by_ring_within_its_bound() {
        let p = params();
        let mut w = Watch::new(&p);
        let lost = cand(0.1, 1.0, 0.0);
        let mut seen = std::collections::HashSet::new();
        // As in an update: the windows of a lost frame, then its record.
        for frame in 0..200u32 {
            let rings =
                (1 + frame / p.redetect_grow_frames).min(p.redetect_max_rings as u32) as i32;
            for _ in 0..p.redetect_windows {
                let o = w.next_window(&p);
                assert!(o != [0, 0] && o[0].abs().max(o[1].abs()) <= rings, "{o:?}");
                seen.insert(o);
            }
            w.record(&p, TrackStatus::Lost, lost.pos, &lost);
        }
        // Every window of the largest search was visited.
        assert_eq!(seen.len(), (2 * p.redetect_max_rings + 1).pow(2) - 1);
    }
}
