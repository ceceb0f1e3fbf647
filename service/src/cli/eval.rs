//! `ibri eval`: One-Pass Evaluation of result folders against ground truth.

use std::collections::BTreeMap;
use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use serde::Serialize;

use crate::eval::{plot, Score};

#[derive(Debug, Args)]
pub(crate) struct EvalArgs {
    /// Folder of sequence folders (img/ and groundtruth.txt each).
    #[arg(long)]
    sequences: PathBuf,
    /// A tracker's results: NAME=DIR, DIR holding <seq>.txt (repeatable).
    #[arg(long = "results", value_name = "NAME=DIR", required = true)]
    results: Vec<String>,
    /// Write the precision and success plots to this PNG.
    #[arg(long)]
    plot: Option<PathBuf>,
    /// Write all scores and curves to this JSON file.
    #[arg(long)]
    json: Option<PathBuf>,
}

#[derive(Debug, Serialize)]
struct TrackerReport {
    sequences: BTreeMap<String, Score>,
    overall: Score,
    frame_weighted: Score,
}

pub(crate) fn run(a: EvalArgs) -> anyhow::Result<()> {
    let seqs = ibri_dataset::discover(&a.sequences)?;
    let mut reports: Vec<(String, TrackerReport)> = Vec::new();
    for spec in &a.results {
        let (name, dir) = spec
            .split_once('=')
            .with_context(|| format!("--results {spec}: expected NAME=DIR"))?;
        let mut per_seq = BTreeMap::new();
        for seq in &seqs {
            let file = PathBuf::from(dir).join(format!("{}.txt", seq.name));
            let boxes =
                ibri_dataset::read_results(&file).with_context(|| format!("results of {name}"))?;
            per_seq.insert(seq.name.clone(), Score::new(&seq.groundtruth, &boxes));
        }
        let all: Vec<Score> = per_seq.values().cloned().collect();
        reports.push((
            name.to_string(),
            TrackerReport {
                overall: Score::combine(&all, false),
                frame_weighted: Score::combine(&all, true),
                sequences: per_seq,
            },
        ));
    }
    print!("{:<16}", "tracker");
    for seq in &seqs {
        print!(" {:>13}", seq.name);
    }
    println!(" {:>13} {:>15}", "overall", "frame-weighted");
    for (name, r) in &reports {
        print!("{name:<16}");
        for s in r.sequences.values() {
            print!(" {:>13}", format!("{:.3}/{:.3}", s.precision, s.auc));
        }
        println!(
            " {:>13} {:>15}",
            format!("{:.3}/{:.3}", r.overall.precision, r.overall.auc),
            format!(
                "{:.3}/{:.3}",
                r.frame_weighted.precision, r.frame_weighted.auc
            )
        );
    }
    println!("(precision at 20 px / success AUC; NaN frames excluded)");
    if let Some(path) = &a.json {
        let map: BTreeMap<&str, &TrackerReport> =
            reports.iter().map(|(n, r)| (n.as_str(), r)).collect();
        std::fs::write(path, serde_json::to_string_pretty(&map)?)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    if let Some(path) = &a.plot {
        let overall: Vec<(String, Score)> = reports
            .iter()
            .map(|(n, r)| (n.clone(), r.overall.clone()))
            .collect();
        plot::draw(path, &overall)?;
        println!("plots written to {}", path.display());
    }
    Ok(())
}
