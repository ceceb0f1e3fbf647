//! Tracking sequences on disk, in the OTB / UAV123 / UAVDT folder format:
//! `img/` with the frames in file-name order (JPEG or PNG) and
//! `groundtruth.txt`, one `x,y,w,h` line per frame (1-based pixels;
//! separators comma, tab or space; `NaN` rows allowed after the first).

pub mod images;

use std::path::{Path, PathBuf};

use thiserror::Error;

use ibri_proto::Rect;

#[derive(Debug, Error)]
pub enum DatasetError {
    // The cause is in the message, not a `source`, so that a chain of
    // causes prints it once.
    #[error("{path}: {error}")]
    Io {
        path: PathBuf,
        error: std::io::Error,
    },
    #[error("{0}: neither a sequence (img/ and groundtruth.txt) nor a folder of sequences")]
    NotASequence(PathBuf),
    #[error("{path}: no JPEG or PNG frames in img/")]
    NoFrames { path: PathBuf },
    #[error("{path} line {line}: expected four numbers x,y,w,h, got {text:?}")]
    BadLine {
        path: PathBuf,
        line: usize,
        text: String,
    },
    #[error("{path}: the first box must be a finite box of positive size")]
    BadFirstBox { path: PathBuf },
    #[error("{path}: {boxes} ground-truth boxes for {frames} frames")]
    LengthMismatch {
        path: PathBuf,
        boxes: usize,
        frames: usize,
    },
}

/// One sequence: its frames and ground truth (`None` where the target is
/// absent or the row is NaN).
#[derive(Debug, Clone)]
pub struct Sequence {
    pub name: String,
    pub dir: PathBuf,
    pub frames: Vec<PathBuf>,
    pub groundtruth: Vec<Option<Rect>>,
    /// Its frames are decoded to gray ([`Sequence::in_gray`]).
    pub gray: bool,
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> DatasetError + '_ {
    move |error| DatasetError::Io {
        path: path.to_path_buf(),
        error,
    }
}

fn is_sequence(dir: &Path) -> bool {
    dir.join("img").is_dir() && dir.join("groundtruth.txt").is_file()
}

/// The sequences named by `path`: the sequence itself, or every sequence
/// folder directly inside it (sorted by name).
pub fn discover(path: &Path) -> Result<Vec<Sequence>, DatasetError> {
    if is_sequence(path) {
        return Ok(vec![Sequence::open(path)?]);
    }
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(path)
        .map_err(io_err(path))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| is_sequence(p))
        .collect();
    if dirs.is_empty() {
        return Err(DatasetError::NotASequence(path.to_path_buf()));
    }
    dirs.sort();
    dirs.iter().map(|d| Sequence::open(d)).collect()
}

impl Sequence {
    pub fn open(dir: &Path) -> Result<Sequence, DatasetError> {
        // A missing folder is named itself, not by its img/.
        std::fs::metadata(dir).map_err(io_err(dir))?;
        let img = dir.join("img");
        let mut frames: Vec<PathBuf> = std::fs::read_dir(&img)
            .map_err(io_err(&img))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| images::is_image(p))
            .collect();
        frames.sort();
        if frames.is_empty() {
            return Err(DatasetError::NoFrames { path: img });
        }
        let gt_path = dir.join("groundtruth.txt");
        let text = std::fs::read_to_string(&gt_path).map_err(io_err(&gt_path))?;
        let groundtruth = parse_groundtruth(&text, &gt_path)?;
        if groundtruth.len() != frames.len() {
            return Err(DatasetError::LengthMismatch {
                path: gt_path,
                boxes: groundtruth.len(),
                frames: frames.len(),
            });
        }
        let name = dir
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        Ok(Sequence {
            name,
            dir: dir.to_path_buf(),
            frames,
            groundtruth,
            gray: false,
        })
    }

    /// Frame `k`, decoded (to gray for a [`Sequence::in_gray`] run).
    pub fn decode(&self, k: usize) -> Result<images::Image, images::ImageError> {
        if self.gray {
            images::decode_gray(&self.frames[k])
        } else {
            images::decode(&self.frames[k])
        }
    }

    /// The sequence as a monochrome camera would film it (its frames
    /// decoded with [`images::decode_gray`]), named `name~gray`.
    pub fn in_gray(&self) -> Sequence {
        Sequence {
            name: format!("{}~gray", self.name),
            gray: true,
            ..self.clone()
        }
    }

    /// The initial box (the first ground-truth row, checked when parsed).
    pub fn initial_box(&self) -> Rect {
        self.groundtruth[0].expect("first box checked when parsed")
    }

    /// The frames (indices into `frames`) of the run at `stride`: every
    /// `stride`-th frame from the first, or, for a negative stride, every
    /// `-stride`-th frame backwards from the last one with ground truth (a
    /// start the sequence's own run never has, and the motion reversed).
    /// Panics on stride 0 (callers check what users give).
    pub fn run_frames(&self, stride: isize) -> Vec<usize> {
        assert!(stride != 0, "a stride is not 0");
        let step = stride.unsigned_abs();
        if stride > 0 {
            return (0..self.frames.len()).step_by(step).collect();
        }
        let last = self
            .groundtruth
            .iter()
            .rposition(Option::is_some)
            .expect("the first box is checked when parsed");
        (0..=last).rev().step_by(step).collect()
    }

    /// The run at `stride` (see [`Sequence::run_frames`]), named
    /// `name@stride`: at stride `k` the camera and the target move `k`
    /// times as far between frames (UAV123@10fps is UAV123 at stride 3).
    /// Stride 1 is the sequence itself.
    pub fn every(&self, stride: isize) -> Sequence {
        if stride == 1 {
            return self.clone();
        }
        let kept = self.run_frames(stride);
        Sequence {
            name: format!("{}@{stride}", self.name),
            dir: self.dir.clone(),
            frames: kept.iter().map(|&i| self.frames[i].clone()).collect(),
            groundtruth: kept.iter().map(|&i| self.groundtruth[i]).collect(),
            gray: self.gray,
        }
    }
}

/// Parses `x,y,w,h` rows (1-based) into 0-based rects; rows with a NaN or a
/// non-positive size are `None`. The first row must be a valid box.
pub fn parse_groundtruth(text: &str, path: &Path) -> Result<Vec<Option<Rect>>, DatasetError> {
    let mut boxes = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        let values: Vec<f64> = line
            .split(|c: char| c == ',' || c.is_whitespace())
            .filter(|s| !s.is_empty())
            .map(|s| s.parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|_| DatasetError::BadLine {
                path: path.into(),
                line: i + 1,
                text: line.into(),
            })?;
        let [x, y, w, h] = values[..] else {
            return Err(DatasetError::BadLine {
                path: path.into(),
                line: i + 1,
                text: line.into(),
            });
        };
        let rect = Rect::from_one_based(x, y, w, h);
        boxes.push((rect.is_finite() && w > 0.0 && h > 0.0).then_some(rect));
    }
    if boxes.first().copied().flatten().is_none() {
        return Err(DatasetError::BadFirstBox { path: path.into() });
    }
    Ok(boxes)
}

/// Writes boxes as toolkit result lines (`x,y,w,h`, 1-based, full float
/// precision): the format the OTB, UAV123 and UAVDT toolkits read.
pub fn format_results(boxes: &[Rect]) -> String {
    let mut out = String::new();
    for b in boxes {
        let [x, y, w, h] = b.to_one_based();
        out.push_str(&format!("{x},{y},{w},{h}\n"));
    }
    out
}

/// Reads a result file written by [`format_results`] (or a toolkit's).
pub fn read_results(path: &Path) -> Result<Vec<Option<Rect>>, DatasetError> {
    let text = std::fs::read_to_string(path).map_err(io_err(path))?;
    parse_groundtruth(&text, path)
}

/// Where the development data lives: `IBRI_DATA`, else `../shared/data`
/// beside the workspace.
pub fn data_root() -> PathBuf {
    std::env::var_os("IBRI_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(beside_workspace)
}

/// `../shared/data` seen from the workspace root (two folders above this crate).
fn beside_workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data")
}

/// The variable that makes missing development data a failure (CI sets it).
pub const REQUIRE_DATA_ENV: &str = "IBRI_REQUIRE_DATA";

/// `part` of the development data (a path under [`data_root`]) for a test:
/// `None` when it is missing, after saying once per process that the tests
/// needing it are skipped and why; a panic instead when
/// [`REQUIRE_DATA_ENV`] is set, so that CI never skips them.
pub fn dev_data(part: &str) -> Option<PathBuf> {
    let path = data_root().join(part);
    if path.exists() {
        return Some(path);
    }
    let why = format!(
        "{} not found: set IBRI_DATA to the development data folder",
        path.display()
    );
    if std::env::var_os(REQUIRE_DATA_ENV).is_some() {
        panic!("{why} ({REQUIRE_DATA_ENV} is set)");
    }
    static SAID: std::sync::Once = std::sync::Once::new();
    // Written to the stream itself: the test harness hides what a passing
    // test prints.
    SAID.call_once(|| {
        use std::io::Write;
        let _ = writeln!(
            std::io::stderr(),
            "skipped: the tests that need the development data ({why})"
        );
    });
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_missing_sequence_folder_is_named_itself() {
        let dir = std::env::temp_dir().join("ibri-dataset-no-such-sequence");
        let e = Sequence::open(&dir).unwrap_err().to_string();
        assert!(e.starts_with(&format!("{}: ", dir.display())), "{e}");
        assert!(!e.contains("img"), "{e}");
    }

    #[test]
    fn the_default_data_root_lies_beside_the_workspace() {
        let workspace = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        let manifest = std::fs::read_to_string(workspace.join("Cargo.toml")).unwrap();
        assert!(manifest.contains("[workspace]"));
        assert_eq!(
            beside_workspace().canonicalize().ok(),
            workspace.join("../shared/data").canonicalize().ok()
        );
        assert!(beside_workspace().ends_with("shared/data"));
    }

    #[test]
    fn parses_separators_nan_rows_and_rejects_garbage() {
        let p = Path::new("gt.txt");
        let b = parse_groundtruth(
            "1,2,3,4\n5\t6\t7\t8\n9 10 11 12\nNaN,NaN,NaN,NaN\n1,1,0,0\n",
            p,
        )
        .unwrap();
        assert_eq!(b.len(), 5);
        assert_eq!(
            b[0],
            Some(Rect {
                x: 0.0,
                y: 1.0,
                width: 3.0,
                height: 4.0
            })
        );
        assert_eq!(b[2].unwrap().to_one_based(), [9.0, 10.0, 11.0, 12.0]);
        assert_eq!((b[3], b[4]), (None, None));
        assert!(matches!(
            parse_groundtruth("NaN,NaN,NaN,NaN\n", p),
            Err(DatasetError::BadFirstBox { .. })
        ));
        assert!(matches!(
            parse_groundtruth("1,2,3\n", p),
            Err(DatasetError::BadLine { line: 1, .. })
        ));
        assert!(matches!(
            parse_groundtruth("1,2,3,4\na,b,c,d\n", p),
            Err(DatasetError::BadLine { line: 2, .. })
        ));
    }

    #[test]
    fn every_stride_keeps_the_first_frame_and_its_box() {
        let boxes: Vec<Option<Rect>> = (0..7)
            .map(|i| {
                (i != 2).then_some(Rect {
                    x: i as f64,
                    y: 0.0,
                    width: 5.0,
                    height: 5.0,
                })
            })
            .collect();
        let seq = Sequence {
            name: "walk".into(),
            dir: PathBuf::from("walk"),
            frames: (0..7).map(|i| PathBuf::from(format!("{i}.jpg"))).collect(),
            groundtruth: boxes,
            gray: false,
        };
        let third = seq.every(3);
        assert_eq!(third.name, "walk@3");
        assert_eq!(third.frames, ["0.jpg", "3.jpg", "6.jpg"].map(PathBuf::from));
        let xs: Vec<f64> = third.groundtruth.iter().map(|b| b.unwrap().x).collect();
        assert_eq!(xs, [0.0, 3.0, 6.0]);
        assert_eq!(third.initial_box(), seq.initial_box());
        let second = seq.every(2);
        assert_eq!((second.frames.len(), second.groundtruth[1]), (4, None));
        assert_eq!(seq.every(1).name, "walk");
        // A gray run keeps decoding to gray at every stride.
        let gray = seq.in_gray().every(3);
        assert_eq!((gray.name.as_str(), gray.gray), ("walk~gray@3", true));
        assert_eq!(gray.frames, third.frames);
    }

    #[test]
    fn a_negative_stride_runs_backwards_from_the_last_box() {
        // Frames 0..7, the target absent from frame 5 on.
        let seq = Sequence {
            name: "walk".into(),
            dir: PathBuf::from("walk"),
            frames: (0..7).map(|i| PathBuf::from(format!("{i}.jpg"))).collect(),
            groundtruth: (0..7)
                .map(|i| {
                    (i < 5).then_some(Rect {
                        x: i as f64,
                        y: 0.0,
                        width: 5.0,
                        height: 5.0,
                    })
                })
                .collect(),
            gray: false,
        };
        assert_eq!(seq.run_frames(-1), [4, 3, 2, 1, 0]);
        let back = seq.every(-2);
        assert_eq!(back.name, "walk@-2");
        assert_eq!(back.frames, ["4.jpg", "2.jpg", "0.jpg"].map(PathBuf::from));
        assert_eq!(back.initial_box().x, 4.0);
    }

    #[test]
    fn results_round_trip_at_full_precision() {
        let r = Rect {
            x: 561.4561767578125,
            y: 125.39022827148438,
            width: 20.0,
            height: 23.000000000000004,
        };
        let text = format_results(&[r]);
        let back = parse_groundtruth(&text, Path::new("r.txt")).unwrap();
        assert_eq!(back[0], Some(r));
    }
}
