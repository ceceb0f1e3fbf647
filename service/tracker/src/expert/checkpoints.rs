//! The numerical checkpoints of docs/algorithm.md (section 17 and
//! `ibri-checkpoints-S0601.json`) on the real S0601 sequence, within the
//! tolerances of 17.4.

use serde_json::Value;

use super::*;
use ibri_dataset::{self as dataset, images};

fn close(got: f64, want: f64, rel: f64, what: &str) {
    let tol = rel * want.abs().max(1e-12);
    assert!(
        (got - want).abs() <= tol,
        "{what}: got {got}, want {want} (tolerance {tol})"
    );
}

/// The checkpoint file beside the development data, if it is there.
fn json() -> Option<Value> {
    let path = dataset::dev_data("../docs/ibri-checkpoints-S0601.json")?;
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("checkpoint file {}: {e}", path.display()));
    Some(serde_json::from_str(&text).unwrap())
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap()
}

struct Run {
    seq: dataset::Sequence,
    tracker: Expert,
    /// Frame 1's feature maps, channels x n x n.
    features: Array3<f32>,
    first: images::Image,
}

fn start() -> Run {
    let seq = dataset::Sequence::open(&dataset::data_root().join("sequences/S0601"))
        .expect("the S0601 sequence beside the checkpoint file");
    let first = images::decode(&seq.frames[0]).unwrap();
    let params = crate::presets::load("ibri-reference", &[]).unwrap();
    let frame = Frame::packed(&first.data, first.width, first.height, first.format).unwrap();
    let mut cache = FeatureCache::default();
    let tracker = Expert::with_colornames(
        &params,
        ColorNames::builtin(),
        &frame,
        seq.initial_box(),
        &mut cache,
    )
    .unwrap();
    // Held since frame 1's training sample: nothing is computed.
    let (g, d) = (tracker.geometry, tracker.extractor.channels());
    let raw = (g.support as f64 * tracker.csf).round() as usize;
    let key = (round_pos(tracker.pos), raw);
    let maps = cache.get_or_compute(key, d * g.n * g.n, |_| panic!("not held"));
    let features = Array3::from_shape_vec((d, g.n, g.n), maps.to_vec()).unwrap();
    Run {
        seq,
        tracker,
        features,
        first,
    }
}

#[test]
fn decoded_frame_matches_the_checkpoint_decoder() {
    let Some(j) = json() else { return };
    let run = start();
    let img = &run.first;
    let sum: u64 = img.data.iter().map(|&v| v as u64).sum();
    assert_eq!(sum, j["image"]["byte_sum"].as_u64().unwrap());
    let px = |r: usize, c: usize| &img.data[(r * img.width + c) * 3..][..3];
    assert_eq!(px(136, 571), [159, 174, 193]);
}

#[test]
fn derived_quantities_and_frame_one() {
    let Some(j) = json() else { return };
    let Run {
        tracker: t,
        features,
        first,
        ..
    } = start();
    let g = t.geometry;
    let init = &j["init"];
    assert_eq!(t.pos, [137.0, 571.5]);
    close(t.csf, f(&init["csf"]), 1e-12, "csf");
    close(g.base[0], f(&init["base"][0]), 1e-12, "base rows");
    close(g.base[1], f(&init["base"][1]), 1e-12, "base cols");
    assert_eq!((g.support, g.n), (152, 38));
    assert_eq!(
        (
            t.interval().admm.crop().rows,
            t.interval().admm.crop().cols,
            t.interval().admm.crop().r0,
            t.interval().admm.crop().c0
        ),
        (8, 6, 15, 16)
    );
    close(t.scale.min_factor, f(&init["min_sf"]), 1e-12, "min_sf");
    close(t.scale.max_factor, f(&init["max_sf"]), 1e-9, "max_sf");

    // Resized training patch (spec 17.4).
    let sum: u64 = t.patch.iter().map(|&v| v as u64).sum();
    assert_eq!(sum, j["sample"]["resized_sum"].as_u64().unwrap());
    assert_eq!(&t.patch[..3], [141, 158, 168]);
    assert_eq!(&t.patch[(76 * 152 + 76) * 3..][..3], [127, 145, 162]);
    // Raw patch sum, read through the same index tables.
    let raw: u64 = (83..192usize)
        .flat_map(|r| (518..627usize).map(move |c| (r, c)))
        .map(|(r, c)| {
            first.data[(r * first.width + c) * 3..][..3]
                .iter()
                .map(|&v| v as u64)
                .sum::<u64>()
        })
        .sum();
    assert_eq!(raw, j["sample"]["raw_sum"].as_u64().unwrap());

    // Features.
    let feats = &j["features"];
    let plane = 38 * 38;
    let ch_sum = |a: usize, b: usize| {
        features.as_slice().unwrap()[a * plane..b * plane]
            .iter()
            .map(|&v| v as f64)
            .sum::<f64>()
    };
    close(ch_sum(0, 1), f(&feats["gray_sum"]), 1e-4, "gray sum");
    close(ch_sum(1, 32), f(&feats["hog_sum"]), 1e-4, "hog sum");
    close(ch_sum(32, 42), f(&feats["cn_sum"]), 1e-4, "cn sum");
    close(
        ch_sum(1, 19),
        f(&feats["hog_contrast_sensitive_sum"]),
        1e-4,
        "hog 0..17",
    );
    close(
        ch_sum(19, 28),
        f(&feats["hog_insensitive_sum"]),
        1e-4,
        "hog 18..26",
    );
    close(
        ch_sum(28, 32),
        f(&feats["hog_texture_sum"]),
        1e-4,
        "hog 27..30",
    );
    for (cell, (r, c)) in [("cell_19_19", (19, 19)), ("cell_0_0", (0, 0))] {
        for (ch, want) in feats[cell].as_object().unwrap() {
            let ch: usize = ch.parse().unwrap();
            let got = features[[ch, r, c]] as f64;
            assert!(
                (got - f(want)).abs() < 1e-4,
                "{cell} channel {ch}: {got} vs {want}"
            );
        }
    }

    // Windows, label, spectra.
    let w = &j["windows"];
    close(
        t.window.iter().map(|&v| v as f64).sum(),
        f(&w["cos_sum"]),
        1e-6,
        "cosine window sum",
    );
    close(t.yhat[[0, 0]].re as f64, f(&w["yf_00"]), 1e-6, "label DC");
    close(
        t.yhat[[19, 19]].re as f64,
        f(&w["yf_19_19"]),
        1e-5,
        "label Nyquist",
    );
    for (ch, want) in j["xlf"]["dc"].as_object().unwrap() {
        let ch: usize = ch.parse().unwrap();
        close(
            t.interval().model[[ch, 0, 0]].re as f64,
            f(&want[0]),
            1e-4,
            "X DC",
        );
    }
    let sxx: Vec<f64> = (0..plane)
        .map(|i| {
            (0..42)
                .map(|d| t.interval().model[[d, i / 38, i % 38]].norm_sqr() as f64)
                .sum()
        })
        .collect();
    close(sxx[0], f(&j["xlf"]["Sxx_00"]), 1e-4, "Sxx[0][0]");
    close(sxx.iter().sum(), f(&j["xlf"]["Sxx_sum"]), 1e-4, "Sxx sum");

    // Filter and frame-1 response (1e-3 relative).
    let fro: f64 = t
        .interval()
        .admm
        .q
        .iter()
        .map(|v| v.norm_sqr() as f64)
        .sum::<f64>()
        .sqrt();
    let fq = &j["filter_frame1"];
    close(fro, f(&fq["fro_norm"]), 1e-3, "filter norm");
    close(
        t.interval().admm.q[0].re as f64,
        f(&fq["q_000"][0]),
        1e-3,
        "Q[0][0][0]",
    );
    close(
        t.interval().admm.q[plane].re as f64,
        f(&fq["q_001"][0]),
        1e-3,
        "Q[0][0][1]",
    );
    let r = &j["response_frame1"];
    close(
        t.resp[[0, 0]] as f64,
        f(&r["max"]),
        1e-3,
        "frame-1 response peak",
    );
    close(
        t.resp.iter().map(|&v| v as f64).sum(),
        f(&r["sum"]),
        1e-3,
        "frame-1 response sum",
    );
    close(
        t.resp.iter().copied().fold(f32::INFINITY, f32::min) as f64,
        f(&r["min"]),
        1e-3,
        "response min",
    );
    close(
        t.resp[[1, 0]] as f64,
        f(&r["neighbours"]["(1,0)"]),
        1e-3,
        "resp[1][0]",
    );
    close(
        t.resp[[0, 1]] as f64,
        f(&r["neighbours"]["(0,1)"]),
        1e-3,
        "resp[0][1]",
    );

    // Scale model.
    let s = &j["scale_frame1"];
    close(t.scale.den(0), f(&s["den_0"]), 1e-3, "den_m[0]");
    close(t.scale.den(16), f(&s["den_16"]), 1e-3, "den_m[16]");
}

#[test]
fn trajectory_of_frames_two_to_ten() {
    let Some(j) = json() else { return };
    let Run {
        seq, mut tracker, ..
    } = start();
    let boxes = j["boxes_1_to_10"].as_array().unwrap();
    let reported = |r: Rect| {
        let [x, y, w, h] = r.to_one_based();
        [x.round(), y.round(), w.round(), h.round()]
    };
    let want_box = |k: usize| -> [f64; 4] { std::array::from_fn(|i| f(&boxes[k][i])) };
    assert_eq!(reported(tracker.rect()), want_box(0));
    for (k, cp) in j["frames_2_to_10"].as_array().unwrap().iter().enumerate() {
        let img = images::decode(&seq.frames[k + 1]).unwrap();
        let e =
            tracker.track(&Frame::packed(&img.data, img.width, img.height, img.format).unwrap());
        let frame = k + 2;
        for a in 0..2 {
            let (got, want) = (tracker.pos[a], f(&cp["pos"][a]));
            assert!(
                (got - want).abs() < 0.01,
                "frame {frame} pos[{a}]: {got} vs {want}"
            );
        }
        close(e.peak as f64, f(&cp["newton_max"]), 1e-3, "Newton maximum");
        assert_eq!(e.scale, 1.0, "frame {frame}: no scale change");
        assert_eq!(reported(e.rect), want_box(k + 1), "frame {frame} box");
    }
}
