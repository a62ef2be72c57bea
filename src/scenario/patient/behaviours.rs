//! `[[patient.behaviours]]`: what the patient does (reach, spasticity, spasm, tremor), each
//! on the patient joints it names, with the literature's defaults at the patient's MAS and
//! mass.

use super::{BehaviourFile, PatientFile};
use crate::patient::behaviour::{Reach, Spasm, Spasticity, Tremor};
use crate::patient::{self, Behaviour, PatientJoint};
use crate::scenario::validate::{err, finite, non_negative, positive};
use crate::scenario::ScenarioError;
use std::path::Path;

/// Every behaviour of `file`, in file order; `joints` are the patient's, `names` their
/// names in the layout.
pub(super) fn resolve_behaviours(
    path: &Path,
    file: &PatientFile,
    mass: f64,
    joints: &[PatientJoint],
    names: &[&str],
) -> Result<Vec<Behaviour>, ScenarioError> {
    file.behaviours
        .iter()
        .enumerate()
        .map(|(i, b)| resolve_behaviour(path, i, b, file.mas, mass, joints, names))
        .collect()
}

/// The `i`-th behaviour.
fn resolve_behaviour(
    path: &Path,
    i: usize,
    b: &BehaviourFile,
    mas: f64,
    mass: f64,
    joints: &[PatientJoint],
    names: &[&str],
) -> Result<Behaviour, ScenarioError> {
    let joint_of = |key: &str, name: &str| joint_index(path, key, name, joints, names);
    let k = |s: &str| format!("patient.behaviours[{i}].{s}");
    Ok(match b {
        BehaviourFile::Reach {
            start_s,
            duration_s,
            to_rad,
            kp_nm_per_rad,
            kd_nms_per_rad,
            delay_s,
            strength_nm,
        } => {
            let mut to: Vec<f64> = joints.iter().map(|j| j.q0_rad).collect();
            for (name, v) in to_rad {
                let j = joint_of(&k("to_rad"), name)?;
                to[j] = finite(path, &k(&format!("to_rad.{name}")), *v)?;
            }
            Behaviour::Reach(Reach {
                start_s: non_negative(path, &k("start_s"), *start_s)?,
                duration_s: positive(path, &k("duration_s"), *duration_s)?,
                from_rad: joints.iter().map(|j| j.q0_rad).collect(),
                to_rad: to,
                kp_nm_per_rad: non_negative(
                    path,
                    &k("kp_nm_per_rad"),
                    kp_nm_per_rad.unwrap_or(4.0),
                )?,
                kd_nms_per_rad: non_negative(
                    path,
                    &k("kd_nms_per_rad"),
                    kd_nms_per_rad.unwrap_or(0.3),
                )?,
                delay_s: non_negative(path, &k("delay_s"), delay_s.unwrap_or(0.06))?,
                strength_nm: positive(path, &k("strength_nm"), strength_nm.unwrap_or(20.0))?,
            })
        }
        BehaviourFile::Spasticity {
            joint,
            gamma_rad,
            mu_s,
            stiffness_nm_per_rad,
            damping_nms_per_rad,
            delay_s,
        } => Behaviour::Spasticity(Spasticity {
            joint: joint_of(&k("joint"), joint)?,
            gamma_rad: finite(
                path,
                &k("gamma_rad"),
                gamma_rad.unwrap_or((73.37 - 5.70 * mas).to_radians()),
            )?,
            mu_s: non_negative(path, &k("mu_s"), mu_s.unwrap_or(0.25))?,
            stiffness_nm_per_rad: non_negative(
                path,
                &k("stiffness_nm_per_rad"),
                stiffness_nm_per_rad.unwrap_or(patient::mccrea_stiffness_nm_per_rad(mas, mass)),
            )?,
            damping_nms_per_rad: non_negative(
                path,
                &k("damping_nms_per_rad"),
                damping_nms_per_rad.unwrap_or(patient::mccrea_damping_nms_per_rad(mas, mass)),
            )?,
            delay_s: non_negative(path, &k("delay_s"), delay_s.unwrap_or(0.03))?,
        }),
        BehaviourFile::Spasm {
            joint,
            onset_s,
            rise_s,
            peak_nm,
            duration_s,
        } => {
            let rise = positive(path, &k("rise_s"), *rise_s)?;
            let dur = positive(path, &k("duration_s"), *duration_s)?;
            if dur < 2.0 * rise {
                return Err(err(
                    path,
                    k("duration_s"),
                    format!(
                        "{dur} s is shorter than rise and fall (2 × rise_s = {} s)",
                        2.0 * rise
                    ),
                ));
            }
            Behaviour::Spasm(Spasm {
                joint: joint_of(&k("joint"), joint)?,
                onset_s: non_negative(path, &k("onset_s"), *onset_s)?,
                rise_s: rise,
                peak_nm: finite(path, &k("peak_nm"), *peak_nm)?,
                duration_s: dur,
            })
        }
        BehaviourFile::Tremor {
            joint,
            amplitude_nm,
            frequency_hz,
            start_s,
        } => Behaviour::Tremor(Tremor {
            joint: joint_of(&k("joint"), joint)?,
            amplitude_nm: finite(path, &k("amplitude_nm"), *amplitude_nm)?,
            frequency_hz: positive(path, &k("frequency_hz"), *frequency_hz)?,
            start_s: non_negative(path, &k("start_s"), *start_s)?,
        }),
    })
}

/// The index of the patient joint `name` that `key` names.
fn joint_index(
    path: &Path,
    key: &str,
    name: &str,
    joints: &[PatientJoint],
    names: &[&str],
) -> Result<usize, ScenarioError> {
    joints.iter().position(|j| j.name == name).ok_or_else(|| {
        err(
            path,
            key,
            format!("no patient joint '{name}' (joints: {})", names.join(", ")),
        )
    })
}
