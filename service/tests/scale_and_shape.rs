//! Scale and aspect estimation beyond the paper (preset `ibri-shape`) on a
//! synthetic target that grows to 3 times its size while its aspect ratio
//! doubles over 200 frames: the final box's width and height within 10 % of
//! the truth. The default preset, which keeps the first frame's aspect
//! ratio, is measured beside it and misses.

use ibri_service::eval::run::view;
use ibri_service::synth::{render, SynthConfig};
use ibri_tracker::presets;
use ibri_tracker::{Rect, Tracker};

/// The last frame's box and true box.
fn last_box(preset: &str, cfg: &SynthConfig) -> (Rect, Rect) {
    let scene = render(cfg);
    let params = presets::load(preset, &[]).unwrap();
    let first = view(&scene.frames[0]).unwrap();
    let mut t = Tracker::new(&params, &first, scene.truth[0].unwrap()).unwrap();
    let mut rect = scene.truth[0].unwrap();
    for img in &scene.frames[1..] {
        rect = t.update(&view(img).unwrap()).rect;
    }
    (rect, scene.truth.last().unwrap().unwrap())
}

/// Relative errors of the width and height.
fn size_errors(got: &Rect, truth: &Rect) -> (f64, f64) {
    (
        (got.width - truth.width).abs() / truth.width,
        (got.height - truth.height).abs() / truth.height,
    )
}

#[test]
fn follows_a_target_that_grows_3x_and_doubles_its_aspect_ratio() {
    let cfg = SynthConfig {
        frames: 200,
        growth: 3.0,
        aspect_change: 2.0,
        ..SynthConfig::default()
    };
    let (got, truth) = last_box("ibri-shape", &cfg);
    let (ew, eh) = size_errors(&got, &truth);
    eprintln!("ibri-shape: last box {got:?}, truth {truth:?}: width {ew:.3}, height {eh:.3} off");
    assert!(ew <= 0.10 && eh <= 0.10, "{got:?} vs {truth:?}");

    let (got, truth) = last_box(presets::Preset::default().name(), &cfg);
    let (ew, eh) = size_errors(&got, &truth);
    eprintln!(
        "{}: last box {got:?}: width {ew:.3}, height {eh:.3} off",
        presets::Preset::default().name()
    );
    assert!(
        ew > 0.10,
        "the default preset keeps the aspect ratio: {got:?}"
    );
}
