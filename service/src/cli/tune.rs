//! `ibri tune`: choose parameters by leave-one-sequence-out
//! cross-validation and report the out-of-fold scores.

use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use anyhow::Context;
use clap::Args;
use serde::Serialize;

use super::TrackerArgs;
use crate::eval::run::{decode_all, run_decoded};
use crate::eval::tune::{self, Axis};
use ibri_dataset::images::Image;
use ibri_dataset::Sequence;

#[derive(Debug, Args)]
pub(crate) struct TuneArgs {
    /// Sequence folders, or folders of sequence folders (at least two
    /// sequences; one given twice is one).
    #[arg(required = true)]
    sequences: Vec<PathBuf>,
    /// The preset the grid's overrides apply to (and its --set overrides).
    #[command(flatten)]
    tracker: TrackerArgs,
    /// One axis of the grid: a parameter and its values, first value first
    /// on a tie (repeatable; candidates are every combination). A value
    /// may be a TOML array: `experts=["ibri-reference","autotrack"],[...]`.
    #[arg(long = "grid", value_name = "KEY=V1,V2,...", required = true)]
    grid: Vec<String>,
    /// What the choice maximises, averaged over the sequences: `auc`, or
    /// `status` for parameters that change only the reported status (per
    /// sequence the fraction of frames with ground truth not reported
    /// lost, averaged with the fraction of frames without it reported
    /// uncertain or lost where there are any).
    #[arg(long, value_enum, default_value_t = Objective::Auc)]
    objective: Objective,
    /// Also run every sequence at these frame strides (every k-th frame:
    /// the camera and target moving k times as far between frames); the
    /// choice averages over all runs, and a sequence's strides are held out
    /// together. A negative stride runs backwards from the sequence's last
    /// frame with ground truth: another start, and the motion reversed.
    #[arg(
        long,
        value_name = "K1,K2,...",
        value_delimiter = ',',
        default_value = "1",
        allow_negative_numbers = true
    )]
    strides: Vec<isize>,
    /// Also run every sequence, at every stride, on its frames in gray (as
    /// `ibri track --gray`: a monochrome camera's view); a fold holds out
    /// a sequence's colour and gray runs together.
    #[arg(long)]
    gray: bool,
    /// A preset scored beside the out-of-fold figures, sequence by
    /// sequence.
    #[arg(long, default_value = "ibri-reference")]
    compare: String,
    /// Write every candidate's scores and the folds to this JSON file.
    #[arg(long)]
    json: Option<PathBuf>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Serialize)]
#[serde(rename_all = "kebab-case")]
enum Objective {
    Auc,
    Status,
}

/// One run's figures on one sequence.
#[derive(Debug, Clone, Copy, Serialize)]
struct Cell {
    precision: f64,
    auc: f64,
    /// Fraction of frames with ground truth reported lost.
    visible_lost: f64,
    /// Of all frames with ground truth, those reported lost with the box
    /// on the target (false alarms).
    false_lost: f64,
    /// Fraction of frames without ground truth reported uncertain or lost.
    absent_flagged: Option<f64>,
}

impl Cell {
    fn objective(&self, o: Objective) -> f64 {
        match o {
            Objective::Auc => self.auc,
            Objective::Status => match self.absent_flagged {
                Some(f) => (f + 1.0 - self.visible_lost) / 2.0,
                None => 1.0 - self.visible_lost,
            },
        }
    }
}

#[derive(Debug, Serialize)]
struct Fold<'a> {
    sequence: &'a str,
    /// The candidate chosen on the other sequences.
    chosen: &'a [String],
    out_of_fold: Cell,
    compare: Cell,
}

#[derive(Debug, Serialize)]
struct StrideMeans {
    stride: isize,
    out_of_fold: [f64; 2],
    compare: [f64; 2],
}

#[derive(Debug, Serialize)]
struct Report<'a> {
    preset: &'a str,
    overrides: &'a [String],
    compare: &'a str,
    objective: Objective,
    /// One column per sequence and stride (`name@stride`; stride 1 is
    /// the name alone).
    sequences: Vec<&'a str>,
    strides: &'a [isize],
    candidates: &'a [Vec<String>],
    /// `cells[candidate][sequence]`, in-fold.
    cells: &'a [Vec<Cell>],
    folds: Vec<Fold<'a>>,
    /// Precision and AUC averaged over all columns, then per stride.
    out_of_fold: [f64; 2],
    compare_overall: [f64; 2],
    by_stride: Vec<StrideMeans>,
    /// The candidate chosen on all sequences: what a preset should use.
    chosen_on_all: &'a [String],
}

pub(crate) fn run(a: TuneArgs) -> anyhow::Result<()> {
    let mut seqs = Vec::new();
    for s in &a.sequences {
        seqs.extend(ibri_dataset::discover(s)?);
    }
    if a.gray {
        seqs = seqs.iter().flat_map(|q| [q.clone(), q.in_gray()]).collect();
    }
    // A fold holds out every run of one sequence folder.
    let folder: Vec<usize> = (seqs.iter())
        .map(|q| (seqs.iter().position(|o| o.dir == q.dir)).expect("a sequence is in its folder"))
        .collect();
    anyhow::ensure!(
        folder.iter().any(|&f| f != folder[0]),
        "cross-validation needs at least two sequences"
    );
    let strides = &a.strides;
    anyhow::ensure!(!strides.contains(&0), "--strides: a stride is not 0");
    anyhow::ensure!(
        (0..strides.len()).all(|i| !strides[..i].contains(&strides[i])),
        "--strides: a stride is given twice"
    );
    // The columns: every sequence at every stride, and each one's fold.
    let columns: Vec<(usize, isize)> = (0..seqs.len())
        .flat_map(|s| strides.iter().map(move |&k| (s, k)))
        .collect();
    let sequence_of: Vec<usize> = columns.iter().map(|&(s, _)| folder[s]).collect();
    let axes = a
        .grid
        .iter()
        .map(|g| Axis::parse(g))
        .collect::<Result<Vec<_>, _>>()?;
    let candidates = tune::candidates(&axes)?;
    // Every candidate's parameters are checked before hours are spent.
    let mut params = Vec::new();
    for c in &candidates {
        let mut sets = a.tracker.overrides.clone();
        sets.extend(c.iter().cloned());
        params.push(
            ibri_tracker::presets::load(&a.tracker.preset, &sets)
                .with_context(|| format!("candidate {}", c.join(" ")))?,
        );
    }
    params.push(ibri_tracker::presets::load(&a.compare, &[]).context("--compare")?);
    let table = a.tracker.colornames()?;
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    println!(
        "{} candidates x {} sequences x {} strides, and {} beside them, on {threads} threads",
        candidates.len(),
        seqs.len(),
        strides.len(),
        a.compare
    );

    // cells[run][column]; the last run is the comparison preset.
    let mut cells: Vec<Vec<Cell>> = vec![Vec::new(); params.len()];
    let mut names = Vec::with_capacity(columns.len());
    let started = Instant::now();
    for (i, seq) in seqs.iter().enumerate() {
        let frames = decode_all(seq)?;
        let runs: Vec<(Sequence, Vec<&Image>)> = strides
            .iter()
            .map(|&k| {
                let kept = seq.run_frames(k).into_iter().map(|i| &frames[i]);
                (seq.every(k), kept.collect())
            })
            .collect();
        // Work item `k`: parameters `k / strides`, stride `k % strides`.
        let next = AtomicUsize::new(0);
        let items = params.len() * runs.len();
        let done: Mutex<Vec<Option<anyhow::Result<Cell>>>> =
            Mutex::new((0..items).map(|_| None).collect());
        std::thread::scope(|scope| {
            for _ in 0..threads {
                scope.spawn(|| loop {
                    let k = next.fetch_add(1, Ordering::Relaxed);
                    if k >= items {
                        break;
                    }
                    let (p, (seq, frames)) = (&params[k / runs.len()], &runs[k % runs.len()]);
                    let cell = run_decoded(p, table.clone(), seq, frames)
                        .map_err(anyhow::Error::from)
                        .map(|run| {
                            let score = run.score(&seq.groundtruth);
                            let flags = run.loss_flags(&seq.groundtruth);
                            Cell {
                                precision: score.precision,
                                auc: score.auc,
                                visible_lost: flags.visible_lost,
                                false_lost: flags.false_lost,
                                absent_flagged: flags.absent_flagged,
                            }
                        });
                    done.lock().expect("no worker panics")[k] = Some(cell);
                });
            }
        });
        for (k, cell) in done
            .into_inner()
            .expect("no worker panics")
            .into_iter()
            .enumerate()
        {
            cells[k / runs.len()].push(cell.expect("every run was taken")?);
        }
        names.extend(runs.into_iter().map(|(seq, _)| seq.name));
        println!(
            "  {} ({}/{}): {} runs, {:.0} s so far",
            seq.name,
            i + 1,
            seqs.len(),
            items,
            started.elapsed().as_secs_f64()
        );
    }
    let compare = cells.pop().expect("the comparison run");
    let score: Vec<Vec<f64>> = cells
        .iter()
        .map(|row| row.iter().map(|c| c.objective(a.objective)).collect())
        .collect();
    let chosen = tune::leave_one_out(&score, &sequence_of);
    let folds: Vec<Fold> = names
        .iter()
        .enumerate()
        .map(|(s, name)| Fold {
            sequence: name,
            chosen: &candidates[chosen[s]],
            out_of_fold: cells[chosen[s]][s],
            compare: compare[s],
        })
        .collect();
    let (oof_cells, cmp_cells) = (
        folds.iter().map(|f| f.out_of_fold).collect::<Vec<_>>(),
        folds.iter().map(|f| f.compare).collect::<Vec<_>>(),
    );
    let (oof, cmp) = (
        means(&oof_cells, &columns, None),
        means(&cmp_cells, &columns, None),
    );
    let by_stride: Vec<StrideMeans> = strides
        .iter()
        .map(|&stride| StrideMeans {
            stride,
            out_of_fold: means(&oof_cells, &columns, Some(stride)),
            compare: means(&cmp_cells, &columns, Some(stride)),
        })
        .collect();
    let on_all = tune::best(&score, &sequence_of, None);

    // The landscape the choice is made on: a flat top or one run deciding
    // it shows here.
    let mean_score = |c: usize| score[c].iter().sum::<f64>() / columns.len() as f64;
    let mut ranked: Vec<usize> = (0..candidates.len()).collect();
    ranked.sort_by(|&x, &y| mean_score(y).total_cmp(&mean_score(x)));
    println!(
        "\nin sample, best first: mean {:?} over all runs, precision/AUC per stride",
        a.objective
    );
    for &c in &ranked {
        let per_stride: Vec<String> = strides
            .iter()
            .map(|&k| {
                let [p, auc] = means(&cells[c], &columns, Some(k));
                format!("{p:.3}/{auc:.3}")
            })
            .collect();
        println!(
            "  {:.4}  {}  {}",
            mean_score(c),
            per_stride.join(" "),
            candidates[c].join(" ")
        );
    }

    let w = super::name_width(names.iter().map(String::as_str));
    println!(
        "\nout of fold: each sequence scored with the candidate chosen on the others \
         (highest mean {:?}); {} beside it",
        a.objective, a.compare
    );
    println!(
        "{:<w$} {:>13} {:>8} {:>10} {:>8} {:>13} {:>7}  chosen",
        "sequence", "prec/AUC", "vis lost", "false lost", "absent", "compare", "dAUC"
    );
    for f in &folds {
        let o = f.out_of_fold;
        println!(
            "{:<w$} {:>13} {:>8.3} {:>10.3} {:>8} {:>13} {:>+7.3}  {}",
            f.sequence,
            format!("{:.3}/{:.3}", o.precision, o.auc),
            o.visible_lost,
            o.false_lost,
            o.absent_flagged.map_or("-".into(), |v| format!("{v:.3}")),
            format!("{:.3}/{:.3}", f.compare.precision, f.compare.auc),
            o.auc - f.compare.auc,
            f.chosen.join(" ")
        );
    }
    let worst_auc = folds
        .iter()
        .map(|f| f.out_of_fold.auc - f.compare.auc)
        .fold(f64::INFINITY, f64::min);
    let worst_precision = folds
        .iter()
        .map(|f| f.out_of_fold.precision - f.compare.precision)
        .fold(f64::INFINITY, f64::min);
    let overall = |label: &str, oof: [f64; 2], cmp: [f64; 2]| {
        println!(
            "{:<w$} {:>13} {:>8} {:>10} {:>8} {:>13} {:>+7.3}",
            label,
            format!("{:.3}/{:.3}", oof[0], oof[1]),
            "",
            "",
            "",
            format!("{:.3}/{:.3}", cmp[0], cmp[1]),
            oof[1] - cmp[1]
        )
    };
    if strides.len() > 1 {
        for m in &by_stride {
            overall(&format!("stride {}", m.stride), m.out_of_fold, m.compare);
        }
    }
    overall("overall", oof, cmp);
    println!(
        "worst sequence against {}: AUC {worst_auc:+.3}, precision {worst_precision:+.3}",
        a.compare
    );
    println!(
        "chosen on all sequences (for a preset): {} (in-fold mean {:?} {:.3})",
        candidates[on_all].join(" "),
        a.objective,
        mean_score(on_all)
    );
    if let Some(path) = &a.json {
        let report = Report {
            preset: &a.tracker.preset,
            overrides: &a.tracker.overrides,
            compare: &a.compare,
            objective: a.objective,
            sequences: names.iter().map(String::as_str).collect(),
            strides,
            candidates: &candidates,
            cells: &cells,
            folds,
            out_of_fold: oof,
            compare_overall: cmp,
            by_stride,
            chosen_on_all: &candidates[on_all],
        };
        std::fs::write(path, serde_json::to_string_pretty(&report)?)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}

/// Mean precision and AUC of the cells (one per column) of the columns at
/// `stride`, or of all of them with `None`.
fn means(cells: &[Cell], columns: &[(usize, isize)], stride: Option<isize>) -> [f64; 2] {
    let kept: Vec<&Cell> = (cells.iter().zip(columns))
        .filter(|(_, &(_, k))| stride.is_none_or(|s| s == k))
        .map(|(c, _)| c)
        .collect();
    let n = kept.len() as f64;
    [
        kept.iter().map(|c| c.precision).sum::<f64>() / n,
        kept.iter().map(|c| c.auc).sum::<f64>() / n,
    ]
}
