//! One-Pass Evaluation as the OTB, UAV123 and UAVDT toolkits compute it:
//! per frame the centre error and the overlap (IoU) against the ground
//! truth; precision = fraction of frames with centre error <= 20 px; success
//! AUC = mean over the 21 IoU thresholds 0, 0.05, ..., 1 of the fraction of
//! frames with IoU > threshold. Frames without ground truth (NaN or zero
//! size) are left out ([`Score::new`]), or counted as the OTB toolkit
//! counts them ([`Score::otb`]).

pub mod bench;
pub mod plot;
pub mod run;
pub mod tune;

use serde::Serialize;

use ibri_tracker::{Rect, TrackStatus};

/// Centre-error threshold of the precision score, in pixels.
pub const PRECISION_THRESHOLD: f64 = 20.0;
/// Thresholds of the precision plot: 0..=50 px.
pub const PRECISION_STEPS: usize = 51;
/// Thresholds of the success plot: 0, 0.05, ..., 1.
pub const SUCCESS_STEPS: usize = 21;

/// Distance between box centres.
pub fn centre_error(a: &Rect, b: &Rect) -> f64 {
    let ([ax, ay], [bx, by]) = (a.centre(), b.centre());
    (ax - bx).hypot(ay - by)
}

/// Centre error and overlap against its truth of the result at frame index
/// `i` (a tracker's run has `Rect`s, a result file `Option<Rect>`s); a
/// missing or non-finite result fails.
fn frame_errors<R: Copy + Into<Option<Rect>>>(gt: &Rect, result: &[R], i: usize) -> (f64, f64) {
    match result
        .get(i)
        .and_then(|&r| r.into())
        .filter(|r| r.is_finite())
    {
        Some(r) => (centre_error(gt, &r), gt.iou(&r)),
        None => (f64::INFINITY, 0.0),
    }
}

/// How a tracker's loss reports match the ground truth of one sequence.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct LossFlags {
    /// Frames without ground truth (target hidden or out of view).
    pub absent: usize,
    /// Fraction of those reported uncertain or lost (None without any).
    pub absent_flagged: Option<f64>,
    /// Fraction of frames with ground truth reported lost.
    pub visible_lost: f64,
    /// Fraction of frames with ground truth reported lost while the box
    /// is on the target (its centre within the precision threshold of the
    /// target's): false alarms. The rest of `visible_lost` are frames the
    /// tracker had indeed lost.
    pub false_lost: f64,
}

impl LossFlags {
    pub fn new<R: Copy + Into<Option<Rect>>>(
        truth: &[Option<Rect>],
        result: &[R],
        statuses: &[TrackStatus],
    ) -> LossFlags {
        let (mut absent, mut flagged, mut visible) = (0, 0, 0);
        let (mut lost, mut false_alarms) = (0, 0);
        for (i, (gt, s)) in truth.iter().zip(statuses).enumerate() {
            match gt {
                Some(gt) => {
                    visible += 1;
                    if *s == TrackStatus::Lost {
                        lost += 1;
                        let (error, _) = frame_errors(gt, result, i);
                        false_alarms += (error <= PRECISION_THRESHOLD) as usize;
                    }
                }
                None => {
                    absent += 1;
                    flagged += (*s != TrackStatus::Tracking) as usize;
                }
            }
        }
        let of_visible = |k: usize| {
            if visible > 0 {
                k as f64 / visible as f64
            } else {
                0.0
            }
        };
        LossFlags {
            absent,
            absent_flagged: (absent > 0).then(|| flagged as f64 / absent as f64),
            visible_lost: of_visible(lost),
            false_lost: of_visible(false_alarms),
        }
    }
}

/// Scores of one tracker on one sequence.
#[derive(Debug, Clone, Serialize)]
pub struct Score {
    /// Frames with ground truth (the ones scored).
    pub frames: usize,
    /// Fraction of frames with centre error <= t px, t = 0..=50.
    pub precision_curve: Vec<f64>,
    /// Fraction of frames with IoU > t, t = 0, 0.05, ..., 1.
    pub success_curve: Vec<f64>,
    pub precision: f64,
    pub auc: f64,
}

impl Score {
    /// Scores `result` against `truth`, frame by frame. A missing result
    /// (or a missing frame at the end) counts as a failure.
    pub fn new<R: Copy + Into<Option<Rect>>>(truth: &[Option<Rect>], result: &[R]) -> Score {
        let (errors, overlaps) = truth
            .iter()
            .enumerate()
            .filter_map(|(i, gt)| Some(frame_errors(gt.as_ref()?, result, i)))
            .unzip();
        Score::from_errors(errors, overlaps)
    }

    /// The OTB toolkit's convention (`calcSeqErrRobust`, also UAV123's):
    /// frames without ground truth count too, with centre error -1 (a hit
    /// at every precision threshold) and overlap -1 (a miss at every
    /// success threshold), whatever the tracker reported.
    pub fn otb<R: Copy + Into<Option<Rect>>>(truth: &[Option<Rect>], result: &[R]) -> Score {
        let (errors, overlaps) = truth
            .iter()
            .enumerate()
            .map(|(i, gt)| match gt {
                Some(gt) => frame_errors(gt, result, i),
                None => (-1.0, -1.0),
            })
            .unzip();
        Score::from_errors(errors, overlaps)
    }

    fn from_errors(errors: Vec<f64>, overlaps: Vec<f64>) -> Score {
        let frames = errors.len();
        let frac = |k: usize| {
            if frames == 0 {
                0.0
            } else {
                k as f64 / frames as f64
            }
        };
        let precision_curve: Vec<f64> = (0..PRECISION_STEPS)
            .map(|t| frac(errors.iter().filter(|&&e| e <= t as f64).count()))
            .collect();
        let success_curve: Vec<f64> = (0..SUCCESS_STEPS)
            .map(|t| frac(overlaps.iter().filter(|&&o| o > t as f64 * 0.05).count()))
            .collect();
        Score::from_curves(frames, precision_curve, success_curve)
    }

    fn from_curves(frames: usize, precision_curve: Vec<f64>, success_curve: Vec<f64>) -> Score {
        let precision = precision_curve[PRECISION_THRESHOLD as usize];
        let auc = success_curve.iter().sum::<f64>() / success_curve.len() as f64;
        Score {
            frames,
            precision_curve,
            success_curve,
            precision,
            auc,
        }
    }

    /// The average of per-sequence curves (`frame_weighted` false, the
    /// toolkits' overall score) or their frame-weighted average.
    pub fn combine(scores: &[Score], frame_weighted: bool) -> Score {
        let weight = |s: &Score| if frame_weighted { s.frames as f64 } else { 1.0 };
        let total: f64 = scores.iter().map(weight).sum();
        let avg = |curve: fn(&Score) -> &Vec<f64>, len: usize| -> Vec<f64> {
            (0..len)
                .map(|i| {
                    if total == 0.0 {
                        0.0
                    } else {
                        scores.iter().map(|s| weight(s) * curve(s)[i]).sum::<f64>() / total
                    }
                })
                .collect()
        };
        let frames = scores.iter().map(|s| s.frames).sum();
        Score::from_curves(
            frames,
            avg(|s| &s.precision_curve, PRECISION_STEPS),
            avg(|s| &s.success_curve, SUCCESS_STEPS),
        )
    }
}

/// Mean per-frame IoU between two trajectories (frames where both have a
/// box; a tracker's run has one in every frame).
pub fn mean_iou<A, B>(a: &[A], b: &[B]) -> f64
where
    A: Copy + Into<Option<Rect>>,
    B: Copy + Into<Option<Rect>>,
{
    let v: Vec<f64> = a
        .iter()
        .zip(b)
        .filter_map(|(&x, &y)| Some(x.into()?.iou(&y.into()?)))
        .collect();
    if v.is_empty() {
        0.0
    } else {
        v.iter().sum::<f64>() / v.len() as f64
    }
}

/// How closely one trajectory reproduces another's reported boxes, both
/// rounded to whole pixels as the MATLAB trackers report them (13.1 of the
/// specification), so that sub-pixel positions do not count as departures.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Agreement {
    /// Frames compared: the longer trajectory's.
    pub frames: usize,
    /// Mean IoU over the frames where both have a box.
    pub mean_iou: f64,
    /// Fraction of the frames with the same rounded box (or neither a box).
    pub identical: f64,
    /// The first frame (1-based) whose rounded boxes differ.
    pub first_difference: Option<usize>,
}

impl Agreement {
    pub fn new(a: &[Option<Rect>], b: &[Option<Rect>]) -> Agreement {
        let rounded = |boxes: &[Option<Rect>]| -> Vec<Option<Rect>> {
            let round = |r: Rect| Rect {
                x: r.x.round(),
                y: r.y.round(),
                width: r.width.round(),
                height: r.height.round(),
            };
            boxes.iter().map(|r| r.map(round)).collect()
        };
        let (a, b) = (rounded(a), rounded(b));
        let frames = a.len().max(b.len());
        let at = |v: &[Option<Rect>], i: usize| v.get(i).copied().flatten();
        let mut differing = (0..frames).filter(|&i| at(&a, i) != at(&b, i));
        let first_difference = differing.next().map(|i| i + 1);
        let different = first_difference.map_or(0, |_| 1 + differing.count());
        Agreement {
            frames,
            mean_iou: mean_iou(&a, &b),
            identical: if frames == 0 {
                0.0
            } else {
                (frames - different) as f64 / frames as f64
            },
            first_difference,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn r(x: f64, y: f64, w: f64, h: f64) -> Option<Rect> {
        Some(Rect {
            x,
            y,
            width: w,
            height: h,
        })
    }

    #[test]
    fn perfect_tracker_scores_one_and_twenty_over_twenty_one() {
        let gt = vec![r(0.0, 0.0, 10.0, 10.0), None, r(5.0, 5.0, 4.0, 4.0)];
        let s = Score::new(&gt, &gt);
        assert_eq!(s.frames, 2);
        assert_eq!(s.precision, 1.0);
        assert!((s.auc - 20.0 / 21.0).abs() < 1e-12);
    }

    #[test]
    fn overlap_and_centre_error_follow_the_toolkit_definitions() {
        let a = Rect {
            x: 0.0,
            y: 0.0,
            width: 10.0,
            height: 10.0,
        };
        let b = Rect {
            x: 5.0,
            y: 0.0,
            width: 10.0,
            height: 10.0,
        };
        assert!((a.iou(&b) - 50.0 / 150.0).abs() < 1e-12);
        assert_eq!(centre_error(&a, &b), 5.0);
        let far = Rect { x: 100.0, ..a };
        assert_eq!(a.iou(&far), 0.0);
        // A failed frame (no box) scores zero overlap and infinite error.
        let s = Score::new(&[Some(a), Some(a)], &[Some(a), None]);
        assert_eq!(s.precision, 0.5);
        assert_eq!(s.success_curve[0], 0.5);
    }

    #[test]
    fn agreement_rounds_to_whole_pixels_and_finds_the_first_departure() {
        let ours = [
            r(10.2, 5.0, 20.4, 10.0),
            r(11.0, 5.0, 20.0, 10.0),
            None,
            r(0.0, 0.0, 4.0, 4.0),
        ];
        let theirs = [r(10.0, 5.0, 20.0, 10.0), r(12.0, 5.0, 20.0, 10.0), None];
        let g = Agreement::new(&ours, &theirs);
        assert_eq!(g.frames, 4);
        assert_eq!(g.first_difference, Some(2));
        // Frames 1 (after rounding) and 3 (neither a box) are the same.
        assert_eq!(g.identical, 0.5);
        assert!((g.mean_iou - (1.0 + 190.0 / 210.0) / 2.0).abs() < 1e-12);
        let same = Agreement::new(&theirs, &theirs);
        assert_eq!((same.first_difference, same.identical), (None, 1.0));
    }

    #[test]
    fn the_otb_convention_counts_absent_frames_as_precision_hits_and_overlap_misses() {
        let a = r(0.0, 0.0, 10.0, 10.0);
        let gt = vec![a, None, None, a];
        let s = Score::otb(&gt, &[a, None, a, a]);
        assert_eq!(s.frames, 4);
        assert_eq!(s.precision, 1.0);
        assert_eq!(s.success_curve[0], 0.5);
        assert_eq!(Score::new(&gt, &[a, None, a, a]).success_curve[0], 1.0);
        // Frame 4 is reported lost on the target, frame 5 lost off it.
        let far = r(60.0, 0.0, 10.0, 10.0);
        let gt = [gt, vec![a]].concat();
        let flags = LossFlags::new(
            &gt,
            &[a, None, a, a, far],
            &[
                TrackStatus::Tracking,
                TrackStatus::Lost,
                TrackStatus::Tracking,
                TrackStatus::Lost,
                TrackStatus::Lost,
            ],
        );
        assert_eq!(flags.absent, 2);
        assert_eq!(flags.absent_flagged, Some(0.5));
        assert_eq!(flags.visible_lost, 2.0 / 3.0);
        assert_eq!(flags.false_lost, 1.0 / 3.0);
    }

    #[test]
    fn a_run_of_boxes_scores_as_the_same_boxes_in_options() {
        let gt = vec![r(0.0, 0.0, 10.0, 10.0), None, r(4.0, 2.0, 10.0, 10.0)];
        let run: Vec<Rect> = [(1.0, 0.0), (50.0, 50.0), (5.0, 2.0)]
            .map(|(x, y)| Rect {
                x,
                y,
                width: 10.0,
                height: 10.0,
            })
            .to_vec();
        let options: Vec<Option<Rect>> = run.iter().copied().map(Some).collect();
        let curves = |s: Score| (s.frames, s.precision_curve, s.success_curve);
        assert_eq!(
            curves(Score::new(&gt, &run)),
            curves(Score::new(&gt, &options))
        );
        assert_eq!(
            curves(Score::otb(&gt, &run)),
            curves(Score::otb(&gt, &options))
        );
        assert_eq!(mean_iou(&run, &gt), mean_iou(&options, &gt));
        // Frames 1 and 3 overlap their truth by 90 / 110, centres 1 px off.
        assert!((mean_iou(&run, &gt) - 9.0 / 11.0).abs() < 1e-12);
        assert_eq!(Score::new(&gt, &run).precision, 1.0);
        // A run that ends early fails the frames it has no box for.
        let short = Score::new(&gt, &run[..1]);
        assert_eq!((short.frames, short.precision), (2, 0.5));
    }

    #[test]
    fn overall_scores_average_curves_per_sequence_or_per_frame() {
        let a = Rect {
            x: 0.0,
            y: 0.0,
            width: 10.0,
            height: 10.0,
        };
        let good = Score::new(&[Some(a)], &[Some(a)]);
        let bad = Score::new(&[Some(a), Some(a), Some(a)], &[None, None, None]);
        let per_seq = Score::combine(&[good.clone(), bad.clone()], false);
        let per_frame = Score::combine(&[good, bad], true);
        assert_eq!(per_seq.precision, 0.5);
        assert_eq!(per_frame.precision, 0.25);
    }
}

#[cfg(test)]
mod properties {
    use super::*;
    use proptest::prelude::*;

    fn rect() -> impl Strategy<Value = Rect> {
        (
            -500.0f64..500.0,
            -500.0f64..500.0,
            0.5f64..300.0,
            0.5f64..300.0,
        )
            .prop_map(|(x, y, width, height)| Rect {
                x,
                y,
                width,
                height,
            })
    }

    proptest! {
        #[test]
        fn iou_is_symmetric_bounded_and_one_for_identical_boxes(a in rect(), b in rect()) {
            let (ab, ba) = (a.iou(&b), b.iou(&a));
            prop_assert!((ab - ba).abs() < 1e-12);
            prop_assert!((0.0..=1.0 + 1e-12).contains(&ab));
            prop_assert!((a.iou(&a) - 1.0).abs() < 1e-12);
            prop_assert!((centre_error(&a, &b) - centre_error(&b, &a)).abs() < 1e-12);
        }
    }
}
