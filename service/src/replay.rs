//! A camera process: replays a sequence folder into a camera stream at a
//! chosen frame rate, or in lock-step with the daemon (each frame published
//! only once every target on the camera has processed the previous one, so
//! no frame is skipped: the service then computes exactly what `ibri track`
//! does).

use std::time::{Duration, Instant};

use anyhow::Context;
use ibri_client::Connection;
use ibri_proto::{clock, Instance};

use ibri_dataset::images;
use ibri_dataset::Sequence;

#[derive(Debug, Clone)]
pub struct ReplayOptions {
    /// Frames per second; 0 publishes as fast as frames decode.
    pub fps: f64,
    /// Before the first frame, wait until this many targets are registered
    /// on the camera and their workers read it (0: wait for any reader).
    pub wait_targets: usize,
    /// After each frame, wait until those targets have processed it.
    pub lockstep: bool,
    /// Start at once, waiting for nothing.
    pub no_wait: bool,
    /// How long to wait for readers, targets and updates.
    pub timeout: Duration,
    /// Replay the sequence for this long (its frames decoded once, up
    /// front), forwards then backwards (see [`looped_frame`]), instead of
    /// once.
    pub duration: Option<Duration>,
}

impl Default for ReplayOptions {
    fn default() -> Self {
        ReplayOptions {
            fps: 30.0,
            wait_targets: 0,
            lockstep: false,
            no_wait: false,
            timeout: Duration::from_secs(30),
            duration: None,
        }
    }
}

fn wait_until(
    timeout: Duration,
    what: &str,
    mut ok: impl FnMut() -> anyhow::Result<bool>,
) -> anyhow::Result<()> {
    let deadline = Instant::now() + timeout;
    while !ok()? {
        anyhow::ensure!(
            Instant::now() < deadline,
            "timed out after {timeout:?} waiting for {what}"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    Ok(())
}

/// The frame (0-based) a looped replay of `frames` frames publishes as its
/// `k`-th: forwards, then backwards, and so on, so that the target moves on
/// smoothly instead of jumping back to its start at each turn.
pub fn looped_frame(k: usize, frames: usize) -> usize {
    if frames < 2 {
        return 0;
    }
    let period = 2 * (frames - 1);
    let at = k % period;
    at.min(period - at)
}

fn sleep_until(t: Instant) {
    if let Some(wait) = t.checked_duration_since(Instant::now()) {
        std::thread::sleep(wait);
    }
}

/// Decodes frame `k` (0-based) of `seq`; one whose JPEG data ends early is
/// published as decoded, with a warning.
fn decode_frame(seq: &Sequence, k: usize) -> anyhow::Result<images::Image> {
    let img = seq.decode(k)?;
    if img.truncated {
        let path = seq.frames[k].display();
        eprintln!("warning: {path}: {}", images::TRUNCATED);
    }
    Ok(img)
}

/// Publishes every frame of `seq` as camera `name`; returns the number of
/// frames published.
pub fn replay(
    instance: &Instance,
    name: &str,
    seq: &Sequence,
    opts: &ReplayOptions,
) -> anyhow::Result<u64> {
    // The first frame; with a duration, every frame (replayed in a loop).
    let mut decoded = vec![decode_frame(seq, 0)?];
    let connection = Connection::open(instance)?;
    let mut camera = connection.camera(name, decoded[0].data.len())?;
    let lockstep = opts.lockstep && opts.wait_targets > 0;
    let mut updates = if lockstep {
        Some(connection.updates()?)
    } else {
        None
    };
    if opts.wait_targets > 0 {
        // Every target registered, and every worker that runs one reading.
        let mut client = connection.control()?;
        let mut readers = 1;
        wait_until(opts.timeout, "the targets to start", || {
            let targets: Vec<_> = client
                .list_targets()
                .unwrap_or_default()
                .into_iter()
                .filter(|t| t.camera == name)
                .collect();
            let mut workers: Vec<usize> = targets.iter().map(|t| t.worker).collect();
            workers.sort_unstable();
            workers.dedup();
            readers = workers.len();
            Ok(targets.len() >= opts.wait_targets)
        })?;
        wait_until(opts.timeout, "the daemon to subscribe", || {
            Ok(camera.subscribers() >= readers)
        })?;
    } else if !opts.no_wait {
        wait_until(opts.timeout, "a reader", || Ok(camera.subscribers() >= 1))?;
    }
    camera.connect_readers()?;
    let period = if opts.fps > 0.0 {
        Duration::from_secs_f64(1.0 / opts.fps)
    } else {
        Duration::ZERO
    };
    if opts.duration.is_some() {
        for k in 1..seq.frames.len() {
            decoded.push(decode_frame(seq, k)?);
        }
    }
    let start = Instant::now();
    let mut published = 0u64;
    for k in 0.. {
        if opts.duration.is_none() && k == seq.frames.len() {
            break;
        }
        // Read the frame out into shared memory half a period ahead, then
        // publish it at its due time, as a camera's readout fills its buffer
        // before the frame is handed over: the copy (0.75 ms for a gray 4K frame
        // here) then never competes with the daemon's wake-up for a core,
        // and right after a publish the daemon has the machine to itself.
        let due = start + period * k as u32;
        sleep_until(due.checked_sub(period / 2).unwrap_or(due));
        let img = match opts.duration {
            Some(d) if start.elapsed() >= d => break,
            Some(_) => std::borrow::Cow::Borrowed(&decoded[looped_frame(k, decoded.len())]),
            None if k == 0 => std::borrow::Cow::Borrowed(&decoded[0]),
            None => std::borrow::Cow::Owned(decode_frame(seq, k)?),
        };
        let stride = (img.width * img.format.bytes_per_pixel()) as u32;
        let loan = camera
            .loan_copy(
                &img.data,
                img.width as u32,
                img.height as u32,
                stride,
                img.format,
            )
            .with_context(|| format!("writing frame {}", k + 1))?;
        sleep_until(due);
        // A replayed frame is captured when it is published: its pixels
        // are already in memory, as after a camera's readout.
        let sequence = camera
            .publish(loan, clock::monotonic_ns())
            .with_context(|| format!("publishing frame {}", k + 1))?;
        published += 1;
        if let Some(u) = &mut updates {
            let mut seen = 0;
            wait_until(opts.timeout, "the targets to process the frame", || {
                while let Some(up) = u.try_next()? {
                    if up.camera.as_str() == name && up.frame_sequence == sequence {
                        seen += 1;
                    }
                }
                Ok(seen >= opts.wait_targets)
            })?;
        }
    }
    Ok(published)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_loop_turns_back_at_each_end_without_a_jump() {
        let order: Vec<usize> = (0..10).map(|k| looped_frame(k, 4)).collect();
        assert_eq!(order, [0, 1, 2, 3, 2, 1, 0, 1, 2, 3]);
        assert_eq!(looped_frame(7, 1), 0);
        for k in 0..100 {
            assert!(looped_frame(k, 5).abs_diff(looped_frame(k + 1, 5)) == 1);
        }
    }
}
