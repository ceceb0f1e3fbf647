//! When a camera's next frame is due, learnt from the publish times of the
//! frames it sent.
//!
//! A worker that sleeps until the frame's event arrives pays the wake-up of
//! an idle core: on a VM whose idle vCPUs halt, that is most of the
//! service's overhead (README "Measured latency"). Cameras publish at a
//! steady rate, so a worker can instead stay awake for a short window
//! around the due time and see the frame as soon as it lands. The window
//! bounds the cost: at most its width per frame, and the worker yields the
//! core to any other thread that wants it meanwhile.

/// Weight of each new interval in the running period (1/8: a few frames
/// follow a rate change, one late frame moves it little).
const SMOOTHING: f64 = 0.125;

/// An interval longer than this many periods is a pause (the camera stopped,
/// or its rate dropped), not jitter: folding it into the mean would put the
/// windows far off for tens of frames, so the mean restarts instead.
const PAUSE_PERIODS: f64 = 4.0;

/// The frames a camera has sent so far, as far as the due time needs.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Cadence {
    /// Sequence number and publish time (CLOCK_MONOTONIC ns) of the last frame.
    last: Option<(u64, u64)>,
    /// Running mean of the time between frames (ns).
    period_ns: Option<f64>,
}

impl Cadence {
    /// Notes a frame taken from the camera. Frames skipped in between (the
    /// worker was busy) count through the sequence numbers, so the period
    /// stays the camera's, not the worker's. After a pause the next interval
    /// sets the period afresh.
    pub(crate) fn observe(&mut self, sequence: u64, publish_ns: u64) {
        if let Some((last_sequence, last_ns)) = self.last {
            if sequence > last_sequence && publish_ns > last_ns {
                let interval = (publish_ns - last_ns) as f64 / (sequence - last_sequence) as f64;
                self.period_ns = match self.period_ns {
                    Some(p) if interval > PAUSE_PERIODS * p => None,
                    Some(p) => Some(p + SMOOTHING * (interval - p)),
                    None => Some(interval),
                };
            }
        }
        self.last = Some((sequence, publish_ns));
    }

    /// The window `[due - half, due + half]` (ns) around the next frame's
    /// publish time, once two frames were seen. `half` is `half_width_ns`,
    /// but at most a quarter of the period, so that a fast camera still
    /// leaves the worker asleep for half of each frame.
    pub(crate) fn window(&self, half_width_ns: u64) -> Option<(u64, u64)> {
        let (_, last_ns) = self.last?;
        let period = self.period_ns?;
        let due = last_ns + period as u64;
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
        // Out-of-order or repeated stamps leave the period alone.
        c.observe(5, 133_000);
        assert_eq!(c.window(100), Some((165_900, 166_100)));
    }

    #[test]
    fn a_late_frame_moves_the_period_a_little() {
        let mut c = Cadence::default();
        for k in 0..10 {
            c.observe(k + 1, k * 1_000);
        }
        c.observe(11, 10_000 + 800);
        // Period 1000 + (1800 - 1000) / 8 = 1100.
        assert_eq!(c.window(0), Some((11_900, 11_900)));
    }

    #[test]
    fn a_pause_restarts_the_period_instead_of_inflating_it() {
        let mut c = Cadence::default();
        for k in 0..10 {
            c.observe(k + 1, k * 1_000);
        }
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
