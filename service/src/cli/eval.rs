//! `ibri eval`: One-Pass Evaluation of result folders against ground truth.

use std::collections::BTreeMap;
use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use serde::Serialize;

use super::RunArgs;
use crate::eval::{plot, Agreement, Score};
use ibri_dataset::DatasetError;
use ibri_tracker::Rect;

#[derive(Debug, Args)]
pub(crate) struct EvalArgs {
    /// Folder of sequence folders (img/ and groundtruth.txt each).
    #[arg(long)]
    sequences: PathBuf,
    #[command(flatten)]
    run: RunArgs,
    /// A tracker's results: NAME=DIR, DIR holding <seq>.txt (<seq>@k.txt with
    /// --stride k) (repeatable).
    #[arg(long = "results", value_name = "NAME=DIR", required = true)]
    results: Vec<String>,
    /// Also compare every other tracker's boxes with this one's (a NAME of
    /// --results), frame by frame: how faithfully one reproduces another.
    #[arg(long, value_name = "NAME")]
    agreement: Option<String>,
    /// Write the precision and success plots to this PNG.
    #[arg(long)]
    plot: Option<PathBuf>,
    /// Write all scores and curves to this JSON file.
    #[arg(long)]
    json: Option<PathBuf>,
}

/// One result file's boxes (`None` for a NaN row).
type Boxes = Vec<Option<Rect>>;

#[derive(Debug, Serialize)]
struct TrackerReport {
    sequences: BTreeMap<String, Score>,
    overall: Score,
    frame_weighted: Score,
    /// Per sequence, against the tracker named by --agreement.
    #[serde(skip_serializing_if = "Option::is_none")]
    agreement: Option<BTreeMap<String, Agreement>>,
}

pub(crate) fn run(a: EvalArgs) -> anyhow::Result<()> {
    let mut seqs = a.run.discover(std::slice::from_ref(&a.sequences))?;
    // Per tracker and sequence its boxes, `None` without a result file.
    let mut found: Vec<(String, Vec<Option<Boxes>>)> = Vec::new();
    for spec in &a.results {
        let (name, dir) = spec
            .split_once('=')
            .with_context(|| format!("--results {spec}: expected NAME=DIR"))?;
        let boxes = seqs
            .iter()
            .map(|seq| {
                let file = PathBuf::from(dir).join(format!("{}.txt", seq.name));
                match ibri_dataset::read_results(&file) {
                    Err(DatasetError::Io { error, .. })
                        if error.kind() == std::io::ErrorKind::NotFound =>
                    {
                        Ok(None)
                    }
                    read => read.map(Some).with_context(|| format!("results of {name}")),
                }
            })
            .collect::<anyhow::Result<_>>()?;
        found.push((name.to_string(), boxes));
    }
    // A sequence some tracker has no results for is left out of every
    // tracker's scores, so that the overall figures compare alike.
    let mut left_out = Vec::new();
    let kept: Vec<bool> = (seqs.iter().enumerate())
        .map(|(s, seq)| {
            let without: Vec<&str> = (found.iter())
                .filter(|(_, boxes)| boxes[s].is_none())
                .map(|(name, _)| name.as_str())
                .collect();
            if !without.is_empty() {
                left_out.push(format!("{} (none from {})", seq.name, without.join(", ")));
            }
            without.is_empty()
        })
        .collect();
    anyhow::ensure!(
        kept.contains(&true),
        "no sequence of {} has a result file in every --results folder: {}",
        a.sequences.display(),
        left_out.join("; ")
    );
    if !left_out.is_empty() {
        println!("left out, without a result file: {}", left_out.join("; "));
    }
    let mut keep = kept.iter();
    seqs.retain(|_| *keep.next().expect("one flag a sequence"));
    let runs: Vec<(String, Vec<Boxes>)> = found
        .into_iter()
        .map(|(name, boxes)| {
            let kept_boxes = boxes.into_iter().zip(&kept);
            (
                name,
                kept_boxes.filter_map(|(b, &k)| b.filter(|_| k)).collect(),
            )
        })
        .collect();
    let against = match &a.agreement {
        Some(name) => Some(
            runs.iter()
                .find(|(n, _)| n == name)
                .with_context(|| format!("--agreement {name}: no --results of that name"))?,
        ),
        None => None,
    };
    let mut reports: Vec<(String, TrackerReport)> = Vec::new();
    for (name, boxes) in &runs {
        let per_seq: BTreeMap<String, Score> = seqs
            .iter()
            .zip(boxes)
            .map(|(seq, b)| (seq.name.clone(), Score::new(&seq.groundtruth, b)))
            .collect();
        let agreement = against.filter(|(n, _)| n != name).map(|(_, theirs)| {
            seqs.iter()
                .zip(boxes.iter().zip(theirs))
                .map(|(seq, (b, t))| (seq.name.clone(), Agreement::new(b, t)))
                .collect()
        });
        let all: Vec<Score> = per_seq.values().cloned().collect();
        reports.push((
            name.to_string(),
            TrackerReport {
                overall: Score::combine(&all, false),
                frame_weighted: Score::combine(&all, true),
                sequences: per_seq,
                agreement,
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
    if let Some(name) = &a.agreement {
        print_agreement(name, &reports);
    }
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

/// One row a sequence, one column a tracker compared with `name`'s boxes.
fn print_agreement(name: &str, reports: &[(String, TrackerReport)]) {
    let compared: Vec<(&String, &BTreeMap<String, Agreement>)> = reports
        .iter()
        .filter_map(|(n, r)| Some((n, r.agreement.as_ref()?)))
        .collect();
    println!("\nagreement with {name}, boxes rounded to whole pixels: mean IoU / identical boxes / first differing frame");
    print!("{:<16}", "sequence");
    for (n, _) in &compared {
        print!(" {n:>20}");
    }
    println!();
    let Some((_, first)) = compared.first() else {
        return;
    };
    for seq in first.keys() {
        print!("{seq:<16}");
        for (_, per_seq) in &compared {
            let g = &per_seq[seq];
            let at = g.first_difference.map_or("none".into(), |f| f.to_string());
            print!(
                " {:>20}",
                format!("{:.3} / {:.3} / {at}", g.mean_iou, g.identical)
            );
        }
        println!();
    }
}
