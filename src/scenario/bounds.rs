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
use std::sync::atomic::{AtomicBool, Ordering};

/// Most steps of `dt_s` in a run (`duration_s / dt_s`): 27.8 hours of simulated time at
/// 1 kHz. A `run` logging every step of that writes about 100 GB. `--force` lifts it to
/// [`FORCED_MAX_STEPS`].
pub const MAX_STEPS: u64 = 100_000_000;

/// Most substeps per step (`integration.substeps`). Not lifted by `--force`: more than
/// this per step is a step that should be shorter.
pub const MAX_SUBSTEPS: u32 = 10_000;

/// Most substeps in a whole run (steps × substeps): about 20 minutes to hours of wall time
/// for the 4-joint arm. `--force` lifts it to [`FORCED_MAX_TOTAL_SUBSTEPS`].
pub const MAX_TOTAL_SUBSTEPS: u64 = 1_000_000_000;

/// Most points of a `[sweep]` grid (the product of the axes' lengths). Each point is a
/// whole run, and each is resolved, checked and held before the first one runs. `--force`
/// lifts it to [`FORCED_MAX_GRID_POINTS`].
pub const MAX_GRID_POINTS: u64 = 10_000;

/// [`MAX_STEPS`] under `--force`: a thousand times more; still a count that the step
/// arithmetic (times from `k · dt_s`, counts in `usize`) handles exactly.
pub const FORCED_MAX_STEPS: u64 = 100_000_000_000;

/// [`MAX_TOTAL_SUBSTEPS`] under `--force`.
pub const FORCED_MAX_TOTAL_SUBSTEPS: u64 = 1_000_000_000_000;

/// [`MAX_GRID_POINTS`] under `--force`: each point's resolved scenario is held until the
/// sweep ends, so memory grows with it.
pub const FORCED_MAX_GRID_POINTS: u64 = 1_000_000;

/// What a step costs, for the message that states what `--force` would cost: the 4-joint
/// exoskeleton with its patient (`exo4_hold`) on a 2-core machine, order-5 stepping, with
/// nothing logged (docs/performance.md). Other arms cost more or less in proportion.
const SECONDS_PER_STEP_ESTIMATE: f64 = 50e-6;

static FORCED: AtomicBool = AtomicBool::new(false);

/// Lifts the bounds on steps, substeps in a run and sweep points to their `FORCED_` values
/// for the rest of the process (`--force` on the command line). Name, file-size and
/// per-step substep bounds stay.
pub fn force(on: bool) {
    FORCED.store(on, Ordering::Relaxed);
}

/// Whether `--force` lifted the size bounds.
pub fn forced() -> bool {
    FORCED.load(Ordering::Relaxed)
}

/// The bound on steps in force.
pub fn max_steps() -> u64 {
    if forced() {
        FORCED_MAX_STEPS
    } else {
        MAX_STEPS
    }
}

fn max_total_substeps() -> u64 {
    if forced() {
        FORCED_MAX_TOTAL_SUBSTEPS
    } else {
        MAX_TOTAL_SUBSTEPS
    }
}

fn max_grid_points() -> u64 {
    if forced() {
        FORCED_MAX_GRID_POINTS
    } else {
        MAX_GRID_POINTS
    }
}

/// What going past a default bound would cost, for its message: nothing when `--force` is
/// already in force (its bound is the last), else how far `--force` goes and the wall time
/// of `substeps` substeps at [`SECONDS_PER_STEP_ESTIMATE`] each.
fn force_hint(substeps: f64, forced_bound: u64) -> String {
    if forced() {
        return String::new();
    }
    format!(
        "; `--force` allows up to {forced_bound:e}, at a cost of about {} of wall time for this run on the 4-joint arm, and 1 GB of CSV per million steps logged",
        wall_time_text(substeps * SECONDS_PER_STEP_ESTIMATE)
    )
}

fn wall_time_text(s: f64) -> String {
    if s < 3600.0 {
        format!("{:.0} min", s / 60.0)
    } else if s < 86_400.0 * 3.0 {
        format!("{:.1} h", s / 3600.0)
    } else {
        format!("{:.0} days", s / 86_400.0)
    }
}

/// The default bounds that a resolved run exceeds (possible only under `--force`), as
/// warnings that state the cost: empty for a run within them.
pub fn over_default(duration_s: f64, dt_s: f64, substeps: u32, grid_points: u64) -> Vec<String> {
    let mut w = Vec::new();
    let steps = (duration_s / dt_s).round();
    let total = steps * f64::from(substeps);
    if steps > MAX_STEPS as f64 || total > MAX_TOTAL_SUBSTEPS as f64 {
        w.push(format!(
            "duration_s: {steps:e} steps of {substeps} substeps, over the default bounds ({MAX_STEPS:e} steps, {MAX_TOTAL_SUBSTEPS:e} substeps), allowed by --force: about {} of wall time on the 4-joint arm, and 1 GB of CSV per million steps logged",
            wall_time_text(total * SECONDS_PER_STEP_ESTIMATE)
        ));
    }
    if grid_points > MAX_GRID_POINTS {
        w.push(format!(
            "sweep.axis: {grid_points} grid points, over the default bound of {MAX_GRID_POINTS}, allowed by --force: every point is a whole run, and each resolved scenario is held in memory until the sweep ends"
        ));
    }
    w
}

/// Most bytes of a name that ends up in file names, tables and messages: the run's name,
/// a sweep key (URDF names have the same bound, in [`crate::model`]).
pub const MAX_NAME_BYTES: usize = crate::model::MAX_NAME_BYTES;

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
    let max_steps = max_steps();
    if steps.is_nan() || steps > max_steps as f64 {
        let hint = if steps <= FORCED_MAX_STEPS as f64 {
            force_hint(steps * f64::from(substeps), FORCED_MAX_STEPS)
        } else {
            String::new()
        };
        return Err(err(
            path,
            "duration_s",
            format!(
                "{duration_s} s at integration.dt_s = {dt_s} s is {steps:e} steps, over the bound of {max_steps:e} steps (shorten duration_s or lengthen dt_s{hint})"
            ),
        ));
    }
    let total = (steps as u64).checked_mul(u64::from(substeps));
    let max_total = max_total_substeps();
    if total.is_none_or(|t| t > max_total) {
        let hint = match total {
            Some(t) if t <= FORCED_MAX_TOTAL_SUBSTEPS => {
                force_hint(t as f64, FORCED_MAX_TOTAL_SUBSTEPS)
            }
            _ => String::new(),
        };
        return Err(err(
            path,
            "integration.substeps",
            format!(
                "{substeps} substeps on each of {steps} steps is over the bound of {max_total:e} substeps in a run{hint}"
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
        let max = max_grid_points();
        points = points
            .checked_mul(axis.values.len() as u64)
            .filter(|&p| p <= max)
            .ok_or_else(|| {
                let hint = if forced() {
                    ""
                } else {
                    " or pass --force (up to 1e6 points; every point is a whole run, and each resolved scenario is held in memory until the sweep ends)"
                };
                err(
                    path,
                    "sweep.axis",
                    format!(
                        "the grid has more than {max} points (the bound) by axis {i} already; split the sweep into several files{hint}"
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
}
