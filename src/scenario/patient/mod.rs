//! `[patient]`, `[[cuffs]]`, `[controller]` and `[safety]`: the patient arm, its straps to
//! the robot, the robot's controller and the safety limits, resolved into the immutable
//! models of [`crate::patient`], [`crate::patient::cuff`], [`crate::control::rehab`] and
//! [`crate::analysis::metrics`].
//!
//! This module holds the file types, the resolved patient and the phases of
//! [`resolve_patient`] that make the arm (body, placement options, layout, joints); the
//! cuffs and their registration are in `cuffs`, the behaviours in `behaviours`, the robot
//! controller in `controller`, the safety limits in `safety`.

mod behaviours;
mod controller;
mod cuffs;
mod safety;

pub use controller::resolve_controller;
pub use safety::resolve_safety;

use super::validate::{err, finite, non_negative, positive};
use super::ScenarioError;
use crate::model::ArmModel;
use crate::patient::anthropometry::{self, Segment, Sex};
use crate::patient::cuff::CuffModel;
use crate::patient::{self, PatientJoint, PatientModel, Placement, Side};
use crate::signal::profile::ProfileFile;
use cuffs::Segments;

use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;

/// `[patient.joints.NAME]`: overrides of the passive joint and the initial state.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PatientJointFile {
    /// Initial angle, rad (default: the robot joint of the same name's q0, else 0).
    pub q0_rad: Option<f64>,
    /// Passive stiffness K, N·m/rad (default McCrea 2003 at `mas`).
    pub stiffness_nm_per_rad: Option<f64>,
    /// Passive damping B, N·m·s/rad (default McCrea 2003 at `mas`).
    pub damping_nms_per_rad: Option<f64>,
    /// Rest angle of K, rad (default q0: relaxed where strapped).
    pub rest_rad: Option<f64>,
    /// Anatomical range [lower, upper], rad.
    pub rom_rad: Option<[f64; 2]>,
    /// End-stop stiffness, N·m/rad (default 50).
    pub stop_stiffness_nm_per_rad: Option<f64>,
    /// End-stop damping, N·m·s/rad (default 1).
    pub stop_damping_nms_per_rad: Option<f64>,
}

/// `[[patient.behaviours]]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum BehaviourFile {
    /// Minimum-jerk reach to `to_rad`.
    Reach {
        /// Start, s.
        start_s: f64,
        /// Duration, s.
        duration_s: f64,
        /// Goal angle per patient joint, rad (joints not named stay at q0).
        to_rad: BTreeMap<String, f64>,
        /// Kp, N·m/rad (default 4).
        kp_nm_per_rad: Option<f64>,
        /// Kd, N·m·s/rad (default 0.3).
        kd_nms_per_rad: Option<f64>,
        /// Feedback delay, s (default 0.06).
        delay_s: Option<f64>,
        /// Strength limit, N·m (default 20).
        strength_nm: Option<f64>,
    },
    /// Stretch-reflex threshold model.
    Spasticity {
        /// The joint.
        joint: String,
        /// γ, rad (default 73.37° − 5.70°·MAS).
        gamma_rad: Option<f64>,
        /// μ, s (default 0.25).
        mu_s: Option<f64>,
        /// Reflex stiffness, N·m/rad (default McCrea at MAS).
        stiffness_nm_per_rad: Option<f64>,
        /// Reflex damping, N·m·s/rad (default McCrea at MAS).
        damping_nms_per_rad: Option<f64>,
        /// Reflex delay, s (default 0.03).
        delay_s: Option<f64>,
    },
    /// A torque pulse.
    Spasm {
        /// The joint.
        joint: String,
        /// Onset, s.
        onset_s: f64,
        /// Rise (and fall) time, s.
        rise_s: f64,
        /// Peak torque, N·m (flexion positive).
        peak_nm: f64,
        /// Total duration, s (≥ 2·rise_s).
        duration_s: f64,
    },
    /// Sinusoidal torque.
    Tremor {
        /// The joint.
        joint: String,
        /// Amplitude, N·m.
        amplitude_nm: f64,
        /// Frequency, Hz (pathological tremor 4–8 Hz).
        frequency_hz: f64,
        /// Start, s (default 0).
        #[serde(default)]
        start_s: f64,
    },
}

/// `[patient]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PatientFile {
    /// Body mass, kg.
    pub mass_kg: f64,
    /// Height, m.
    pub height_m: f64,
    /// "male" or "female".
    pub sex: String,
    /// Modified Ashworth Score 0–4 (default 0) for the passive and reflex defaults.
    #[serde(default)]
    pub mas: f64,
    /// "planar" (default: shoulder and elbow about +z) or "spatial" (3 shoulder DoFs +
    /// elbow, hanging under gravity; aligned to exo4).
    pub layout: Option<String>,
    /// Shoulder joint centre in the world, m (default the origin).
    #[serde(default)]
    pub shoulder_position_m: [f64; 3],
    /// Orientation of the thorax frame in the world, URDF roll–pitch–yaw, rad (default 0).
    #[serde(default)]
    pub shoulder_rpy_rad: [f64; 3],
    /// "right" (default) or "left": a left arm mirrors the right through the sagittal plane.
    pub side: Option<String>,
    /// "as_given" (default: the cuffs must sit within the tolerance of their segments at
    /// t = 0) or "fit" (the shoulder position and the joints' q0 are fitted to the cuffs).
    pub place_patient: Option<String>,
    /// How far a robot cuff point may be from its patient segment at t = 0, m (default 0.02).
    pub registration_tolerance_m: Option<f64>,
    /// Upper arm, forearm, hand lengths, m (default de Leva's means scaled by height).
    pub segment_lengths_m: Option<[f64; 3]>,
    /// Per joint (`shoulder`, `elbow`).
    #[serde(default)]
    pub joints: BTreeMap<String, PatientJointFile>,
    /// Behaviours (default: relaxed).
    #[serde(default)]
    pub behaviours: Vec<BehaviourFile>,
}

/// `[[cuffs]]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CuffFile {
    /// Name.
    pub name: String,
    /// Body region: "upper_arm", "forearm", "hand".
    pub region: String,
    /// Robot link name (URDF).
    pub robot_link: String,
    /// Point in the robot link frame, m.
    pub robot_point_m: [f64; 3],
    /// Patient segment: "upper_arm", "forearm", "hand" (default the region).
    pub patient_segment: Option<String>,
    /// Distance along the segment from its proximal joint, m (default half its length).
    pub patient_position_m: Option<f64>,
    /// k, N/m (default ISO/TS 15066 Table A.3 for the region).
    pub stiffness_n_per_m: Option<f64>,
    /// c, N·s/m (default 2·0.3·√(k·m_H)).
    pub damping_ns_per_m: Option<f64>,
    /// k_θ, N·m/rad (default k·0.08²/4).
    pub rot_stiffness_nm_per_rad: Option<f64>,
    /// c_θ, N·m·s/rad (default c·0.08²/4).
    pub rot_damping_nms_per_rad: Option<f64>,
    /// Contact area, cm² (default 40).
    pub contact_area_cm2: Option<f64>,
    /// This cuff's registration tolerance, m (default `patient.registration_tolerance_m`).
    pub registration_tolerance_m: Option<f64>,
}

/// `[controller.joints.NAME]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerJointFile {
    /// K, N·m/rad.
    pub stiffness_nm_per_rad: f64,
    /// D, N·m·s/rad (default 0).
    #[serde(default)]
    pub damping_nms_per_rad: f64,
    /// q_ref(t), rad (default: constant at the joint's q0).
    pub reference_rad: Option<ProfileFile>,
    /// Assist-as-needed band, rad (default 0).
    #[serde(default)]
    pub band_rad: f64,
}

/// `[controller]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotControllerFile {
    /// "zero", "zero_torque", "impedance", "passive_rom", "assist_as_needed".
    #[serde(rename = "type")]
    pub law: String,
    /// Per robot joint.
    #[serde(default)]
    pub joints: BTreeMap<String, ControllerJointFile>,
}

/// `[safety.cuffs.NAME]`: limit overrides of one cuff.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SafetyCuffFile {
    /// Quasi-static force limit, N (default ISO/TS 15066 Table A.2; transient 2×).
    pub force_limit_n: Option<f64>,
    /// Quasi-static pressure limit, N/cm² (default Table A.2; transient 2×).
    pub pressure_limit_n_per_cm2: Option<f64>,
    /// Limit on the peak contact energy |F|²/(2k) stored in the soft tissue, J (default
    /// the transient (2F)²/(2k) of Annex A with the ISO k).
    pub contact_energy_limit_j: Option<f64>,
}

/// `[safety]`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SafetyFile {
    /// Peak patient joint speed limit, rad/s (default 4.71 = 270°/s, the fast Tardieu
    /// stretch).
    pub joint_speed_limit_rad_s: Option<f64>,
    /// How far past the anatomical range a joint may go, rad (default 0.0873 = 5°).
    pub rom_tolerance_rad: Option<f64>,
    /// Peak interaction torque limit at any patient joint, N·m (default none).
    pub interaction_torque_limit_nm: Option<f64>,
    /// A force above the quasi-static limit for longer than this is a quasi-static
    /// violation, s (default 0.5).
    pub quasi_static_after_s: Option<f64>,
    /// Per cuff.
    #[serde(default)]
    pub cuffs: BTreeMap<String, SafetyCuffFile>,
}

/// How the patient is put where the cuffs are (`patient.place_patient`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlacePatient {
    /// As the scenario states; every cuff must already sit on its segment.
    AsGiven,
    /// Shoulder position and joint q0 fitted to the cuff points by least squares.
    Fit,
}

impl PlacePatient {
    /// The scenario spelling.
    pub fn name(self) -> &'static str {
        match self {
            PlacePatient::AsGiven => "as_given",
            PlacePatient::Fit => "fit",
        }
    }
}

/// How one cuff lines up with the patient at t = 0 (robot and patient at their q0): the
/// initial misalignment that strapping absorbs (the cuff starts unloaded, its patient point
/// moved onto the robot's).
#[derive(Debug, Clone, PartialEq)]
pub struct CuffRegistration {
    /// The cuff.
    pub name: String,
    /// Distance from the robot's cuff point to the patient segment (the line segment from
    /// its proximal to its distal joint centre), m: what the tolerance bounds under
    /// `as_given`.
    pub distance_m: f64,
    /// Distance from the robot's cuff point to the patient's stated cuff point (segment and
    /// `patient_position_m`), m: the residual `fit` minimises and bounds.
    pub point_distance_m: f64,
    /// The tolerance it was checked against, m.
    pub tolerance_m: f64,
}

/// The patient part of a scenario, resolved.
#[derive(Debug, Clone, PartialEq)]
pub struct PatientSetup {
    /// The patient.
    pub model: PatientModel,
    /// The cuffs.
    pub cuffs: Vec<CuffModel>,
    /// How the patient was placed.
    pub place_patient: PlacePatient,
    /// Per cuff (in `cuffs` order), the misalignment at t = 0 after placement.
    pub registration: Vec<CuffRegistration>,
}

/// `value` if it lies in `[lo, hi]`, else an error naming the range and its reason.
fn in_range(
    path: &Path,
    key: &str,
    v: f64,
    [lo, hi]: [f64; 2],
    unit: &str,
    why: &str,
) -> Result<f64, ScenarioError> {
    if v.is_finite() && (lo..=hi).contains(&v) {
        Ok(v)
    } else {
        Err(err(
            path,
            key,
            format!("{v} {unit} is outside {lo}–{hi} {unit} ({why})"),
        ))
    }
}

fn sex(path: &Path, s: &str) -> Result<Sex, ScenarioError> {
    match s {
        "male" => Ok(Sex::Male),
        "female" => Ok(Sex::Female),
        _ => Err(err(
            path,
            "patient.sex",
            format!("'{s}' must be \"male\" or \"female\" (the de Leva 1996 columns)"),
        )),
    }
}

/// Resolves `[patient]` and `[[cuffs]]` against the robot; `robot_q0` gives the initial
/// angle of each robot joint by name.
pub fn resolve_patient(
    path: &Path,
    file: &PatientFile,
    cuffs: &[CuffFile],
    robot: &ArmModel,
    robot_q0: &dyn Fn(&str) -> Option<f64>,
) -> Result<PatientSetup, ScenarioError> {
    let (mass, height, sex) = resolve_body(path, file)?;
    let (side, place, tolerance) = resolve_placement(path, file)?;
    let mut placement = Placement {
        shoulder_position_m: file.shoulder_position_m,
        shoulder_rpy_rad: file.shoulder_rpy_rad,
        side,
    };
    let segments = anthropometry::segments(mass, height, sex, file.segment_lengths_m);
    let layout = resolve_layout(path, file)?;
    let names = layout.joints();
    let (mut joints, rest_given) = resolve_joints(path, file, names, mass, robot_q0)?;
    let on = Segments {
        params: &segments,
        layout,
    };
    let strapping = cuffs::resolve_cuffs(path, cuffs, robot, on, robot_q0)?;
    if place == PlacePatient::Fit && !strapping.cuffs.is_empty() {
        cuffs::fit(&strapping, on, &mut placement, &mut joints, &rest_given);
    }
    let arm = patient::arm_model(&segments, &placement, layout);
    let registration = cuffs::register(path, &strapping, on, &arm, &joints, place, tolerance)?;
    let behaviours = behaviours::resolve_behaviours(path, file, mass, &joints, names)?;
    Ok(PatientSetup {
        model: PatientModel {
            mass_kg: mass,
            height_m: height,
            sex,
            mas: file.mas,
            segments,
            shoulder_position_m: placement.shoulder_position_m,
            shoulder_rpy_rad: placement.shoulder_rpy_rad,
            side,
            joints,
            behaviours,
            layout,
            arm,
        },
        cuffs: strapping.cuffs,
        place_patient: place,
        registration,
    })
}

/// `(mass, height, sex)`, each in its adult range, with the MAS, the shoulder pose and the
/// segment lengths checked on the way.
fn resolve_body(path: &Path, file: &PatientFile) -> Result<(f64, f64, Sex), ScenarioError> {
    let mass = in_range(
        path,
        "patient.mass_kg",
        file.mass_kg,
        anthropometry::BODY_MASS_RANGE_KG,
        "kg",
        "adult body mass; in kg, not g or lb",
    )?;
    let height = in_range(
        path,
        "patient.height_m",
        file.height_m,
        anthropometry::HEIGHT_RANGE_M,
        "m",
        "adult height; in m, not cm",
    )?;
    let sex = sex(path, &file.sex)?;
    if !(0.0..=4.0).contains(&file.mas) {
        return Err(err(
            path,
            "patient.mas",
            format!(
                "{} must be a Modified Ashworth Score in [0, 4] (Bohannon & Smith 1987)",
                file.mas
            ),
        ));
    }
    for (i, x) in file.shoulder_position_m.iter().enumerate() {
        finite(path, &format!("patient.shoulder_position_m[{i}]"), *x)?;
    }
    for (i, x) in file.shoulder_rpy_rad.iter().enumerate() {
        finite(path, &format!("patient.shoulder_rpy_rad[{i}]"), *x)?;
    }
    if let Some(l) = file.segment_lengths_m {
        for (i, x) in l.iter().enumerate() {
            let seg = Segment::ALL[i];
            in_range(
                path,
                &format!("patient.segment_lengths_m[{i}]"),
                *x,
                anthropometry::segment_length_range_m(sex, seg, height)
                    .map(|v| (v * 1e3).round() / 1e3),
                "m",
                &format!(
                    "the {} length of de Leva 1996 scaled to height_m = {height} m, ±{:.0} %",
                    seg.name(),
                    anthropometry::SEGMENT_LENGTH_TOLERANCE * 100.0
                ),
            )?;
        }
    }
    Ok((mass, height, sex))
}

/// `(side, place_patient, registration tolerance)`.
fn resolve_placement(
    path: &Path,
    file: &PatientFile,
) -> Result<(Side, PlacePatient, f64), ScenarioError> {
    let side = match file.side.as_deref() {
        None | Some("right") => Side::Right,
        Some("left") => Side::Left,
        Some(other) => {
            return Err(err(
                path,
                "patient.side",
                format!("'{other}' must be \"right\" or \"left\""),
            ))
        }
    };
    let place = match file.place_patient.as_deref() {
        None | Some("as_given") => PlacePatient::AsGiven,
        Some("fit") => PlacePatient::Fit,
        Some(other) => {
            return Err(err(
                path,
                "patient.place_patient",
                format!("'{other}' must be \"as_given\" or \"fit\""),
            ))
        }
    };
    let tolerance = positive(
        path,
        "patient.registration_tolerance_m",
        file.registration_tolerance_m.unwrap_or(0.02),
    )?;
    Ok((side, place, tolerance))
}

/// The arm's layout, and every `[patient.joints.NAME]` naming one of its joints.
fn resolve_layout(path: &Path, file: &PatientFile) -> Result<patient::ArmLayout, ScenarioError> {
    let layout = match file.layout.as_deref() {
        None | Some("planar") => patient::ArmLayout::Planar,
        Some("spatial") => patient::ArmLayout::Spatial,
        Some(other) => {
            return Err(err(
                path,
                "patient.layout",
                format!("'{other}' must be \"planar\" or \"spatial\""),
            ))
        }
    };
    let names = layout.joints();
    for name in file.joints.keys() {
        if !names.contains(&name.as_str()) {
            return Err(err(
                path,
                format!("patient.joints.{name}"),
                format!(
                    "no patient joint of that name (joints: {})",
                    names.join(", ")
                ),
            ));
        }
    }
    Ok(layout)
}

/// Each patient joint of the layout (`names`) with its passive properties and q0 (default
/// the robot joint's of the same name), and whether the file gives its rest angle.
fn resolve_joints(
    path: &Path,
    file: &PatientFile,
    names: &[&str],
    mass: f64,
    robot_q0: &dyn Fn(&str) -> Option<f64>,
) -> Result<(Vec<PatientJoint>, Vec<bool>), ScenarioError> {
    let mut joints = Vec::new();
    let mut rest_given = Vec::new();
    for &name in names {
        let k = |s: &str| format!("patient.joints.{name}.{s}");
        let jf = file.joints.get(name).cloned().unwrap_or_default();
        let q0 = match jf.q0_rad {
            Some(q) => finite(path, &k("q0_rad"), q)?,
            None => robot_q0(name).unwrap_or(0.0),
        };
        let mut p = patient::default_passive(name, file.mas, mass, q0);
        if let Some(v) = jf.stiffness_nm_per_rad {
            p.stiffness_nm_per_rad = non_negative(path, &k("stiffness_nm_per_rad"), v)?;
        }
        if let Some(v) = jf.damping_nms_per_rad {
            p.damping_nms_per_rad = non_negative(path, &k("damping_nms_per_rad"), v)?;
        }
        if let Some(v) = jf.rest_rad {
            p.rest_rad = finite(path, &k("rest_rad"), v)?;
        }
        if let Some([lo, hi]) = jf.rom_rad {
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Err(err(
                    path,
                    k("rom_rad"),
                    format!("[{lo}, {hi}] must be finite with lower < upper"),
                ));
            }
            p.rom_rad = [lo, hi];
        }
        if let Some(v) = jf.stop_stiffness_nm_per_rad {
            p.stop_stiffness_nm_per_rad = non_negative(path, &k("stop_stiffness_nm_per_rad"), v)?;
        }
        if let Some(v) = jf.stop_damping_nms_per_rad {
            p.stop_damping_nms_per_rad = non_negative(path, &k("stop_damping_nms_per_rad"), v)?;
        }
        joints.push(PatientJoint {
            name: name.into(),
            passive: p,
            q0_rad: q0,
        });
        rest_given.push(jf.rest_rad.is_some());
    }
    Ok((joints, rest_given))
}
