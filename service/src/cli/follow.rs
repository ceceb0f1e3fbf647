//! `ibri follow`: start a target from a sequence's first ground-truth box
//! and print its boxes and latency.

use std::path::PathBuf;
use std::time::Duration;

use clap::Args;
use ibri_proto::Instance;

use crate::follow::follow;
use ibri_dataset::Sequence;

#[derive(Debug, Args)]
pub(crate) struct FollowArgs {
    /// The sequence the camera replays (for the initial box).
    sequence: PathBuf,
    #[arg(long, default_value = ibri_proto::names::DEFAULT_INSTANCE)]
    instance: String,
    #[arg(long, default_value = "camera0")]
    camera: String,
    #[arg(long)]
    preset: Option<String>,
    /// Stop after this many frames' updates, notices not counted (default:
    /// one per frame of the sequence).
    #[arg(long)]
    updates: Option<usize>,
}

pub(crate) fn run(a: FollowArgs) -> anyhow::Result<()> {
    let instance = Instance::new(&a.instance)?;
    let seq = Sequence::open(&a.sequence)?;
    let max = a.updates.unwrap_or(seq.frames.len());
    let f = follow(
        &instance,
        &a.camera,
        seq.initial_box(),
        a.preset.as_deref(),
        Duration::from_secs(3),
        max,
        |u, _| {
            let [x, y, w, h] = u.rect.to_one_based();
            let e2e = u
                .telemetry
                .box_publish_ns
                .saturating_sub(u.telemetry.capture_ns) as f64
                / 1e3;
            println!(
            "frame {:>5} {:<11} box {x:.1},{y:.1},{w:.1},{h:.1} confidence {:.1} latency {e2e:.0} us skipped {}",
            u.frame_sequence,
            u.status().name(),
            u.confidence,
            u.telemetry.skipped_frames
        );
        },
    )?;
    println!(
        "target {}: {} updates\n{}",
        f.target,
        f.updates.len(),
        f.latency.report()
    );
    Ok(())
}
