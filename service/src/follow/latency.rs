//! Latency statistics of track updates, per stage and end to end.

use hdrhistogram::Histogram;
use ibri_proto::TrackUpdate;

/// A stage a track update's telemetry splits into: its name and its
/// duration (ns) in an update.
#[derive(Debug, Clone, Copy)]
pub struct Stage {
    pub name: &'static str,
    pub ns: fn(&TrackUpdate) -> u64,
}

/// The stages: capture to box publish; the service's overhead (frame
/// publish to box publish, less the tracker's compute); publish to daemon
/// receive; receive to processing start; then the tracker's own stages.
pub const STAGES: [Stage; 9] = [
    stage("end-to-end", |u| {
        let t = &u.telemetry;
        t.box_publish_ns.saturating_sub(t.capture_ns)
    }),
    stage("overhead", |u| {
        let t = &u.telemetry;
        let compute = t.processing_end_ns.saturating_sub(t.processing_start_ns);
        t.box_publish_ns
            .saturating_sub(t.publish_ns)
            .saturating_sub(compute)
    }),
    stage("transport", |u| {
        let t = &u.telemetry;
        t.receive_ns.saturating_sub(t.publish_ns)
    }),
    stage("queue", |u| {
        let t = &u.telemetry;
        t.processing_start_ns.saturating_sub(t.receive_ns)
    }),
    stage("features", |u| u.telemetry.features_ns),
    stage("fft", |u| u.telemetry.fft_ns),
    stage("detection", |u| u.telemetry.detection_ns),
    stage("scale", |u| u.telemetry.scale_ns),
    stage("training", |u| u.telemetry.training_ns),
];

const fn stage(name: &'static str, ns: fn(&TrackUpdate) -> u64) -> Stage {
    Stage { name, ns }
}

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
    /// Stage durations of one update, in ns, in [`STAGES`] order.
    pub fn stages(u: &TrackUpdate) -> [u64; STAGES.len()] {
        STAGES.map(|stage| (stage.ns)(u))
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
        for (i, stage) in STAGES.iter().enumerate() {
            s.push_str(&format!(
                "  {:<11} p50 {:>7} us   p99 {:>7} us   max {:>7} us\n",
                stage.name,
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
