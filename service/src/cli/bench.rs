//! `ibri bench`: the tracker's speed on one core, per stage and sequence.

use std::collections::BTreeMap;
use std::path::PathBuf;

use anyhow::Context;
use clap::Args;

use super::{RunArgs, TrackerArgs};
use crate::eval::bench::{self, BenchReport};

#[derive(Debug, Args)]
pub(crate) struct BenchArgs {
    /// Sequence folders, or folders of sequence folders [default: the dev
    /// sequences under $IBRI_DATA/sequences].
    sequences: Vec<PathBuf>,
    #[command(flatten)]
    tracker: TrackerArgs,
    #[command(flatten)]
    run: RunArgs,
    /// Print one JSON object (`sequences`: name -> fps and per-stage
    /// milliseconds, `median_fps`, `rounds`, `host`, `vector_code`) instead
    /// of the table.
    #[arg(long)]
    json: bool,
    /// The core to run on [default: the last one this process may use].
    #[arg(long)]
    core: Option<usize>,
    /// Runs per sequence; each sequence's figures are its fastest run's
    /// (other processes only add time to a run).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u16).range(1..))]
    rounds: u16,
}

pub(crate) fn run(a: BenchArgs) -> anyhow::Result<()> {
    let roots = if a.sequences.is_empty() {
        vec![ibri_dataset::data_root().join("sequences")]
    } else {
        a.sequences.clone()
    };
    let seqs = a.run.discover(&roots)?;
    let w = super::name_width(seqs.iter().map(|q| q.name.as_str()));
    let params = a.tracker.params()?;
    let table = a.tracker.colornames()?;
    // Before pinning, which leaves this process one CPU.
    let host = bench::host();
    let vector_code = ibri_tracker::VectorIsa::in_use().name();
    let core = bench::pin_to_core(a.core).context("pinning to one core")?;
    if !a.json {
        println!("host: {host}; vector code: {vector_code}");
        let runs = match a.rounds {
            1 => String::new(),
            n => format!(", fastest of {n} runs"),
        };
        println!(
            "preset {}, one core (cpu {core}), frames decoded first{runs}; ms per frame:",
            a.tracker.preset
        );
        println!(
            "{:<w$} {:>6} {:>8} {:>8} {:>8} {:>9} {:>8} {:>8}",
            "sequence", "frames", "fps", "features", "fft", "detection", "scale", "training"
        );
    }
    let mut sequences = BTreeMap::new();
    for seq in &seqs {
        let speed = bench::bench_sequence(&params, table.clone(), seq, a.rounds.into())?;
        if !a.json {
            let s = &speed.stages_ms;
            println!(
                "{:<w$} {:>6} {:>8.1} {:>8.3} {:>8.3} {:>9.3} {:>8.3} {:>8.3}",
                seq.name,
                speed.updates,
                speed.fps,
                s.features,
                s.fft,
                s.detection,
                s.scale,
                s.training
            );
        }
        sequences.insert(seq.name.clone(), speed);
    }
    let fps: Vec<f64> = sequences.values().map(|s| s.fps).collect();
    let report = BenchReport {
        preset: a.tracker.preset.clone(),
        host,
        vector_code,
        core,
        rounds: a.rounds.into(),
        median_fps: bench::median(&fps),
        sequences,
    };
    if a.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        println!(
            "median {:.1} fps over {} sequences",
            report.median_fps,
            fps.len()
        );
    }
    Ok(())
}
