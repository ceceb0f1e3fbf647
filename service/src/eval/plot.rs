//! Precision and success plots (PNG), one line per tracker with its score
//! in the legend, as the tracking benchmarks draw them.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use thiserror::Error;

use super::{Score, PRECISION_STEPS, SUCCESS_STEPS};

#[derive(Debug, Error)]
pub enum PlotError {
    #[error("no TrueType font found for the plot labels (looked at $IBRI_FONT and {0}); set IBRI_FONT to a .ttf file")]
    NoFont(String),
    #[error("drawing {path}: {message}")]
    Draw { path: PathBuf, message: String },
}

/// Fonts tried when `IBRI_FONT` is not set (Debian's fonts-dejavu-core).
const FONT_PATHS: [&str; 2] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
];

/// Registers a system font once per process as plotters' "sans-serif".
fn register_font() -> Result<(), PlotError> {
    static DONE: OnceLock<bool> = OnceLock::new();
    let ok = *DONE.get_or_init(|| {
        let candidates = std::env::var("IBRI_FONT")
            .into_iter()
            .chain(FONT_PATHS.iter().map(|s| s.to_string()));
        for path in candidates {
            if let Ok(bytes) = std::fs::read(&path) {
                // plotters keeps fonts for the life of the process.
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                if plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_ok() {
                    return true;
                }
            }
        }
        false
    });
    if ok {
        Ok(())
    } else {
        Err(PlotError::NoFont(FONT_PATHS.join(", ")))
    }
}

type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;

/// Turns a plotters error into a [`PlotError`] naming the file drawn.
type ErrFn<'a> = &'a dyn Fn(&dyn std::fmt::Display) -> PlotError;

/// Draws with `draw` on a white canvas of `size` and saves it as PNG at
/// `path`, by the image crate (plotters' own encoder would add a second,
/// older image crate to the build).
fn draw_png(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(&Area<'_>, ErrFn<'_>) -> Result<(), PlotError>,
) -> Result<(), PlotError> {
    register_font()?;
    let err = |e: &dyn std::fmt::Display| PlotError::Draw {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let (w, h) = size;
    let mut rgb = vec![0; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&e))?;
        draw(&root, &err)?;
        root.present().map_err(|e| err(&e))?;
    }
    image::RgbImage::from_raw(w, h, rgb)
        .ok_or_else(|| err(&format!("a {w} x {h} canvas without its pixels")))?
        .save_with_format(path, image::ImageFormat::Png)
        .map_err(|e| err(&e))
}

/// Draws the precision plot (left) and success plot (right) of the named
/// overall scores into `path`.
pub fn draw(path: &Path, scores: &[(String, Score)]) -> Result<(), PlotError> {
    draw_png(path, (1400, 600), |root, err| {
        draw_scores(root, scores, err)
    })
}

/// One of the score plots: a curve per tracker against a threshold, the
/// trackers listed by the summary `value` the legend gives.
struct ScorePanel {
    title: &'static str,
    x_desc: &'static str,
    y_desc: &'static str,
    x_max: f64,
    curve: fn(&Score) -> Vec<(f64, f64)>,
    value: fn(&Score) -> f64,
    legend: SeriesLabelPosition,
}

const PRECISION_PANEL: ScorePanel = ScorePanel {
    title: "Precision plot",
    x_desc: "Location error threshold (px)",
    y_desc: "Precision",
    x_max: 50.0,
    curve: |s| {
        (0..PRECISION_STEPS)
            .map(|t| (t as f64, s.precision_curve[t]))
            .collect()
    },
    value: |s| s.precision,
    legend: SeriesLabelPosition::LowerRight,
};

const SUCCESS_PANEL: ScorePanel = ScorePanel {
    title: "Success plot",
    x_desc: "Overlap threshold",
    y_desc: "Success rate",
    x_max: 1.0,
    curve: |s| {
        (0..SUCCESS_STEPS)
            .map(|t| (t as f64 * 0.05, s.success_curve[t]))
            .collect()
    },
    value: |s| s.auc,
    legend: SeriesLabelPosition::LowerLeft,
};

fn draw_scores(
    root: &Area<'_>,
    scores: &[(String, Score)],
    err: ErrFn<'_>,
) -> Result<(), PlotError> {
    let (left, right) = root.split_horizontally(700);
    for (area, panel) in [(left, PRECISION_PANEL), (right, SUCCESS_PANEL)] {
        let mut list: Vec<&(String, Score)> = scores.iter().collect();
        list.sort_by(|a, b| (panel.value)(&b.1).total_cmp(&(panel.value)(&a.1)));
        let mut chart = ChartBuilder::on(&area)
            .caption(panel.title, ("sans-serif", 24))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(55)
            .build_cartesian_2d(0.0..panel.x_max, 0.0..1.0)
            .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .x_desc(panel.x_desc)
            .y_desc(panel.y_desc)
            .draw()
            .map_err(|e| err(&e))?;
        for (i, (name, s)) in list.iter().enumerate() {
            let colour = Palette99::pick(i).to_rgba();
            chart
                .draw_series(LineSeries::new((panel.curve)(s), colour.stroke_width(2)))
                .map_err(|e| err(&e))?
                .label(format!("{name} [{:.3}]", (panel.value)(s)))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .position(panel.legend)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 16))
            .draw()
            .map_err(|e| err(&e))?;
    }
    Ok(())
}

/// One sample of a soak run's timeline.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct TimelinePoint {
    /// Seconds since the start.
    pub t: f64,
    /// End-to-end latency quantiles of the updates in this window (ms).
    pub p50_ms: f64,
    pub p99_ms: f64,
    /// The daemon's resident memory (MiB).
    pub rss_mib: f64,
}

/// Draws latency (left) and memory (right) over time into `path`.
pub fn draw_timeline(path: &Path, title: &str, points: &[TimelinePoint]) -> Result<(), PlotError> {
    draw_png(path, (1400, 500), |root, err| {
        draw_timeline_on(root, title, points, err)
    })
}

/// A chart of `y_desc` (0 to `y_max`) against seconds (0 to `t_max`) on
/// `area`, its mesh drawn.
fn time_chart<'a, 'b>(
    area: &'a Area<'b>,
    caption: &str,
    (t_max, y_max): (f64, f64),
    y_desc: &str,
    err: ErrFn<'_>,
) -> Result<
    ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    PlotError,
> {
    let mut chart = ChartBuilder::on(area)
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .caption(caption, ("sans-serif", 18))
        .build_cartesian_2d(0.0..t_max, 0.0..y_max)
        .map_err(|e| err(&e))?;
    chart
        .configure_mesh()
        .x_desc("seconds")
        .y_desc(y_desc)
        .draw()
        .map_err(|e| err(&e))?;
    Ok(chart)
}

fn draw_timeline_on(
    root: &Area<'_>,
    title: &str,
    points: &[TimelinePoint],
    err: ErrFn<'_>,
) -> Result<(), PlotError> {
    let root = root
        .titled(title, ("sans-serif", 22))
        .map_err(|e| err(&e))?;
    let (left, right) = root.split_horizontally(700);
    let t_max = points.last().map_or(1.0, |p| p.t).max(1.0);
    let lat_max = points.iter().map(|p| p.p99_ms).fold(1.0, f64::max) * 1.1;
    let caption = "end-to-end latency per window";
    let mut chart = time_chart(&left, caption, (t_max, lat_max), "ms", err)?;
    for (name, colour, pick) in [
        (
            "p50",
            BLUE,
            (|p: &TimelinePoint| p.p50_ms) as fn(&TimelinePoint) -> f64,
        ),
        ("p99", RED, |p: &TimelinePoint| p.p99_ms),
    ] {
        chart
            .draw_series(LineSeries::new(
                points.iter().map(|p| (p.t, pick(p))),
                colour.stroke_width(2),
            ))
            .map_err(|e| err(&e))?
            .label(name)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
            });
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| err(&e))?;
    let rss_max = points.iter().map(|p| p.rss_mib).fold(1.0, f64::max) * 1.2;
    let caption = "daemon resident memory";
    let mut chart = time_chart(&right, caption, (t_max, rss_max), "MiB", err)?;
    chart
        .draw_series(LineSeries::new(
            points.iter().map(|p| (p.t, p.rss_mib)),
            GREEN.stroke_width(2),
        ))
        .map_err(|e| err(&e))?;
    Ok(())
}
