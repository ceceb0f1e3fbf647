//! Named parameter presets, stored as TOML data beside this file.
//!
//! A preset file may start from another (`base = "NAME"`) and override
//! fields. `--set key=value` overrides work on the same tables, so every
//! field of [`Params`] can be changed without recompiling.

use std::fmt;
use std::path::Path;
use std::str::FromStr;

use thiserror::Error;
use toml::{Table, Value};

use crate::{Algorithm, Params};

/// The built-in presets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Preset {
    /// The authors' final code, to the bit (what loss handling and fusion
    /// are measured against, docs/loss-detection.md).
    IbriReference,
    /// `ibri-reference` that learns less while uncertain and searches for a
    /// lost target.
    IbriRedetect,
    /// `ibri-redetect` with finer scale and aspect-ratio estimation.
    IbriShape,
    /// The paper's equations where the code departs from them.
    Ibri,
    /// `ibri` without the disruptor-aware bucketing.
    IbriNoDa,
    /// ARCF-HC: a single-frame history, no bucketing.
    Arcf,
    /// AutoTrack: automatic spatio-temporal regularisation instead of the
    /// interval term.
    Autotrack,
    /// `ibri-reference` and `autotrack` on every frame: IBRI's box while
    /// they agree, where they part the one that responds best against its
    /// own history and under the other's filter (the default: it measures
    /// best out of fold, docs/fusion.md).
    #[default]
    IbriFused,
}

impl Preset {
    pub const ALL: [Preset; 8] = [
        Preset::IbriReference,
        Preset::IbriRedetect,
        Preset::IbriShape,
        Preset::Ibri,
        Preset::IbriNoDa,
        Preset::Arcf,
        Preset::Autotrack,
        Preset::IbriFused,
    ];

    /// The preset's name, as the CLI, the control messages and preset
    /// files' `base` spell it.
    pub const fn name(self) -> &'static str {
        match self {
            Preset::IbriReference => "ibri-reference",
            Preset::IbriRedetect => "ibri-redetect",
            Preset::IbriShape => "ibri-shape",
            Preset::Ibri => "ibri",
            Preset::IbriNoDa => "ibri-no-da",
            Preset::Arcf => "arcf",
            Preset::Autotrack => "autotrack",
            Preset::IbriFused => "ibri-fused",
        }
    }

    fn toml(self) -> &'static str {
        match self {
            Preset::IbriReference => include_str!("ibri-reference.toml"),
            Preset::IbriRedetect => include_str!("ibri-redetect.toml"),
            Preset::IbriShape => include_str!("ibri-shape.toml"),
            Preset::Ibri => include_str!("ibri.toml"),
            Preset::IbriNoDa => include_str!("ibri-no-da.toml"),
            Preset::Arcf => include_str!("arcf.toml"),
            Preset::Autotrack => include_str!("autotrack.toml"),
            Preset::IbriFused => include_str!("ibri-fused.toml"),
        }
    }

    /// The preset's parameters.
    pub fn params(self) -> Params {
        self.builder()
            .build()
            .expect("built-in presets are valid (tested)")
    }

    /// The preset's parameters with overrides, checked when built.
    pub fn builder(self) -> ParamsBuilder {
        ParamsBuilder {
            preset: self,
            overrides: Vec::new(),
        }
    }
}

impl fmt::Display for Preset {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Preset {
    type Err = PresetError;

    fn from_str(name: &str) -> Result<Preset, PresetError> {
        Preset::ALL
            .into_iter()
            .find(|p| p.name() == name)
            .ok_or_else(|| unknown(name))
    }
}

impl Default for Params {
    fn default() -> Params {
        Preset::default().params()
    }
}

/// Overrides on a preset, by parameter name:
///
/// ```
/// use ibri_tracker::presets::Preset;
///
/// let params = Preset::Ibri
///     .builder()
///     .set("learning_rate", 0.02)
///     .set("bucketing", false)
///     .build()
///     .unwrap();
/// assert!(!params.bucketing);
/// ```
#[derive(Debug, Clone)]
pub struct ParamsBuilder {
    preset: Preset,
    overrides: Vec<String>,
}

impl ParamsBuilder {
    /// Sets parameter `key` (a field of [`Params`]) to `value`, written as
    /// in a preset file (numbers, booleans, names such as `adapt`).
    pub fn set(mut self, key: &str, value: impl fmt::Display) -> ParamsBuilder {
        self.overrides.push(format!("{key}={value}"));
        self
    }

    /// The parameters, or which override is wrong and why.
    pub fn build(self) -> Result<Params, PresetError> {
        load(self.preset.name(), &self.overrides)
    }
}

fn unknown(name: &str) -> PresetError {
    PresetError::Unknown {
        name: name.into(),
        known: Preset::ALL.map(Preset::name).join(", "),
    }
}

#[derive(Debug, Error)]
pub enum PresetError {
    #[error("unknown preset '{name}' (built-in: {known}; or a path to a .toml file)")]
    Unknown { name: String, known: String },
    // Causes are in the messages, not `source`s, so that a chain of
    // causes prints each once.
    #[error("cannot read preset file {path}: {error}")]
    Read { path: String, error: std::io::Error },
    #[error("preset {name}: {error}")]
    Toml {
        name: String,
        error: toml::de::Error,
    },
    #[error("preset {0}: 'base' must be a preset name")]
    BadBase(String),
    #[error(
        "preset {0}: a fused preset file needs a base (its single tracker's \
         fields reach the experts as changes to the base's)"
    )]
    FusedWithoutBase(String),
    #[error("preset {0}: its bases form a cycle")]
    Cycle(String),
    #[error("--set {0}: expected key=value")]
    SetSyntax(String),
    #[error("--set {key}: unknown parameter (known: {known})")]
    SetUnknown { key: String, known: String },
    #[error("invalid parameters: {0}")]
    Invalid(String),
}

/// Loads a preset by built-in name or from a `.toml` path, applies
/// `key=value` overrides and validates the result. On a fused preset a
/// single tracker's parameter, overridden or set by a file on a base, goes
/// to the experts too ([`Params::expert_overrides`]).
pub fn load(name: &str, overrides: &[String]) -> Result<Params, PresetError> {
    let (mut table, changed) = resolve(name, 0)?;
    let known: Vec<String> = table.keys().cloned().collect();
    // What a file on a base and the overrides change of a single tracker's
    // parameters, for a fused tracker's experts.
    let mut single: Vec<String> = (changed.iter())
        .filter(|(key, _)| !fused_reads(key))
        .map(|(key, value)| format!("{key} = {value}"))
        .collect();
    for o in overrides {
        let (key, value) = o
            .split_once('=')
            .ok_or_else(|| PresetError::SetSyntax(o.clone()))?;
        let key = key.trim();
        if !table.contains_key(key) {
            return Err(PresetError::SetUnknown {
                key: key.into(),
                known: known.join(", "),
            });
        }
        table.insert(key.into(), parse_value(value.trim()));
        if !fused_reads(key) {
            single.push(o.trim().into());
        }
    }
    let mut params: Params = Value::Table(table)
        .try_into()
        .map_err(|e: toml::de::Error| PresetError::Invalid(e.to_string()))?;
    // A fused tracker reads only its own parameters: a single tracker's
    // goes to its experts.
    if params.algorithm == Algorithm::Fused {
        params.expert_overrides.extend(single);
    }
    params
        .validate()
        .map_err(|e| PresetError::Invalid(e.to_string()))?;
    Ok(params)
}

/// A value as TOML (numbers, booleans, quoted strings), else a bare string.
fn parse_value(text: &str) -> Value {
    let doc = format!("v = {text}");
    match doc.parse::<Table>() {
        Ok(mut t) => t.remove("v").unwrap_or_else(|| Value::String(text.into())),
        Err(_) => Value::String(text.into()),
    }
}

/// The preset's table with its bases', and the values that files on a base
/// set (a built-in preset's are its own; a file without a base, such as a
/// printed single tracker's preset, is taken whole; a fused one needs a
/// base).
fn resolve(name: &str, depth: usize) -> Result<(Table, Vec<(String, Value)>), PresetError> {
    if depth > Preset::ALL.len() {
        return Err(PresetError::Cycle(name.into()));
    }
    let text = match Preset::from_str(name) {
        Ok(preset) => preset.toml().to_string(),
        Err(_) if name.ends_with(".toml") => {
            std::fs::read_to_string(Path::new(name)).map_err(|error| PresetError::Read {
                path: name.into(),
                error,
            })?
        }
        Err(e) => return Err(e),
    };
    let mut table: Table = text.parse().map_err(|error| PresetError::Toml {
        name: name.into(),
        error,
    })?;
    let algorithm: Option<Algorithm> = table
        .get("algorithm")
        .and_then(|a| a.clone().try_into().ok());
    match table.remove("base") {
        // Whole, its single tracker's fields would be what every expert
        // ignores: the experts keep their own presets' values.
        None if algorithm == Some(Algorithm::Fused) => {
            Err(PresetError::FusedWithoutBase(name.into()))
        }
        None => Ok((table, Vec::new())),
        Some(Value::String(base)) => {
            let (mut merged, mut changed) = resolve(&base, depth + 1)?;
            if Preset::from_str(name).is_err() {
                changed.extend(table.iter().map(|(k, v)| (k.clone(), v.clone())));
            }
            merged.extend(table);
            Ok((merged, changed))
        }
        Some(_) => Err(PresetError::BadBase(name.into())),
    }
}

/// Whether a fused tracker reads parameter `key` itself (the others are its
/// experts').
fn fused_reads(key: &str) -> bool {
    key.starts_with("fusion_") || ["algorithm", "experts", "expert_overrides"].contains(&key)
}

/// The fully resolved preset as TOML text (for `ibri presets`). For a fused
/// tracker only the fields it reads, on the built-in fused preset's base:
/// the others would be read by nothing.
pub fn to_toml(params: &Params) -> String {
    if params.algorithm != Algorithm::Fused {
        return toml::to_string(params).expect("parameters serialise");
    }
    let mut own = Table::try_from(params).expect("parameters serialise");
    own.retain(|key, _| fused_reads(key));
    // The built-in fused preset's base fills the fields the fused tracker
    // does not read, so that the printed preset loads back the same.
    let builtin: Table = Preset::IbriFused
        .toml()
        .parse()
        .expect("a built-in preset parses");
    own.insert("base".into(), builtin["base"].clone());
    toml::to_string(&own).expect("a table serialises")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Algorithm, CosineWindow, HistoryShift, HistoryTerm};

    /// A new folder for a test's preset files (the caller removes it).
    fn scratch_dir(test: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("ibri-{test}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn every_builtin_loads_and_validates() {
        for preset in Preset::ALL {
            let params = load(preset.name(), &[]).unwrap_or_else(|e| panic!("{preset}: {e}"));
            assert_eq!(preset.params(), params);
            assert_eq!(preset.name().parse::<Preset>().unwrap(), preset);
        }
        assert_eq!(Params::default(), Preset::IbriFused.params());
    }

    #[test]
    fn presets_differ_exactly_where_the_algorithm_document_says() {
        let reference = load("ibri-reference", &[]).unwrap();
        let paper = load("ibri", &[]).unwrap();
        assert_eq!(paper.history_term, HistoryTerm::Spectrum);
        assert_eq!(paper.history_shift, HistoryShift::ToPeak);
        let back = Params {
            history_term: HistoryTerm::Spatial,
            history_shift: HistoryShift::Accumulate,
            ..paper.clone()
        };
        assert_eq!(back, reference);
        let no_da = load("ibri-no-da", &[]).unwrap();
        assert_eq!(
            Params {
                bucketing: true,
                ..no_da
            },
            paper
        );
        let arcf = load("arcf", &[]).unwrap();
        assert_eq!(
            (arcf.history_length, arcf.admm_lambda, arcf.bucketing),
            (1, 0.01, false)
        );
        let autotrack = load("autotrack", &[]).unwrap();
        assert_eq!(
            (autotrack.algorithm, autotrack.cosine_window),
            (Algorithm::Autotrack, CosineWindow::HannInterior)
        );
        assert_eq!(reference.algorithm, Algorithm::Ibri);
    }

    #[test]
    fn overrides_apply_and_bad_ones_are_named() {
        let p = load(
            "ibri",
            &["admm_lambda=2.5".into(), "bucketing=false".into()],
        )
        .unwrap();
        assert_eq!((p.admm_lambda, p.bucketing), (2.5, false));
        let p = load("ibri", &["history_term=spatial".into()]).unwrap();
        assert_eq!(p.history_term, HistoryTerm::Spatial);
        assert!(matches!(
            load("ibri", &["nope=1".into()]),
            Err(PresetError::SetUnknown { .. })
        ));
        assert!(matches!(
            load("ibri", &["admm_lambda".into()]),
            Err(PresetError::SetSyntax(_))
        ));
        assert!(matches!(
            load("ibri", &["admm_lambda=x".into()]),
            Err(PresetError::Invalid(_))
        ));
        assert!(matches!(
            load("ibri", &["scale_step=0.5".into()]),
            Err(PresetError::Invalid(_))
        ));
        assert!(matches!(
            load("nope", &[]),
            Err(PresetError::Unknown { .. })
        ));
        // A fused preset's experts: two to four single trackers' presets.
        for experts in [
            r#"["ibri"]"#,
            r#"["ibri", "ibri", "ibri", "ibri", "ibri"]"#,
            r#"["ibri", "ibri-fused"]"#,
            r#"["ibri", "nope"]"#,
        ] {
            let err = load("ibri-fused", &[format!("experts={experts}")]).unwrap_err();
            assert!(
                matches!(&err, PresetError::Invalid(m) if m.contains("experts")),
                "{experts}: {err}"
            );
        }
        let p = load("ibri-fused", &[r#"experts=["arcf", "autotrack"]"#.into()]).unwrap();
        assert_eq!(p.experts, ["arcf", "autotrack"]);
    }

    #[test]
    fn a_single_trackers_override_on_a_fused_preset_reaches_every_expert() {
        let p = load(
            "ibri-fused",
            &["search_area_scale = 4".into(), "fusion_bias=1".into()],
        )
        .unwrap();
        assert_eq!(p.expert_overrides, ["search_area_scale = 4"]);
        assert_eq!(p.fusion_bias, 1.0);
        let experts = p.validated_experts().unwrap();
        assert_eq!(experts.len(), 2);
        for e in &experts {
            assert_eq!(e.search_area_scale, 4.0);
            assert_eq!(e.fusion_bias, 0.0, "the fused tracker's own stay its own");
        }
        assert_eq!(experts[1].algorithm, Algorithm::Autotrack);
        // A single tracker keeps its overrides to itself.
        let single = load("autotrack", &["search_area_scale=4".into()]).unwrap();
        assert!(single.expert_overrides.is_empty());
        // An override no expert takes names the expert.
        let err = load("ibri-fused", &[r#"expert_overrides=["nope=1"]"#.into()]).unwrap_err();
        assert!(
            matches!(&err, PresetError::Invalid(m) if m.contains("expert ibri-reference")),
            "{err}"
        );
        // An expert may be a preset file, the overrides on top of it.
        let dir = scratch_dir("expert");
        let file = dir.join("wide.toml");
        std::fs::write(&file, "base = \"autotrack\"\nsearch_area_scale = 6.0\n").unwrap();
        let experts = format!(
            r#"experts=["ibri-reference", {:?}]"#,
            file.to_str().unwrap()
        );
        let p = load("ibri-fused", &[experts, "learning_rate=0.02".into()]).unwrap();
        let experts = p.validated_experts().unwrap();
        assert_eq!(
            experts
                .iter()
                .map(|e| e.search_area_scale)
                .collect::<Vec<_>>(),
            [5.0, 6.0]
        );
        assert!(experts.iter().all(|e| e.learning_rate == 0.02));
        // A file on a fused base passes its single tracker's values on as
        // --set does; a printed fused preset has only its own fields, and
        // loads back the same.
        let delta = dir.join("delta.toml");
        std::fs::write(&delta, "base = \"ibri-fused\"\nadmm_lambda = 2.5\n").unwrap();
        let p = load(delta.to_str().unwrap(), &[]).unwrap();
        assert_eq!(p.expert_overrides, ["admm_lambda = 2.5"]);
        assert!(p
            .validated_experts()
            .unwrap()
            .iter()
            .all(|e| e.admm_lambda == 2.5));
        let printed = dir.join("printed.toml");
        let text = to_toml(&Preset::IbriFused.params());
        assert!(!text.contains("learning_rate") && text.contains("fusion_bias"));
        std::fs::write(&printed, text).unwrap();
        assert_eq!(
            load(printed.to_str().unwrap(), &[]).unwrap(),
            Preset::IbriFused.params()
        );
        // A whole fused file, without a base, is refused: nothing would
        // read its single tracker's fields.
        let whole = dir.join("whole.toml");
        let mut table = Table::try_from(Preset::IbriFused.params()).unwrap();
        table.insert("search_area_scale".into(), Value::Float(6.0));
        std::fs::write(&whole, toml::to_string(&table).unwrap()).unwrap();
        let err = load(whole.to_str().unwrap(), &[]).unwrap_err();
        assert!(matches!(err, PresetError::FusedWithoutBase(_)), "{err}");
        std::fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn printed_preset_loads_back_identically() {
        let p = load("arcf", &[]).unwrap();
        let dir = scratch_dir("preset");
        let file = dir.join("mine.toml");
        std::fs::write(&file, to_toml(&p)).unwrap();
        assert_eq!(load(file.to_str().unwrap(), &[]).unwrap(), p);
        std::fs::remove_dir_all(dir).unwrap();
    }
}
