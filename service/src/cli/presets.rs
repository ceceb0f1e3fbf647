//! `ibri presets`: the built-in presets as TOML.

use clap::Args;

use ibri_tracker::presets::{self, Preset};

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
        println!("# preset: {name}{default}\n{}", presets::to_toml(&p));
    }
    Ok(())
}
