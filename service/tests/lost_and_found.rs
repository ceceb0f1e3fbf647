//! Loss handling (`ibri-redetect`) on synthetic full occlusions: a canopy
//! fixed on the ground hides the target for 10, 30 or 60 frames. The
//! tracker reports the hidden frames lost, holds a predicted box and finds
//! the target again; the paper's tracking (`loss_handling=report`) is
//! measured beside it. (With the look-alike vehicle in the next lane the
//! search may take it for the target: docs/loss-detection.md.)

use ibri_service::eval::centre_error;
use ibri_service::eval::run::view;
use ibri_service::synth::{render, SynthConfig};
use ibri_tracker::presets;
use ibri_tracker::{Rect, TrackStatus, Tracker};

/// Frames hidden from this frame (0-based) on; the scene has 220 frames.
const OCCLUSION_START: usize = 90;
const FRAMES: usize = 220;

struct Outcome {
    /// Status and centre error (None while hidden) per frame after the first.
    frames: Vec<(TrackStatus, Option<f64>)>,
}

fn run(preset_overrides: &[&str], hidden: usize) -> Outcome {
    let cfg = SynthConfig {
        frames: FRAMES,
        occlusion: Some((OCCLUSION_START, hidden)),
        distractor: false,
        ..SynthConfig::default()
    };
    let scene = render(&cfg);
    let sets: Vec<String> = preset_overrides.iter().map(|s| s.to_string()).collect();
    let params = presets::load("ibri-redetect", &sets).unwrap();
    let first = view(&scene.frames[0]).unwrap();
    let init: Rect = scene.truth[0].unwrap();
    let mut t = Tracker::new(&params, &first, init).unwrap();
    let frames = scene.frames[1..]
        .iter()
        .zip(&scene.truth[1..])
        .map(|(img, truth)| {
            let e = t.update(&view(img).unwrap());
            // While lost the box is a prediction of the last size, never a made-up one.
            if e.status == TrackStatus::Lost {
                assert!(
                    e.rect.is_finite() && e.rect.width >= 0.5 * init.width,
                    "{e:?}"
                );
            }
            (e.status, truth.map(|g| centre_error(&g, &e.rect)))
        })
        .collect();
    Outcome { frames }
}

/// Fraction of `frames[range]` for which `f` holds.
fn fraction(
    o: &Outcome,
    range: std::ops::Range<usize>,
    f: impl Fn(&(TrackStatus, Option<f64>)) -> bool,
) -> f64 {
    let part = &o.frames[range];
    part.iter().filter(|x| f(x)).count() as f64 / part.len() as f64
}

fn on_target(x: &(TrackStatus, Option<f64>)) -> bool {
    x.0 == TrackStatus::Tracking && x.1.is_some_and(|e| e <= 10.0)
}

#[test]
fn recovers_after_full_occlusions_of_10_30_and_60_frames() {
    // `frames[i]` is frame i + 1 (0-based), the first update.
    let hidden_range = |len: usize| OCCLUSION_START - 1..OCCLUSION_START - 1 + len;
    for hidden in [10, 30, 60] {
        let o = run(&[], hidden);
        let flagged = fraction(&o, hidden_range(hidden), |x| x.0 != TrackStatus::Tracking);
        let lost_before = fraction(&o, 0..70, |x| x.0 == TrackStatus::Lost);
        let end = FRAMES - 21..FRAMES - 1;
        let found = fraction(&o, end.clone(), on_target);
        eprintln!(
            "hidden {hidden}: {:.0} % of hidden frames flagged, {:.0} % lost before, on target at the end {:.0} %",
            100.0 * flagged,
            100.0 * lost_before,
            100.0 * found
        );
        assert!(
            flagged >= 0.95,
            "hidden {hidden}: only {flagged:.2} of the hidden frames flagged"
        );
        assert_eq!(
            lost_before, 0.0,
            "hidden {hidden}: lost while plainly visible"
        );
        assert_eq!(found, 1.0, "hidden {hidden}: not found again");
        // The paper's behaviour learns the canopy and does not come back.
        let paper = run(&["loss_handling=report"], hidden);
        let paper_found = fraction(&paper, end, on_target);
        eprintln!(
            "hidden {hidden}: loss_handling=report on target at the end {:.0} %",
            100.0 * paper_found
        );
        if hidden >= 30 {
            assert!(
                paper_found < 0.5,
                "hidden {hidden}: the paper's tracker recovered too"
            );
        }
    }
}
