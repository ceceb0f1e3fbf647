//! The tracker in a program of its own: frames from image files, the first
//! box from the command line (0-based x,y,width,height), a box per frame out.
//!
//!     cargo run --release -p ibri-tracker --example track -- X,Y,W,H FRAME...

use ibri_tracker::{presets::Preset, Frame, PixelFormat, Rect, Tracker};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let b: Vec<f64> = args[0]
        .split(',')
        .map(str::parse)
        .collect::<Result<_, _>>()?;
    let init = Rect {
        x: b[0],
        y: b[1],
        width: b[2],
        height: b[3],
    };
    let load = |path: &String| image::open(path).map(|i| i.to_rgb8());
    let first = load(&args[1])?;
    let (w, h) = (first.width() as usize, first.height() as usize);
    let frame = Frame::packed(&first, w, h, PixelFormat::Rgb8)?;
    let mut tracker = Tracker::new(&Preset::default().params(), &frame, init)?;
    for path in &args[2..] {
        let e = tracker.update(&Frame::packed(&load(path)?, w, h, PixelFormat::Rgb8)?);
        println!(
            "{path}: {:?} {} {:.1}",
            e.rect,
            e.status.name(),
            e.confidence
        );
    }
    Ok(())
}
