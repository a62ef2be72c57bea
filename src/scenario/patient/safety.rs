//! `[safety]`: the limits the verdict judges a run against, per patient and per cuff, with
//! ISO/TS 15066 defaults.

use super::SafetyFile;
use crate::patient::cuff::CuffModel;
use crate::scenario::limits::{CuffLimits, SafetyLimits};
use crate::scenario::validate::{err, non_negative, positive};
use crate::scenario::ScenarioError;
use std::path::Path;

/// Resolves `[safety]` for the cuffs.
pub fn resolve_safety(
    path: &Path,
    file: &SafetyFile,
    cuffs: &[CuffModel],
) -> Result<SafetyLimits, ScenarioError> {
    for name in file.cuffs.keys() {
        if !cuffs.iter().any(|c| &c.name == name) {
            return Err(err(
                path,
                format!("safety.cuffs.{name}"),
                "no cuff of that name",
            ));
        }
    }
    let mut per_cuff = Vec::new();
    for c in cuffs {
        let k = |s: &str| format!("safety.cuffs.{}.{s}", c.name);
        let f = file.cuffs.get(&c.name).cloned().unwrap_or_default();
        let force = positive(
            path,
            &k("force_limit_n"),
            f.force_limit_n.unwrap_or(c.region.iso_force_limit_n()),
        )?;
        let iso_f = c.region.iso_force_limit_n();
        per_cuff.push(CuffLimits {
            force_limit_n: force,
            pressure_limit_n_per_cm2: positive(
                path,
                &k("pressure_limit_n_per_cm2"),
                f.pressure_limit_n_per_cm2
                    .unwrap_or(c.region.iso_pressure_limit_n_per_cm2()),
            )?,
            contact_energy_limit_j: positive(
                path,
                &k("contact_energy_limit_j"),
                f.contact_energy_limit_j
                    .unwrap_or((2.0 * iso_f).powi(2) / (2.0 * c.region.iso_stiffness_n_per_m())),
            )?,
        });
    }
    Ok(SafetyLimits {
        joint_speed_limit_rad_s: positive(
            path,
            "safety.joint_speed_limit_rad_s",
            file.joint_speed_limit_rad_s.unwrap_or(270f64.to_radians()),
        )?,
        rom_tolerance_rad: non_negative(
            path,
            "safety.rom_tolerance_rad",
            file.rom_tolerance_rad.unwrap_or(5f64.to_radians()),
        )?,
        interaction_torque_limit_nm: match file.interaction_torque_limit_nm {
            Some(v) => Some(positive(path, "safety.interaction_torque_limit_nm", v)?),
            None => None,
        },
        quasi_static_after_s: positive(
            path,
            "safety.quasi_static_after_s",
            file.quasi_static_after_s.unwrap_or(0.5),
        )?,
        cuffs: per_cuff,
    })
}
