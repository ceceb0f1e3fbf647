//! The IBRI tracking service: the tracker core (`tracker`), its named
//! parameter presets (`presets`), and the tools around it.

pub mod cli;
pub mod daemon;
pub mod dataset;
pub mod eval;
pub mod live;
pub mod presets;
pub mod resources;
pub mod synth;
pub mod tracker;
