//! Loss detection and re-detection (`redetect`) on synthetic full
//! occlusions: a canopy fixed on the ground hides the target for 10, 30 or
//! 60 frames. With `redetect` the tracker reports the hidden frames lost,
//! holds a predicted box and finds the target again; the paper's behaviour
//! (`redetect=false`) is measured beside it. A second test adds the
//! look-alike in the next lane, which the search may take for the target.

use ibri_service::eval::centre_error;
use ibri_service::presets;
use ibri_service::synth::{render, SynthConfig};
use ibri_service::tracker::{Rect, TrackStatus, Tracker};

/// Frames hidden from this frame (0-based) on; the scene has 220 frames.
const OCCLUSION_START: usize = 90;
const FRAMES: usize = 220;

struct Outcome {
    /// Status and centre error (None while hidden) per frame after the first.
    frames: Vec<(TrackStatus, Option<f64>)>,
}

fn run(preset_overrides: &[&str], hidden: usize, distractor: bool) -> Outcome {
    let cfg = SynthConfig {
        frames: FRAMES,
        occlusion: Some((OCCLUSION_START, hidden)),
        distractor,
        ..SynthConfig::default()
    };
    let scene = render(&cfg);
    let sets: Vec<String> = preset_overrides.iter().map(|s| s.to_string()).collect();
    let params = presets::load("ibri-aerial", &sets).unwrap();
    let first = scene.frames[0].frame().unwrap();
    let init: Rect = scene.truth[0].unwrap();
    let mut t = Tracker::new(&params, None, &first, init).unwrap();
    let frames = scene.frames[1..]
        .iter()
        .zip(&scene.truth[1..])
        .map(|(img, truth)| {
            let e = t.update(&img.frame().unwrap());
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
        let o = run(&[], hidden, false);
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
        let paper = run(&["redetect=false"], hidden, false);
        let paper_found = fraction(&paper, end, on_target);
        eprintln!(
            "hidden {hidden}: redetect=false on target at the end {:.0} %",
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

#[test]
fn a_look_alike_in_the_next_lane_is_reported_not_hidden() {
    // With a look-alike nearby, re-detection may take it for the target
    // while the target is hidden (README "Lost and found" says so); the
    // frames are then not flagged, but the target is found again when it
    // comes out and the look-alike leaves the search.
    for hidden in [10, 30, 60] {
        let o = run(&[], hidden, true);
        let end = FRAMES - 21..FRAMES - 1;
        let flagged = fraction(&o, OCCLUSION_START - 1..OCCLUSION_START - 1 + hidden, |x| {
            x.0 != TrackStatus::Tracking
        });
        eprintln!(
            "with look-alike, hidden {hidden}: {:.0} % of hidden frames flagged",
            100.0 * flagged
        );
        assert_eq!(
            fraction(&o, end, on_target),
            1.0,
            "hidden {hidden}: not found again"
        );
    }
}
