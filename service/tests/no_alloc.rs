//! The per-frame path allocates nothing: after a warm-up (buffers sized at
//! initialisation, or grown once to the largest patch seen), `update` makes
//! no heap allocation at all. A counting global allocator proves it.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use ibri_proto::PixelFormat;
use ibri_service::resources;
use ibri_service::synth::{render, SynthConfig};
use ibri_tracker::presets;
use ibri_tracker::{Frame, TrackStatus, Tracker};

struct Counting;

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.with(Cell::get) {
            COUNT.with(|c| c.set(c.get() + 1));
        }
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNTING.with(Cell::get) {
            COUNT.with(|c| c.set(c.get() + 1));
        }
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

/// Allocations in updates 30..60 with `preset`, and how many of those
/// updates reported the target lost (a canopy hides it from frame 32 on
/// when `hidden`).
fn allocations_in_steady_state(colour: bool, preset: &str, hidden: bool) -> (usize, usize) {
    let scene = render(&SynthConfig {
        frames: 60,
        occlusion: hidden.then_some((32, 28)),
        distractor: !hidden,
        ..SynthConfig::default()
    });
    // Colour frames: the gray scene tinted, so the colour test passes.
    let frames: Vec<Vec<u8>> = scene
        .frames
        .iter()
        .map(|f| {
            if colour {
                f.data
                    .iter()
                    .flat_map(|&v| [v, v / 2 + 40, 255 - v])
                    .collect()
            } else {
                f.data.clone()
            }
        })
        .collect();
    let format = if colour {
        PixelFormat::Rgb8
    } else {
        PixelFormat::Gray8
    };
    let (w, h) = (scene.frames[0].width, scene.frames[0].height);
    let params = presets::load(preset, &[]).unwrap();
    let table = resources::colornames(None).unwrap();
    let view = |k: usize| Frame::packed(&frames[k], w, h, format).unwrap();
    let mut tracker =
        Tracker::with_colornames(&params, table, &view(0), scene.truth[0].unwrap()).unwrap();
    for k in 1..30 {
        tracker.update(&view(k));
    }
    COUNT.with(|c| c.set(0));
    let mut lost = 0;
    COUNTING.with(|c| c.set(true));
    for k in 30..60 {
        lost += (tracker.update(&view(k)).status == TrackStatus::Lost) as usize;
    }
    COUNTING.with(|c| c.set(false));
    (COUNT.with(Cell::get), lost)
}

#[test]
fn update_does_not_allocate_on_gray_frames() {
    assert_eq!(
        allocations_in_steady_state(false, "ibri-reference", false).0,
        0
    );
}

#[test]
fn update_does_not_allocate_on_colour_frames() {
    assert_eq!(
        allocations_in_steady_state(true, "ibri-reference", false).0,
        0
    );
}

#[test]
fn searching_for_a_lost_target_does_not_allocate() {
    let (allocations, lost) = allocations_in_steady_state(false, "ibri-redetect", true);
    assert!(lost >= 20, "only {lost} lost updates");
    assert_eq!(allocations, 0);
}

#[test]
fn scale_and_aspect_estimation_do_not_allocate() {
    assert_eq!(allocations_in_steady_state(true, "ibri-shape", false).0, 0);
}

#[test]
fn autotrack_and_the_fused_experts_do_not_allocate() {
    for preset in ["autotrack", "ibri-fused"] {
        for colour in [false, true] {
            let allocations = allocations_in_steady_state(colour, preset, false).0;
            assert_eq!(allocations, 0, "{preset}, colour {colour}");
        }
    }
}

#[test]
fn the_counter_sees_allocations() {
    COUNT.with(|c| c.set(0));
    COUNTING.with(|c| c.set(true));
    let v: Vec<u8> = std::hint::black_box(Vec::with_capacity(16));
    COUNTING.with(|c| c.set(false));
    drop(v);
    assert_eq!(COUNT.with(Cell::get), 1);
}
