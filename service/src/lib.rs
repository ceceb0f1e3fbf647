//! The IBRI tracking service: the tracker core (`tracker`), its named
//! parameter presets (`presets`), and the tools around it.

pub mod presets;
pub mod tracker;
pub mod dataset;
pub mod eval;
pub mod synth;
pub mod resources;
pub mod cli;
