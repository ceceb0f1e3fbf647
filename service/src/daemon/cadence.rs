//! When a camera's next frame is due, learnt from the publish times of the
//! frames it sent.
//!
//! A worker that sleeps until the frame's event arrives pays the wake-up of
//! an idle core: on a VM whose idle vCPUs halt, that is most of the
//! service's overhead (docs/service.md, "Waiting for frames"). Cameras publish at a
//! steady rate, so a worker can instead stay awake for a short window
//! around the due time and see the frame as soon as it lands. The window
//! bounds the cost: at most its width per frame, and the worker yields the
//! core to any other thread that wants it meanwhile.
//!
//! A camera's frames come late, never early: it publishes on its clock's
//! ticks, each after a readout or copy that now and then takes longer (the
//! first 4K frame, for one, faults in its 25 MB of shared memory). So the
//! period is the median of the recent intervals, which one late frame does
//! not move, and the due time is extrapolated from the recent frame that
//! came most on time, not from the last one.

/// Frames remembered: enough for a median that ignores a late frame or two,
/// few enough that a change of rate is followed within a handful of frames.
const RECENT: usize = 8;

/// An interval longer than this many periods is a pause (the camera stopped,
/// or its rate dropped), not a late frame: the frames before it say nothing
/// about the ones after, so the cadence starts afresh.
const PAUSE_PERIODS: f64 = 4.0;

/// The frames a camera has sent recently, as far as the due time needs.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Cadence {
    /// Sequence number and publish time (CLOCK_MONOTONIC ns) of the last
    /// `len` frames taken, oldest first.
    recent: [(u64, u64); RECENT],
    len: usize,
    /// The period (ns) and the next frame's due time (ns), once two frames
    /// were seen: computed once per frame, read on every wait.
    next: Option<(f64, u64)>,
}

impl Cadence {
    /// Notes a frame taken from the camera. Frames skipped in between (the
    /// worker was busy) count through the sequence numbers, so the period
    /// stays the camera's, not the worker's. Repeated or out-of-order
    /// stamps are ignored.
    pub(crate) fn observe(&mut self, sequence: u64, publish_ns: u64) {
        if let Some(&(last_sequence, last_ns)) = self.frames().last() {
            if sequence <= last_sequence || publish_ns <= last_ns {
                return;
            }
            let interval = (publish_ns - last_ns) as f64 / (sequence - last_sequence) as f64;
            if self.next.is_some_and(|(p, _)| interval > PAUSE_PERIODS * p) {
                self.len = 0;
            }
        }
        if self.len == RECENT {
            self.recent.copy_within(1.., 0);
            self.len -= 1;
        }
        self.recent[self.len] = (sequence, publish_ns);
        self.len += 1;
        self.next = self.period_ns().and_then(|p| Some((p, self.due_ns(p)?)));
    }

    fn frames(&self) -> &[(u64, u64)] {
        &self.recent[..self.len]
    }

    /// The median time between frames (ns), once two frames were seen. Of
    /// an even count, the upper middle: a late frame makes one interval
    /// long and the next short, and the startup's first frame is late, so
    /// short intervals are the likelier outliers.
    fn period_ns(&self) -> Option<f64> {
        let mut intervals = [0f64; RECENT];
        let n = self.len.checked_sub(1).filter(|&n| n > 0)?;
        for (i, w) in self.frames().windows(2).enumerate() {
            intervals[i] = (w[1].1 - w[0].1) as f64 / (w[1].0 - w[0].0) as f64;
        }
        let intervals = &mut intervals[..n];
        intervals.sort_unstable_by(f64::total_cmp);
        Some(intervals[n / 2])
    }

    /// The next frame's publish time, extrapolated from each recent frame
    /// by `period`: the earliest, from the frame that came most on time.
    fn due_ns(&self, period: f64) -> Option<u64> {
        let &(last, _) = self.frames().last()?;
        self.frames()
            .iter()
            .map(|&(sequence, ns)| ns + (period * (last + 1 - sequence) as f64) as u64)
            .min()
    }

    /// The window `[due - half, due + half]` (ns) around the next frame's
    /// publish time, once two frames were seen. `half` is `half_width_ns`,
    /// but at most a quarter of the period, so that a fast camera still
    /// leaves the worker asleep for half of each frame.
    pub(crate) fn window(&self, half_width_ns: u64) -> Option<(u64, u64)> {
        let (period, due) = self.next?;
        let half = half_width_ns.min((period / 4.0) as u64);
        Some((due.saturating_sub(half), due + half))
    }
}

/// The soonest of the windows that has not passed at `now_ns`, if any.
pub(crate) fn soonest(
    windows: impl Iterator<Item = (u64, u64)>,
    now_ns: u64,
) -> Option<(u64, u64)> {
    windows.filter(|&(_, end)| end > now_ns).min()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A camera ticking every 1000 ns from 0, each frame `late[k]` ns late.
    fn camera(late: &[u64]) -> Cadence {
        let mut c = Cadence::default();
        for (k, l) in late.iter().enumerate() {
            c.observe(k as u64 + 1, k as u64 * 1_000 + l);
        }
        c
    }

    #[test]
    fn the_period_is_the_cameras_even_when_frames_are_skipped() {
        let mut c = Cadence::default();
        c.observe(1, 1_000);
        assert_eq!(c.window(100), None, "one frame gives no period");
        c.observe(2, 34_000);
        assert_eq!(c.window(100), Some((66_900, 67_100)));
        // Frames 3 and 4 were skipped: the interval is per frame.
        c.observe(5, 133_000);
        assert_eq!(c.window(100), Some((165_900, 166_100)));
        // Out-of-order or repeated stamps leave the cadence alone.
        c.observe(5, 133_000);
        c.observe(4, 140_000);
        assert_eq!(c.window(100), Some((165_900, 166_100)));
    }

    #[test]
    fn a_late_frame_moves_neither_the_period_nor_the_next_window() {
        let on_time = camera(&[0; 10]);
        assert_eq!(on_time.window(0), Some((10_000, 10_000)));
        // Frame 10 came 700 ns late: frame 11 is still due at 10_000.
        let late = camera(&[0, 0, 0, 0, 0, 0, 0, 0, 0, 700]);
        assert_eq!(late.window(0), Some((10_000, 10_000)));
    }

    #[test]
    fn a_late_first_frame_is_outvoted_from_the_second_interval() {
        // The first frame faults in its buffer: 600 ns late, so the first
        // interval is 400.
        let mut c = camera(&[600, 0]);
        assert_eq!(c.window(0), Some((1_400, 1_400)));
        c.observe(3, 2_000);
        assert_eq!(c.window(0), Some((3_000, 3_000)));
        c.observe(4, 3_000);
        assert_eq!(c.window(0), Some((4_000, 4_000)));
    }

    #[test]
    fn a_pause_starts_the_cadence_afresh() {
        let mut c = camera(&[0; 10]);
        // The camera stops for 50 periods, then goes on at its old rate.
        c.observe(11, 59_000);
        assert_eq!(c.window(0), None, "no window right after a pause");
        c.observe(12, 60_000);
        assert_eq!(c.window(0), Some((61_000, 61_000)));
        // A rate that really dropped is taken up from its second interval.
        c.observe(13, 70_000);
        assert_eq!(c.window(0), None);
        c.observe(14, 80_000);
        assert_eq!(c.window(0), Some((90_000, 90_000)));
    }

    #[test]
    fn the_window_is_at_most_half_the_period() {
        let mut c = Cadence::default();
        c.observe(1, 0);
        c.observe(2, 2_000);
        assert_eq!(c.window(1_000_000), Some((3_500, 4_500)));
    }

    #[test]
    fn the_soonest_window_that_has_not_passed_is_chosen() {
        let windows = [(4_500u64, 5_500u64), (1_500, 2_500), (8_500, 9_500)];
        assert_eq!(soonest(windows.into_iter(), 0), Some((1_500, 2_500)));
        assert_eq!(soonest(windows.into_iter(), 2_600), Some((4_500, 5_500)));
        assert_eq!(soonest(windows.into_iter(), 9_500), None);
        assert_eq!(soonest(std::iter::empty(), 0), None);
    }
}
