//! `ibri demo`: synthesise a scene in a temporary folder, track it with the
//! default preset and print the scores. Needs no data or setup.

use clap::Args;

use super::TrackerArgs;
use crate::dataset::Sequence;
use crate::synth::{self, SynthConfig};

#[derive(Debug, Args)]
pub(crate) struct DemoArgs {
    #[command(flatten)]
    tracker: TrackerArgs,
    #[arg(long, default_value_t = SynthConfig::default().frames)]
    frames: usize,
    #[arg(long, default_value_t = SynthConfig::default().seed)]
    seed: u64,
}

pub(crate) fn run(a: DemoArgs) -> anyhow::Result<()> {
    anyhow::ensure!(a.frames >= 2, "--frames must be at least 2");
    let dir = tempfile::tempdir()?;
    let seq_dir = dir.path().join("synthetic");
    let cfg = SynthConfig {
        frames: a.frames,
        seed: a.seed,
        ..SynthConfig::default()
    };
    synth::write(&seq_dir, &cfg)?;
    println!(
        "synthetic scene: {} frames of {}x{} in {}",
        cfg.frames,
        cfg.width,
        cfg.height,
        seq_dir.display()
    );
    let seq = Sequence::open(&seq_dir)?;
    super::track::track_all(&a.tracker, &[seq], &dir.path().join("results"))?;
    Ok(())
}
