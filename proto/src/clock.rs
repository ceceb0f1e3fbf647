//! Timestamps: CLOCK_MONOTONIC nanoseconds, comparable across the
//! processes of one host (std's `Instant` reads the same clock but cannot be
//! sent to another process).

/// Now, in CLOCK_MONOTONIC nanoseconds.
pub fn monotonic_ns() -> u64 {
    let t = rustix::time::clock_gettime(rustix::time::ClockId::Monotonic);
    t.tv_sec as u64 * 1_000_000_000 + t.tv_nsec as u64
}
