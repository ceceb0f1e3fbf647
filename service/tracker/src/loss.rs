//! Knowing when the target is lost, and finding it again (not in the
//! paper; preset parameter `loss_handling`).
//!
//! Every frame is judged from its response against the target's own
//! history, as LMCF judges its APCE, not against absolute thresholds that
//! suit one kind of footage: the response peak and its peak-to-sidelobe
//! ratio (PSR), each relative to its running mean. A frame where both fall
//! below `uncertain_ratio` is *uncertain*; `lost_frames` frames in a row
//! with both below `lost_ratio` are *lost*. A lost target is *tracking*
//! again as soon as a response is back above `recover_ratio`.
//!
//! With `loss_handling = "adapt"` the judgement acts: learning (model and
//! scale model) slows to `uncertain_learning` while uncertain and stops
//! while lost; a lost target's box holds a constant-velocity
//! prediction and the frozen filter is evaluated on a few extra windows
//! around it, in rings that grow while the loss lasts. With `"report"` the
//! status is reported and the tracking is unchanged.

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
    /// Whether the box it implies lies wholly inside the image. Only such a
    /// candidate can end a loss: beyond the border the sample repeats the
    /// edge pixels, whose streaks match the filter now and then.
    pub(crate) in_view: bool,
}

/// Running mean of one measure over the frames judged tracking.
#[derive(Debug, Clone, Copy, Default)]
struct Running {
    mean: f64,
    /// Frames seen so far; while fewer than 1 / rate the mean is a plain
    /// average.
    weight: f64,
}

impl Running {
    fn push(&mut self, x: f64, rate: f64) {
        if !x.is_finite() {
            return;
        }
        self.weight += 1.0;
        let a = rate.max(1.0 / self.weight);
        self.mean += a * (x - self.mean);
    }

    /// `x` relative to the mean (1 before any history; NaN stays NaN).
    fn ratio(&self, x: f64) -> f64 {
        if self.mean > 0.0 {
            x / self.mean
        } else {
            1.0
        }
    }
}

/// The loss state of one tracker and its search pattern.
#[derive(Debug)]
pub(crate) struct Watch {
    status: TrackStatus,
    peak: Running,
    psr: Running,
    /// Frames judged so far.
    frames: u32,
    /// Frames in a row with evidence of loss.
    evidence: u32,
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
            peak: Running::default(),
            psr: Running::default(),
            frames: 0,
            evidence: 0,
            velocity: [0.0; 2],
            lost_frames: 0,
            offsets,
            cursor: 0,
        }
    }

    pub(crate) fn status(&self) -> TrackStatus {
        self.status
    }

    /// How `c` compares with the history: the larger of its peak's and its
    /// PSR's ratio to their running means, so both must be low to count; 0
    /// for a non-finite response.
    fn score(&self, c: &Candidate) -> f64 {
        let r = self.peak.ratio(c.peak).max(self.psr.ratio(c.psr as f64));
        if r.is_nan() {
            0.0
        } else {
            r
        }
    }

    /// Whether a lost target is found again at `c`.
    pub(crate) fn recovers(&self, p: &Params, c: &Candidate) -> bool {
        c.in_view && self.score(c) >= p.recover_ratio
    }

    /// The state the detection `c` at the expected position implies.
    pub(crate) fn judge(&self, p: &Params, c: &Candidate) -> TrackStatus {
        let r = self.score(c);
        if self.frames < p.loss_warmup_frames && r > 0.0 {
            TrackStatus::Tracking
        } else if self.status == TrackStatus::Lost {
            if self.recovers(p, c) {
                TrackStatus::Tracking
            } else {
                TrackStatus::Lost
            }
        } else if r < p.lost_ratio && self.evidence + 1 >= p.lost_frames {
            TrackStatus::Lost
        } else if r < p.uncertain_ratio {
            TrackStatus::Uncertain
        } else {
            TrackStatus::Tracking
        }
    }

    /// How much of a frame in `status` is learnt, relative to the paper.
    pub(crate) fn learning(p: &Params, status: TrackStatus) -> f64 {
        match status {
            TrackStatus::Tracking => 1.0,
            TrackStatus::Uncertain => p.uncertain_learning,
            _ => 0.0,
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
        let evidence = self.score(c) < p.lost_ratio;
        // The history holds tracking frames only, so that the frames of a
        // loss in the making do not lower the bar they are judged by.
        let ends_loss = self.status == TrackStatus::Lost;
        if status == TrackStatus::Tracking && !ends_loss {
            self.peak.push(c.peak, p.loss_rate);
            self.psr.push(c.psr as f64, p.loss_rate);
            let a = p.loss_rate;
            for ((v, &to), &at) in self.velocity.iter_mut().zip(&c.pos).zip(&from) {
                *v = *v * (1.0 - a) + (to - at) * a;
            }
        }
        self.evidence = if evidence && status != TrackStatus::Tracking {
            self.evidence.saturating_add(1)
        } else {
            0
        };
        self.frames = self.frames.saturating_add(1);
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
        crate::presets::load("ibri-reference", &["loss_handling=adapt".into()]).unwrap()
    }

    fn cand(peak: f64, psr: f32) -> Candidate {
        Candidate {
            pos: [50.0, 60.0],
            peak,
            psr,
            in_view: true,
        }
    }

    /// A watch after `frames` tracking frames whose peak alternates
    /// 0.95 / 1.05 and PSR 18 / 22 (means 1 and 20).
    fn steady(p: &Params, frames: usize) -> Watch {
        let mut w = Watch::new(p);
        for k in 0..frames {
            let c = if k % 2 == 0 {
                cand(0.95, 18.0)
            } else {
                cand(1.05, 22.0)
            };
            assert_eq!(w.judge(p, &c), TrackStatus::Tracking);
            w.record(p, TrackStatus::Tracking, c.pos, &c);
        }
        w
    }

    #[test]
    fn a_frame_is_judged_against_the_targets_own_history() {
        let p = params();
        let w = steady(&p, 40);
        // One measure low alone is no evidence; both low is.
        assert_eq!(w.judge(&p, &cand(1.0, 5.0)), TrackStatus::Tracking);
        assert_eq!(w.judge(&p, &cand(0.5, 20.0)), TrackStatus::Tracking);
        assert_eq!(w.judge(&p, &cand(0.65, 12.0)), TrackStatus::Uncertain);
        // Strong evidence is only uncertain until it has held for
        // `lost_frames` frames.
        assert_eq!(w.judge(&p, &cand(0.4, 8.0)), TrackStatus::Uncertain);
        // Numbers that are weak against a strong history are normal on a
        // history as weak.
        let mut weak = Watch::new(&p);
        for _ in 0..40 {
            let c = cand(0.5, 5.0);
            weak.record(&p, TrackStatus::Tracking, c.pos, &c);
        }
        assert_eq!(weak.judge(&p, &cand(0.5, 5.0)), TrackStatus::Tracking);
    }

    #[test]
    fn loss_needs_evidence_on_several_frames_in_a_row_and_ends_on_a_consistent_response() {
        let p = params();
        let mut w = steady(&p, 40);
        let gone = cand(0.3, 4.0);
        for k in 1..p.lost_frames {
            assert_eq!(w.judge(&p, &gone), TrackStatus::Uncertain, "frame {k}");
            w.record(&p, TrackStatus::Uncertain, gone.pos, &gone);
        }
        // A normal frame in between starts the count again.
        let mut broken = steady(&p, 40);
        for _ in 1..p.lost_frames {
            broken.record(&p, TrackStatus::Uncertain, gone.pos, &gone);
        }
        broken.record(&p, TrackStatus::Tracking, gone.pos, &cand(1.0, 20.0));
        assert_eq!(broken.judge(&p, &gone), TrackStatus::Uncertain);
        // The evidence has held: lost; NaN is evidence too.
        assert_eq!(w.judge(&p, &gone), TrackStatus::Lost);
        assert_eq!(w.judge(&p, &cand(f64::NAN, f32::NAN)), TrackStatus::Lost);
        w.record(&p, TrackStatus::Lost, gone.pos, &gone);
        // Once lost, a response back at `recover_ratio` of the history ends it,
        // but not when its box reaches beyond the image.
        assert_eq!(w.judge(&p, &gone), TrackStatus::Lost);
        assert_eq!(w.judge(&p, &cand(0.97, 19.0)), TrackStatus::Tracking);
        let cut = Candidate {
            in_view: false,
            ..cand(0.97, 19.0)
        };
        assert_eq!(w.judge(&p, &cut), TrackStatus::Lost);
    }

    #[test]
    fn a_slow_decline_is_followed_not_flagged() {
        // The response of a target that turns or shrinks weakens over many
        // frames: the history follows it and the track is never judged lost.
        let p = params();
        let mut w = steady(&p, 40);
        let (mut peak, mut psr) = (1.0, 20.0f32);
        for k in 0..300 {
            peak *= 0.995;
            psr *= 0.995;
            let c = cand(peak, psr);
            let s = w.judge(&p, &c);
            assert_ne!(s, TrackStatus::Lost, "frame {k}: {peak:.3} {psr:.2}");
            w.record(&p, s, c.pos, &c);
        }
    }

    #[test]
    fn the_first_frames_are_tracking_while_the_history_fills() {
        let p = params();
        let mut w = Watch::new(&p);
        for k in 0..p.loss_warmup_frames {
            let c = cand(1.0 / (k + 1) as f64, 20.0 / (k + 1) as f32);
            assert_eq!(w.judge(&p, &c), TrackStatus::Tracking, "frame {k}");
            w.record(&p, TrackStatus::Tracking, c.pos, &c);
        }
    }

    #[test]
    fn the_frame_that_ends_a_loss_does_not_move_the_velocity() {
        let p = params();
        let mut w = Watch::new(&p);
        let at = |pos: [f64; 2]| Candidate {
            pos,
            ..cand(1.0, 20.0)
        };
        w.record(&p, TrackStatus::Tracking, [50.0, 50.0], &at([51.0, 50.0]));
        let v = w.predict([100.0, 100.0], 480, 640);
        w.record(&p, TrackStatus::Lost, [51.0, 50.0], &cand(0.1, 1.0));
        // Found again 300 px away: a jump, not motion.
        w.record(&p, TrackStatus::Tracking, [52.0, 50.0], &at([352.0, 50.0]));
        assert_eq!(w.predict([100.0, 100.0], 480, 640), v);
    }

    #[test]
    fn the_prediction_moves_at_the_tracked_velocity_and_stays_inside() {
        let p = params();
        let mut w = Watch::new(&p);
        let mut pos = [50.0, 50.0];
        for _ in 0..400 {
            let c = Candidate {
                pos: [pos[0] + 1.0, pos[1] - 2.0],
                ..cand(1.0, 20.0)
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
        let lost = cand(0.1, 1.0);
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
