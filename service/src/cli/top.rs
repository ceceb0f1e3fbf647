//! `ibri top`: a live view of every target of a running daemon.

use std::collections::{BTreeMap, VecDeque};
use std::time::{Duration, Instant};

use clap::Args;
use ibri_client::{Connection, TargetId};
use ibri_proto::Instance;

#[derive(Debug, Args)]
pub(crate) struct TopArgs {
    #[arg(long, default_value = ibri_proto::names::DEFAULT_INSTANCE)]
    instance: String,
    /// Seconds between refreshes.
    #[arg(long, default_value_t = 1.0)]
    interval: f64,
    /// Print this many snapshots, then exit (default: until interrupted).
    #[arg(long)]
    count: Option<u64>,
}

/// Recent end-to-end latencies (us) and arrival times of one target.
#[derive(Default)]
struct Recent {
    latencies: VecDeque<u64>,
    arrivals: VecDeque<Instant>,
}

const WINDOW: usize = 300;

fn quantile(v: &VecDeque<u64>, q: f64) -> u64 {
    let mut s: Vec<u64> = v.iter().copied().collect();
    s.sort_unstable();
    s.get(((s.len() as f64 - 1.0) * q).round() as usize)
        .copied()
        .unwrap_or(0)
}

pub(crate) fn run(a: TopArgs) -> anyhow::Result<()> {
    let instance = Instance::new(&a.instance)?;
    let connection = Connection::open(&instance)?;
    let mut client = connection.control()?;
    let mut updates = connection.updates()?;
    let mut recent: BTreeMap<TargetId, Recent> = BTreeMap::new();
    let interval = Duration::from_secs_f64(a.interval.max(0.05));
    let mut shown = 0u64;
    loop {
        let until = Instant::now() + interval;
        while Instant::now() < until {
            if let Some(u) =
                updates.next_timeout(until.saturating_duration_since(Instant::now()))?
            {
                let r = recent.entry(u.target).or_default();
                r.latencies.push_back(
                    u.telemetry
                        .box_publish_ns
                        .saturating_sub(u.telemetry.capture_ns)
                        / 1000,
                );
                r.arrivals.push_back(Instant::now());
                if r.latencies.len() > WINDOW {
                    r.latencies.pop_front();
                    r.arrivals.pop_front();
                }
            }
        }
        let status = client.status();
        let targets = client.list_targets();
        let mut out = String::from("\x1b[2J\x1b[H");
        match (&status, &targets) {
            (Ok(s), Ok(targets)) => {
                out.push_str(&format!(
                    "ibri {} (pid {}): {} workers, {} cameras, {} targets, frames {} received / {} rejected, up {:.0} s\n\n",
                    s.instance,
                    s.pid,
                    s.workers,
                    s.cameras.len(),
                    s.targets,
                    s.frames_received,
                    s.frames_rejected,
                    s.uptime_ms as f64 / 1e3
                ));
                out.push_str(&format!(
                    "{:>6} {:<14} {:<10} {:<14} {:<11} {:>6} {:>7} {:>9} {:>9} {:>8}\n",
                    "id",
                    "name",
                    "camera",
                    "preset",
                    "status",
                    "conf",
                    "fps",
                    "p50 us",
                    "p99 us",
                    "skipped"
                ));
                for t in targets {
                    let r = recent.get(&t.target);
                    let fps = r
                        .filter(|r| r.arrivals.len() > 1)
                        .map(|r| {
                            let span = r
                                .arrivals
                                .back()
                                .unwrap()
                                .duration_since(*r.arrivals.front().unwrap());
                            (r.arrivals.len() - 1) as f64 / span.as_secs_f64().max(1e-9)
                        })
                        .unwrap_or(0.0);
                    let (p50, p99) = r
                        .map(|r| (quantile(&r.latencies, 0.5), quantile(&r.latencies, 0.99)))
                        .unwrap_or((0, 0));
                    out.push_str(&format!(
                        "{:>6} {:<14} {:<10} {:<14} {:<11} {:>6.1} {:>7.1} {:>9} {:>9} {:>8}\n",
                        t.target,
                        t.name,
                        t.camera,
                        t.preset,
                        t.status.name(),
                        t.confidence,
                        fps,
                        p50,
                        p99,
                        t.frames_skipped
                    ));
                }
            }
            (Err(e), _) | (_, Err(e)) => out.push_str(&format!(
                "daemon of instance '{}' not answering: {e}\n",
                a.instance
            )),
        }
        print!("{out}");
        shown += 1;
        if a.count.is_some_and(|c| shown >= c) {
            return Ok(());
        }
    }
}
