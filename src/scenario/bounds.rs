//! Size bounds on what a scenario may ask for, checked when it is resolved (so `svasim
//! check` reports them too): the number of steps and substeps, the sweep grid, names, and
//! the adaptive tolerance against what double precision resolves. Each bound is far above
//! what a real run needs and well below what would exhaust memory or run for days; each
//! error names the key, the value and the bound (docs/scenario-reference.md, "Bounds").
//!
//! Sizes are multiplied with `checked_mul`, never wrapped.

use super::file::SweepFile;
use super::integration::{Method, Stepping, MIN_TOLERANCE_RAD};
use super::validate::err;
use super::{JointSetup, ScenarioError};
use std::path::Path;

/// Most steps of `dt_s` in a run (`duration_s / dt_s`): 27.8 hours of simulated time at
/// 1 kHz. A `run` logging every step of that writes about 100 GB; one of `compare`,
/// `drive` or `workprec`, which keep their runs in memory, is refused long before (see
/// [`check_in_memory`]).
pub const MAX_STEPS: u64 = 100_000_000;

/// Most substeps per step (`integration.substeps`).
pub const MAX_SUBSTEPS: u32 = 10_000;

/// Most substeps in a whole run (steps × substeps): about 20 minutes to hours of wall time
/// for the 4-joint arm.
pub const MAX_TOTAL_SUBSTEPS: u64 = 1_000_000_000;

/// Most points of a `[sweep]` grid (the product of the axes' lengths). Each point is a
/// whole run, and each is resolved, checked and held before the first one runs.
pub const MAX_GRID_POINTS: u64 = 10_000;

/// Most bytes of a name that ends up in file names, tables and messages: the run's name,
/// a sweep key (URDF names have the same bound, in [`crate::model`]).
pub const MAX_NAME_BYTES: usize = crate::model::MAX_NAME_BYTES;

/// Most bytes of memory that a command which keeps its whole run in memory (`compare`,
/// `drive`, `workprec`) may plan for before it starts.
pub const MAX_IN_MEMORY_BYTES: u64 = 4 << 30;

/// Most `[[environment]]` objects: the contact pairs grow with the objects times the
/// other shapes, and every pair is culled once per substep.
pub const MAX_ENVIRONMENT_OBJECTS: usize = 256;

/// The number of `[[environment]]` objects, bounded by [`MAX_ENVIRONMENT_OBJECTS`].
pub fn check_environment(path: &Path, n: usize) -> Result<(), ScenarioError> {
    if n > MAX_ENVIRONMENT_OBJECTS {
        return Err(err(
            path,
            "environment",
            format!("{n} objects, more than the {MAX_ENVIRONMENT_OBJECTS} allowed"),
        ));
    }
    Ok(())
}

/// The step and substep counts of a run, bounded.
pub fn check_run_size(
    path: &Path,
    duration_s: f64,
    dt_s: f64,
    substeps: u32,
) -> Result<(), ScenarioError> {
    if substeps > MAX_SUBSTEPS {
        return Err(err(
            path,
            "integration.substeps",
            format!("{substeps} is over the bound of {MAX_SUBSTEPS} substeps a step"),
        ));
    }
    // In floating point first: the ratio of a hostile file may not fit any integer.
    let steps = (duration_s / dt_s).round();
    if steps.is_nan() || steps > MAX_STEPS as f64 {
        return Err(err(
            path,
            "duration_s",
            format!(
                "{duration_s} s at integration.dt_s = {dt_s} s is {steps:e} steps, over the bound of {MAX_STEPS:e} steps (shorten duration_s or lengthen dt_s)"
            ),
        ));
    }
    let total = (steps as u64).checked_mul(u64::from(substeps));
    if total.is_none_or(|t| t > MAX_TOTAL_SUBSTEPS) {
        return Err(err(
            path,
            "integration.substeps",
            format!(
                "{substeps} substeps on each of {steps} steps is over the bound of {MAX_TOTAL_SUBSTEPS:e} substeps in a run"
            ),
        ));
    }
    Ok(())
}

/// A name bounded in length (`key` names it in the error).
pub fn check_name(path: &Path, key: &str, name: &str) -> Result<(), ScenarioError> {
    if name.len() > MAX_NAME_BYTES {
        return Err(err(
            path,
            key,
            format!(
                "a name of {} bytes is over the bound of {MAX_NAME_BYTES} bytes",
                name.len()
            ),
        ));
    }
    Ok(())
}

/// The number of points of a `[sweep]` grid: each axis key once and of bounded length, the
/// product of the axes' lengths computed without wrapping and bounded.
pub fn check_sweep(path: &Path, sweep: Option<&SweepFile>) -> Result<u64, ScenarioError> {
    let Some(sweep) = sweep else {
        return Ok(0);
    };
    let mut points: u64 = 1;
    for (i, axis) in sweep.axis.iter().enumerate() {
        let key = format!("sweep.axis[{i}].key");
        check_name(path, &key, &axis.key)?;
        if let Some(j) = sweep.axis[..i].iter().position(|a| a.key == axis.key) {
            return Err(err(
                path,
                key,
                format!(
                    "'{}' is already the key of sweep.axis[{j}]: give each key one axis with all its values",
                    axis.key
                ),
            ));
        }
        points = points
            .checked_mul(axis.values.len() as u64)
            .filter(|&p| p <= MAX_GRID_POINTS)
            .ok_or_else(|| {
                err(
                    path,
                    "sweep.axis",
                    format!(
                        "the grid has more than {MAX_GRID_POINTS} points (the bound) by axis {i} already; split the sweep into several files"
                    ),
                )
            })?;
    }
    Ok(points)
}

/// The smallest adaptive tolerance that the arithmetic can meet on this scenario: a step's
/// error estimate is a difference of joint states, which cannot resolve less than a few
/// ulps of the largest of them. [`MIN_TOLERANCE_RAD`] is that for angles up to π; a joint
/// that starts or may move further (its initial position, its URDF limits) raises it in
/// proportion.
pub fn min_tolerance_rad(joints: &[JointSetup], limits: &[(f64, f64)]) -> f64 {
    let scale = joints
        .iter()
        .map(|j| j.q0.abs())
        .chain(limits.iter().flat_map(|&(lo, hi)| [lo.abs(), hi.abs()]))
        .filter(|v| v.is_finite())
        .fold(std::f64::consts::PI, f64::max);
    MIN_TOLERANCE_RAD * scale / std::f64::consts::PI
}

/// `integration.tolerance_rad` against [`min_tolerance_rad`].
pub fn check_tolerance(
    path: &Path,
    stepping: &Stepping,
    joints: &[JointSetup],
    limits: &[(f64, f64)],
) -> Result<(), ScenarioError> {
    if let Method::Adaptive { tolerance_rad, .. } = stepping.method {
        let min = min_tolerance_rad(joints, limits);
        if tolerance_rad < min {
            return Err(err(
                path,
                "integration.tolerance_rad",
                format!(
                    "{tolerance_rad:e} rad is below what double precision resolves on this arm's joint positions (up to {:.3e}): it must be ≥ {min:.3e} rad",
                    min / MIN_TOLERANCE_RAD * std::f64::consts::PI
                ),
            ));
        }
    }
    Ok(())
}

/// Refuses a run that a command would keep in memory whole when it would need more than
/// [`MAX_IN_MEMORY_BYTES`]: `rows` rows of `bytes_per_row`, multiplied without wrapping.
/// `command` names the command in the message.
pub fn check_in_memory(
    path: &Path,
    command: &str,
    rows: u64,
    bytes_per_row: u64,
) -> Result<(), ScenarioError> {
    let need = rows.checked_mul(bytes_per_row);
    if need.is_none_or(|n| n > MAX_IN_MEMORY_BYTES) {
        return Err(err(
            path,
            "duration_s",
            format!(
                "`svasim {command}` keeps the run in memory: {rows} rows of {bytes_per_row} bytes is over its bound of {} GiB (shorten duration_s, lengthen integration.dt_s, or use `svasim run`, which streams)",
                MAX_IN_MEMORY_BYTES >> 30
            ),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn run_sizes_are_bounded_without_overflow() {
        let p = Path::new("s.toml");
        assert!(check_run_size(p, 2.0, 1e-3, 4).is_ok());
        let e = check_run_size(p, 1e12, 1e-3, 1).unwrap_err();
        assert_eq!(e.key, "duration_s");
        assert!(e.reason.contains("over the bound of 1e8 steps"), "{e}");
        assert_eq!(
            check_run_size(p, 2.0, 1e-9, 1).unwrap_err().key,
            "duration_s"
        );
        assert_eq!(
            check_run_size(p, f64::MAX, f64::MIN_POSITIVE, 1)
                .unwrap_err()
                .key,
            "duration_s"
        );
        assert_eq!(
            check_run_size(p, 2.0, 1e-3, 4_000_000_000).unwrap_err().key,
            "integration.substeps"
        );
        // 1e8 steps of 20 substeps: each count within its bound, the product not.
        let e = check_run_size(p, 1e5, 1e-3, 20).unwrap_err();
        assert!(e.reason.contains("substeps in a run"), "{e}");
    }

    #[test]
    fn memory_plans_multiply_without_wrapping() {
        let p = Path::new("s.toml");
        assert!(check_in_memory(p, "compare", 1000, 1000).is_ok());
        assert!(check_in_memory(p, "compare", u64::MAX, 2).is_err());
        assert!(check_in_memory(p, "compare", 1 << 30, 8).is_err());
    }
}
