//! Programs that use the running service through the client library: a
//! camera replaying a sequence, a follower printing a target's boxes, and
//! the latency statistics they share.

pub mod camera;
pub mod follow;
pub mod latency;
