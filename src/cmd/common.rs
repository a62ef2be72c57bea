//! What every command shares at the edge: the logging interval from a rate, the output
//! folder made ready before a run, mesh lookup, the exit status of runs that diverged, and
//! the typed parsers of list arguments.

use crate::actuator::ActuatorKind;
use crate::analysis::outcome::RunOutcome;
use crate::model::{ArmModel, DrawnVisual, PackagePath};
use crate::physics::EngineKind;
use crate::report::RunFiles;
use crate::scenario::Scenario;
use anyhow::{bail, Context, Result};
use clap::Args;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Steps between logged samples of `scn` for a logging rate of `hz`: at most every step.
/// A rate below once in the run logs its start alone (as any interval longer than the run
/// does); the interval is capped there, so that it always fits the runner's `u32`.
pub fn log_every(scn: &Scenario, hz: f64) -> Result<usize> {
    if !(hz.is_finite() && hz > 0.0) {
        bail!(
            "{}: --log-hz: must be a positive number of Hz, got {hz}",
            scn.source.display()
        );
    }
    let longest = scn.n_steps().saturating_add(1) as f64;
    Ok((1.0 / (hz * scn.dt_s)).round().clamp(1.0, longest) as usize)
}

/// The error and its causes on one line, each cause once: many errors already say their
/// cause in their own message, and `{:#}` would repeat it.
pub fn error_line(e: &anyhow::Error) -> String {
    let mut line = e.to_string();
    for cause in e.chain().skip(1) {
        let c = cause.to_string();
        if !line.contains(&c) {
            line.push_str(": ");
            line.push_str(&c);
        }
    }
    line
}

/// Removes what an earlier run of the same name left at `paths` (its summary first), before
/// this run writes anything: a `"complete": true` summary of that run must not stand beside
/// this run's files should this one fail or be interrupted.
pub fn remove_previous(paths: &[&Path]) -> Result<()> {
    for p in paths {
        match std::fs::remove_file(p) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => {
                return Err(anyhow::anyhow!(
                    "{}: cannot remove the previous run's file ({e}); it would stand beside this run's outputs",
                    p.display()
                ))
            }
        }
    }
    Ok(())
}

/// Removes the files of `files` that this run renamed into place, when a later one (the
/// summary) could not be written: without their summary they claim nothing, but they are
/// not a run's complete output either.
pub fn remove_run_files(files: &RunFiles) {
    for p in [&files.rrd, &files.csv].into_iter().flatten() {
        let _ = std::fs::remove_file(p);
    }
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

/// Loads a scenario, warning of each default size bound it goes past (possible only under
/// `--force`) with what that costs.
pub fn load_scenario(path: &Path) -> Result<Scenario> {
    let scn = crate::scenario::load(path)?;
    warn_over_default(&scn);
    Ok(scn)
}

/// The warnings of [`load_scenario`] for a scenario already loaded.
pub fn warn_over_default(scn: &Scenario) {
    let points = scn.sweep.as_ref().map_or(0, |s| {
        s.axis
            .iter()
            .fold(1u64, |p, a| p.saturating_mul(a.values.len() as u64))
    });
    for w in crate::scenario::bounds::over_default(scn.duration_s, scn.dt_s, scn.substeps, points) {
        eprintln!("warning: {}: {w}", scn.source.display());
    }
}

/// Where meshes are looked for, and what a missing one means.
#[derive(Debug, Clone, Args)]
pub struct MeshArgs {
    /// A folder searched for `package://NAME/…` meshes (a package is a folder named NAME or
    /// holding a package.xml naming it); may be repeated; searched before ROS_PACKAGE_PATH.
    #[arg(long = "package-path", value_name = "DIR")]
    pub package_path: Vec<PathBuf>,
    /// Make a mesh that cannot be found or read an error instead of a warning.
    #[arg(long)]
    pub strict: bool,
}

impl MeshArgs {
    /// Resolves the visuals of `model`: prints a warning per unusable mesh, or fails on the
    /// first one under `--strict`.
    pub fn visuals(&self, model: &ArmModel) -> Result<Vec<Vec<DrawnVisual>>> {
        let (drawn, warnings) = model.resolve_visuals(&PackagePath::from_env(&self.package_path));
        if let (true, Some(w)) = (self.strict, warnings.first()) {
            bail!(
                "{}: link '{}' {} {}: mesh '{}' {} (--strict)",
                w.urdf.display(),
                w.link,
                w.element,
                w.visual,
                w.problem.uri,
                w.problem.reason
            );
        }
        for w in &warnings {
            eprintln!("warning: {w}");
        }
        Ok(drawn)
    }
}

/// One actuator kind of a comma-separated `--actuators` list (sva, stiff, sea, ideal, none).
pub fn actuator_kind(name: &str) -> Result<ActuatorKind, String> {
    ActuatorKind::from_name(name.trim())
        .ok_or_else(|| format!("unknown actuator '{name}' (known: sva, stiff, sea, ideal, none)"))
}

/// A stepping method named as `svasim workprec --methods` names them (`euler`,
/// `extrapolated-K`, `adaptive-TOL`, `dopri5`), for clap.
pub fn stepping_method(s: &str) -> Result<crate::sim::stepping::Method, String> {
    crate::analysis::workprec::parse_method(s.trim()).map_err(|e| format!("{e:#}"))
}

/// One engine name of `--engine` / `--engines` (articulated, rapier).
pub fn engine_kind(name: &str) -> Result<EngineKind, String> {
    EngineKind::from_name(name.trim())
        .ok_or_else(|| format!("unknown engine '{name}' (known: articulated, rapier)"))
}

/// A comma-separated list of `option` checked for repeats.
pub fn distinct<T: PartialEq>(items: &[T], option: &str, name: impl Fn(&T) -> &str) -> Result<()> {
    for (i, k) in items.iter().enumerate() {
        if items[..i].contains(k) {
            bail!("{option}: '{}' given twice", name(k));
        }
    }
    Ok(())
}

/// The `--actuators` list checked as a whole: at least one, none twice.
pub fn distinct_kinds(kinds: &[ActuatorKind]) -> Result<()> {
    if kinds.is_empty() {
        bail!("--actuators: name at least one actuator");
    }
    distinct(kinds, "--actuators", |k| k.name())
}

/// Most timed repetitions `--repeat` takes: each is a whole run, and the timings are kept.
pub const MAX_REPEAT: usize = 1000;

/// A `--repeat` count: 1 to [`MAX_REPEAT`] (0 would time nothing; it used to be taken as 1
/// without a word).
pub fn repeat_count(s: &str) -> Result<usize, String> {
    match s.trim().parse::<usize>() {
        Ok(n) if (1..=MAX_REPEAT).contains(&n) => Ok(n),
        _ => Err(format!(
            "'{s}' is not a whole number of repetitions from 1 to {MAX_REPEAT}"
        )),
    }
}

/// A positive, finite number of seconds (one element of `--dts`).
pub fn positive_seconds(s: &str) -> Result<f64, String> {
    s.trim()
        .parse::<f64>()
        .ok()
        .filter(|v| *v > 0.0 && v.is_finite())
        .ok_or_else(|| format!("'{s}' is not a positive number of seconds"))
}

/// Exit status of a run that could not be judged completely: one of its simulations
/// diverged (its files were written up to the divergence and say `"complete": false`).
pub const EXIT_DIVERGED: u8 = 3;

/// `EXIT_DIVERGED` when any outcome diverged (and a line on standard error saying so),
/// else success: a FAIL verdict is a result, not an error.
pub fn exit_for(scn: &Scenario, outcomes: &[RunOutcome]) -> ExitCode {
    let diverged: Vec<_> = outcomes
        .iter()
        .filter_map(|o| o.divergence.as_ref())
        .collect();
    if diverged.is_empty() {
        return ExitCode::SUCCESS;
    }
    for d in diverged {
        eprintln!(
            "error: {}: the simulation diverged at t = {:.6} s: {} = {:.4e} (verdict FAIL; outputs written up to there, marked \"complete\": false; check the parameters and the initial state, or try a smaller integration.dt_s)",
            scn.source.display(),
            d.t_s,
            d.what,
            d.value
        );
    }
    ExitCode::from(EXIT_DIVERGED)
}

/// Lists the files a run wrote (the summary last, as it was written).
pub fn print_written(files: &RunFiles) {
    for p in [&files.rrd, &files.csv].into_iter().flatten() {
        println!("wrote {}", p.display());
    }
    println!("wrote {}", files.summary.display());
}

/// `run` and `compare` apply the open-loop command; a closed-loop controller would be
/// silently skipped there, so it is refused with a pointer to `drive`.
pub fn refuse_closed_loop(scn: &Scenario, command: &str) -> Result<()> {
    use crate::control::ControllerSpec;
    if let Some(js) = scn.joints.iter().find(|j| {
        matches!(
            j.controller,
            ControllerSpec::Torque { .. } | ControllerSpec::Impedance { .. }
        )
    }) {
        bail!(
            "{}: joints.{}.controller: `svasim {command}` applies the open-loop command only; run this closed-loop controller with `svasim drive {} --driver sim`",
            scn.source.display(),
            js.name,
            scn.source.display()
        );
    }
    Ok(())
}
