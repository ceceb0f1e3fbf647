//! Locating what the tracker reads at start-up: the Color Names table
//! (built in; a file may override it).

use std::path::{Path, PathBuf};
use std::sync::Arc;

use thiserror::Error;

use ibri_tracker::ColorNames;

/// The environment variable naming the Color Names table.
pub const COLORNAMES_ENV: &str = "IBRI_COLORNAMES";

#[derive(Debug, Error)]
pub enum ResourceError {
    #[error("cannot read the Color Names table {path}: {message}")]
    BadColorNames { path: PathBuf, message: String },
}

/// The table at `explicit`, else at `$IBRI_COLORNAMES`, else the built-in
/// one.
pub fn colornames(explicit: Option<&Path>) -> Result<Arc<ColorNames>, ResourceError> {
    let Some(path) = explicit
        .map(Path::to_path_buf)
        .or_else(|| std::env::var_os(COLORNAMES_ENV).map(PathBuf::from))
    else {
        return Ok(ColorNames::builtin());
    };
    let bad = |message: String| ResourceError::BadColorNames {
        path: path.clone(),
        message,
    };
    let bytes = std::fs::read(&path).map_err(|e| bad(e.to_string()))?;
    Ok(Arc::new(
        ColorNames::from_bytes(&bytes).map_err(|e| bad(e.to_string()))?,
    ))
}
