//! `[controller]`: the robot's rehabilitation controller, its law and per-joint gains and
//! references.

use super::RobotControllerFile;
use crate::control::rehab::{ControlLaw, Controller, JointGains};
use crate::scenario::validate::{err, non_negative};
use crate::scenario::ScenarioError;
use crate::signal::profile::{Profile, ProfileFile};
use std::path::Path;

/// Resolves `[controller]`; `joints` are the robot's moving joints (name, q0).
pub fn resolve_controller(
    path: &Path,
    file: &RobotControllerFile,
    joints: &[(String, f64)],
) -> Result<Controller, ScenarioError> {
    let law = ControlLaw::from_name(&file.law).ok_or_else(|| {
        err(
            path,
            "controller.type",
            format!(
                "'{}' is not one of zero, zero_torque, impedance, passive_rom, assist_as_needed",
                file.law
            ),
        )
    })?;
    for name in file.joints.keys() {
        if !joints.iter().any(|(n, _)| n == name) {
            return Err(err(
                path,
                format!("controller.joints.{name}"),
                "no moving robot joint of that name",
            ));
        }
    }
    let mut out = Vec::new();
    for (name, q0) in joints {
        let k = |s: &str| format!("controller.joints.{name}.{s}");
        out.push(match file.joints.get(name) {
            None => None,
            Some(j) => Some(JointGains {
                stiffness_nm_per_rad: non_negative(
                    path,
                    &k("stiffness_nm_per_rad"),
                    j.stiffness_nm_per_rad,
                )?,
                damping_nms_per_rad: non_negative(
                    path,
                    &k("damping_nms_per_rad"),
                    j.damping_nms_per_rad,
                )?,
                reference_rad: match &j.reference_rad {
                    Some(p) => Profile::new(p.clone())
                        .map_err(|(key, why)| err(path, k(&format!("reference_rad.{key}")), why))?,
                    None => Profile::new(ProfileFile::Constant { value: *q0 })
                        .map_err(|(key, why)| err(path, k(&key), why))?,
                },
                band_rad: non_negative(path, &k("band_rad"), j.band_rad)?,
            }),
        });
    }
    Ok(Controller { law, joints: out })
}
