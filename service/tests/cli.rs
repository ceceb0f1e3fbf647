//! The `ibri` binary end to end: synth -> track -> eval, presets, and the
//! errors a user sees for bad input.

use std::path::Path;
use std::process::{Command, Output};

fn ibri(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_ibri"));
    cmd.args(args).env_remove("IBRI_COLORNAMES");
    for (k, v) in env {
        cmd.env(k, v);
    }
    cmd.output().expect("run ibri")
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// `ibri eval` of the `(NAME, DIR)` results on the sequences under `root`,
/// with `extra` options, its report written to `json`.
fn eval(root: &Path, results: &[(&str, &Path)], extra: &[&str], json: &Path) -> Output {
    let mut args = vec![
        "eval".to_string(),
        "--sequences".into(),
        root.display().to_string(),
    ];
    for (name, dir) in results {
        args.extend(["--results".into(), format!("{name}={}", dir.display())]);
    }
    args.extend(extra.iter().map(|s| s.to_string()));
    args.extend(["--json".into(), json.display().to_string()]);
    ibri(&args.iter().map(String::as_str).collect::<Vec<_>>(), &[])
}

/// `ibri track` of the sequences under `root`, results into `out`.
fn track(root: &Path, out: &Path) -> Output {
    let args = [
        "track",
        root.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    ibri(&args, &[])
}

/// Asserts that `o`'s output says `what`.
fn assert_says(o: &Output, what: &str) {
    let t = text(o);
    assert!(t.contains(what), "{what:?} missing from: {t}");
}

fn read_json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Three synthetic scenes `a`, `b`, `c` under `root`, of these seeds.
fn synth_scenes(root: &Path, seeds: [&str; 3], frames: &str) {
    for (name, seed) in ["a", "b", "c"].into_iter().zip(seeds) {
        let seq = root.join(name);
        let o = ibri(
            &[
                "synth",
                seq.to_str().unwrap(),
                "--frames",
                frames,
                "--seed",
                seed,
            ],
            &[],
        );
        assert!(o.status.success(), "{}", text(&o));
    }
}

#[test]
fn track_runs_a_sequence_backwards_at_a_stride() {
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("walk");
    let o = ibri(&["synth", seq.to_str().unwrap(), "--frames", "9"], &[]);
    assert!(o.status.success(), "{}", text(&o));
    let out = dir.path().join("results");
    let track = |stride: &str| {
        let args = [
            "track",
            seq.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ];
        ibri(&[&args[..], &["--stride", stride]].concat(), &[])
    };
    let o = track("-2");
    assert!(o.status.success(), "{}", text(&o));
    let row = String::from_utf8_lossy(&o.stdout)
        .lines()
        .find(|l| l.starts_with("walk@-2"))
        .map(str::to_string)
        .unwrap_or_else(|| panic!("no walk@-2 row: {}", text(&o)));
    assert_eq!(row.split_whitespace().nth(1), Some("5"), "{row}");
    // Frames 9, 7, 5, 3, 1: the run starts from the last box.
    let results = std::fs::read_to_string(out.join("walk@-2.txt")).unwrap();
    let truth = std::fs::read_to_string(seq.join("groundtruth.txt")).unwrap();
    assert_eq!(results.lines().count(), 5);
    let numbers =
        |line: &str| -> Vec<f64> { line.split(',').map(|v| v.parse().unwrap()).collect() };
    let (first, last) = (
        results.lines().next().unwrap(),
        truth.lines().last().unwrap(),
    );
    assert_eq!(numbers(first), numbers(last));
    // `ibri eval --stride` scores that result file as `track` did.
    assert_eval_scores_as_track(dir.path(), &out, &["--stride", "-2"], &row);
    let o = track("0");
    assert!(!o.status.success());
    assert!(text(&o).contains("--stride"), "{}", text(&o));
}

#[test]
fn track_and_eval_run_a_colour_sequence_in_gray() {
    // A real colour sequence: the tracker takes a frame whose channels are
    // equal (the synthetic scenes') for gray anyway.
    let Some(root) = ibri_dataset::dev_data("sequences") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("S0601");
    std::os::unix::fs::symlink(root.join("S0601"), &seq).unwrap();
    let out = dir.path().join("results");
    let track = |extra: &[&str]| {
        let args = [
            "track",
            seq.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ];
        ibri(&[&args[..], extra].concat(), &[])
    };
    let o = track(&["--stride", "2"]);
    assert!(o.status.success(), "{}", text(&o));
    let o = track(&["--gray", "--stride", "2"]);
    assert!(o.status.success(), "{}", text(&o));
    let row = String::from_utf8_lossy(&o.stdout)
        .lines()
        .find(|l| l.starts_with("S0601~gray@2 "))
        .map(str::to_string)
        .unwrap_or_else(|| panic!("no S0601~gray@2 row: {}", text(&o)));
    // Without Color Names and with one channel's gradients the boxes are
    // not those of the colour run at the same stride.
    let colour = std::fs::read_to_string(out.join("S0601@2.txt")).unwrap();
    let gray = std::fs::read_to_string(out.join("S0601~gray@2.txt")).unwrap();
    assert_eq!((gray.lines().count(), colour.lines().count()), (41, 41));
    assert_ne!(gray, colour);
    // `ibri eval --gray` scores that result file as `track` did.
    assert_eval_scores_as_track(dir.path(), &out, &["--gray", "--stride", "2"], &row);
}

/// `ibri eval` of the result files in `out`, the runs of the sequences
/// under `sequences` chosen by `runs`, gives the precision and AUC of
/// `track`'s table row `row`.
fn assert_eval_scores_as_track(sequences: &Path, out: &Path, runs: &[&str], row: &str) {
    let results = format!("t={}", out.display());
    let args = [
        "eval",
        "--sequences",
        sequences.to_str().unwrap(),
        "--results",
        &results,
    ];
    let o = ibri(&[&args[..], runs].concat(), &[]);
    assert!(o.status.success(), "{}", text(&o));
    let scored = String::from_utf8_lossy(&o.stdout)
        .lines()
        .find_map(|l| l.strip_prefix("t ").map(str::to_string))
        .unwrap_or_else(|| panic!("no score row: {}", text(&o)));
    let tracked: Vec<&str> = row.split_whitespace().skip(3).take(2).collect();
    assert_eq!(
        scored.split_whitespace().next(),
        Some(tracked.join("/").as_str()),
        "{row}"
    );
}

#[test]
fn synth_track_eval_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("scenes/synthetic");
    let o = ibri(
        &[
            "synth",
            seq.to_str().unwrap(),
            "--frames",
            "40",
            "--seed",
            "3",
        ],
        &[],
    );
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(std::fs::read_dir(seq.join("img")).unwrap().count(), 40);

    let out = dir.path().join("results");
    let o = ibri(
        &[
            "track",
            dir.path().join("scenes").to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        &[],
    );
    assert!(o.status.success(), "{}", text(&o));
    let line = String::from_utf8_lossy(&o.stdout)
        .lines()
        .find(|l| l.starts_with("synthetic"))
        .unwrap()
        .to_string();
    let cols: Vec<&str> = line.split_whitespace().collect();
    assert_eq!(cols[1], "40");
    let precision: f64 = cols[3].parse().unwrap();
    assert!(precision > 0.9, "synthetic precision {precision}: {line}");
    let results = std::fs::read_to_string(out.join("synthetic.txt")).unwrap();
    assert_eq!(results.lines().count(), 40);

    // The ground truth as a second tracker's results, to compare with.
    let truth = dir.path().join("truth");
    std::fs::create_dir(&truth).unwrap();
    std::fs::copy(seq.join("groundtruth.txt"), truth.join("synthetic.txt")).unwrap();
    let json = dir.path().join("eval.json");
    let scenes = dir.path().join("scenes");
    let eval = |agreement: &str| {
        let results = [("mine", out.as_path()), ("truth", truth.as_path())];
        eval(&scenes, &results, &["--agreement", agreement], &json)
    };
    let o = eval("truth");
    assert!(o.status.success(), "{}", text(&o));
    let report = read_json(&json);
    let p = report["mine"]["overall"]["precision"].as_f64().unwrap();
    assert!(
        (p - precision).abs() < 1e-3,
        "eval {p} vs track {precision}"
    );
    // Frame 1 is the initial box, so the boxes part later if at all.
    let agreement = &report["mine"]["agreement"]["synthetic"];
    assert!(agreement["mean_iou"].as_f64().unwrap() > 0.5, "{agreement}");
    assert_ne!(
        agreement["first_difference"].as_u64(),
        Some(1),
        "{agreement}"
    );
    assert!(report["truth"].get("agreement").is_none());
    let o = eval("nobody");
    assert!(!o.status.success());
    assert!(text(&o).contains("--agreement nobody"), "{}", text(&o));
}

#[test]
fn eval_plot_needs_a_font_and_draws_when_there_is_one() {
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("s/a");
    assert!(
        ibri(&["synth", seq.to_str().unwrap(), "--frames", "5"], &[])
            .status
            .success()
    );
    // The ground truth itself as a result folder.
    let res = dir.path().join("r");
    std::fs::create_dir_all(&res).unwrap();
    std::fs::copy(seq.join("groundtruth.txt"), res.join("a.txt")).unwrap();
    let png = dir.path().join("plot.png");
    let root = dir.path().join("s");
    let results = format!("truth={}", res.display());
    let args = [
        "eval",
        "--sequences",
        root.to_str().unwrap(),
        "--results",
        &results,
        "--plot",
        png.to_str().unwrap(),
    ];
    let o = ibri(&args, &[]);
    let font = Path::new("/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf").exists();
    if font {
        assert!(o.status.success(), "{}", text(&o));
        let bytes = std::fs::read(&png).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        assert!(
            text(&o).contains("1.000/0.952"),
            "a perfect tracker: {}",
            text(&o)
        );
    }
    let o = ibri(&args, &[("IBRI_FONT", "/nonexistent.ttf")]);
    if !font {
        assert!(
            !o.status.success() && text(&o).contains("IBRI_FONT"),
            "{}",
            text(&o)
        );
    }
}

#[test]
fn colour_frames_use_the_built_in_table_and_a_bad_override_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("rgb");
    let seq = seq.to_str().unwrap();
    let o = ibri(&["synth", seq, "--frames", "5", "--rgb"], &[]);
    assert!(o.status.success(), "{}", text(&o));
    let out = dir.path().join("out");
    let out = out.to_str().unwrap();
    let o = ibri(&["track", seq, "--out", out], &[]);
    assert!(o.status.success(), "{}", text(&o));
    let o = ibri(
        &[
            "track",
            seq,
            "--out",
            out,
            "--colornames",
            "/nonexistent.bin",
        ],
        &[],
    );
    assert!(
        !o.status.success() && text(&o).contains("/nonexistent.bin"),
        "{}",
        text(&o)
    );
    let o = ibri(
        &["track", seq, "--out", out],
        &[("IBRI_COLORNAMES", "/elsewhere.bin")],
    );
    assert!(
        !o.status.success() && text(&o).contains("/elsewhere.bin"),
        "{}",
        text(&o)
    );
}

#[test]
fn bad_presets_and_overrides_are_explained() {
    let o = ibri(&["presets"], &[]);
    assert!(o.status.success());
    let t = text(&o);
    for name in [
        "# preset: ibri-reference\n",
        "ibri-redetect",
        "# preset: ibri\n",
        "ibri-no-da",
        "ibri-shape",
        "arcf",
        "autotrack",
        "ibri-fused (default)\n# A fused tracker: the fields it reads",
    ] {
        assert!(t.contains(name), "{name} missing from: {t}");
    }
    assert_eq!(t.matches("# A fused tracker").count(), 1, "{t}");
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("a");
    assert!(
        ibri(&["synth", seq.to_str().unwrap(), "--frames", "3"], &[])
            .status
            .success()
    );
    let s = seq.to_str().unwrap();
    let o = ibri(&["track", s, "--preset", "nope"], &[]);
    assert!(!o.status.success() && text(&o).contains("unknown preset 'nope'"));
    let o = ibri(&["track", s, "--set", "admm_lambdaa=1"], &[]);
    assert!(!o.status.success() && text(&o).contains("unknown parameter"));
    // Each cause once: a message that holds its cause does not chain it too.
    let missing = dir.path().join("missing");
    for args in [
        vec!["track", missing.to_str().unwrap()],
        vec!["track", s, "--preset", "missing.toml"],
    ] {
        let o = ibri(&args, &[]);
        let t = text(&o);
        assert!(!o.status.success() && t.contains("missing"), "{t}");
        assert_eq!(t.matches("No such file").count(), 1, "{t}");
    }
}

#[test]
fn bench_prints_per_stage_figures_as_json() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("scenes");
    synth_scenes(&root, ["1", "2", "3"], "12");
    // The paper's behaviour learns on every frame, so every stage runs (the
    // 12-frame scene moves too fast for a loss-handling preset to stay sure
    // of it).
    let o = ibri(
        &[
            "bench",
            root.to_str().unwrap(),
            "--json",
            "--preset",
            "ibri-reference",
            "--rounds",
            "2",
        ],
        &[],
    );
    assert!(o.status.success(), "{}", text(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("one JSON object");
    assert_eq!(v["rounds"], 2);
    let host = v["host"].as_str().unwrap();
    assert!(host.ends_with(" CPU") || host.ends_with(" CPUs"), "{host}");
    assert!(
        ["baseline", "avx2", "avx512"].contains(&v["vector_code"].as_str().unwrap()),
        "{v}"
    );
    let seqs = v["sequences"].as_object().unwrap();
    assert_eq!(seqs.len(), 3);
    let mut fps: Vec<f64> = seqs
        .values()
        .map(|s| {
            assert_eq!(s["updates"], 11);
            for stage in ["features", "fft", "detection", "scale", "training"] {
                assert!(
                    s["stages_ms"][stage].as_f64().unwrap() > 0.0,
                    "{stage}: {s}"
                );
            }
            s["fps"].as_f64().unwrap()
        })
        .collect();
    fps.sort_by(f64::total_cmp);
    assert_eq!(v["median_fps"].as_f64().unwrap(), fps[1]);
    // Backwards at stride 2: frames 12, 10, ..., 2 of each scene.
    let o = ibri(
        &["bench", root.to_str().unwrap(), "--json", "--stride", "-2"],
        &[],
    );
    assert!(o.status.success(), "{}", text(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("one JSON object");
    let seqs = v["sequences"].as_object().unwrap();
    assert_eq!(seqs.keys().collect::<Vec<_>>(), ["a@-2", "b@-2", "c@-2"]);
    assert!(seqs.values().all(|s| s["updates"] == 5), "{v}");
    // No run at all is not a benchmark.
    let o = ibri(&["bench", root.to_str().unwrap(), "--rounds", "0"], &[]);
    assert!(!o.status.success());
    assert!(text(&o).contains("--rounds"), "{}", text(&o));
    // Not a sequence: a clear error, no output.
    let o = ibri(
        &["bench", dir.path().join("missing").to_str().unwrap()],
        &[],
    );
    assert!(!o.status.success());
    assert!(text(&o).contains("missing"), "{}", text(&o));
}

#[test]
fn tune_holds_out_every_stride_of_a_sequence_together() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("scenes");
    synth_scenes(&root, ["4", "5", "6"], "16");
    let json = dir.path().join("tune.json");
    let root = root.to_str().unwrap();
    let tune = |runs: &[&str]| {
        let args = [
            "tune",
            root,
            // A single tracker, whose candidates score differently.
            "--preset",
            "ibri-reference",
            "--grid",
            "admm_iterations=1,2",
            "--json",
            json.to_str().unwrap(),
        ];
        ibri(&[&args[..], runs].concat(), &[])
    };
    // Stride -2: every second frame, backwards from the last; and each
    // scene's frames in gray, a run of the same folder as well.
    let runs: [(&[&str], [&str; 6]); 2] = [
        (
            &["--strides", "1,-2"],
            ["a", "a@-2", "b", "b@-2", "c", "c@-2"],
        ),
        (&["--gray"], ["a", "a~gray", "b", "b~gray", "c", "c~gray"]),
    ];
    for (extra, expected) in runs {
        let o = tune(extra);
        assert!(o.status.success(), "{}", text(&o));
        let v = read_json(&json);
        let names: Vec<&str> = v["sequences"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s.as_str().unwrap())
            .collect();
        assert_eq!(names, expected);
        // Each column's choice is the best candidate on the other
        // sequences' columns, both runs of its own folder left out.
        let auc = |c: usize, s: usize| v["cells"][c][s]["auc"].as_f64().unwrap();
        let candidates = v["candidates"].as_array().unwrap();
        let folds = v["folds"].as_array().unwrap();
        for (s, fold) in folds.iter().enumerate() {
            let others = |c: usize| {
                (0..6)
                    .filter(|t| t / 2 != s / 2)
                    .map(|t| auc(c, t))
                    .sum::<f64>()
            };
            let want = if others(1) > others(0) { 1 } else { 0 };
            assert_eq!(fold["chosen"], candidates[want], "{}", names[s]);
            assert_eq!(fold["out_of_fold"]["auc"].as_f64().unwrap(), auc(want, s));
        }
        // The in-sample table lists every candidate, best mean first.
        let mean = |c: usize| (0..6).map(|t| auc(c, t)).sum::<f64>() / 6.0;
        let stdout = String::from_utf8_lossy(&o.stdout);
        let table: Vec<&str> = stdout
            .lines()
            .skip_while(|l| !l.starts_with("in sample"))
            .skip(1)
            .take(2)
            .collect();
        let best = if mean(1) > mean(0) { 1 } else { 0 };
        for (line, c) in table.iter().zip([best, 1 - best]) {
            let want = format!("{:.4}", mean(c));
            assert!(line.trim_start().starts_with(&want), "{line}: {want}");
            assert!(line.ends_with(candidates[c].as_array().unwrap()[0].as_str().unwrap()));
        }
        if expected[1] == "a@-2" {
            let stride2 = &v["by_stride"][1];
            assert_eq!(stride2["stride"], -2);
            let mean2 = [1, 3, 5]
                .iter()
                .map(|&s| folds[s]["out_of_fold"]["auc"].as_f64().unwrap())
                .sum::<f64>()
                / 3.0;
            assert!((stride2["out_of_fold"][1].as_f64().unwrap() - mean2).abs() < 1e-12);
        }
    }
    // Bad strides are refused before any run.
    for bad in ["0", "2,2"] {
        let o = tune(&["--strides", bad]);
        assert!(!o.status.success());
        assert!(text(&o).contains("--strides"), "{}", text(&o));
    }
}

#[test]
fn eval_leaves_out_sequences_a_results_folder_lacks() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("scenes");
    synth_scenes(&root, ["7", "8", "9"], "6");
    // The ground truth as two trackers' results, one of them without b.
    let (all, some, none) = (
        dir.path().join("all"),
        dir.path().join("some"),
        dir.path().join("none"),
    );
    for (folder, names) in [
        (&all, &["a", "b", "c"][..]),
        (&some, &["a", "c"]),
        (&none, &[]),
    ] {
        std::fs::create_dir(folder).unwrap();
        for n in names {
            let truth = root.join(n).join("groundtruth.txt");
            std::fs::copy(truth, folder.join(format!("{n}.txt"))).unwrap();
        }
    }
    let json = dir.path().join("eval.json");
    let eval = |second: &Path| eval(&root, &[("all", &all), ("other", second)], &[], &json);
    let o = eval(&some);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("b (none from other)"), "{}", text(&o));
    let report = read_json(&json);
    for name in ["all", "other"] {
        let seqs: Vec<&String> = report[name]["sequences"]
            .as_object()
            .unwrap()
            .keys()
            .collect();
        assert_eq!(seqs, ["a", "c"], "{name}");
        let precision = report[name]["overall"]["precision"].as_f64();
        assert_eq!(precision, Some(1.0), "{name}");
    }
    let o = eval(&none);
    assert!(!o.status.success());
    assert!(text(&o).contains("no sequence"), "{}", text(&o));
}

#[test]
fn a_sequence_that_fails_costs_only_itself() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("scenes");
    synth_scenes(&root, ["4", "5", "6"], "8");
    let frames = ibri_dataset::Sequence::open(&root.join("b"))
        .unwrap()
        .frames;
    std::fs::write(&frames[4], b"not an image").unwrap();
    let out = dir.path().join("results");
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("b.txt"), "1,1,1,1\n").unwrap();

    let o = track(&root, &out);
    assert!(!o.status.success(), "{}", text(&o));
    assert_says(&o, &frames[4].display().to_string());
    assert_says(&o, "1 of 3 sequences failed, without result files: b");
    for name in ["a", "c"] {
        let results = std::fs::read_to_string(out.join(format!("{name}.txt"))).unwrap();
        assert_eq!(results.lines().count(), 8, "{name}");
    }
    assert!(!out.join("b.txt").exists(), "the stale result file is left");
}

/// The fused default on S0601 with the vector code capped at each set
/// (`IBRI_MAX_ISA`): the AVX-512 and AVX2 copies give the same boxes to the
/// bit, the baseline (no fused multiply-adds) the same up to rounding. A
/// CPU without a set runs the next narrower one, so there the comparison
/// is of a copy with itself; a bad cap is refused.
#[test]
fn every_vector_copy_tracks_the_same_boxes() {
    let Some(root) = ibri_dataset::dev_data("sequences") else {
        return;
    };
    let seq = root.join("S0601");
    let dir = tempfile::tempdir().unwrap();
    // The result file of a run capped at `isa`.
    let results = |isa: &str| {
        let out = dir.path().join(isa);
        let args = [
            "track",
            seq.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ];
        let o = ibri(&args, &[("IBRI_MAX_ISA", isa)]);
        assert!(o.status.success(), "{}", text(&o));
        out.join("S0601.txt")
    };
    let (wide, avx2) = (results("avx512"), results("avx2"));
    let read = |path| std::fs::read_to_string(path).unwrap();
    assert_eq!(read(&wide), read(&avx2));
    let avx2 = ibri_dataset::read_results(&avx2).unwrap();
    let baseline = ibri_dataset::read_results(&results("baseline")).unwrap();
    assert_eq!((avx2.len(), baseline.len()), (82, 82));
    for (a, b) in avx2.iter().zip(&baseline) {
        let (a, b) = (a.unwrap(), b.unwrap());
        let apart = [a.x - b.x, a.y - b.y, a.width - b.width, a.height - b.height]
            .map(f64::abs)
            .into_iter()
            .fold(0.0, f64::max);
        assert!(apart < 1e-3, "{a:?} against {b:?}");
    }
    let o = ibri(&["presets"], &[("IBRI_MAX_ISA", "sse9")]);
    assert!(!o.status.success());
    assert_says(
        &o,
        "IBRI_MAX_ISA=sse9: expected one of baseline, avx2, avx512",
    );
}

#[test]
fn a_jpeg_frame_cut_short_is_tracked_with_a_warning() {
    let Some(root) = ibri_dataset::dev_data("sequences") else {
        return;
    };
    let source = ibri_dataset::Sequence::open(&root.join("S0601")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("cut");
    std::fs::create_dir_all(seq.join("img")).unwrap();
    for (k, frame) in source.frames[..6].iter().enumerate() {
        let mut bytes = std::fs::read(frame).unwrap();
        if k == 3 {
            bytes.truncate(bytes.len() / 2);
        }
        std::fs::write(seq.join("img").join(frame.file_name().unwrap()), bytes).unwrap();
    }
    let truth = std::fs::read_to_string(source.dir.join("groundtruth.txt")).unwrap();
    let truth: String = truth.lines().take(6).map(|l| format!("{l}\n")).collect();
    std::fs::write(seq.join("groundtruth.txt"), truth).unwrap();

    let out = dir.path().join("results");
    let o = track(&seq, &out);
    assert!(o.status.success(), "{}", text(&o));
    assert_says(
        &o,
        "warning: cut: frame(s) 4: the JPEG data ends early; its missing rows were decoded grey",
    );
    let results = std::fs::read_to_string(out.join("cut.txt")).unwrap();
    assert_eq!(results.lines().count(), 6);

    // A camera replaying it publishes that frame too, with the same warning.
    let instance = format!("clicut{}", std::process::id());
    let o = ibri(
        &[
            "camera",
            seq.to_str().unwrap(),
            "--instance",
            &instance,
            "--fps",
            "0",
            "--no-wait",
        ],
        &[],
    );
    assert!(o.status.success(), "{}", text(&o));
    assert_says(&o, "published 6 frames");
    assert_says(
        &o,
        "the JPEG data ends early; its missing rows were decoded grey",
    );
}
