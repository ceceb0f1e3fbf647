//! A camera process: publishes a sequence folder (or `ibri synth` output)
//! into shared memory at a chosen frame rate, copying each frame's rows
//! straight into the loaned buffer.
//!
//!     cargo run --release -p ibri-client --example camera -- SEQ [FPS] [CAMERA] [INSTANCE]

use std::time::{Duration, Instant};

use ibri_client::proto::{clock, Instance};
use ibri_client::Connection;
use ibri_dataset::{images, Sequence};

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let seq = Sequence::open(args.first().map(String::as_str).unwrap_or(".").as_ref())?;
    let fps: f64 = args.get(1).map(|s| s.parse()).transpose()?.unwrap_or(30.0);
    let name = args.get(2).map(String::as_str).unwrap_or("camera0");
    let instance = Instance::new(args.get(3).map(String::as_str).unwrap_or("ibri"))?;

    let first = images::decode(&seq.frames[0])?;
    let connection = Connection::open(&instance)?;
    let mut camera = connection.camera(name, first.data.len())?;
    let start = Instant::now();
    for (k, path) in seq.frames.iter().enumerate() {
        let img = images::decode(path)?;
        if let Some(wait) =
            (start + Duration::from_secs_f64(k as f64 / fps)).checked_duration_since(Instant::now())
        {
            std::thread::sleep(wait);
        }
        let capture_ns = clock::monotonic_ns();
        let row = img.width * img.format.bytes_per_pixel();
        // The pixels go straight into shared memory: no intermediate copy.
        let mut loan = camera.loan(img.width as u32, img.height as u32, row as u32, img.format)?;
        loan.write_rows(&img.data, row)?;
        let sequence = camera.publish(loan, capture_ns)?;
        println!(
            "published frame {sequence} ({} readers)",
            camera.subscribers()
        );
    }
    Ok(())
}
