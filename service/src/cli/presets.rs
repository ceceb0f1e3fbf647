//! `ibri presets`: the built-in presets as TOML.

use clap::Args;

use ibri_tracker::presets::{self, Preset};
use ibri_tracker::Algorithm;

/// What a fused preset's printout would otherwise suggest: that its
/// single-tracker fields are read.
const FUSED_NOTE: &str = "\
# A fused tracker reads only algorithm, experts, expert_overrides and the
# fusion_ values; each expert takes its other parameters from its own preset,
# with expert_overrides (\"key=value\" strings) on top.";

#[derive(Debug, Args)]
pub(crate) struct PresetsArgs {
    /// Print only this preset (a name or a .toml file), fully resolved.
    name: Option<String>,
}

pub(crate) fn run(args: PresetsArgs) -> anyhow::Result<()> {
    let names: Vec<String> = match args.name {
        Some(n) => vec![n],
        None => Preset::ALL.iter().map(|p| p.name().to_string()).collect(),
    };
    for name in names {
        let p = presets::load(&name, &[])?;
        let default = if name == Preset::default().name() {
            " (default)"
        } else {
            ""
        };
        println!("# preset: {name}{default}");
        if p.algorithm == Algorithm::Fused {
            println!("{FUSED_NOTE}");
        }
        println!("{}", presets::to_toml(&p));
    }
    Ok(())
}
