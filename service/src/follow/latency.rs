//! Latency statistics of track updates, per stage and end to end.

use hdrhistogram::Histogram;
use ibri_proto::TrackUpdate;

/// The stages a track update's telemetry splits into.
pub const STAGES: [&str; 9] = [
    "end-to-end",
    "overhead",
    "transport",
    "queue",
    "features",
    "fft",
    "detection",
    "scale",
    "training",
];

/// One histogram (microseconds) per stage.
#[derive(Debug)]
pub struct Latency {
    hist: Vec<Histogram<u64>>,
}

impl Default for Latency {
    fn default() -> Self {
        Latency {
            hist: (0..STAGES.len())
                .map(|_| Histogram::new(3).expect("valid precision"))
                .collect(),
        }
    }
}

impl Latency {
    /// Stage durations of one update, in ns, in [`STAGES`] order:
    /// capture to box publish; the service's overhead (frame publish to
    /// box publish, less the tracker's compute); publish to daemon
    /// receive; receive to processing start; then the tracker's stages.
    pub fn stages(u: &TrackUpdate) -> [u64; 9] {
        let t = &u.telemetry;
        let compute = t.processing_end_ns.saturating_sub(t.processing_start_ns);
        [
            t.box_publish_ns.saturating_sub(t.capture_ns),
            t.box_publish_ns
                .saturating_sub(t.publish_ns)
                .saturating_sub(compute),
            t.receive_ns.saturating_sub(t.publish_ns),
            t.processing_start_ns.saturating_sub(t.receive_ns),
            t.features_ns,
            t.fft_ns,
            t.detection_ns,
            t.scale_ns,
            t.training_ns,
        ]
    }

    /// Adds `u`'s stages; an update that carries no frame (source lost,
    /// stopped, starting) has no frame latency and is left out.
    pub fn record(&mut self, u: &TrackUpdate) {
        if !u.status().carries_frame() {
            return;
        }
        for (h, ns) in self.hist.iter_mut().zip(Self::stages(u)) {
            // Auto-resizing: never saturates.
            let _ = h.record(ns / 1000);
        }
    }

    pub fn count(&self) -> u64 {
        self.hist[0].len()
    }

    /// The histogram of stage `i` (microseconds).
    pub fn histogram(&self, i: usize) -> &Histogram<u64> {
        &self.hist[i]
    }

    /// Quantile `q` of stage `i`, in microseconds.
    pub fn quantile_us(&self, i: usize, q: f64) -> u64 {
        self.hist[i].value_at_quantile(q)
    }

    /// `stage p50/p99` lines.
    pub fn report(&self) -> String {
        let mut s = String::new();
        for (i, name) in STAGES.iter().enumerate() {
            s.push_str(&format!(
                "  {name:<11} p50 {:>7} us   p99 {:>7} us   max {:>7} us\n",
                self.quantile_us(i, 0.5),
                self.quantile_us(i, 0.99),
                self.hist[i].max()
            ));
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ibri_proto::TrackStatus;

    #[test]
    fn updates_without_a_frame_add_no_latency() {
        let mut l = Latency::default();
        let mut u = TrackUpdate {
            status_code: TrackStatus::Tracking as u32,
            ..TrackUpdate::default()
        };
        u.telemetry.capture_ns = 1_000_000;
        u.telemetry.box_publish_ns = 5_000_000;
        l.record(&u);
        // A source-lost notice has a publish time but no capture time.
        let mut notice = TrackUpdate {
            status_code: TrackStatus::SourceLost as u32,
            ..u
        };
        notice.telemetry.capture_ns = 0;
        notice.telemetry.box_publish_ns = 2_786_948_105_000;
        l.record(&notice);
        assert_eq!(l.count(), 1);
        // 4000 us within the histogram's three significant digits.
        assert!((4000..4010).contains(&l.histogram(0).max()));
    }
}
