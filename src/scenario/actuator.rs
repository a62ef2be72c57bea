//! `[joints.NAME.actuator]`: one motor + gearbox description shared by every actuator kind,
//! the drive friction, and the series element of each kind, so that `svasim compare` can
//! swap the kind and change nothing else.

use super::validate::{damper, err, finite, non_negative, positive};
use super::ScenarioError;
use crate::actuator::ideal::IdealParams;
use crate::actuator::motor::{DriveFriction, MotorGearbox};
use crate::actuator::sea::SeaParams;
use crate::actuator::stiff::StiffParams;
use crate::actuator::sva::SvaParams;
use crate::actuator::thesis;
use crate::actuator::{ActuatorKind, ActuatorModel};
use serde::Deserialize;
use std::path::Path;

/// `[joints.NAME.actuator.drive]`: every key defaults to the thesis rig (Table 1 and the
/// documented inertia estimates), with no limits and a lossless gearbox.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotorGearboxFile {
    /// g (default 837/13).
    pub gear_ratio: Option<f64>,
    /// KT, N·m/A (default 0.049).
    pub torque_constant_nm_per_a: Option<f64>,
    /// R, Ω (default 120).
    pub resistance_ohm: Option<f64>,
    /// L, H (default 0: neglected).
    pub inductance_h: Option<f64>,
    /// Jm, kg·m² (default 4.3e-7).
    pub rotor_inertia_kgm2: Option<f64>,
    /// Jg at the gearbox output, kg·m² (default 1.24e-4).
    pub gearbox_inertia_kgm2: Option<f64>,
    /// |Vin| limit, V (default none).
    pub supply_voltage_v: Option<f64>,
    /// |i| limit, A (default none; only with L = 0).
    pub current_limit_a: Option<f64>,
    /// η in (0, 1] (default 1).
    pub gearbox_efficiency: Option<f64>,
}

/// `[joints.NAME.actuator.friction]`: drive friction at the gearbox output (default none).
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrictionFile {
    /// τc, N·m.
    pub coulomb_nm: Option<f64>,
    /// τs ≥ τc, N·m (default τc).
    pub static_nm: Option<f64>,
    /// bv, N·m·s/rad.
    pub viscous_nms_per_rad: Option<f64>,
}

/// `[joints.NAME.actuator.sva]`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SvaFile {
    /// B1, N·m·s/rad.
    pub b1_nms_per_rad: Option<f64>,
    /// B1 by thesis Table 3 name ("B1H", "B1M", "B1L", or any Table 3 damper).
    pub b1_preset: Option<String>,
}

/// `[joints.NAME.actuator.sea]`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SeaFile {
    /// k, N·m/rad.
    pub spring_nm_per_rad: Option<f64>,
    /// c in parallel with k, N·m·s/rad (default 0).
    pub spring_damping_nms_per_rad: Option<f64>,
}

/// `[joints.NAME.actuator]`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorFile {
    /// "sva", "stiff", "sea", "ideal" or "none" (default "none").
    #[serde(rename = "type")]
    pub kind: Option<String>,
    /// The motor and gearbox, shared by every kind.
    #[serde(default)]
    pub drive: MotorGearboxFile,
    /// Drive friction, shared by every kind.
    #[serde(default)]
    pub friction: FrictionFile,
    /// The SVA's damper.
    pub sva: Option<SvaFile>,
    /// The SEA's spring.
    pub sea: Option<SeaFile>,
    /// Initial gearbox output speed ω1, rad/s (default 0).
    pub omega1_0_rad_s: Option<f64>,
}

/// Everything a scenario says about the actuator of one joint, resolved and checked.
#[derive(Debug, Clone, PartialEq)]
pub struct ActuatorSpec {
    /// The kind `run` uses.
    pub kind: ActuatorKind,
    /// The shared drive.
    pub drive: MotorGearbox,
    /// The shared drive friction.
    pub friction: DriveFriction,
    /// B1, if given.
    pub b1_nms_per_rad: Option<f64>,
    /// (k, c), if given.
    pub spring: Option<(f64, f64)>,
    /// Initial ω1, rad/s.
    pub omega1_0_rad_s: f64,
}

impl ActuatorSpec {
    /// Resolves the file table (`None`: no actuator) under the dotted `key`.
    pub fn resolve(
        path: &Path,
        key: &str,
        file: Option<&ActuatorFile>,
    ) -> Result<ActuatorSpec, ScenarioError> {
        let empty = ActuatorFile::default();
        let f = file.unwrap_or(&empty);
        let k = |s: &str| format!("{key}.{s}");
        let kind = resolve_kind(path, &k, f)?;
        let drive = resolve_drive(path, &k, &f.drive)?;
        let friction = resolve_friction(path, &k, &f.friction)?;
        let b1 = resolve_b1(path, &k, f.sva.as_ref())?;
        let spring = resolve_spring(path, &k, f.sea.as_ref())?;
        let spec = ActuatorSpec {
            kind,
            drive,
            friction,
            b1_nms_per_rad: b1,
            spring,
            omega1_0_rad_s: finite(path, &k("omega1_0_rad_s"), f.omega1_0_rad_s.unwrap_or(0.0))?,
        };
        spec.model(kind).map_err(|reason| err(path, key, reason))?;
        Ok(spec)
    }

    /// The actuator of `kind` built from this spec: the same drive and friction, the
    /// series element of that kind. Fails when the kind's own parameters are missing.
    pub fn model(&self, kind: ActuatorKind) -> Result<ActuatorModel, String> {
        Ok(match kind {
            ActuatorKind::None => ActuatorModel::None,
            ActuatorKind::Ideal => ActuatorModel::Ideal(IdealParams { drive: self.drive }),
            ActuatorKind::Stiff => ActuatorModel::Stiff(StiffParams {
                drive: self.drive,
                friction: self.friction,
            }),
            ActuatorKind::Sva => ActuatorModel::Sva(SvaParams {
                drive: self.drive,
                b1_nms_per_rad: self
                    .b1_nms_per_rad
                    .ok_or("an SVA needs its damper: add sva = { b1_preset = \"B1H\" } (or b1_nms_per_rad)")?,
                friction: self.friction,
            }),
            ActuatorKind::Sea => {
                let (k, c) = self
                    .spring
                    .ok_or("an SEA needs its spring: add sea = { spring_nm_per_rad = … }")?;
                ActuatorModel::Sea(SeaParams {
                    drive: self.drive,
                    spring_nm_per_rad: k,
                    spring_damping_nms_per_rad: c,
                    friction: self.friction,
                })
            }
        })
    }
}

/// `type`: the kind `run` uses (default none).
fn resolve_kind(
    path: &Path,
    k: &dyn Fn(&str) -> String,
    f: &ActuatorFile,
) -> Result<ActuatorKind, ScenarioError> {
    Ok(match &f.kind {
        None => ActuatorKind::None,
        Some(name) => ActuatorKind::from_name(name).ok_or_else(|| {
            err(
                path,
                k("type"),
                format!("unknown actuator type '{name}' (known: sva, stiff, sea, ideal, none)"),
            )
        })?,
    })
}

/// `drive`: the motor and gearbox, the thesis rig's where not given.
fn resolve_drive(
    path: &Path,
    k: &dyn Fn(&str) -> String,
    dr: &MotorGearboxFile,
) -> Result<MotorGearbox, ScenarioError> {
    let d = thesis::drive();
    let kd = |s: &str| k(&format!("drive.{s}"));
    let drive = MotorGearbox {
        gear_ratio: positive(
            path,
            &kd("gear_ratio"),
            dr.gear_ratio.unwrap_or(d.gear_ratio),
        )?,
        torque_constant_nm_per_a: positive(
            path,
            &kd("torque_constant_nm_per_a"),
            dr.torque_constant_nm_per_a
                .unwrap_or(d.torque_constant_nm_per_a),
        )?,
        resistance_ohm: positive(
            path,
            &kd("resistance_ohm"),
            dr.resistance_ohm.unwrap_or(d.resistance_ohm),
        )?,
        inductance_h: non_negative(
            path,
            &kd("inductance_h"),
            dr.inductance_h.unwrap_or(d.inductance_h),
        )?,
        rotor_inertia_kgm2: non_negative(
            path,
            &kd("rotor_inertia_kgm2"),
            dr.rotor_inertia_kgm2.unwrap_or(d.rotor_inertia_kgm2),
        )?,
        gearbox_inertia_kgm2: non_negative(
            path,
            &kd("gearbox_inertia_kgm2"),
            dr.gearbox_inertia_kgm2.unwrap_or(d.gearbox_inertia_kgm2),
        )?,
        supply_voltage_v: dr
            .supply_voltage_v
            .map(|v| positive(path, &kd("supply_voltage_v"), v))
            .transpose()?,
        current_limit_a: dr
            .current_limit_a
            .map(|v| positive(path, &kd("current_limit_a"), v))
            .transpose()?,
        gearbox_efficiency: positive(
            path,
            &kd("gearbox_efficiency"),
            dr.gearbox_efficiency.unwrap_or(1.0),
        )?,
    };
    if drive.gearbox_efficiency > 1.0 {
        return Err(err(
            path,
            kd("gearbox_efficiency"),
            format!(
                "{} is above 1: a gearbox cannot make power",
                drive.gearbox_efficiency
            ),
        ));
    }
    if drive.current_limit_a.is_some() && drive.inductance_h > 0.0 {
        return Err(err(
            path,
            kd("current_limit_a"),
            "a current limit is modelled only with inductance_h = 0",
        ));
    }
    if drive.jd_kgm2() <= 0.0 {
        return Err(err(
            path,
            kd("rotor_inertia_kgm2"),
            "rotor and gearbox inertia are both zero: Jd = Jg + g²·Jm must be positive",
        ));
    }
    Ok(drive)
}

/// `friction`: Coulomb, static and viscous drive friction (default none).
fn resolve_friction(
    path: &Path,
    k: &dyn Fn(&str) -> String,
    f: &FrictionFile,
) -> Result<DriveFriction, ScenarioError> {
    let kf = |s: &str| k(&format!("friction.{s}"));
    let coulomb = non_negative(path, &kf("coulomb_nm"), f.coulomb_nm.unwrap_or(0.0))?;
    let stat = non_negative(path, &kf("static_nm"), f.static_nm.unwrap_or(coulomb))?;
    if stat < coulomb {
        return Err(err(
            path,
            kf("static_nm"),
            format!("{stat} N·m is below coulomb_nm = {coulomb} N·m: breakaway needs at least the sliding torque"),
        ));
    }
    Ok(DriveFriction {
        coulomb_nm: coulomb,
        static_nm: stat,
        viscous_nms_per_rad: non_negative(
            path,
            &kf("viscous_nms_per_rad"),
            f.viscous_nms_per_rad.unwrap_or(0.0),
        )?,
    })
}

/// `sva`: the damper B1, by value or by preset.
fn resolve_b1(
    path: &Path,
    k: &dyn Fn(&str) -> String,
    sva: Option<&SvaFile>,
) -> Result<Option<f64>, ScenarioError> {
    Ok(match sva {
        None => None,
        Some(sf) => match (sf.b1_nms_per_rad, &sf.b1_preset) {
            (Some(_), Some(_)) => {
                return Err(err(
                    path,
                    k("sva.b1_preset"),
                    "give b1_nms_per_rad or b1_preset, not both",
                ))
            }
            (Some(b), None) => Some(positive(path, &k("sva.b1_nms_per_rad"), b)?),
            (None, Some(p)) => Some(damper(path, &k("sva.b1_preset"), p)?),
            (None, None) => {
                return Err(err(
                    path,
                    k("sva"),
                    "give the damper: b1_nms_per_rad or b1_preset",
                ))
            }
        },
    })
}

/// `sea`: the spring (k, c).
fn resolve_spring(
    path: &Path,
    k: &dyn Fn(&str) -> String,
    sea: Option<&SeaFile>,
) -> Result<Option<(f64, f64)>, ScenarioError> {
    Ok(match sea {
        None => None,
        Some(sf) => {
            let kk = sf.spring_nm_per_rad.ok_or_else(|| {
                err(
                    path,
                    k("sea.spring_nm_per_rad"),
                    "an SEA needs its spring stiffness",
                )
            })?;
            Some((
                positive(path, &k("sea.spring_nm_per_rad"), kk)?,
                non_negative(
                    path,
                    &k("sea.spring_damping_nms_per_rad"),
                    sf.spring_damping_nms_per_rad.unwrap_or(0.0),
                )?,
            ))
        }
    })
}
