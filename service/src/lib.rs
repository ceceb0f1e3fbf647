//! The IBRI tracking service: the engine and daemon that run `ibri-tracker`
//! trackers on shared-memory camera streams, and the tools around them.

pub mod bridge;
pub mod cli;
pub mod daemon;
pub mod eval;
pub mod follow;
#[cfg(feature = "gstreamer")]
pub mod pipeline;
pub mod replay;
pub mod resources;
pub mod synth;
