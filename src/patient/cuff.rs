//! Cuffs: compliant straps between a robot link and a patient segment.
//!
//! A cuff is a 6-D spring–damper between a point/frame on the robot link and one on the
//! patient segment. With x_r, x_p the two attachment points in the world and Q the rotation
//! from the patient's cuff frame to the robot's (identity when strapped):
//! F = k·(x_r − x_p) + c·(ẋ_r − ẋ_p) on the patient (at x_p), −F on the robot (at x_r);
//! T = k_θ·φ + c_θ·φ̇ on the patient, −T on the robot, φ = the rotation vector of Q (world).
//! The two forces act at points a |x_r − x_p| apart, so the pair's net moment is
//! (x_r − x_p)×F: second order in the cuff's stretch.
//!
//! Default stiffness: the ISO/TS 15066 Table A.3 body-model constants of the region (upper
//! arm 30 N/mm, lower arm 40 N/mm, hand 75 N/mm). Default damping
//! c = 2·ζ·√(k·m_H), ζ = 0.3, m_H the Table A.3 effective mass (3, 2, 0.6 kg). Default
//! rotational stiffness k_θ = k·w²/4 for a strap of width w = 0.08 m, c_θ = c·w²/4.
//!
//! Integration: the spring–damper is explicit (evaluated once per substep from the poses
//! after the last substep; the relative velocity is the backward difference of the
//! stretch over that substep, exactly the velocity the engine's symplectic Euler used to move
//! the poses). Stable while ω·h < 2 with ω = √(k/m_eff): for the shipped scenarios
//! (forearm cuff 40 N/mm on a ≈ 1 kg effective mass, ω ≈ 200 rad/s) h = 1 ms gives
//! ω·h ≈ 0.2; see docs/models/patient-and-safety.md for the measured limits.

use crate::physics::{ArmId, LinkWrench, Physics};
use nalgebra::{Isometry3, Rotation3, UnitQuaternion, Vector3};

/// An ISO/TS 15066 body region (Annex A, Tables A.2 and A.3): where a cuff sits or a
/// contact lands.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BodyRegion {
    /// Skull and forehead.
    Skull,
    /// Face.
    Face,
    /// Neck.
    Neck,
    /// Back and shoulders.
    Back,
    /// Chest.
    Chest,
    /// Abdomen.
    Abdomen,
    /// Pelvis.
    Pelvis,
    /// Upper arms and elbow joints.
    UpperArm,
    /// Lower arms and wrist joints.
    Forearm,
    /// Hands and fingers.
    Hand,
    /// Thighs and knees.
    Thigh,
    /// Lower legs.
    LowerLeg,
}

/// Per region: name; Table A.3 k (N/mm) and m_H (kg); Table A.2 quasi-static force (N) and
/// the lowest quasi-static pressure of its specific areas (N/cm²).
const REGIONS: [(BodyRegion, &str, f64, f64, f64, f64); 12] = [
    // forehead 130, temple 110
    (BodyRegion::Skull, "skull", 150.0, 4.4, 130.0, 110.0),
    // masticatory muscle
    (BodyRegion::Face, "face", 75.0, 4.4, 65.0, 110.0),
    // neck muscle 140, 7th neck muscle 210
    (BodyRegion::Neck, "neck", 50.0, 1.2, 150.0, 140.0),
    // shoulder joint 160, 5th lumbar vertebra 210
    (BodyRegion::Back, "back", 35.0, 40.0, 210.0, 160.0),
    // sternum 120, pectoral muscle 170
    (BodyRegion::Chest, "chest", 25.0, 40.0, 140.0, 120.0),
    (BodyRegion::Abdomen, "abdomen", 10.0, 40.0, 110.0, 140.0),
    (BodyRegion::Pelvis, "pelvis", 25.0, 40.0, 180.0, 210.0),
    // deltoid 190, humerus 220
    (BodyRegion::UpperArm, "upper_arm", 30.0, 3.0, 150.0, 190.0),
    // radial bone 190, forearm muscle 180, arm nerve 180
    (BodyRegion::Forearm, "forearm", 40.0, 2.0, 160.0, 180.0),
    // thenar eminence and back of the hand 200 (the finger areas are higher)
    (BodyRegion::Hand, "hand", 75.0, 0.6, 140.0, 200.0),
    // thigh muscle 250, kneecap 220
    (BodyRegion::Thigh, "thigh", 50.0, 75.0, 220.0, 220.0),
    // middle of shin 220, calf muscle 210
    (BodyRegion::LowerLeg, "lower_leg", 60.0, 75.0, 130.0, 210.0),
];

impl BodyRegion {
    fn row(self) -> &'static (BodyRegion, &'static str, f64, f64, f64, f64) {
        REGIONS
            .iter()
            .find(|r| r.0 == self)
            .expect("every region has a row")
    }

    /// Every region, in Table A.2 order.
    pub fn all() -> impl Iterator<Item = BodyRegion> {
        REGIONS.iter().map(|r| r.0)
    }

    /// The scenario name.
    pub fn name(self) -> &'static str {
        self.row().1
    }

    /// The region with this name.
    pub fn from_name(name: &str) -> Option<Self> {
        REGIONS.iter().find(|r| r.1 == name).map(|r| r.0)
    }

    /// ISO/TS 15066 Table A.3 effective spring constant, N/m.
    pub fn iso_stiffness_n_per_m(self) -> f64 {
        self.row().2 * 1e3
    }

    /// ISO/TS 15066 Table A.3 effective mass, kg.
    pub fn iso_mass_kg(self) -> f64 {
        self.row().3
    }

    /// ISO/TS 15066 Table A.2 quasi-static force limit, N (transient: twice this).
    pub fn iso_force_limit_n(self) -> f64 {
        self.row().4
    }

    /// ISO/TS 15066 Table A.2 quasi-static pressure limit, N/cm²: the lowest of the
    /// region's specific areas (transient: twice this).
    pub fn iso_pressure_limit_n_per_cm2(self) -> f64 {
        self.row().5
    }
}

/// A cuff (immutable).
#[derive(Debug, Clone, PartialEq)]
pub struct CuffModel {
    /// Name.
    pub name: String,
    /// Body region.
    pub region: BodyRegion,
    /// Robot link (`LinkId` index of the robot model).
    pub robot_link: usize,
    /// Attachment point in the robot link frame, m.
    pub robot_point_m: Vector3<f64>,
    /// Patient link (`LinkId` index of the patient arm model).
    pub patient_link: usize,
    /// Attachment point in the patient link frame, m (as stated; strapping moves it onto
    /// the robot's point, see [`CuffState::strap`]).
    pub patient_point_m: Vector3<f64>,
    /// k, N/m.
    pub stiffness_n_per_m: f64,
    /// c, N·s/m.
    pub damping_ns_per_m: f64,
    /// k_θ, N·m/rad.
    pub rot_stiffness_nm_per_rad: f64,
    /// c_θ, N·m·s/rad.
    pub rot_damping_nms_per_rad: f64,
    /// Contact area the force spreads over, cm² (pressure = |F| / area).
    pub contact_area_cm2: f64,
}

impl CuffModel {
    /// The default damping of a cuff of stiffness `k` on `region` (ζ = 0.3 on the ISO
    /// effective mass), N·s/m.
    pub fn default_damping_ns_per_m(region: BodyRegion, k: f64) -> f64 {
        2.0 * 0.3 * (k * region.iso_mass_kg()).sqrt()
    }

    /// w²/4 for the default strap width w = 0.08 m, m²: k_θ = k·w²/4.
    pub const ROT_FACTOR_M2: f64 = 0.08 * 0.08 / 4.0;
}

/// The state of one cuff: where it is strapped and its stretch one substep ago.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CuffState {
    /// The patient attachment point after strapping, in the patient link frame, m.
    pub patient_point_m: Vector3<f64>,
    /// Rest rotation: the robot link's orientation relative to the patient link's at
    /// strapping (R_p⁻¹·R_r).
    pub rest_rel: UnitQuaternion<f64>,
    /// Distance between the stated attachment points at strapping, m.
    pub misalignment_m: f64,
    /// Stretch x_r − x_p after the last substep, m (world).
    pub dx_m: Vector3<f64>,
    /// Rotation vector φ after the last substep, rad (world).
    pub phi_rad: Vector3<f64>,
    /// Relative velocity over the last substep, m/s.
    pub dv_m_s: Vector3<f64>,
    /// φ̇ over the last substep, rad/s.
    pub dphi_rad_s: Vector3<f64>,
    /// Patient attachment point after the last substep, m (world).
    pub xp_m: Vector3<f64>,
    /// Its velocity over the last substep, m/s.
    pub vp_m_s: Vector3<f64>,
}

/// What a cuff does over the next substep.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CuffWrench {
    /// Force on the patient, N (world); −this on the robot.
    pub force_n: Vector3<f64>,
    /// Couple on the patient, N·m (world); −this on the robot.
    pub torque_nm: Vector3<f64>,
    /// Patient attachment point, m (world).
    pub patient_point_m: Vector3<f64>,
    /// Robot attachment point, m (world).
    pub robot_point_m: Vector3<f64>,
    /// Velocity of the patient attachment point over the last substep, m/s.
    pub patient_velocity_m_s: Vector3<f64>,
}

fn poses(phys: &Physics, m: &CuffModel, patient: ArmId) -> (Isometry3<f64>, Isometry3<f64>) {
    (
        phys.link_pose(m.robot_link),
        phys.arm_link_pose(patient, m.patient_link),
    )
}

impl CuffState {
    /// Straps the cuff where the bodies are now: the patient attachment point is moved onto
    /// the robot's, and the current relative orientation becomes the rest, so the cuff
    /// starts unloaded.
    pub fn strap(m: &CuffModel, phys: &Physics, patient: ArmId) -> Self {
        let (r, p) = poses(phys, m, patient);
        let xr = r * nalgebra::Point3::from(m.robot_point_m);
        let xp = p * nalgebra::Point3::from(m.patient_point_m);
        CuffState {
            patient_point_m: (p.inverse() * xr).coords,
            rest_rel: p.rotation.inverse() * r.rotation,
            misalignment_m: (xr - xp).norm(),
            dx_m: Vector3::zeros(),
            phi_rad: Vector3::zeros(),
            dv_m_s: Vector3::zeros(),
            dphi_rad_s: Vector3::zeros(),
            xp_m: xr.coords,
            vp_m_s: Vector3::zeros(),
        }
    }

    /// The stretch (x_r − x_p, φ) and the patient attachment point in the world now.
    ///
    /// From the links' frames as rotation matrices ([`Physics::arm_link_frame`]): the
    /// relative rotation is one matrix product and one conversion to a quaternion for its
    /// logarithm (whose `atan2` keeps small angles exact, where the matrix's `acos` of the
    /// trace would not), instead of a quaternion per link.
    fn stretch(&self, m: &CuffModel, phys: &Physics, patient: ArmId) -> [Vector3<f64>; 3] {
        let (rr, tr) = phys.arm_link_frame(ArmId::ROBOT, m.robot_link);
        let (rp, tp) = phys.arm_link_frame(patient, m.patient_link);
        let xr = rr * Vector3::from(m.robot_point_m) + tr;
        let xp = rp * self.patient_point_m + tp;
        // Q maps the patient's cuff frame onto the robot's: R_r·(R_p·rest)⁻¹, in the world.
        let rest = self.rest_rel.to_rotation_matrix().into_inner();
        let q = rr * (rp * rest).transpose();
        let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(q));
        [xr - xp, q.scaled_axis(), xp]
    }

    /// Updates the stretch and its rate after a substep of length `h` (`h = 0`: only the
    /// stretch, e.g. right after strapping or in a static check).
    pub fn update(&mut self, m: &CuffModel, phys: &Physics, patient: ArmId, h: f64) {
        let [dx, phi, xp] = self.stretch(m, phys, patient);
        if h > 0.0 {
            self.dv_m_s = (dx - self.dx_m) / h;
            self.dphi_rad_s = (phi - self.phi_rad) / h;
            self.vp_m_s = (xp - self.xp_m) / h;
        }
        self.xp_m = xp;
        self.dx_m = dx;
        self.phi_rad = phi;
    }

    /// The cuff's wrench for the next substep, from the state of the last
    /// [`CuffState::update`] (or [`CuffState::strap`]), which holds the attachment points
    /// at the current pose (x_p, and x_r = x_p + Δx): the poses are not computed again.
    pub fn wrench(&self, m: &CuffModel) -> CuffWrench {
        let force = self.dx_m * m.stiffness_n_per_m + self.dv_m_s * m.damping_ns_per_m;
        let torque =
            self.phi_rad * m.rot_stiffness_nm_per_rad + self.dphi_rad_s * m.rot_damping_nms_per_rad;
        CuffWrench {
            force_n: force,
            torque_nm: torque,
            patient_point_m: self.xp_m,
            robot_point_m: self.xp_m + self.dx_m,
            patient_velocity_m_s: self.vp_m_s,
        }
    }
}

impl CuffWrench {
    /// The two link wrenches (patient, robot): equal and opposite.
    // Inline: out of line (as the compiler chose for one build of the crate, with no
    // change here) the array is returned through memory and copied again, 0.6 % of
    // exo4_hold's instructions.
    #[inline]
    pub fn link_wrenches(&self, m: &CuffModel, patient: ArmId) -> [LinkWrench; 2] {
        let a = |v: Vector3<f64>| [v.x, v.y, v.z];
        [
            LinkWrench {
                arm: patient,
                link: m.patient_link,
                point_m: a(self.patient_point_m),
                force_n: a(self.force_n),
                torque_nm: a(self.torque_nm),
            },
            LinkWrench {
                arm: ArmId::ROBOT,
                link: m.robot_link,
                point_m: a(self.robot_point_m),
                force_n: a(-self.force_n),
                torque_nm: a(-self.torque_nm),
            },
        ]
    }
}
