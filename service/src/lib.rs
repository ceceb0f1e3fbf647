//! The IBRI tracking service: the tracker core (`tracker`), its named
//! parameter presets (`presets`), and the tools around it.

pub mod cli;
pub mod dataset;
pub mod eval;
pub mod presets;
pub mod resources;
pub mod synth;
pub mod tracker;
pub mod daemon;
pub mod live;
