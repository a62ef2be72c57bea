//! One moving joint's `[joints.NAME]` resolved into its [`JointSetup`]: the initial state
//! within the URDF limits, the damping, the actuator and its command, the safety limits
//! (defaults from the URDF and the actuator), the drive controller and the environment
//! back-driving it.

use super::actuator::ActuatorSpec;
use super::controller::resolve_joint_controller;
use super::file::{BackdriveFile, JointFile, LimitsFile, ScenarioFile};
use super::limits::JointLimits;
use super::validate::{damper, err, finite, non_negative, optional_positive, positive};
use super::{Backdrive, JointSetup, ScenarioError};
use crate::actuator::ActuatorModel;
use crate::model::{ArmModel, Joint, JointId, JointKind};
use crate::signal::profile::{Profile, ProfileFile};
use std::path::Path;

/// The setup of the moving joint `id` of `robot`, from its `[joints.NAME]` table if any.
pub(super) fn resolve_joint(
    path: &Path,
    file: &ScenarioFile,
    robot: &ArmModel,
    id: JointId,
) -> Result<JointSetup, ScenarioError> {
    let j = robot.joint(id);
    let k = |s: &str| format!("joints.{}.{s}", j.name);
    let jf = file.joints.get(&j.name);
    let (q0, qd0) = initial_state(path, &k, jf, j)?;
    let damping = resolve_damping(path, &k, jf, j)?;
    let spec = ActuatorSpec::resolve(path, &k("actuator"), jf.and_then(|f| f.actuator.as_ref()))?;
    let actuator = spec
        .model(spec.kind)
        .map_err(|reason| err(path, k("actuator"), reason))?;
    let omega1_0 = spec.omega1_0_rad_s;
    let command = resolve_command(path, &k, jf, &actuator)?;
    let limits = resolve_limits(path, &k, jf.and_then(|f| f.limits.clone()), j, &actuator)?;
    let controller = resolve_joint_controller(
        path,
        &k,
        jf,
        &actuator,
        &command,
        &limits,
        file.drive.estimator_bandwidth_hz,
    )?;
    let backdrive = resolve_backdrive(path, &k, jf.and_then(|f| f.backdrive.clone()))?;
    Ok(JointSetup {
        joint: id,
        name: j.name.clone(),
        q0,
        qd0,
        damping_nms_per_rad: damping,
        friction_nm: j.friction,
        actuator,
        spec,
        omega1_0_rad_s: omega1_0,
        command,
        backdrive,
        controller,
        limits,
    })
}

/// `(q0, qd0)`, the initial position within the URDF limits (a continuous joint has none).
fn initial_state(
    path: &Path,
    k: &dyn Fn(&str) -> String,
    jf: Option<&JointFile>,
    j: &Joint,
) -> Result<(f64, f64), ScenarioError> {
    let q0 = finite(path, &k("q0_rad"), jf.map_or(0.0, |f| f.q0_rad))?;
    let qd0 = finite(path, &k("qd0_rad_s"), jf.map_or(0.0, |f| f.qd0_rad_s))?;
    if let Some(lim) = j.limit {
        if j.kind != JointKind::Continuous && (q0 < lim.lower || q0 > lim.upper) {
            return Err(err(
                path,
                k("q0_rad"),
                format!(
                    "{q0} is outside the joint's limits [{}, {}] in the URDF",
                    lim.lower, lim.upper
                ),
            ));
        }
    }
    Ok((q0, qd0))
}

/// The joint's viscous damping: the scenario's value or preset, else the URDF's.
fn resolve_damping(
    path: &Path,
    k: &dyn Fn(&str) -> String,
    jf: Option<&JointFile>,
    j: &Joint,
) -> Result<f64, ScenarioError> {
    Ok(
        match jf.map(|f| (&f.damping_nms_per_rad, &f.damping_preset)) {
            Some((Some(_), Some(_))) => {
                return Err(err(
                    path,
                    k("damping_preset"),
                    "give damping_nms_per_rad or damping_preset, not both",
                ))
            }
            Some((Some(b), None)) => non_negative(path, &k("damping_nms_per_rad"), *b)?,
            Some((None, Some(p))) => damper(path, &k("damping_preset"), p)?,
            _ => j.damping,
        },
    )
}

/// The Vin profile (default 0 V); only a joint with an actuator can be commanded.
fn resolve_command(
    path: &Path,
    k: &dyn Fn(&str) -> String,
    jf: Option<&JointFile>,
    actuator: &ActuatorModel,
) -> Result<Profile, ScenarioError> {
    if *actuator == ActuatorModel::None && jf.is_some_and(|f| f.command.is_some()) {
        return Err(err(
            path,
            k("command"),
            "this joint has no actuator to command (add [joints.NAME.actuator])",
        ));
    }
    Ok(match jf.and_then(|f| f.command.clone()) {
        Some(c) => Profile::new(c.vin_v)
            .map_err(|(key, why)| err(path, k(&format!("command.vin_v.{key}")), why))?,
        None => Profile::zero(),
    })
}

/// `[joints.NAME.backdrive]`: a speed source or a torque source, not both.
fn resolve_backdrive(
    path: &Path,
    k: &dyn Fn(&str) -> String,
    file: Option<BackdriveFile>,
) -> Result<Backdrive, ScenarioError> {
    let Some(b) = file else {
        return Ok(Backdrive::None);
    };
    let prof = |p: ProfileFile, name: &str| {
        Profile::new(p).map_err(|(key, why)| err(path, k(&format!("backdrive.{name}.{key}")), why))
    };
    Ok(match (b.speed_rad_s, b.torque_nm) {
        (Some(_), Some(_)) => {
            return Err(err(
                path,
                k("backdrive"),
                "give speed_rad_s or torque_nm, not both",
            ))
        }
        (None, None) => return Err(err(path, k("backdrive"), "needs speed_rad_s or torque_nm")),
        (Some(sp), None) => Backdrive::Speed {
            profile: prof(sp, "speed_rad_s")?,
            servo_nms_per_rad: positive(
                path,
                &k("backdrive.servo_damping_nms_per_rad"),
                b.servo_damping_nms_per_rad.unwrap_or(1e4),
            )?,
        },
        (None, Some(tq)) => {
            if b.servo_damping_nms_per_rad.is_some() {
                return Err(err(
                    path,
                    k("backdrive.servo_damping_nms_per_rad"),
                    "only a speed backdrive has a servo",
                ));
            }
            Backdrive::Torque(prof(tq, "torque_nm")?)
        }
    })
}

/// `[joints.NAME.limits]` with the URDF's limits and the actuator's supply as defaults.
fn resolve_limits(
    path: &Path,
    k: &dyn Fn(&str) -> String,
    file: Option<LimitsFile>,
    joint: &Joint,
    actuator: &ActuatorModel,
) -> Result<JointLimits, ScenarioError> {
    let f = file.unwrap_or_default();
    let kl = |s: &str| k(&format!("limits.{s}"));
    let supply = actuator.drive().and_then(|d| d.supply_voltage_v);
    let b1 = match actuator {
        ActuatorModel::Sva(p) => Some(p.b1_nms_per_rad),
        _ => None,
    };
    let urdf = if joint.kind == JointKind::Continuous {
        None
    } else {
        joint.limit.map(|l| (l.lower, l.upper))
    };
    let lower = f.min_position_rad.or(urdf.map(|u| u.0));
    let upper = f.max_position_rad.or(urdf.map(|u| u.1));
    let position_rad = match (lower, upper) {
        (None, None) => None,
        (lo, hi) => {
            let lo = finite(
                path,
                &kl("min_position_rad"),
                lo.unwrap_or(f64::NEG_INFINITY).max(-1e300),
            )?;
            let hi = finite(
                path,
                &kl("max_position_rad"),
                hi.unwrap_or(f64::INFINITY).min(1e300),
            )?;
            if lo >= hi {
                return Err(err(
                    path,
                    kl("min_position_rad"),
                    format!("the position range [{lo}, {hi}] is empty"),
                ));
            }
            Some((lo, hi))
        }
    };
    Ok(JointLimits {
        max_voltage_v: optional_positive(path, &kl("max_voltage_v"), f.max_voltage_v.or(supply))?,
        max_current_a: optional_positive(path, &kl("max_current_a"), f.max_current_a)?,
        position_rad,
        max_speed_rad_s: optional_positive(
            path,
            &kl("max_speed_rad_s"),
            f.max_speed_rad_s.or(joint.velocity_limit),
        )?,
        max_torque_nm: optional_positive(
            path,
            &kl("max_torque_nm"),
            f.max_torque_nm.or(joint.effort_limit),
        )?,
        b1_nms_per_rad: b1,
    })
}
