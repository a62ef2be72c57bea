//! `[[cuffs]]`: the straps between robot links and patient segments, and how they line up
//! at t = 0: each cuff resolved against the robot and the patient's segments, the robot's
//! cuff points, the least-squares placement of the patient (`place_patient = "fit"`), and
//! the registration checked against its tolerance.

use super::{CuffFile, CuffRegistration, PlacePatient};
use crate::model::ArmModel;
use crate::patient::anthropometry::{self, Segment};
use crate::patient::cuff::{BodyRegion, CuffModel};
use crate::patient::{self, PatientJoint, Placement};
use crate::scenario::validate::{err, finite, non_negative, positive};
use crate::scenario::ScenarioError;
use nalgebra::{DMatrix, DVector, Point3, Vector3};
use std::path::Path;

/// The patient's segments and how they are laid out: what a cuff is strapped to.
#[derive(Clone, Copy)]
pub(super) struct Segments<'a> {
    /// Upper arm, forearm, hand.
    pub(super) params: &'a [anthropometry::SegmentParams; 3],
    /// Planar or spatial.
    pub(super) layout: patient::ArmLayout,
}

/// The cuffs as written, resolved, and where each one's robot point is at t = 0.
pub(super) struct Strapping<'a> {
    /// `[[cuffs]]`, in file order.
    pub(super) files: &'a [CuffFile],
    /// The cuffs resolved, in the same order.
    pub(super) cuffs: Vec<CuffModel>,
    /// Each cuff's robot point in the world with the robot at its q0, m.
    pub(super) targets: Vec<Vector3<f64>>,
}

/// Every cuff of `files`, resolved against the robot and the patient's segments, and its
/// robot point at the robot's q0 (`robot_q0` by joint name).
pub(super) fn resolve_cuffs<'a>(
    path: &Path,
    files: &'a [CuffFile],
    robot: &ArmModel,
    segments: Segments,
    robot_q0: &dyn Fn(&str) -> Option<f64>,
) -> Result<Strapping<'a>, ScenarioError> {
    let mut cuffs = Vec::new();
    for (i, c) in files.iter().enumerate() {
        let cuff = resolve_cuff(path, i, c, &cuffs, robot, segments)?;
        cuffs.push(cuff);
    }
    let robot_q: Vec<f64> = robot
        .moving_joints()
        .map(|id| robot_q0(&robot.joint(id).name).unwrap_or(0.0))
        .collect();
    let robot_poses = robot.link_poses(&robot_q);
    let targets: Vec<Vector3<f64>> = cuffs
        .iter()
        .map(|c| (robot_poses[c.robot_link] * Point3::from(c.robot_point_m)).coords)
        .collect();
    Ok(Strapping {
        files,
        cuffs,
        targets,
    })
}

/// `cuffs[i]`, with the ISO/TS 15066 defaults of its region; `before` are the cuffs
/// resolved so far (a name may not repeat).
fn resolve_cuff(
    path: &Path,
    i: usize,
    c: &CuffFile,
    before: &[CuffModel],
    robot: &ArmModel,
    segments: Segments,
) -> Result<CuffModel, ScenarioError> {
    let layout = segments.layout;
    let k = |s: &str| format!("cuffs[{i}].{s}");
    if before.iter().any(|r: &CuffModel| r.name == c.name) {
        return Err(err(path, k("name"), format!("'{}' given twice", c.name)));
    }
    // A cuff straps an arm segment, so only the arm's regions.
    let region = BodyRegion::from_name(&c.region)
        .filter(|r| {
            matches!(
                r,
                BodyRegion::UpperArm | BodyRegion::Forearm | BodyRegion::Hand
            )
        })
        .ok_or_else(|| {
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
    let len = segments.params[seg as usize].length_m;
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
    Ok(CuffModel {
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
    })
}

/// `place_patient = "fit"`: moves the shoulder and the joints' q0 so that the patient's
/// cuff points meet the robot's; a joint whose rest angle the file does not give rests
/// where it was fitted.
pub(super) fn fit(
    strapping: &Strapping,
    segments: Segments,
    placement: &mut Placement,
    joints: &mut [PatientJoint],
    rest_given: &[bool],
) {
    let q: Vec<f64> = joints.iter().map(|j| j.q0_rad).collect();
    let (shoulder, q) = fit_placement(
        segments.params,
        segments.layout,
        placement,
        &q,
        &strapping.cuffs,
        &strapping.targets,
    );
    placement.shoulder_position_m = shoulder;
    for ((j, q), given) in joints.iter_mut().zip(q).zip(rest_given) {
        j.q0_rad = q;
        if !given {
            j.passive.rest_rad = q;
        }
    }
}

/// How each cuff lines up with `arm` at its joints' q0, checked against its tolerance
/// (`tolerance` unless the cuff gives its own): the distance to the segment under
/// `as_given`, to the stated cuff point under `fit`.
pub(super) fn register(
    path: &Path,
    strapping: &Strapping,
    segments: Segments,
    arm: &ArmModel,
    joints: &[PatientJoint],
    place: PlacePatient,
    tolerance: f64,
) -> Result<Vec<CuffRegistration>, ScenarioError> {
    let layout = segments.layout;
    let cuffs = strapping.files;
    let q: Vec<f64> = joints.iter().map(|j| j.q0_rad).collect();
    let poses = arm.link_poses(&q);
    let points = patient_points(arm, &q, &strapping.cuffs);
    let mut registration = Vec::new();
    for (i, ((c, xr), xp)) in strapping
        .cuffs
        .iter()
        .zip(&strapping.targets)
        .zip(&points)
        .enumerate()
    {
        let seg = Segment::ALL
            .into_iter()
            .find(|&s| layout.segment_links()[s as usize].0 == c.patient_link)
            .expect("a cuff's patient link is a segment link");
        let pose = poses[c.patient_link];
        let a = pose.translation.vector;
        let b = (pose
            * Point3::from(layout.segment_axis() * segments.params[seg as usize].length_m))
        .coords;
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
    Ok(registration)
}

/// Distance from `p` to the line segment `a`–`b`.
fn distance_to_segment(p: &Vector3<f64>, a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    let ab = b - a;
    let t = ((p - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0);
    (p - (a + ab * t)).norm()
}

/// The patient's stated cuff points (world, at joint angles `q`) for `arm`.
fn patient_points(arm: &ArmModel, q: &[f64], cuffs: &[CuffModel]) -> Vec<Vector3<f64>> {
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
