//! The resolution of a parsed scenario file into a [`Scenario`], phase by phase in the
//! order that decides which error a file with several faults reports first: the run's
//! name and timing, the output, the stepping, the robot and the joint names, every moving
//! joint, the drive settings, the patient and its cuffs, the robot controller, and the
//! safety and task limits.

use super::file::{
    CouplingFile, DriveSettingsFile, EngineFile, IntegrationFile, MethodFile, OutputFile,
    ScenarioFile, TaskFile,
};
use super::integration::{Method, Stepping, DEFAULT_ORDER, MAX_ORDER, MIN_TOLERANCE_RAD};
use super::joint::resolve_joint;
use super::validate::{err, finite, non_negative, positive};
use super::{limits, patient, JointSetup, Scenario, ScenarioError};
use crate::actuator::CouplingScheme;
use crate::control::rehab::Controller;
use crate::model::{load_urdf, ArmModel, JointKind};
use crate::physics::EngineKind;
use std::path::Path;

/// Resolves a parsed scenario file: loads the robot, applies defaults, checks every value.
pub fn resolve(path: &Path, file: ScenarioFile) -> Result<Scenario, ScenarioError> {
    let name = resolve_name(path, file.name.as_deref())?;
    let (duration_s, dt_s) = resolve_timing(path, &file)?;
    super::bounds::check_run_size(path, duration_s, dt_s, file.integration.substeps)?;
    super::bounds::check_sweep(path, file.sweep.as_ref())?;
    let population = super::population::resolve_population(path, file.population.as_ref())?;
    check_output(path, &file.output)?;
    let (coupling, stepping) = resolve_stepping(path, &file.integration)?;
    let robot = resolve_robot(path, &file)?;
    let joints = robot
        .moving_joints()
        .map(|id| resolve_joint(path, &file, &robot, id))
        .collect::<Result<Vec<_>, _>>()?;
    let limits: Vec<(f64, f64)> = joints
        .iter()
        .filter_map(|j| robot.joint(j.joint).limit.map(|l| (l.lower, l.upper)))
        .collect();
    super::bounds::check_tolerance(path, &stepping, &joints, &limits)?;
    check_drive(path, &file.drive)?;
    let patient = resolve_patient(path, &file, &robot, &joints)?;
    let controller = resolve_robot_controller(path, &file, &joints)?;
    let safety = patient::resolve_safety(
        path,
        &file.safety.clone().unwrap_or_default(),
        patient.as_ref().map_or(&[][..], |p| &p.cuffs[..]),
    )?;
    let task = resolve_task(path, &file.task, duration_s)?;
    super::bounds::check_environment(path, file.environment.len())?;
    let contact = super::contact::resolve_contact(
        path,
        file.contact.as_ref(),
        &file.environment,
        &robot,
        patient.as_ref().map(|p| (&p.model, &p.cuffs[..])),
    )?;
    let faults = super::faults::resolve_faults(
        path,
        &file.faults,
        &joints,
        duration_s,
        file.controller.is_some(),
    )?;
    Ok(Scenario {
        contact,
        faults,
        patient,
        controller,
        safety,
        task,
        name,
        description: file.description,
        source: path.to_path_buf(),
        robot,
        duration_s,
        gravity_m_s2: file.gravity_m_s2,
        dt_s,
        substeps: file.integration.substeps,
        coupling,
        stepping,
        engine: match file.integration.engine {
            None => EngineKind::default(),
            Some(EngineFile::Articulated) => EngineKind::Articulated,
            Some(EngineFile::Rapier) => EngineKind::Rapier,
        },
        output: file.output,
        joints,
        sweep: file.sweep,
        population,
        drive: file.drive,
    })
}

/// The run's name (default: the file stem); it names output files.
fn resolve_name(path: &Path, name: Option<&str>) -> Result<String, ScenarioError> {
    Ok(match name {
        Some(n) => {
            super::bounds::check_name(path, "name", n)?;
            if n.is_empty()
                || !n
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-' || c == '.')
            {
                return Err(err(
                    path,
                    "name",
                    format!("'{n}' must be non-empty and use only letters, digits, '_', '-', '.' (it names output files)"),
                ));
            }
            n.to_string()
        }
        None => path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "run".into()),
    })
}

/// `(duration_s, dt_s)`, with the gravity and the substeps checked on the way.
fn resolve_timing(path: &Path, file: &ScenarioFile) -> Result<(f64, f64), ScenarioError> {
    let duration_s = positive(path, "duration_s", file.duration_s)?;
    for (i, g) in file.gravity_m_s2.iter().enumerate() {
        finite(path, &format!("gravity_m_s2[{i}]"), *g)?;
    }
    let dt_s = positive(path, "integration.dt_s", file.integration.dt_s)?;
    if dt_s > duration_s {
        return Err(err(
            path,
            "integration.dt_s",
            format!("{dt_s} s is longer than duration_s = {duration_s} s"),
        ));
    }
    if file.integration.substeps == 0 {
        return Err(err(path, "integration.substeps", "must be at least 1"));
    }
    Ok((duration_s, dt_s))
}

/// `[output]`: the logging interval.
fn check_output(path: &Path, output: &OutputFile) -> Result<(), ScenarioError> {
    if output.log_every_n_steps == 0 {
        return Err(err(path, "output.log_every_n_steps", "must be at least 1"));
    }
    Ok(())
}

/// The coupling of the base substep and the stepping, validated.
fn resolve_stepping(
    path: &Path,
    i: &IntegrationFile,
) -> Result<(CouplingScheme, Stepping), ScenarioError> {
    let d = Stepping::default();
    let method = i.method.unwrap_or(match d.method {
        Method::Euler => MethodFile::Euler,
        Method::Extrapolated { .. } => MethodFile::Extrapolated,
        Method::Adaptive { .. } => MethodFile::Adaptive,
        Method::Dopri5 => MethodFile::Dopri5,
    });
    let order = |default: u32| -> Result<u32, ScenarioError> {
        let o = i.order.unwrap_or(default);
        if !(2..=MAX_ORDER).contains(&o) {
            return Err(err(
                path,
                "integration.order",
                format!("{o} is outside 2..={MAX_ORDER}"),
            ));
        }
        Ok(o)
    };
    let only = |key: &str, given: bool, methods: &str| -> Result<(), ScenarioError> {
        if given {
            return Err(err(
                path,
                format!("integration.{key}"),
                format!("applies to method = {methods} only"),
            ));
        }
        Ok(())
    };
    // The methods without a tableau take neither an order nor a tolerance.
    let fixed = |m: Method| -> Result<Method, ScenarioError> {
        only(
            "order",
            i.order.is_some(),
            "\"extrapolated\" or \"adaptive\"",
        )?;
        only("tolerance_rad", i.tolerance_rad.is_some(), "\"adaptive\"")?;
        Ok(m)
    };
    let method = match method {
        MethodFile::Euler => fixed(Method::Euler)?,
        MethodFile::Extrapolated => {
            only("tolerance_rad", i.tolerance_rad.is_some(), "\"adaptive\"")?;
            Method::Extrapolated {
                order: order(DEFAULT_ORDER)?,
            }
        }
        MethodFile::Adaptive => {
            let tol = positive(
                path,
                "integration.tolerance_rad",
                i.tolerance_rad.unwrap_or(1e-7),
            )?;
            if tol < MIN_TOLERANCE_RAD {
                return Err(err(
                    path,
                    "integration.tolerance_rad",
                    format!("{tol:e} rad is below what double precision resolves on a joint angle: it must be ≥ {MIN_TOLERANCE_RAD:e} rad"),
                ));
            }
            Method::Adaptive {
                tolerance_rad: tol,
                max_order: order(6)?,
            }
        }
        MethodFile::Dopri5 => fixed(Method::Dopri5)?,
    };
    if method != Method::Euler {
        only("coupling", i.coupling.is_some(), "\"euler\"")?;
        only(
            "estimate_every_n_steps",
            i.estimate_every_n_steps.is_some(),
            "\"euler\" (the extrapolating methods estimate every step)",
        )?;
    }
    // Kept as given even under an extrapolating method (which uses backward Euler, see
    // `Scenario::base_coupling`), so that switching a loaded scenario to Euler restores it.
    let coupling = match i.coupling.unwrap_or_default() {
        CouplingFile::Trapezoidal => CouplingScheme::Trapezoidal,
        CouplingFile::BackwardEuler => CouplingScheme::BackwardEuler,
    };
    let stepping = Stepping {
        method,
        estimate_every_n_steps: i.estimate_every_n_steps.unwrap_or(d.estimate_every_n_steps),
        warn_error_rad: positive(
            path,
            "integration.warn_error_rad",
            i.warn_error_rad.unwrap_or(d.warn_error_rad),
        )?,
    };
    Ok((coupling, stepping))
}

/// The robot URDF (relative to the scenario file), and every `[joints.NAME]` naming one of
/// its moving joints.
fn resolve_robot(path: &Path, file: &ScenarioFile) -> Result<ArmModel, ScenarioError> {
    let base = path.parent().unwrap_or(Path::new("."));
    let robot_path = base.join(&file.robot);
    let robot = load_urdf(&robot_path).map_err(|e| err(path, "robot", e.to_string()))?;
    for name in file.joints.keys() {
        match robot.joint_id(name) {
            None => {
                let names: Vec<&str> = robot
                    .moving_joints()
                    .map(|j| robot.joint(j).name.as_str())
                    .collect();
                return Err(err(
                    path,
                    format!("joints.{name}"),
                    format!(
                        "no joint of that name in {} (moving joints: {})",
                        robot_path.display(),
                        names.join(", ")
                    ),
                ));
            }
            Some(id) if robot.joint(id).kind == JointKind::Fixed => {
                return Err(err(
                    path,
                    format!("joints.{name}"),
                    "is a fixed joint: it has no state, actuator or command",
                ));
            }
            Some(_) => {}
        }
    }
    Ok(robot)
}

/// `[drive]`: the settings of `svasim drive` shared by all joints.
fn check_drive(path: &Path, drive: &DriveSettingsFile) -> Result<(), ScenarioError> {
    if drive.watchdog_missed_periods == 0 {
        return Err(err(
            path,
            "drive.watchdog_missed_periods",
            "must be at least 1",
        ));
    }
    if drive.stale_after_periods == 0 {
        return Err(err(path, "drive.stale_after_periods", "must be at least 1"));
    }
    positive(
        path,
        "drive.estimator_bandwidth_hz",
        drive.estimator_bandwidth_hz,
    )?;
    non_negative(path, "drive.gage_noise_nm", drive.gage_noise_nm)?;
    finite(path, "drive.mock_rad_s_per_v", drive.mock_rad_s_per_v)?;
    if drive.encoder_counts_per_rev == Some(0) {
        return Err(err(
            path,
            "drive.encoder_counts_per_rev",
            "must be at least 1 (leave it out for exact angles)",
        ));
    }
    Ok(())
}

/// `[patient]` and its `[[cuffs]]`, placed against the robot at its initial joint positions.
fn resolve_patient(
    path: &Path,
    file: &ScenarioFile,
    robot: &ArmModel,
    joints: &[JointSetup],
) -> Result<Option<patient::PatientSetup>, ScenarioError> {
    if !file.cuffs.is_empty() && file.patient.is_none() {
        return Err(err(path, "cuffs", "cuffs need a [patient] to strap to"));
    }
    let q0_of = |name: &str| joints.iter().find(|j| j.name == name).map(|j| j.q0);
    Ok(match &file.patient {
        Some(pf) => Some(patient::resolve_patient(
            path,
            pf,
            &file.cuffs,
            robot,
            &q0_of,
        )?),
        None => None,
    })
}

/// `[controller]`, the robot controller: it sets the voltages, so no joint may have a
/// command profile.
fn resolve_robot_controller(
    path: &Path,
    file: &ScenarioFile,
    joints: &[JointSetup],
) -> Result<Option<Controller>, ScenarioError> {
    Ok(match &file.controller {
        Some(cf) => {
            if let Some(j) = file.joints.iter().find(|(_, j)| j.command.is_some()) {
                return Err(err(
                    path,
                    format!("joints.{}.command", j.0),
                    "a [controller] sets the voltages: remove the command profile",
                ));
            }
            let names: Vec<(String, f64)> = joints.iter().map(|j| (j.name.clone(), j.q0)).collect();
            Some(patient::resolve_controller(path, cf, &names)?)
        }
        None => None,
    })
}

/// `[task]`: its thresholds and window, defaults from [`limits::TaskLimits`].
fn resolve_task(
    path: &Path,
    f: &TaskFile,
    duration_s: f64,
) -> Result<limits::TaskLimits, ScenarioError> {
    let d = limits::TaskLimits::default();
    let tracking = match f.tracking_error_limit_rad {
        Some(v) => positive(path, "task.tracking_error_limit_rad", v)?,
        None => d.tracking_error_limit_rad,
    };
    let sat = match f.saturation_limit_fraction {
        Some(v) if v.is_finite() && (0.0..=1.0).contains(&v) => v,
        Some(v) => {
            return Err(err(
                path,
                "task.saturation_limit_fraction",
                format!("must be a fraction from 0 to 1, got {v}"),
            ))
        }
        None => d.saturation_limit_fraction,
    };
    if let Some([t0, t1]) = f.window_s {
        if !(t0.is_finite() && t1.is_finite() && 0.0 <= t0 && t0 < t1 && t1 <= duration_s) {
            return Err(err(
                path,
                "task.window_s",
                format!("must be [t0, t1] with 0 <= t0 < t1 <= duration_s = {duration_s} s, got [{t0}, {t1}]"),
            ));
        }
    }
    Ok(limits::TaskLimits {
        tracking_error_limit_rad: tracking,
        saturation_limit_fraction: sat,
        window_s: f.window_s,
    })
}
