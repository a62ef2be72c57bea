//! The patient's arm: an immutable [`PatientModel`] (segments from de Leva 1996, joints
//! aligned to the robot's, passive joint impedance, anatomical range of motion with stiff
//! damped end stops, behaviours) and a mutable [`PatientState`] (the delay lines the
//! reflexes and the voluntary controller read).
//!
//! The arm becomes its own multibody ([`PatientModel::arm`], an [`ArmModel`] built here, not
//! read from a URDF) in the same world as the robot; everything here is a pure function of
//! the model, the state and the joint measurements, and returns generalised joint torques
//! (N·m, flexion positive).
//!
//! Layout (`"planar"`): shoulder horizontal flexion and elbow flexion about the vertical
//! world axis +z, the arm in the horizontal plane through `shoulder_position_m`; at q = 0
//! the upper arm points along +x and the elbow is straight; the hand is welded to the
//! forearm (no wrist DoF).

pub mod anthropometry;
pub mod behaviour;

use crate::model::{ArmModel, Inertial, Joint, JointKind, Link, LinkId};
use anthropometry::{Segment, SegmentParams, Sex};
pub use behaviour::{Behaviour, PatientState};
use nalgebra::{Isometry3, Matrix3, Translation3, Unit, UnitQuaternion, Vector3};
use std::f64::consts::PI;

/// Degrees per radian, for the per-degree constants of the sources.
const DEG_PER_RAD: f64 = 180.0 / PI;

/// Passive elbow-flexor stiffness from the Modified Ashworth Score, McCrea, Eng & Hodgson
/// 2003 (via the numbers sheet §5.3 [V]): K = (2.22e-4·MAS + 1.62e-4) N·m/deg per kg of body
/// mass. Returns N·m/rad.
pub fn mccrea_stiffness_nm_per_rad(mas: f64, body_mass_kg: f64) -> f64 {
    (2.22e-4 * mas + 1.62e-4) * DEG_PER_RAD * body_mass_kg
}

/// Passive elbow-flexor damping from the MAS (McCrea 2003, §5.3 [V]):
/// B = (7.12e-5·MAS + 2.47e-5) N·m·s/deg per kg. Returns N·m·s/rad.
pub fn mccrea_damping_nms_per_rad(mas: f64, body_mass_kg: f64) -> f64 {
    (7.12e-5 * mas + 2.47e-5) * DEG_PER_RAD * body_mass_kg
}

/// The passive impedance and range of motion of one patient joint:
/// `τ = −K·(q − q_rest) − B·q̇ + τ_stop`, with the end stop
/// `τ_stop = k_s·(lower − q) − b_s·q̇` below `lower`, `k_s·(upper − q) − b_s·q̇` above
/// `upper`, zero inside. K and the stop spring are explicit; B and b_s enter the
/// multibody's implicit damping.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PassiveJoint {
    /// K, N·m/rad.
    pub stiffness_nm_per_rad: f64,
    /// B, N·m·s/rad.
    pub damping_nms_per_rad: f64,
    /// q_rest, rad.
    pub rest_rad: f64,
    /// Anatomical range of motion [lower, upper], rad.
    pub rom_rad: [f64; 2],
    /// k_s, N·m/rad.
    pub stop_stiffness_nm_per_rad: f64,
    /// b_s, N·m·s/rad.
    pub stop_damping_nms_per_rad: f64,
}

impl PassiveJoint {
    /// The affine joint load `(force, damping)` at angle `q` and speed `qd`
    /// (`τ = force − damping·q̇⁺`).
    pub fn load(&self, q: f64, qd: f64) -> (f64, f64) {
        let _ = qd;
        let mut force = -self.stiffness_nm_per_rad * (q - self.rest_rad);
        let mut damping = self.damping_nms_per_rad;
        let [lo, hi] = self.rom_rad;
        if q < lo {
            force += self.stop_stiffness_nm_per_rad * (lo - q);
            damping += self.stop_damping_nms_per_rad;
        } else if q > hi {
            force += self.stop_stiffness_nm_per_rad * (hi - q);
            damping += self.stop_damping_nms_per_rad;
        }
        (force, damping)
    }
}

/// One patient joint.
#[derive(Debug, Clone, PartialEq)]
pub struct PatientJoint {
    /// Name (`shoulder`, `elbow`).
    pub name: String,
    /// Passive impedance and range of motion.
    pub passive: PassiveJoint,
    /// Initial angle, rad.
    pub q0_rad: f64,
}

/// The immutable patient.
#[derive(Debug, Clone, PartialEq)]
pub struct PatientModel {
    /// Body mass, kg.
    pub mass_kg: f64,
    /// Height, m.
    pub height_m: f64,
    /// Sex.
    pub sex: Sex,
    /// Modified Ashworth Score used for the defaults.
    pub mas: f64,
    /// Upper arm, forearm, hand.
    pub segments: [SegmentParams; 3],
    /// Shoulder joint centre in the world, m.
    pub shoulder_position_m: [f64; 3],
    /// The moving joints, in multibody DoF order.
    pub joints: Vec<PatientJoint>,
    /// The behaviours, all summed.
    pub behaviours: Vec<Behaviour>,
    /// The generated multibody.
    pub arm: ArmModel,
}

/// The model link index of each segment in [`PatientModel::arm`].
pub fn segment_link(seg: Segment) -> LinkId {
    LinkId(seg as usize + 1)
}

fn inertial(s: &SegmentParams) -> Inertial {
    // Segment along +x, flexion axis +z: sagittal r_g about z, transverse about y,
    // longitudinal about x.
    let [sag, trans, long] = s.inertia_kgm2;
    Inertial {
        mass_kg: s.mass_kg,
        com_m: Vector3::new(s.com_m, 0.0, 0.0),
        inertia_kgm2: Matrix3::from_diagonal(&Vector3::new(long, trans, sag)),
    }
}

/// The planar arm multibody: thorax (fixed) → shoulder (z) → upper arm → elbow (z) →
/// forearm → wrist (fixed) → hand.
pub fn planar_arm(segments: &[SegmentParams; 3], shoulder_m: [f64; 3]) -> ArmModel {
    let links = vec![
        Link {
            name: "thorax".into(),
            inertial: None,
        },
        Link {
            name: "upper_arm".into(),
            inertial: Some(inertial(&segments[0])),
        },
        Link {
            name: "forearm".into(),
            inertial: Some(inertial(&segments[1])),
        },
        Link {
            name: "hand".into(),
            inertial: Some(inertial(&segments[2])),
        },
    ];
    let joint = |name: &str, kind, parent, child, x: [f64; 3]| Joint {
        name: name.into(),
        kind,
        parent: LinkId(parent),
        child: LinkId(child),
        origin: Isometry3::from_parts(
            Translation3::new(x[0], x[1], x[2]),
            UnitQuaternion::identity(),
        ),
        axis: Unit::new_normalize(Vector3::z()),
        limit: None,
        effort_limit: None,
        velocity_limit: None,
        damping: 0.0,
        friction: 0.0,
    };
    let joints = vec![
        joint("shoulder", JointKind::Continuous, 0, 1, shoulder_m),
        joint(
            "elbow",
            JointKind::Continuous,
            1,
            2,
            [segments[0].length_m, 0.0, 0.0],
        ),
        joint(
            "wrist",
            JointKind::Fixed,
            2,
            3,
            [segments[1].length_m, 0.0, 0.0],
        ),
    ];
    ArmModel {
        name: "patient_arm".into(),
        source: "(generated patient arm)".into(),
        links,
        joints,
        root: LinkId(0),
    }
}

/// The default passive joints of the planar layout: McCrea 2003 stiffness and damping at
/// the given MAS (the sheet gives elbow values only; the shoulder uses the same MAS-0 law,
/// within the 0.5–2 N·m/rad healthy relaxed range [R]); ROM shoulder −30…120°, elbow
/// 0…150° (the public stroke-arm model of §3 gives elbow 0…170°, shoulder flexion −30…100°);
/// end stops 50 N·m/rad and 1 N·m·s/rad (≈ 10–70 × the passive stiffness, so excursions
/// past the limit stay a few degrees under the torques of a reach or a spasm).
pub fn default_passive(name: &str, mas: f64, mass_kg: f64, rest_rad: f64) -> PassiveJoint {
    let (k, b, rom) = match name {
        "elbow" => (
            mccrea_stiffness_nm_per_rad(mas, mass_kg),
            mccrea_damping_nms_per_rad(mas, mass_kg),
            [0.0, 150f64.to_radians()],
        ),
        _ => (
            mccrea_stiffness_nm_per_rad(0.0, mass_kg),
            mccrea_damping_nms_per_rad(0.0, mass_kg),
            [(-30f64).to_radians(), 120f64.to_radians()],
        ),
    };
    PassiveJoint {
        stiffness_nm_per_rad: k,
        damping_nms_per_rad: b,
        rest_rad,
        rom_rad: rom,
        stop_stiffness_nm_per_rad: 50.0,
        stop_damping_nms_per_rad: 1.0,
    }
}

impl PatientModel {
    /// The joint names of the planar layout.
    pub const PLANAR_JOINTS: [&'static str; 2] = ["shoulder", "elbow"];

    /// Index of the joint with this name.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// The planar 2-link mass matrix M(q) (shoulder, elbow; the hand welded to the forearm),
    /// the patient's own internal model for feed-forward: with link 2 = forearm + hand of
    /// mass m2, centre of mass at c2 from the elbow and inertia I2 about it,
    /// M11 = I1 + m1c1² + I2 + m2(L1² + c2² + 2L1c2 cos q2), M12 = I2 + m2(c2² + L1c2 cos q2),
    /// M22 = I2 + m2c2², and the velocity terms h = m2L1c2 sin q2:
    /// C = [−h(2q̇1q̇2 + q̇2²), h q̇1²].
    pub fn planar_dynamics(&self, q: &[f64], qd: &[f64], qdd: &[f64]) -> [f64; 2] {
        let [u, f, h] = &self.segments;
        let (m1, c1, i1) = (u.mass_kg, u.com_m, u.inertia_kgm2[0]);
        let m2 = f.mass_kg + h.mass_kg;
        let xh = f.length_m + h.com_m;
        let c2 = (f.mass_kg * f.com_m + h.mass_kg * xh) / m2;
        let i2 = f.inertia_kgm2[0]
            + f.mass_kg * (f.com_m - c2).powi(2)
            + h.inertia_kgm2[0]
            + h.mass_kg * (xh - c2).powi(2);
        let l1 = u.length_m;
        let cq = q[1].cos();
        let m11 = i1 + m1 * c1 * c1 + i2 + m2 * (l1 * l1 + c2 * c2 + 2.0 * l1 * c2 * cq);
        let m12 = i2 + m2 * (c2 * c2 + l1 * c2 * cq);
        let m22 = i2 + m2 * c2 * c2;
        let hh = m2 * l1 * c2 * q[1].sin();
        [
            m11 * qdd[0] + m12 * qdd[1] - hh * (2.0 * qd[0] * qd[1] + qd[1] * qd[1]),
            m12 * qdd[0] + m22 * qdd[1] + hh * qd[0] * qd[0],
        ]
    }

    /// The hand's end point (3rd metacarpale, the distal end of the hand segment) in the
    /// hand link frame, m.
    pub fn hand_tip_m(&self) -> Vector3<f64> {
        Vector3::new(self.segments[2].length_m, 0.0, 0.0)
    }
}
