//! `[joints.NAME.controller]` resolved into the [`ControllerSpec`] `svasim drive` runs on a
//! joint, checked against the joint's actuator, command profile and limits: the keys the
//! controller's kind leaves unused, the open-loop and passive cases, the torque loop's
//! parameters and the closed loop's targets.

use super::file::{ControllerKind, JointControllerFile, JointFile};
use super::limits::JointLimits;
use super::validate::{err, non_negative, optional_positive, positive};
use super::ScenarioError;
use crate::actuator::sva::SvaParams;
use crate::actuator::ActuatorModel;
use crate::control::{ControllerSpec, ImpedanceParams, MotorModel, TorqueLoopParams};
use crate::signal::profile::{Profile, ProfileFile};
use std::path::Path;

/// `[joints.NAME.controller]` checked against the joint's actuator, command and limits.
pub(super) fn resolve_joint_controller(
    path: &Path,
    k: &dyn Fn(&str) -> String,
    jf: Option<&JointFile>,
    actuator: &ActuatorModel,
    command: &Profile,
    limits: &JointLimits,
    default_bandwidth_hz: f64,
) -> Result<ControllerSpec, ScenarioError> {
    let kc = |s: &str| k(&format!("controller.{s}"));
    let given = jf.and_then(|f| f.controller.clone());
    let f = given.clone().unwrap_or_default();
    check_unused_keys(path, &kc, &f)?;
    if f.kind != ControllerKind::OpenLoop && jf.is_some_and(|f| f.command.is_some()) {
        return Err(err(
            path,
            k("command"),
            "a torque or impedance controller computes Vin itself: remove the command profile or use type = \"open_loop\"",
        ));
    }
    let bandwidth = positive(
        path,
        &kc("estimator_bandwidth_hz"),
        f.estimator_bandwidth_hz.unwrap_or(default_bandwidth_hz),
    )?;
    let ActuatorModel::Sva(p) = actuator else {
        if given.is_some() {
            return Err(err(
                path,
                k("controller"),
                format!(
                    "the damper-torque controllers need an SVA on this joint (its actuator is '{}')",
                    actuator.kind_name()
                ),
            ));
        }
        return Ok(match actuator {
            ActuatorModel::None => ControllerSpec::Passive,
            _ => ControllerSpec::OpenLoop {
                vin: command.clone(),
                estimate: None,
            },
        });
    };
    if f.kind == ControllerKind::OpenLoop {
        return Ok(ControllerSpec::OpenLoop {
            vin: command.clone(),
            estimate: Some((p.b1_nms_per_rad, bandwidth)),
        });
    }
    let params = torque_loop_params(path, &kc, &f, p, limits, bandwidth)?;
    closed_loop(path, &kc, &f, limits, params)
}

/// A key the controller's kind does not use is an error rather than silently ignored.
fn check_unused_keys(
    path: &Path,
    kc: &dyn Fn(&str) -> String,
    f: &JointControllerFile,
) -> Result<(), ScenarioError> {
    let torque_keys = [
        ("kp_v_per_nm", f.kp_v_per_nm.is_some()),
        ("ki_v_per_nm_s", f.ki_v_per_nm_s.is_some()),
        ("max_voltage_v", f.max_voltage_v.is_some()),
        ("b1_nms_per_rad", f.b1_nms_per_rad.is_some()),
        ("feedforward", f.feedforward.is_some()),
    ];
    let impedance_keys = [
        ("stiffness_nm_per_rad", f.stiffness_nm_per_rad.is_some()),
        ("damping_nms_per_rad", f.damping_nms_per_rad.is_some()),
        ("max_torque_nm", f.max_torque_nm.is_some()),
        ("target_rad", f.target_rad.is_some()),
    ];
    let unused: Vec<&str> = match f.kind {
        ControllerKind::OpenLoop => torque_keys
            .iter()
            .chain(&impedance_keys)
            .chain(&[("target_nm", f.target_nm.is_some())])
            .filter(|k| k.1)
            .map(|k| k.0)
            .collect(),
        ControllerKind::Torque => impedance_keys.iter().filter(|k| k.1).map(|k| k.0).collect(),
        ControllerKind::Impedance => [("target_nm", f.target_nm.is_some())]
            .iter()
            .filter(|k| k.1)
            .map(|k| k.0)
            .collect(),
    };
    if let Some(key) = unused.first() {
        return Err(err(
            path,
            kc(key),
            format!("is not a key of a controller of type {:?}", f.kind),
        ));
    }
    Ok(())
}

/// The error for a key a closed loop of kind `f.kind` cannot do without.
fn required_key(
    path: &Path,
    kc: &dyn Fn(&str) -> String,
    f: &JointControllerFile,
    key: &str,
) -> ScenarioError {
    err(
        path,
        kc(key),
        format!("is required for a {:?} controller", f.kind),
    )
}

/// The damper-torque loop shared by the torque and impedance controllers, its defaults
/// from the joint's SVA and limits.
fn torque_loop_params(
    path: &Path,
    kc: &dyn Fn(&str) -> String,
    f: &JointControllerFile,
    p: &SvaParams,
    limits: &JointLimits,
    bandwidth: f64,
) -> Result<TorqueLoopParams, ScenarioError> {
    let required = |key: &str, v: Option<f64>| v.ok_or_else(|| required_key(path, kc, f, key));
    let max_voltage_v = match f.max_voltage_v.or(limits.max_voltage_v) {
        Some(v) => positive(path, &kc("max_voltage_v"), v)?,
        None => {
            return Err(err(
                path,
                kc("max_voltage_v"),
                "the torque loop needs an output limit for its anti-windup: set controller.max_voltage_v, limits.max_voltage_v or actuator.drive.supply_voltage_v",
            ))
        }
    };
    let d = &p.drive;
    Ok(TorqueLoopParams {
        b1_nms_per_rad: positive(
            path,
            &kc("b1_nms_per_rad"),
            f.b1_nms_per_rad.unwrap_or(p.b1_nms_per_rad),
        )?,
        kp_v_per_nm: non_negative(
            path,
            &kc("kp_v_per_nm"),
            required("kp_v_per_nm", f.kp_v_per_nm)?,
        )?,
        ki_v_per_nm_s: non_negative(path, &kc("ki_v_per_nm_s"), f.ki_v_per_nm_s.unwrap_or(0.0))?,
        max_voltage_v,
        estimator_bandwidth_hz: bandwidth,
        feedforward: f.feedforward.unwrap_or(true).then_some(MotorModel {
            gkt_nm_per_a: d.gear_ratio * d.torque_constant_nm_per_a,
            resistance_ohm: d.resistance_ohm,
        }),
    })
}

/// The torque or impedance controller on the torque loop `params`, with its target.
fn closed_loop(
    path: &Path,
    kc: &dyn Fn(&str) -> String,
    f: &JointControllerFile,
    limits: &JointLimits,
    params: TorqueLoopParams,
) -> Result<ControllerSpec, ScenarioError> {
    let required = |key: &str, v: Option<f64>| v.ok_or_else(|| required_key(path, kc, f, key));
    let target = |key: &str, t: Option<ProfileFile>| -> Result<Profile, ScenarioError> {
        let t = t.ok_or_else(|| required_key(path, kc, f, key))?;
        Profile::new(t).map_err(|(sub, why)| err(path, kc(&format!("{key}.{sub}")), why))
    };
    Ok(match f.kind {
        ControllerKind::Torque => ControllerSpec::Torque {
            target_nm: target("target_nm", f.target_nm.clone())?,
            params,
        },
        _ => ControllerSpec::Impedance {
            law: ImpedanceParams {
                stiffness_nm_per_rad: non_negative(
                    path,
                    &kc("stiffness_nm_per_rad"),
                    required("stiffness_nm_per_rad", f.stiffness_nm_per_rad)?,
                )?,
                damping_nms_per_rad: non_negative(
                    path,
                    &kc("damping_nms_per_rad"),
                    f.damping_nms_per_rad.unwrap_or(0.0),
                )?,
                max_torque_nm: optional_positive(
                    path,
                    &kc("max_torque_nm"),
                    f.max_torque_nm.or(limits.max_torque_nm),
                )?,
                target_rad: target("target_rad", f.target_rad.clone())?,
            },
            params,
        },
    })
}
