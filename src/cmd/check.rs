//! `svasim check`: validate URDF and scenario files without running them.

use super::common::{self, MeshArgs};
use crate::analysis::sweep;
use crate::model::load_urdf;
use anyhow::Result;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// The command line of `svasim check`.
#[derive(Debug, Clone, clap::Args)]
#[command(allow_negative_numbers = true)]
pub struct Args {
    /// Files to check.
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
    /// Mesh search path and strictness.
    #[command(flatten)]
    pub meshes: MeshArgs,
}

/// Runs the command: every file is checked, each failure reported, the status failing if
/// any did.
pub fn exec(args: &Args) -> ExitCode {
    let (files, meshes) = (&args.files, &args.meshes);
    let mut failed = false;
    for f in files {
        let is_urdf = f
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("urdf"));
        let outcome: Result<String> = if is_urdf {
            load_urdf(f)
                .map_err(anyhow::Error::from)
                .and_then(|m| meshes.visuals(&m).map(|_| m.joint_table()))
        } else {
            check_scenario(f, meshes)
        };
        match outcome {
            Ok(text) => {
                println!("ok: {}", f.display());
                print!("{text}");
            }
            Err(e) => {
                failed = true;
                eprintln!("error: {}", super::common::error_line(&e));
            }
        }
    }
    if failed {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    }
}

fn check_scenario(path: &Path, meshes: &MeshArgs) -> Result<String> {
    let scn = common::load_scenario(path)?;
    meshes.visuals(&scn.robot)?;
    // What a run refuses at its start, before its first step (the engine's build of the
    // arms, a stepping method's own checks such as dopri5's stiffness), is refused here too.
    let sim = crate::sim::state::SimState::new(&scn)?;
    crate::sim::stepping::Stepper::new(&sim, &scn)?;
    let mut s = format!(
        "scenario '{}': robot {} ({} moving joints), {} s at dt = {} s × {} substep(s)\n",
        scn.name,
        scn.robot.source.display(),
        scn.joints.len(),
        scn.duration_s,
        scn.dt_s,
        scn.substeps
    );
    for j in &scn.joints {
        s.push_str(&format!(
            "  {:<16} actuator {:<5} damping {:.4e} N·m·s/rad  command {:?}\n",
            j.name,
            j.actuator.kind_name(),
            j.damping_nms_per_rad,
            j.command.file()
        ));
    }
    // A hint, never a change of method: where dopri5 qualifies it takes fewer evaluations
    // a step than extrapolation at the same order, and the user may not know it exists.
    if let crate::sim::stepping::Method::Extrapolated { order } = scn.stepping.method {
        let mut alt = scn.clone();
        alt.stepping.method = crate::sim::stepping::Method::Dopri5;
        if crate::sim::stepping::Stepper::new(&sim, &alt).is_ok() {
            s.push_str(&format!(
                "  hint: method = \"dopri5\" can run this scenario (no patient, not stiff at this step): order 5 in 6 evaluations a step, against {} base substeps a step for extrapolated order {order} (docs/models/integration.md)\n",
                order * (order + 1) / 2
            ));
        }
    }
    for (i, f) in scn.faults.iter().enumerate() {
        s.push_str(&format!(
            "  fault {i}: {} on '{}' at {} s\n",
            f.kind.describe(),
            f.joint_name,
            f.t_s
        ));
    }
    if scn.sweep.is_some() {
        let mut points = 0usize;
        sweep::expand_with(path, |_| {
            points += 1;
            Ok(())
        })?;
        s.push_str(&format!("  sweep: {points} grid points, all valid\n"));
    }
    if scn.population.is_some() {
        let plan = crate::analysis::population::Plan::new(path)?;
        plan.validate(crate::analysis::population::Shard::WHOLE)?;
        s.push_str(&format!(
            "  population: {} patients × {} cells = {} runs, all valid\n",
            plan.spec.size,
            plan.cells.len(),
            plan.runs()
        ));
    }
    Ok(s)
}
