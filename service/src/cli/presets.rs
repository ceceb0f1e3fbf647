//! `ibri presets`: the built-in presets as TOML.

use clap::Args;

use ibri_tracker::presets::{self, Preset};
use ibri_tracker::Algorithm;

/// How a fused preset's printout reads.
const FUSED_NOTE: &str = "\
# A fused tracker: the fields it reads. Its experts take the others from
# their own presets, with expert_overrides (\"key=value\" strings) on top; a
# single tracker's parameter added to this file goes there too.";

#[derive(Debug, Args)]
pub(crate) struct PresetsArgs {
    /// Print only this preset (a name or a .toml file), fully resolved (a
    /// fused one: the fields it reads, on a base).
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
