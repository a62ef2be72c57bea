//! `[patient]`, `[[cuffs]]`, `[controller]` and `[safety]`: the patient arm, its straps to
//! the robot, the robot's controller and the safety limits, resolved into the immutable
//! models of [`crate::patient`], [`crate::patient::cuff`], [`crate::control::rehab`] and
//! [`crate::analysis::metrics`].

use super::limits::{CuffLimits, SafetyLimits};
use super::validate::{err, finite, non_negative, positive};
use super::ScenarioError;
use crate::control::rehab::{ControlLaw, Controller, JointGains};
use crate::model::ArmModel;
use crate::patient::anthropometry::{self, Segment, Sex};
use crate::patient::behaviour::{Reach, Spasm, Spasticity, Tremor};
use crate::patient::cuff::{BodyRegion, CuffModel};
use crate::patient::{self, Behaviour, PatientJoint, PatientModel, Placement, Side};
use crate::signal::profile::{Profile, ProfileFile};

use nalgebra::{DMatrix, DVector, Point3, Vector3};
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

/// Distance from `p` to the line segment `a`–`b`.
fn distance_to_segment(p: &Vector3<f64>, a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    let ab = b - a;
    let t = ((p - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0);
    (p - (a + ab * t)).norm()
}

/// The patient's stated cuff points (world, at joint angles `q`) for `arm`.
fn patient_points(
    arm: &crate::model::ArmModel,
    q: &[f64],
    cuffs: &[CuffModel],
) -> Vec<Vector3<f64>> {
    let poses = arm.link_poses(q);
    cuffs
        .iter()
        .map(|c| (poses[c.patient_link] * Point3::from(c.patient_point_m)).coords)
        .collect()
}

/// Least-squares fit of the shoulder position and the joint angles that put each cuff's
/// patient point onto `targets` (Levenberg–Marquardt, central-difference Jacobian). Starts
/// from `placement` and `q`; the base orientation and side stay as given (a base yaw is
/// redundant with the first joint of the planar layout). Returns (shoulder, q).
fn fit_placement(
    segments: &[anthropometry::SegmentParams; 3],
    layout: patient::ArmLayout,
    placement: &Placement,
    q: &[f64],
    cuffs: &[CuffModel],
    targets: &[Vector3<f64>],
) -> ([f64; 3], Vec<f64>) {
    let n = 3 + q.len();
    let unpack = |x: &DVector<f64>| {
        let mut pl = *placement;
        pl.shoulder_position_m = [x[0], x[1], x[2]];
        (pl, x.rows(3, q.len()).iter().copied().collect::<Vec<_>>())
    };
    let residual = |x: &DVector<f64>| -> DVector<f64> {
        let (pl, qq) = unpack(x);
        let arm = patient::arm_model(segments, &pl, layout);
        let pts = patient_points(&arm, &qq, cuffs);
        DVector::from_iterator(
            3 * cuffs.len(),
            pts.iter()
                .zip(targets)
                .flat_map(|(p, t)| (p - t).iter().copied().collect::<Vec<_>>()),
        )
    };
    let mut x = DVector::from_iterator(n, placement.shoulder_position_m.iter().chain(q).copied());
    let mut r = residual(&x);
    let mut lambda = 1e-6;
    for _ in 0..200 {
        let h = 1e-6;
        let mut jac = DMatrix::zeros(r.len(), n);
        for k in 0..n {
            let (mut xp, mut xm) = (x.clone(), x.clone());
            xp[k] += h;
            xm[k] -= h;
            jac.set_column(k, &((residual(&xp) - residual(&xm)) / (2.0 * h)));
        }
        let a = jac.transpose() * &jac;
        let g = jac.transpose() * &r;
        let cost = r.norm_squared();
        let mut stepped = false;
        while lambda < 1e8 {
            let damped = &a + DMatrix::identity(n, n) * lambda;
            let Some(chol) = damped.cholesky() else {
                lambda *= 10.0;
                continue;
            };
            let delta = -chol.solve(&g);
            let x_new = &x + &delta;
            let r_new = residual(&x_new);
            if r_new.norm_squared() < cost {
                let small = delta.norm() < 1e-12;
                (x, r) = (x_new, r_new);
                lambda = (lambda / 10.0).max(1e-12);
                stepped = !small;
                break;
            }
            lambda *= 10.0;
        }
        if !stepped {
            break;
        }
    }
    let (pl, qq) = unpack(&x);
    (pl.shoulder_position_m, qq)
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
    let mut placement = Placement {
        shoulder_position_m: file.shoulder_position_m,
        shoulder_rpy_rad: file.shoulder_rpy_rad,
        side,
    };
    let segments = anthropometry::segments(mass, height, sex, file.segment_lengths_m);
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
    let mut resolved_cuffs = Vec::new();
    for (i, c) in cuffs.iter().enumerate() {
        let k = |s: &str| format!("cuffs[{i}].{s}");
        if resolved_cuffs.iter().any(|r: &CuffModel| r.name == c.name) {
            return Err(err(path, k("name"), format!("'{}' given twice", c.name)));
        }
        let region = BodyRegion::from_name(&c.region).ok_or_else(|| {
            err(
                path,
                k("region"),
                format!("'{}' is not one of upper_arm, forearm, hand", c.region),
            )
        })?;
        let robot_link = robot.link_id(&c.robot_link).ok_or_else(|| {
            err(
                path,
                k("robot_link"),
                format!("no link '{}' in {}", c.robot_link, robot.source.display()),
            )
        })?;
        if robot_link == robot.root {
            return Err(err(path, k("robot_link"), "is the robot's fixed root"));
        }
        for (a, x) in c.robot_point_m.iter().enumerate() {
            finite(path, &k(&format!("robot_point_m[{a}]")), *x)?;
        }
        let seg_name = c.patient_segment.as_deref().unwrap_or(region.name());
        let seg = Segment::from_name(seg_name).ok_or_else(|| {
            err(
                path,
                k("patient_segment"),
                format!("'{seg_name}' is not one of upper_arm, forearm, hand"),
            )
        })?;
        let len = segments[seg as usize].length_m;
        let along = finite(
            path,
            &k("patient_position_m"),
            c.patient_position_m.unwrap_or(0.5 * len),
        )?;
        let stiff = positive(
            path,
            &k("stiffness_n_per_m"),
            c.stiffness_n_per_m
                .unwrap_or(region.iso_stiffness_n_per_m()),
        )?;
        let damp = non_negative(
            path,
            &k("damping_ns_per_m"),
            c.damping_ns_per_m
                .unwrap_or(CuffModel::default_damping_ns_per_m(region, stiff)),
        )?;
        resolved_cuffs.push(CuffModel {
            name: c.name.clone(),
            region,
            robot_link: robot_link.0,
            robot_point_m: c.robot_point_m.into(),
            patient_link: layout.segment_links()[seg as usize].0,
            // Along the segment's axis: +x (planar) or −z (spatial).
            patient_point_m: match layout {
                patient::ArmLayout::Planar => nalgebra::Vector3::new(along, 0.0, 0.0),
                patient::ArmLayout::Spatial => nalgebra::Vector3::new(0.0, 0.0, -along),
            },
            stiffness_n_per_m: stiff,
            damping_ns_per_m: damp,
            rot_stiffness_nm_per_rad: non_negative(
                path,
                &k("rot_stiffness_nm_per_rad"),
                c.rot_stiffness_nm_per_rad
                    .unwrap_or(stiff * CuffModel::ROT_FACTOR_M2),
            )?,
            rot_damping_nms_per_rad: non_negative(
                path,
                &k("rot_damping_nms_per_rad"),
                c.rot_damping_nms_per_rad
                    .unwrap_or(damp * CuffModel::ROT_FACTOR_M2),
            )?,
            contact_area_cm2: positive(
                path,
                &k("contact_area_cm2"),
                c.contact_area_cm2.unwrap_or(40.0),
            )?,
        });
    }
    let robot_q: Vec<f64> = robot
        .moving_joints()
        .map(|id| robot_q0(&robot.joint(id).name).unwrap_or(0.0))
        .collect();
    let robot_poses = robot.link_poses(&robot_q);
    let targets: Vec<Vector3<f64>> = resolved_cuffs
        .iter()
        .map(|c| (robot_poses[c.robot_link] * Point3::from(c.robot_point_m)).coords)
        .collect();
    if place == PlacePatient::Fit && !resolved_cuffs.is_empty() {
        let q: Vec<f64> = joints.iter().map(|j| j.q0_rad).collect();
        let (shoulder, q) =
            fit_placement(&segments, layout, &placement, &q, &resolved_cuffs, &targets);
        placement.shoulder_position_m = shoulder;
        for ((j, q), given) in joints.iter_mut().zip(q).zip(&rest_given) {
            j.q0_rad = q;
            if !given {
                j.passive.rest_rad = q;
            }
        }
    }
    let arm = patient::arm_model(&segments, &placement, layout);
    let q: Vec<f64> = joints.iter().map(|j| j.q0_rad).collect();
    let poses = arm.link_poses(&q);
    let points = patient_points(&arm, &q, &resolved_cuffs);
    let mut registration = Vec::new();
    for (i, ((c, xr), xp)) in resolved_cuffs.iter().zip(&targets).zip(&points).enumerate() {
        let seg = Segment::ALL
            .into_iter()
            .find(|&s| layout.segment_links()[s as usize].0 == c.patient_link)
            .expect("a cuff's patient link is a segment link");
        let pose = poses[c.patient_link];
        let a = pose.translation.vector;
        let b =
            (pose * Point3::from(layout.segment_axis() * segments[seg as usize].length_m)).coords;
        let (tol, tol_key) = match cuffs[i].registration_tolerance_m {
            Some(t) => (
                positive(path, &format!("cuffs[{i}].registration_tolerance_m"), t)?,
                format!("cuffs[{i}].registration_tolerance_m"),
            ),
            None => (tolerance, "patient.registration_tolerance_m".to_string()),
        };
        let r = CuffRegistration {
            name: c.name.clone(),
            distance_m: distance_to_segment(xr, &a, &b),
            point_distance_m: (xr - xp).norm(),
            tolerance_m: tol,
        };
        let key = format!("cuffs[{i}] '{}'", c.name);
        match place {
            PlacePatient::AsGiven if r.distance_m > tol => {
                return Err(err(
                    path,
                    key,
                    format!(
                        "the robot point is {:.3} m from the patient's {} at t = 0 (tolerance \
                         {tol} m, {tol_key}); move the cuff, place the patient, or set \
                         place_patient = \"fit\"",
                        r.distance_m,
                        seg.name()
                    ),
                ))
            }
            PlacePatient::Fit if r.point_distance_m > tol => {
                return Err(err(
                    path,
                    key,
                    format!(
                        "after place_patient = \"fit\" the robot point is still {:.3} m from \
                         the patient's cuff point on the {} (tolerance {tol} m, {tol_key}); \
                         this arm cannot reach the cuffs: check robot_point_m, \
                         patient_position_m, the segment lengths and the robot's q0",
                        r.point_distance_m,
                        seg.name()
                    ),
                ))
            }
            _ => registration.push(r),
        }
    }
    let joint_of = |key: &str, name: &str| -> Result<usize, ScenarioError> {
        joints.iter().position(|j| j.name == name).ok_or_else(|| {
            err(
                path,
                key,
                format!("no patient joint '{name}' (joints: {})", names.join(", ")),
            )
        })
    };
    let mut behaviours = Vec::new();
    for (i, b) in file.behaviours.iter().enumerate() {
        let k = |s: &str| format!("patient.behaviours[{i}].{s}");
        behaviours.push(match b {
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
                    gamma_rad.unwrap_or((73.37 - 5.70 * file.mas).to_radians()),
                )?,
                mu_s: non_negative(path, &k("mu_s"), mu_s.unwrap_or(0.25))?,
                stiffness_nm_per_rad: non_negative(
                    path,
                    &k("stiffness_nm_per_rad"),
                    stiffness_nm_per_rad
                        .unwrap_or(patient::mccrea_stiffness_nm_per_rad(file.mas, mass)),
                )?,
                damping_nms_per_rad: non_negative(
                    path,
                    &k("damping_nms_per_rad"),
                    damping_nms_per_rad
                        .unwrap_or(patient::mccrea_damping_nms_per_rad(file.mas, mass)),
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
        });
    }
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
        cuffs: resolved_cuffs,
        place_patient: place,
        registration,
    })
}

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
