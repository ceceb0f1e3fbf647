//! `ibri track`: run a tracker over sequences, write toolkit result files
//! and print speed and scores.

use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};

use super::{RunArgs, TrackerArgs};
use crate::eval::run::run_sequence;
use crate::eval::{Score, PRECISION_THRESHOLD};
use ibri_dataset::{images, Sequence};

#[derive(Debug, Args)]
pub(crate) struct TrackArgs {
    /// Sequence folders, or folders of sequence folders.
    #[arg(required = true)]
    sequences: Vec<PathBuf>,
    #[command(flatten)]
    tracker: TrackerArgs,
    /// Where to write <seq>.txt result files [default: results/<preset>].
    #[arg(long)]
    out: Option<PathBuf>,
    #[command(flatten)]
    run: RunArgs,
}

pub(crate) fn run(a: TrackArgs) -> anyhow::Result<()> {
    let seqs = a.run.discover(&a.sequences)?;
    let preset_name = Path::new(&a.tracker.preset)
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned());
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("results").join(preset_name.unwrap_or_default()));
    track_all(&a.tracker, &seqs, &out)?;
    Ok(())
}

/// Tracks every sequence, writes `<out>/<seq>.txt` and prints a table;
/// returns the sequence-averaged score. A sequence that fails (a frame that
/// does not decode, say) is reported and the others go on; the call then
/// fails, naming it.
pub(crate) fn track_all(t: &TrackerArgs, seqs: &[Sequence], out: &Path) -> anyhow::Result<Score> {
    let params = t.params()?;
    let table = t.colornames()?;
    let w = super::name_width(seqs.iter().map(|q| q.name.as_str()));
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    println!("preset {}, results in {}", t.preset, out.display());
    println!(
        "(OTB: frames without ground truth counted as the OTB toolkit does; absent: of those, \
         the fraction reported uncertain or lost; vis lost: frames with ground truth reported lost; \
         false lost: those with the box within {PRECISION_THRESHOLD} px of the target)"
    );
    println!(
        "{:<w$} {:>6} {:>9} {:>9} {:>7} {:>13} {:>8} {:>8} {:>10}",
        "sequence",
        "frames",
        "fps",
        "precision",
        "AUC",
        "OTB prec/AUC",
        "absent",
        "vis lost",
        "false lost"
    );
    let mut scores = Vec::new();
    let mut failed = Vec::new();
    let mut total_frames = 0usize;
    let mut total_time = 0.0f64;
    for seq in seqs {
        let bar = ProgressBar::new(seq.frames.len() as u64).with_style(
            ProgressStyle::with_template(
                "{msg:<14} [{bar:30}] {pos}/{len} frames, {per_sec}, eta {eta}",
            )
            .expect("valid template")
            .progress_chars("=> "),
        );
        bar.set_message(seq.name.clone());
        let result = run_sequence(&params, table.clone(), seq, |k| bar.set_position(k as u64));
        bar.finish_and_clear();
        let boxes_path = out.join(format!("{}.txt", seq.name));
        let status_path = out.join(format!("{}.status.txt", seq.name));
        let run = match result {
            Ok(run) => run,
            Err(e) => {
                // One bad sequence costs only itself; a stale result file
                // of an earlier run must not pass for this run's.
                println!("{:<w$} failed: {e}", seq.name);
                for stale in [&boxes_path, &status_path] {
                    match std::fs::remove_file(stale) {
                        Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                            return Err(e).with_context(|| format!("removing {}", stale.display()));
                        }
                        _ => {}
                    }
                }
                failed.push(seq.name.as_str());
                continue;
            }
        };
        std::fs::write(&boxes_path, ibri_dataset::format_results(&run.boxes))
            .with_context(|| format!("writing {}", boxes_path.display()))?;
        let statuses: String = run
            .statuses
            .iter()
            .map(|s| format!("{}\n", s.name()))
            .collect();
        std::fs::write(&status_path, statuses)
            .with_context(|| format!("writing {}", status_path.display()))?;
        if !run.truncated.is_empty() {
            let frames: Vec<String> = run.truncated.iter().map(|k| k.to_string()).collect();
            let (name, frames) = (&seq.name, frames.join(", "));
            eprintln!("warning: {name}: frame(s) {frames}: {}", images::TRUNCATED);
        }
        let score = run.score(&seq.groundtruth);
        let otb = Score::otb(&seq.groundtruth, &run.boxes);
        let flags = run.loss_flags(&seq.groundtruth);
        println!(
            "{:<w$} {:>6} {:>9.1} {:>9.3} {:>7.3} {:>13} {:>8} {:>8.3} {:>10.3}",
            seq.name,
            seq.frames.len(),
            run.fps(),
            score.precision,
            score.auc,
            format!("{:.3}/{:.3}", otb.precision, otb.auc),
            flags
                .absent_flagged
                .map_or("-".into(), |f| format!("{f:.3}")),
            flags.visible_lost,
            flags.false_lost
        );
        total_frames += run.boxes.len().saturating_sub(1);
        total_time += run.update_time.as_secs_f64();
        scores.push(score);
    }
    let overall = Score::combine(&scores, false);
    if scores.len() > 1 {
        let weighted = Score::combine(&scores, true);
        let fps = if total_time > 0.0 {
            total_frames as f64 / total_time
        } else {
            0.0
        };
        println!(
            "{:<w$} {:>6} {:>9.1} {:>9.3} {:>7.3}   (frame-weighted {:.3} / {:.3})",
            "overall",
            total_frames,
            fps,
            overall.precision,
            overall.auc,
            weighted.precision,
            weighted.auc
        );
    }
    if !failed.is_empty() {
        anyhow::bail!(
            "{} of {} sequences failed, without result files: {}",
            failed.len(),
            seqs.len(),
            failed.join(", ")
        );
    }
    Ok(overall)
}
