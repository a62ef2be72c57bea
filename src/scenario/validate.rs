//! The value checks every part of the resolution shares, and the one-line error they
//! build: a key and the reason its value is refused.

use super::ScenarioError;
use crate::actuator::thesis;
use std::path::Path;

/// The error for `key` of `file`, on one line.
pub(super) fn err(file: &Path, key: impl Into<String>, reason: impl Into<String>) -> ScenarioError {
    // Messages from serde, toml and the URDF loader may carry line breaks; errors are one line.
    let one_line = |s: String| s.split_whitespace().collect::<Vec<_>>().join(" ");
    ScenarioError {
        file: file.display().to_string(),
        key: one_line(key.into()),
        reason: one_line(reason.into()),
    }
}

/// `v`, if it is finite and > 0.
pub(super) fn positive(path: &Path, key: &str, v: f64) -> Result<f64, ScenarioError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(err(
            path,
            key,
            format!("must be a positive finite number, got {v}"),
        ))
    }
}

/// `v`, if it is finite and ≥ 0.
pub(super) fn non_negative(path: &Path, key: &str, v: f64) -> Result<f64, ScenarioError> {
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(err(
            path,
            key,
            format!("must be a finite number ≥ 0, got {v}"),
        ))
    }
}

/// `v`, if it is finite.
pub(super) fn finite(path: &Path, key: &str, v: f64) -> Result<f64, ScenarioError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(err(path, key, format!("must be a finite number, got {v}")))
    }
}

/// The damping of a thesis Table 3 damper preset, N·m·s/rad.
pub(super) fn damper(path: &Path, key: &str, name: &str) -> Result<f64, ScenarioError> {
    thesis::damper_preset(name).ok_or_else(|| {
        err(
            path,
            key,
            format!(
                "unknown damper preset '{name}' (thesis Table 3 names: {})",
                thesis::DAMPER_NAMES.join(", ")
            ),
        )
    })
}

/// [`positive`] on a value that may be absent.
pub(super) fn optional_positive(
    path: &Path,
    key: &str,
    v: Option<f64>,
) -> Result<Option<f64>, ScenarioError> {
    v.map(|v| positive(path, key, v)).transpose()
}
