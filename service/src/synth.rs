//! Deterministic synthetic aerial sequences, in the same folder format as
//! the benchmarks: textured ground seen by a drifting camera, a small
//! vehicle-like target with its true box, a partial occluder it passes
//! under, a look-alike distractor driving nearby, and optionally a canopy
//! that hides the target completely for a while. Tests and the demo
//! use it where no real data is at hand.

use std::path::Path;

use ibri_proto::PixelFormat;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use ibri_dataset::format_results;
use ibri_dataset::images::{write_png, Image, ImageError};
use ibri_tracker::Rect;

/// How far the canopy reaches beyond the hidden boxes: their shadow and a
/// pixel of rounding.
const CANOPY_PAD: f64 = 3.0;

/// What to synthesise.
#[derive(Debug, Clone)]
pub struct SynthConfig {
    pub frames: usize,
    pub seed: u64,
    pub width: usize,
    pub height: usize,
    /// Target size (width, height) in the first frame.
    pub target: (f64, f64),
    /// Target size in the last frame relative to the first (1 = constant).
    pub growth: f64,
    /// Aspect ratio (width / height) in the last frame relative to the
    /// first (1 = constant).
    pub aspect_change: f64,
    /// A full occlusion: first frame (0-based) and length. A canopy fixed on
    /// the ground covers the stretch of the target's lane it drives along in
    /// those frames (so it enters and leaves it partly hidden just before
    /// and after); those frames have no ground truth.
    pub occlusion: Option<(usize, usize)>,
    /// A look-alike vehicle in the next lane.
    pub distractor: bool,
    /// How much of the whole path (half the frame width across, a sine
    /// wave up and down) the scene covers: 1 = all of it; less = the same
    /// path's start, so the target moves slower per frame.
    pub span: f64,
    /// Three-channel RGB frames (the gray scene in every channel) instead
    /// of gray ones: a colour camera's bytes per frame.
    pub rgb: bool,
}

impl Default for SynthConfig {
    fn default() -> Self {
        SynthConfig {
            frames: 150,
            seed: 1,
            width: 640,
            height: 360,
            target: (24.0, 14.0),
            growth: 1.0,
            aspect_change: 1.0,
            occlusion: None,
            distractor: true,
            span: 1.0,
            rgb: false,
        }
    }
}

/// A rendered scene: its frames and the true boxes (`None` while hidden).
#[derive(Debug)]
pub struct Scene {
    pub frames: Vec<Image>,
    pub truth: Vec<Option<Rect>>,
}

/// Ground texture: value noise over a few octaves, 8-bit.
struct Ground {
    width: usize,
    texels: Vec<u8>,
}

impl Ground {
    fn new(width: usize, height: usize, rng: &mut ChaCha8Rng) -> Ground {
        let mut acc = vec![0.0f32; width * height];
        let mut amplitude = 1.0f32;
        for cell in [64usize, 24, 9, 3] {
            let (gw, gh) = (width / cell + 2, height / cell + 2);
            let grid: Vec<f32> = (0..gw * gh).map(|_| rng.random::<f32>()).collect();
            for y in 0..height {
                let fy = y as f32 / cell as f32;
                let (y0, ty) = (fy as usize, fy.fract());
                for x in 0..width {
                    let fx = x as f32 / cell as f32;
                    let (x0, tx) = (fx as usize, fx.fract());
                    let g = |i: usize, j: usize| grid[j * gw + i];
                    let top = g(x0, y0) * (1.0 - tx) + g(x0 + 1, y0) * tx;
                    let bottom = g(x0, y0 + 1) * (1.0 - tx) + g(x0 + 1, y0 + 1) * tx;
                    acc[y * width + x] += amplitude * (top * (1.0 - ty) + bottom * ty);
                }
            }
            amplitude *= 0.55;
        }
        let max = acc.iter().copied().fold(f32::MIN, f32::max);
        let min = acc.iter().copied().fold(f32::MAX, f32::min);
        let texels = acc
            .iter()
            .map(|v| (60.0 + 110.0 * (v - min) / (max - min)) as u8)
            .collect();
        Ground { width, texels }
    }
}

/// Paints a vehicle seen from above: dark body, bright roof, dark
/// windscreen, a shadow to one side.
fn paint_vehicle(img: &mut Image, r: &Rect) {
    let (x0, y0) = (r.x.round() as i64, r.y.round() as i64);
    let (w, h) = (
        r.width.round().max(2.0) as i64,
        r.height.round().max(2.0) as i64,
    );
    for y in y0..y0 + h + 2 {
        for x in x0..x0 + w + 2 {
            if x < 0 || y < 0 || x >= img.width as i64 || y >= img.height as i64 {
                continue;
            }
            let (u, v) = (x - x0, y - y0);
            let i = y as usize * img.width + x as usize;
            let inside = u < w && v < h;
            img.data[i] = if !inside {
                // Shadow to the lower right.
                (img.data[i] as f32 * 0.55) as u8
            } else if u < w / 10 + 1 || v < h / 8 + 1 || u >= w - w / 10 - 1 || v >= h - h / 8 - 1 {
                30
            } else if u >= w * 6 / 10 && u < w * 3 / 4 {
                45
            } else {
                225
            };
        }
    }
}

/// Renders the scene described by `cfg`.
pub fn render(cfg: &SynthConfig) -> Scene {
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let margin = 80usize;
    let ground = Ground::new(cfg.width + 2 * margin, cfg.height + 2 * margin, &mut rng);
    let phase: f64 = rng.random::<f64>() * std::f64::consts::TAU;
    let n = cfg.frames.max(1);
    let path_y = |t: f64| {
        margin as f64 + cfg.height as f64 * (0.5 + 0.15 * (t * std::f64::consts::TAU).sin())
    };
    // Where the path passes the sign: 0.25 + 0.5 t = 0.42.
    let sign_y = path_y(0.34);
    // The target's centre and size in world coordinates in frame k.
    let world_box = |k: usize| {
        let t = cfg.span * k as f64 / (n.max(2) - 1) as f64;
        let scale = 1.0 + (cfg.growth - 1.0) * t;
        let aspect = 1.0 + (cfg.aspect_change - 1.0) * t;
        let (w, h) = (
            cfg.target.0 * scale * aspect.sqrt(),
            cfg.target.1 * scale / aspect.sqrt(),
        );
        let cx = margin as f64 + cfg.width as f64 * (0.25 + 0.5 * t);
        (cx, path_y(t), w, h)
    };
    // A full occluder (a canopy of trees) fixed on the ground over the
    // stretch of the target's lane it drives along while hidden: world x0,
    // y0, x1, y1.
    let canopy = cfg.occlusion.map(|(start, len)| {
        let mut c = [
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        ];
        for k in start..(start + len).min(n) {
            let (cx, cy, w, h) = world_box(k);
            c = [
                c[0].min(cx - w / 2.0 - CANOPY_PAD),
                c[1].min(cy - h / 2.0 - CANOPY_PAD),
                c[2].max(cx + w / 2.0 + CANOPY_PAD),
                c[3].max(cy + h / 2.0 + CANOPY_PAD),
            ];
        }
        c
    });
    let mut frames = Vec::with_capacity(n);
    let mut truth = Vec::with_capacity(n);
    for k in 0..n {
        let t = cfg.span * k as f64 / (n.max(2) - 1) as f64;
        // Camera drift (integer, in world pixels).
        let cam = (
            (margin as f64 + 30.0 * (2.0 * t * std::f64::consts::TAU / 3.0 + phase).sin()).round()
                as usize,
            (margin as f64 + 20.0 * (t * std::f64::consts::TAU + phase).cos()).round() as usize,
        );
        let mut img = Image {
            data: vec![0; cfg.width * cfg.height],
            width: cfg.width,
            height: cfg.height,
            format: PixelFormat::Gray8,
            truncated: false,
        };
        for y in 0..cfg.height {
            let row = &ground.texels[(y + cam.1) * ground.width + cam.0..][..cfg.width];
            img.data[y * cfg.width..][..cfg.width].copy_from_slice(row);
        }
        let (cx, cy, w, h) = world_box(k);
        let target = Rect {
            x: (cx - w / 2.0 - cam.0 as f64).round(),
            y: (cy - h / 2.0 - cam.1 as f64).round(),
            width: w.round(),
            height: h.round(),
        };
        if cfg.distractor {
            // The look-alike drives a parallel lane, 3.5 target heights away.
            let distractor = Rect {
                x: target.x - 3.0 * w,
                y: target.y + 3.5 * cfg.target.1.max(h),
                ..target
            };
            paint_vehicle(&mut img, &distractor);
        }
        paint_vehicle(&mut img, &target);
        // A partial occluder (an overhead sign), fixed on the ground where
        // the path crosses 42 % of the width; it hides the target's upper half.
        let sign_x = (margin as f64 + cfg.width as f64 * 0.42 - cam.0 as f64).round() as i64;
        let sign_y1 = (sign_y - cam.1 as f64).round() as i64;
        for y in (sign_y1 - 60).max(0)..sign_y1.min(cfg.height as i64) {
            for x in sign_x.max(0)..(sign_x + 14).min(cfg.width as i64) {
                img.data[y as usize * cfg.width + x as usize] = 200;
            }
        }
        if let Some([x0, y0, x1, y1]) = canopy {
            let frame_range = |a: f64, b: f64, cam: usize, len: usize| {
                let a = (a - cam as f64).round().clamp(0.0, len as f64) as usize;
                let b = (b - cam as f64).round().clamp(0.0, len as f64) as usize;
                a..b
            };
            for y in frame_range(y0, y1, cam.1, cfg.height) {
                for x in frame_range(x0, x1, cam.0, cfg.width) {
                    // Leaf texture in world coordinates, so it moves with the ground.
                    let (u, v) = ((x + cam.0) as f64, (y + cam.1) as f64);
                    let leaf = 40.0 + 25.0 * ((u * 0.7).sin() * (v * 0.5).cos() + 1.0);
                    img.data[y * cfg.width + x] = leaf as u8;
                }
            }
        }
        let hidden = cfg
            .occlusion
            .is_some_and(|(start, len)| (start..start + len).contains(&k));
        if cfg.rgb {
            img = Image {
                data: img.data.iter().flat_map(|&v| [v; 3]).collect(),
                format: PixelFormat::Rgb8,
                ..img
            };
        }
        frames.push(img);
        truth.push((!hidden).then_some(target));
    }
    Scene { frames, truth }
}

/// Renders `cfg` and writes it as a sequence folder `dir` (`img/` of PNG
/// frames and `groundtruth.txt`).
pub fn write(dir: &Path, cfg: &SynthConfig) -> Result<Scene, ImageError> {
    let scene = render(cfg);
    let io = |e: std::io::Error| ImageError::Decode {
        path: dir.display().to_string(),
        message: e.to_string(),
    };
    std::fs::create_dir_all(dir.join("img")).map_err(io)?;
    for (k, img) in scene.frames.iter().enumerate() {
        write_png(&dir.join(format!("img/{:06}.png", k + 1)), img)?;
    }
    let nan = "NaN,NaN,NaN,NaN\n";
    let gt: String = scene
        .truth
        .iter()
        .map(|b| {
            b.map(|b| format_results(&[b]))
                .unwrap_or_else(|| nan.to_string())
        })
        .collect();
    std::fs::write(dir.join("groundtruth.txt"), gt).map_err(io)?;
    Ok(scene)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scenes_are_deterministic_and_seeds_differ() {
        let cfg = SynthConfig {
            frames: 5,
            ..SynthConfig::default()
        };
        let (a, b) = (render(&cfg), render(&cfg));
        assert!(a
            .frames
            .iter()
            .zip(&b.frames)
            .all(|(x, y)| x.data == y.data));
        assert_eq!(a.truth, b.truth);
        let c = render(&SynthConfig { seed: 2, ..cfg });
        assert_ne!(a.frames[0].data, c.frames[0].data);
    }

    #[test]
    fn rgb_scenes_are_the_gray_scene_in_every_channel() {
        let cfg = SynthConfig {
            frames: 3,
            ..SynthConfig::default()
        };
        let (gray, rgb) = (render(&cfg), render(&SynthConfig { rgb: true, ..cfg }));
        for (g, c) in gray.frames.iter().zip(&rgb.frames) {
            assert_eq!(c.format, PixelFormat::Rgb8);
            assert_eq!(c.data.len(), 3 * g.data.len());
            assert!(c.data.chunks(3).zip(&g.data).all(|(px, &v)| px == [v; 3]));
        }
        assert_eq!(gray.truth, rgb.truth);
    }

    #[test]
    fn growth_and_occlusion_show_in_the_truth() {
        let cfg = SynthConfig {
            frames: 20,
            growth: 3.0,
            aspect_change: 2.0,
            occlusion: Some((5, 3)),
            ..SynthConfig::default()
        };
        let s = render(&cfg);
        let (first, last) = (s.truth[0].unwrap(), s.truth[19].unwrap());
        assert!((last.width * last.height / (first.width * first.height) - 9.0).abs() < 1.0);
        assert!(last.width / last.height > 1.8 * first.width / first.height);
        assert!(s.truth[5..8].iter().all(|b| b.is_none()) && s.truth[8].is_some());
    }
}
