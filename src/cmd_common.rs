//! What every command shares at the edge: the logging interval from a rate, and the
//! output folder made ready before a run.

use anyhow::{bail, Context, Result};
use std::path::Path;

/// Steps between logged samples for a logging rate of `hz` at step `dt_s`.
pub fn log_every(hz: f64, dt_s: f64) -> Result<usize> {
    if !(hz.is_finite() && hz > 0.0) {
        bail!("--log-hz: must be a positive number of Hz, got {hz}");
    }
    Ok(((1.0 / (hz * dt_s)).round() as usize).max(1))
}

/// Fails early, before a run, when the output folder cannot be created.
pub fn prepare_out_dir(out: &Path) -> Result<()> {
    std::fs::create_dir_all(out)
        .with_context(|| format!("{}: cannot create the output folder", out.display()))?;
    if !out.is_dir() {
        bail!("{}: the output path is not a folder", out.display());
    }
    Ok(())
}
