//! End-to-end runs of every preset on the real dev sequences
//! (`$IBRI_DATA/sequences`, else `../shared/data/sequences`):
//!
//! * `ibri-reference` against the authors' own code on the same sequences;
//! * `arcf` against the original ARCF-HC results, `autotrack` against the
//!   original AutoTrack results;
//! * every preset against the checked-in regression table
//!   (`regression.toml` beside this file), so a change in behaviour shows.
//!
//! `IBRI_BLESS=1` rewrites the table's entries for the presets run, instead
//! of checking them.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::{Arc, Mutex, OnceLock};

use ibri_dataset::Sequence;
use ibri_service::eval::run::{run_sequence, Run};
use ibri_service::eval::{mean_iou, tune, Score};
use ibri_service::resources;
use ibri_tracker::presets;
use ibri_tracker::{ColorNames, Rect};
use serde::{Deserialize, Serialize};

/// Scores may move by this much before the table is considered broken.
const SCORE_TOLERANCE: f64 = 0.01;
/// Agreement with a reference trajectory may drop by this much.
const IOU_TOLERANCE: f64 = 0.02;

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
struct Row {
    precision: f64,
    auc: f64,
    /// Mean per-frame IoU against the reference trajectory, where there is one.
    #[serde(skip_serializing_if = "Option::is_none")]
    reference_iou: Option<f64>,
}

type Table = BTreeMap<String, BTreeMap<String, Row>>;

fn table_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/regression.toml")
}

/// The Color Names table, read once for every run.
fn colornames() -> Arc<ColorNames> {
    static TABLE: OnceLock<Arc<ColorNames>> = OnceLock::new();
    TABLE
        .get_or_init(|| resources::colornames(None).expect("Color Names table"))
        .clone()
}

struct PresetRun {
    seqs: Vec<Sequence>,
    /// The shared runs, one per sequence.
    runs: Vec<Arc<Run>>,
    scores: Vec<Score>,
}

/// The preset's run on `seq`, made once: several tests score the same
/// presets on the same sequences, and a run takes seconds. A test asking
/// for a run another one is making waits for it.
fn run(name: &str, seq: &Sequence) -> Arc<Run> {
    type Runs = BTreeMap<(String, PathBuf), Arc<OnceLock<Arc<Run>>>>;
    static RUNS: Mutex<Runs> = Mutex::new(BTreeMap::new());
    let key = (name.to_owned(), seq.dir.clone());
    let cell = RUNS.lock().unwrap().entry(key).or_default().clone();
    cell.get_or_init(|| {
        let params = presets::load(name, &[]).unwrap();
        Arc::new(run_sequence(&params, colornames(), seq, |_| {}).unwrap())
    })
    .clone()
}

/// The preset's run on the dev sequences; `None` without the data.
fn run_preset(name: &str) -> Option<PresetRun> {
    let seqs = ibri_dataset::discover(&ibri_dataset::dev_data("sequences")?).unwrap();
    let runs: Vec<Arc<Run>> = seqs.iter().map(|seq| run(name, seq)).collect();
    let scores = runs
        .iter()
        .zip(&seqs)
        .map(|(r, seq)| r.score(&seq.groundtruth))
        .collect();
    Some(PresetRun { seqs, runs, scores })
}

fn reference(kind: &str, seq: &str) -> Vec<Option<Rect>> {
    ibri_dataset::read_results(
        &ibri_dataset::data_root().join(format!("reference/{kind}/{seq}.txt")),
    )
    .unwrap()
}

/// Checks (or with IBRI_BLESS=1 records) the preset's rows of the table.
fn check_table(preset: &str, run: &PresetRun, reference_kind: Option<&str>) {
    let measured: BTreeMap<String, Row> = run
        .seqs
        .iter()
        .enumerate()
        .map(|(i, seq)| {
            let reference_iou =
                reference_kind.map(|k| mean_iou(&run.runs[i].boxes, &reference(k, &seq.name)));
            (
                seq.name.clone(),
                Row {
                    precision: run.scores[i].precision,
                    auc: run.scores[i].auc,
                    reference_iou,
                },
            )
        })
        .collect();
    for (seq, row) in &measured {
        eprintln!(
            "{preset} {seq}: precision {:.3} AUC {:.3} reference IoU {:?}",
            row.precision, row.auc, row.reference_iou
        );
    }
    if std::env::var_os("IBRI_BLESS").is_some() {
        bless(preset, measured);
        return;
    }
    let text = std::fs::read_to_string(table_path()).expect("regression table");
    let table: Table = toml::from_str(&text).expect("valid table");
    let expected = table
        .get(preset)
        .unwrap_or_else(|| panic!("no rows for {preset} in the table"));
    assert_eq!(
        expected.keys().collect::<Vec<_>>(),
        measured.keys().collect::<Vec<_>>(),
        "{preset}: sequences"
    );
    for (seq, want) in expected {
        let got = &measured[seq];
        assert!(
            (got.precision - want.precision).abs() <= SCORE_TOLERANCE,
            "{preset} {seq}: precision {} vs {}",
            got.precision,
            want.precision
        );
        assert!(
            (got.auc - want.auc).abs() <= SCORE_TOLERANCE,
            "{preset} {seq}: AUC {} vs {}",
            got.auc,
            want.auc
        );
        if let (Some(g), Some(w)) = (got.reference_iou, want.reference_iou) {
            assert!(
                g >= w - IOU_TOLERANCE,
                "{preset} {seq}: IoU against the reference fell to {g} (table {w})"
            );
        }
    }
}

fn bless(preset: &str, rows: BTreeMap<String, Row>) {
    // Tests run in parallel: serialise the read-modify-write.
    static LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _guard = LOCK.lock().unwrap();
    let mut table: Table = std::fs::read_to_string(table_path())
        .ok()
        .and_then(|t| toml::from_str(&t).ok())
        .unwrap_or_default();
    let rounded = rows
        .into_iter()
        .map(|(k, r)| {
            let round = |v: f64| (v * 1e4).round() / 1e4;
            (
                k,
                Row {
                    precision: round(r.precision),
                    auc: round(r.auc),
                    reference_iou: r.reference_iou.map(round),
                },
            )
        })
        .collect();
    table.insert(preset.into(), rounded);
    let header = "# Precision at 20 px and success AUC of every preset on the dev sequences,\n\
                  # and the mean IoU against the reference trajectory where there is one.\n\
                  # Checked by tests/sequences.rs; regenerate with IBRI_BLESS=1 cargo test --test sequences.\n\n";
    std::fs::write(
        table_path(),
        format!("{header}{}", toml::to_string(&table).unwrap()),
    )
    .unwrap();
}

#[test]
fn ibri_reference_agrees_with_the_authors_code() {
    let Some(run) = run_preset("ibri-reference") else {
        return;
    };
    let mut close = 0;
    let mut ref_scores = Vec::new();
    for (i, seq) in run.seqs.iter().enumerate() {
        let theirs = reference("IBRI-reference", &seq.name);
        let iou = mean_iou(&run.runs[i].boxes, &theirs);
        eprintln!("{}: mean IoU with the authors' code {iou:.3}", seq.name);
        close += (iou >= 0.9) as usize;
        ref_scores.push(Score::new(&seq.groundtruth, &theirs));
    }
    assert!(close >= 6, "mean IoU >= 0.9 on only {close} of 7 sequences");
    let (ours, theirs) = (
        Score::combine(&run.scores, false),
        Score::combine(&ref_scores, false),
    );
    assert!(
        (ours.precision - theirs.precision).abs() <= 0.01,
        "precision {} vs {}",
        ours.precision,
        theirs.precision
    );
    assert!(
        (ours.auc - theirs.auc).abs() <= 0.01,
        "AUC {} vs {}",
        ours.auc,
        theirs.auc
    );
    check_table("ibri-reference", &run, Some("IBRI-reference"));
}

#[test]
fn arcf_agrees_with_the_original_arcf_results() {
    if let Some(run) = run_preset("arcf") {
        check_table("arcf", &run, Some("ARCF"));
    }
}

/// `autotrack` follows the original AutoTrack code's boxes: mean IoU 0.9 or
/// more on most dev sequences. The others part at one frame and then track
/// on their own: Gull2 at a near tie of two scale bins, car14 one pixel
/// apart on frame 40 (not yet explained); docs/autotrack.md.
#[test]
fn autotrack_agrees_with_the_original_autotrack_results() {
    let Some(run) = run_preset("autotrack") else {
        return;
    };
    check_table("autotrack", &run, Some("AutoTrack"));
    let agreeing = run
        .seqs
        .iter()
        .zip(&run.runs)
        .filter(|(seq, r)| mean_iou(&r.boxes, &reference("AutoTrack", &seq.name)) >= 0.9)
        .count();
    assert!(
        2 * agreeing > run.seqs.len(),
        "{agreeing} of {} sequences agree",
        run.seqs.len()
    );
}

/// Besides its table: the default reports a target lost only where its
/// box is off it (a loss detector firing on a visible target it still
/// tracks is the failure a user sees first).
#[test]
fn ibri_fused_holds_its_scores_and_never_reports_a_tracked_target_lost() {
    let Some(run) = run_preset("ibri-fused") else {
        return;
    };
    check_table("ibri-fused", &run, None);
    for (seq, r) in run.seqs.iter().zip(&run.runs) {
        let flags = r.loss_flags(&seq.groundtruth);
        assert_eq!(flags.false_lost, 0.0, "{}: {flags:?}", seq.name);
    }
}

#[test]
fn ibri_paper_preset_holds_its_scores() {
    if let Some(run) = run_preset("ibri") {
        check_table("ibri", &run, None);
    }
}

#[test]
fn ibri_without_bucketing_holds_its_scores() {
    if let Some(run) = run_preset("ibri-no-da") {
        check_table("ibri-no-da", &run, None);
    }
}

#[test]
fn ibri_shape_holds_its_scores() {
    if let Some(run) = run_preset("ibri-shape") {
        check_table("ibri-shape", &run, None);
    }
}

#[test]
fn ibri_redetect_holds_its_scores_and_flags_the_hidden_frames() {
    let Some(run) = run_preset("ibri-redetect") else {
        return;
    };
    check_table("ibri-redetect", &run, None);
    for (i, seq) in run.seqs.iter().enumerate() {
        let flags = run.runs[i].loss_flags(&seq.groundtruth);
        eprintln!("ibri-redetect {}: {flags:?}", seq.name);
        if let Some(flagged) = flags.absent_flagged {
            assert!(
                flagged >= 0.8,
                "{}: only {flagged:.2} of the absent frames flagged",
                seq.name
            );
        }
    }
}

/// The dev and calibration sequences together; `None` without the data.
fn all_sequences() -> Option<Vec<Sequence>> {
    let mut seqs = ibri_dataset::discover(&ibri_dataset::dev_data("sequences")?).unwrap();
    seqs.extend(ibri_dataset::discover(&ibri_dataset::dev_data("calibration")?).unwrap());
    Some(seqs)
}

/// The preset's scores on each of `seqs`.
fn scores(name: &str, seqs: &[Sequence]) -> Vec<Score> {
    seqs.iter()
        .map(|seq| run(name, seq).score(&seq.groundtruth))
        .collect()
}

/// The default is what cross-validation supports, in two parts.
///
/// The IBRI it tracks with (its first expert): the choice between the
/// paper's tracking (`ibri-reference`) and loss handling (`ibri-redetect`)
/// is made by leave-one-sequence-out cross-validation over the dev and
/// calibration sequences; loss handling may be chosen only if, out of
/// fold, no held-out sequence scores more than 0.02 AUC or 0.05 precision
/// below `ibri-reference` and the overall AUC is not below it. The default
/// itself must meet the same bar.
///
/// The fusion: the default is the fused tracker, scoring better than each
/// of its experts alone, higher mean precision and AUC than each and no
/// sequence more than 0.05 AUC below the better of them. Its parameters
/// were chosen by that rule out of fold (`ibri tune --strides 1,2,3`,
/// docs/fusion.md); this holds the preset to it.
#[test]
fn the_default_is_what_cross_validation_supports() {
    let Some(seqs) = all_sequences() else {
        return;
    };
    let default = presets::Preset::default();
    let params = default.params();
    assert_eq!(params.algorithm, ibri_tracker::Algorithm::Fused);
    let candidates = ["ibri-reference", "ibri-redetect"];
    let cells: Vec<Vec<Score>> = candidates.iter().map(|c| scores(c, &seqs)).collect();
    let meets_the_bar = |got: &[&Score]| {
        let base = &cells[0];
        let per_sequence = got
            .iter()
            .zip(base)
            .all(|(g, b)| g.auc >= b.auc - 0.02 && g.precision >= b.precision - 0.05);
        // Both sums run over the same sequences: the means compare alike.
        per_sequence
            && got.iter().map(|g| g.auc).sum::<f64>() >= base.iter().map(|b| b.auc).sum::<f64>()
    };
    let auc: Vec<Vec<f64>> = cells
        .iter()
        .map(|row| row.iter().map(|c| c.auc).collect())
        .collect();
    let each: Vec<usize> = (0..seqs.len()).collect();
    let chosen = tune::leave_one_out(&auc, &each);
    let out_of_fold: Vec<&Score> = chosen
        .iter()
        .enumerate()
        .map(|(s, &c)| &cells[c][s])
        .collect();
    for (s, seq) in seqs.iter().enumerate() {
        eprintln!(
            "{}: {} out of fold {:.3}/{:.3}, ibri-reference {:.3}/{:.3}",
            seq.name,
            candidates[chosen[s]],
            out_of_fold[s].precision,
            out_of_fold[s].auc,
            cells[0][s].precision,
            cells[0][s].auc
        );
    }
    let supported = if meets_the_bar(&out_of_fold) {
        candidates[tune::best(&auc, &each, None)]
    } else {
        "ibri-reference"
    };
    assert_eq!(params.experts[0], supported);
    let fused = scores(default.name(), &seqs);
    assert!(meets_the_bar(&fused.iter().collect::<Vec<_>>()));

    // Each expert's scores alone.
    let alone: Vec<Vec<Score>> = params.experts.iter().map(|e| scores(e, &seqs)).collect();
    // Mean precision and AUC over the sequences.
    let means = |s: &[Score]| {
        let n = s.len() as f64;
        [
            s.iter().map(|c| c.precision).sum::<f64>() / n,
            s.iter().map(|c| c.auc).sum::<f64>() / n,
        ]
    };
    for (name, expert) in params.experts.iter().zip(&alone) {
        let (got, theirs) = (means(&fused), means(expert));
        assert!(
            got[0] > theirs[0] && got[1] > theirs[1],
            "mean precision / AUC: {} {got:.3?}, {name} {theirs:.3?}",
            default.name()
        );
    }
    for (s, seq) in seqs.iter().enumerate() {
        let better = alone.iter().map(|a| a[s].auc).fold(f64::MIN, f64::max);
        assert!(
            fused[s].auc >= better - 0.05,
            "{}: AUC {:.3} against the better expert's {better:.3}",
            seq.name,
            fused[s].auc
        );
    }
}
