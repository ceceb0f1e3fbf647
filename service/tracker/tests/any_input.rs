//! Whatever a camera sends and whatever box and overrides a client asks
//! for, a tracker of any preset either refuses to start with the reason,
//! or starts and then reports a finite box for every frame: frames flat or
//! noisy, of any size and pixel format, changing from one frame to the
//! next. The update is the service's hot path, where a panic would take
//! down a worker and an unbounded allocation the daemon.

use ibri_tracker::presets::Preset;
use ibri_tracker::{Frame, PixelFormat, Rect, TrackStatus, Tracker, TrackerError, MAX_BOX_FRAMES};
use proptest::prelude::*;
use std::sync::mpsc::RecvTimeoutError;
use std::sync::LazyLock;

/// A frame's pixels: its size, format and content.
#[derive(Debug, Clone)]
struct Image {
    width: usize,
    height: usize,
    format: PixelFormat,
    pixels: Vec<u8>,
}

impl Image {
    fn frame(&self) -> Frame<'_> {
        Frame::packed(&self.pixels, self.width, self.height, self.format).expect("packed")
    }
}

const FORMATS: [PixelFormat; 5] = [
    PixelFormat::Gray8,
    PixelFormat::Rgb8,
    PixelFormat::Bgr8,
    PixelFormat::Rgba8,
    PixelFormat::Bgra8,
];

/// Flat (one value), a ramp, or random pixels.
fn image() -> impl Strategy<Value = Image> {
    (1usize..=160, 1usize..=120, 0..FORMATS.len(), 0u8..3).prop_flat_map(
        |(width, height, f, content)| {
            let format = FORMATS[f];
            let len = width * height * format.bytes_per_pixel();
            let pixels = match content {
                0 => any::<u8>().prop_map(move |v| vec![v; len]).boxed(),
                1 => Just((0..len).map(|i| (i % 251) as u8).collect()).boxed(),
                _ => proptest::collection::vec(any::<u8>(), len).boxed(),
            };
            pixels.prop_map(move |pixels| Image {
                width,
                height,
                format,
                pixels,
            })
        },
    )
}

/// Boxes inside, across the border of and outside a frame of up to 160 x
/// 120, from a fraction of a pixel to larger than the frame.
fn rect() -> impl Strategy<Value = Rect> {
    let side = prop_oneof![0.2f64..4.0, 4.0f64..60.0, 60.0f64..300.0];
    (-80.0f64..200.0, -80.0f64..160.0, side.clone(), side).prop_map(|(x, y, width, height)| Rect {
        x,
        y,
        width,
        height,
    })
}

proptest! {
    // A failing case is printed in full (shrunk, for at most two minutes:
    // each try of a case that runs on takes `CASE_TIME_LIMIT`); an
    // integration test has no source file beside it for proptest's
    // regression files.
    #![proptest_config(ProptestConfig {
        cases: 256,
        failure_persistence: None,
        max_shrink_time: 120_000,
        ..ProptestConfig::default()
    })]

    #[test]
    fn any_preset_starts_or_says_why_and_then_reports_finite_boxes(
        preset in 0..Preset::ALL.len(),
        first in image(),
        init in rect(),
        later in proptest::collection::vec(image(), 1..4),
        repeats in 1usize..4,
    ) {
        let preset = Preset::ALL[preset];
        let (w, h) = (first.width as f64, first.height as f64);
        let tracker = Tracker::new(&preset.params(), &first.frame(), init);
        // The checks in the order the tracker makes them.
        let small = init.width < 1.0 || init.height < 1.0;
        let large = init.width > MAX_BOX_FRAMES * w || init.height > MAX_BOX_FRAMES * h;
        let outside = init.x >= w || init.y >= h || init.x + init.width <= 0.0
            || init.y + init.height <= 0.0;
        let mut tracker = match tracker {
            Err(TrackerError::TooSmall(_)) => {
                prop_assert!(small);
                return Ok(());
            }
            Err(TrackerError::OutsideFrame { .. }) => {
                prop_assert!(!small && outside);
                return Ok(());
            }
            Err(TrackerError::TooLarge { .. }) => {
                prop_assert!(!small && !outside && large);
                return Ok(());
            }
            Err(e) => return Err(TestCaseError::fail(format!("{}: {e}", preset.name()))),
            Ok(t) => {
                prop_assert!(!small && !large && !outside);
                t
            }
        };
        for image in later.iter().cycle().take(repeats * later.len()) {
            let e = tracker.update(&image.frame());
            let what = format!("{} on {}x{} {:?}", preset.name(), image.width, image.height, image.format);
            prop_assert!(e.rect.is_finite(), "{what}: {:?}", e.rect);
            prop_assert!(e.rect.width > 0.0 && e.rect.height > 0.0, "{what}: {:?}", e.rect);
            prop_assert!(e.confidence.is_finite() && e.scale.is_finite(), "{what}: {e:?}");
            if !e.rect.overlaps_image(image.width, image.height) {
                prop_assert_eq!(e.status, TrackStatus::Lost, "{}", what);
            }
            prop_assert_eq!(tracker.rect(), e.rect, "{}", what);
        }
    }

    /// Overrides reach the daemon from any client: whatever values pass
    /// validation, the tracker starts and tracks, in bounded time and
    /// memory (a value the bounds miss fails the case after
    /// `CASE_TIME_LIMIT`, naming the parameters, or aborts the test on its
    /// allocation).
    #[test]
    fn any_overrides_are_refused_or_start_and_track(
        preset in 0..Preset::ALL.len(),
        sets in proptest::collection::vec((any::<prop::sample::Index>(), 0..VALUES.len()), 1..4),
        image in image(),
    ) {
        let preset = Preset::ALL[preset];
        let mut builder = preset.builder();
        for (name, value) in &sets {
            builder = builder.set(name.get(&PARAMETER_NAMES).as_str(), VALUES[*value]);
        }
        let Ok(params) = builder.build() else {
            return Ok(());
        };
        let what = format!("{} {:?}", preset.name(), params);
        let init = Rect { x: 0.0, y: 0.0, width: image.width as f64, height: image.height as f64 };
        // On a thread of its own, so that a case that runs on is a failure
        // that names its parameters rather than a test that never ends.
        let (done, outcome) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let rects = Tracker::new(&params, &image.frame(), init)
                .map(|mut t| (0..3).map(|_| t.update(&image.frame()).rect).collect::<Vec<_>>());
            let _ = done.send(rects.map_err(|e| e.to_string()));
        });
        let rects = match outcome.recv_timeout(CASE_TIME_LIMIT) {
            Ok(Ok(rects)) => rects,
            Ok(Err(e)) => return Err(TestCaseError::fail(format!("{what}: {e}"))),
            Err(RecvTimeoutError::Timeout) => return Err(TestCaseError::fail(format!("{what}: still running after {CASE_TIME_LIMIT:?}"))),
            Err(RecvTimeoutError::Disconnected) => return Err(TestCaseError::fail(format!("{what}: panicked (its message above)"))),
        };
        for rect in rects {
            prop_assert!(rect.is_finite(), "{what}: {rect:?}");
        }
    }
}

/// Far beyond what any case within the bounds takes (the whole test, 256
/// cases of each property, runs in seconds).
const CASE_TIME_LIMIT: std::time::Duration = std::time::Duration::from_secs(60);

/// Values for any parameter: bounds, zeros, negatives, huge and tiny, as
/// reals and as integers (an integer parameter refuses `1e6`).
const VALUES: [&str; 18] = [
    "0",
    "1",
    "2",
    "3",
    "0.5",
    "1e-6",
    "1e6",
    "1e12",
    "-1",
    "255",
    "16",
    "8",
    "1.0001",
    "100",
    "100000",
    "4000000000",
    "true",
    "false",
];

/// The numeric and boolean parameters, as `ibri presets` prints them.
static PARAMETER_NAMES: LazyLock<Vec<String>> = LazyLock::new(|| {
    let printout = ibri_tracker::presets::to_toml(&Preset::IbriReference.params());
    printout
        .lines()
        .filter_map(|l| l.split_once(" = "))
        .filter(|(_, v)| !v.starts_with(['"', '[']))
        .map(|(k, _)| k.to_string())
        .collect()
});

/// The cases the property first found: a box twice as large as a
/// one-pixel frame (its scale limits would cross) and a box a pixel and a
/// half wide (which AutoTrack's whole-pixel box, shrunk, would round to
/// nothing).
#[test]
fn a_box_twice_the_frame_or_a_pixel_wide_tracks_on() {
    let ramp = |width, height| Image {
        width,
        height,
        format: PixelFormat::Gray8,
        pixels: (0..width * height).map(|i| (i * 7 % 251) as u8).collect(),
    };
    let cases = [
        (
            ramp(1, 1),
            Rect {
                x: -1.0,
                y: -1.0,
                width: 2.0,
                height: 2.0,
            },
        ),
        (
            ramp(74, 47),
            Rect {
                x: 0.0,
                y: 0.0,
                width: 1.6,
                height: 94.0,
            },
        ),
    ];
    for preset in Preset::ALL {
        for (image, init) in &cases {
            let mut t = Tracker::new(&preset.params(), &image.frame(), *init).unwrap();
            for _ in 0..3 {
                let r = t.update(&ramp(1, 1).frame()).rect;
                assert!(
                    r.is_finite() && r.width > 0.0 && r.height > 0.0,
                    "{}: {r:?}",
                    preset.name()
                );
            }
        }
    }
}
