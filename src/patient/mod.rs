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
//! Layouts ([`ArmLayout`]): `"planar"` — shoulder horizontal flexion and elbow flexion about
//! the vertical world axis +z, the arm in the horizontal plane through
//! `shoulder_position_m`; at q = 0 the upper arm points along +x and the elbow is straight.
//! `"spatial"` — a right arm hanging along −z at q = 0 with shoulder abduction (−x),
//! flexion (−y) and rotation (+z, the upper-arm axis) and elbow flexion (−y), aligned to
//! `robots/exo4.urdf`; the two links between the shoulder DoFs carry a token 1 g (rapier
//! needs a mass on every moving body; the segments downstream dominate each axis).
//! In both, the hand is welded to the forearm (no wrist DoF).
//!
//! Placement ([`Placement`]): the thorax frame sits at `shoulder_position_m`, turned by
//! `shoulder_rpy_rad` (URDF roll–pitch–yaw); a left arm ([`Side::Left`]) is the right one
//! reflected through the thorax frame's x–z plane (the sagittal plane of the exo4 convention:
//! x forward, y left, z up), so every joint still flexes for positive q.

pub mod anthropometry;
pub mod behaviour;
pub mod body;
pub mod cuff;

use crate::model::{ArmModel, Inertial, Joint, JointKind, Link, LinkId};
use anthropometry::{Segment, SegmentParams, Sex};
pub use behaviour::{Behaviour, PatientState};
use nalgebra::{Isometry3, Matrix3, Translation3, Unit, UnitQuaternion, Vector3};
use std::f64::consts::PI;

/// Degrees per radian, for the per-degree constants of the sources.
const DEG_PER_RAD: f64 = 180.0 / PI;

/// Passive elbow-flexor stiffness from the Modified Ashworth Score (McCrea, Eng & Hodgson,
/// "Linear spring-damper model of the hypertonic elbow flexors in chronic hemiparetic
/// stroke", *Clin. Neurophysiol.* 2003): K = (2.22e-4·MAS + 1.62e-4) N·m/deg per kg of body
/// mass. Returns N·m/rad.
pub fn mccrea_stiffness_nm_per_rad(mas: f64, body_mass_kg: f64) -> f64 {
    (2.22e-4 * mas + 1.62e-4) * DEG_PER_RAD * body_mass_kg
}

/// Passive elbow-flexor damping from the MAS (McCrea, Eng & Hodgson 2003):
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
    /// The affine joint load `(force, damping)` at angle `q` (`τ = force − damping·q̇⁺`:
    /// the speed enters implicitly, through `damping`).
    pub fn load(&self, q: f64) -> (f64, f64) {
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

/// Which arm the patient model is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// The right arm (the layouts as documented).
    Right,
    /// The left arm: the right one mirrored through the thorax frame's x–z plane.
    Left,
}

impl Side {
    /// The scenario spelling.
    pub fn name(self) -> &'static str {
        match self {
            Side::Right => "right",
            Side::Left => "left",
        }
    }
}

/// Where the patient's arm is: the thorax frame (origin at the shoulder joint centre) in
/// the world, and which arm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Placement {
    /// Shoulder joint centre in the world, m.
    pub shoulder_position_m: [f64; 3],
    /// Orientation of the thorax frame in the world, URDF roll–pitch–yaw (fixed axes x, y,
    /// z), rad.
    pub shoulder_rpy_rad: [f64; 3],
    /// Right or left arm.
    pub side: Side,
}

impl Placement {
    /// A right arm with its shoulder at `shoulder_position_m` and the thorax frame aligned
    /// with the world.
    pub fn right_at(shoulder_position_m: [f64; 3]) -> Self {
        Placement {
            shoulder_position_m,
            shoulder_rpy_rad: [0.0; 3],
            side: Side::Right,
        }
    }

    /// The thorax frame in the world.
    pub fn base_pose(&self) -> Isometry3<f64> {
        let [x, y, z] = self.shoulder_position_m;
        let [r, p, yaw] = self.shoulder_rpy_rad;
        Isometry3::from_parts(
            Translation3::new(x, y, z),
            UnitQuaternion::from_euler_angles(r, p, yaw),
        )
    }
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
    /// Orientation of the thorax frame in the world (roll, pitch, yaw), rad.
    pub shoulder_rpy_rad: [f64; 3],
    /// Right or left arm.
    pub side: Side,
    /// The moving joints, in multibody DoF order.
    pub joints: Vec<PatientJoint>,
    /// The behaviours, all summed.
    pub behaviours: Vec<Behaviour>,
    /// The joint layout.
    pub layout: ArmLayout,
    /// The generated multibody.
    pub arm: ArmModel,
}

/// The joint layout of the patient's arm.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ArmLayout {
    /// Shoulder and elbow about +z, in the horizontal plane (for `rehab_planar2`).
    Planar,
    /// Three shoulder DoFs and the elbow, hanging under gravity (for `exo4`).
    Spatial,
}

impl ArmLayout {
    /// The scenario spelling.
    pub fn name(self) -> &'static str {
        match self {
            ArmLayout::Planar => "planar",
            ArmLayout::Spatial => "spatial",
        }
    }

    /// The moving joints, in DoF order.
    pub fn joints(self) -> &'static [&'static str] {
        match self {
            ArmLayout::Planar => &["shoulder", "elbow"],
            ArmLayout::Spatial => &[
                "shoulder_abduction",
                "shoulder_flexion",
                "shoulder_rotation",
                "elbow",
            ],
        }
    }

    /// The model link of each segment (upper arm, forearm, hand) in the generated arm.
    pub fn segment_links(self) -> [LinkId; 3] {
        match self {
            ArmLayout::Planar => [LinkId(1), LinkId(2), LinkId(3)],
            ArmLayout::Spatial => [LinkId(3), LinkId(4), LinkId(5)],
        }
    }

    /// The unit direction of every segment in its link frame, proximal → distal joint
    /// centre (+x planar, −z spatial; the same for a left arm, the mirror keeping x and z).
    pub fn segment_axis(self) -> Vector3<f64> {
        match self {
            ArmLayout::Planar => Vector3::x(),
            ArmLayout::Spatial => -Vector3::z(),
        }
    }
}

fn inertial(s: &SegmentParams, layout: ArmLayout) -> Inertial {
    let [sag, trans, long] = s.inertia_kgm2;
    match layout {
        // Segment along +x, flexion axis +z: sagittal r_g about z, transverse about y,
        // longitudinal about x.
        ArmLayout::Planar => Inertial {
            mass_kg: s.mass_kg,
            com_m: Vector3::new(s.com_m, 0.0, 0.0),
            inertia_kgm2: Matrix3::from_diagonal(&Vector3::new(long, trans, sag)),
        },
        // Segment along −z, flexion axis y: sagittal about y, transverse about x.
        ArmLayout::Spatial => Inertial {
            mass_kg: s.mass_kg,
            com_m: Vector3::new(0.0, 0.0, -s.com_m),
            inertia_kgm2: Matrix3::from_diagonal(&Vector3::new(trans, sag, long)),
        },
    }
}

/// The token mass of the links between the shoulder DoFs of the spatial layout.
fn token_inertial() -> Inertial {
    Inertial {
        mass_kg: 1e-3,
        com_m: Vector3::zeros(),
        inertia_kgm2: Matrix3::from_diagonal_element(1e-7),
    }
}

fn joint(
    name: &str,
    kind: JointKind,
    parent: usize,
    child: usize,
    x: [f64; 3],
    axis: Vector3<f64>,
) -> Joint {
    Joint {
        name: name.into(),
        kind,
        parent: LinkId(parent),
        child: LinkId(child),
        origin: Isometry3::from_parts(
            Translation3::new(x[0], x[1], x[2]),
            UnitQuaternion::identity(),
        ),
        axis: Unit::new_normalize(axis),
        limit: None,
        effort_limit: None,
        velocity_limit: None,
        damping: 0.0,
        friction: 0.0,
    }
}

fn link(name: &str, inertial: Option<Inertial>) -> Link {
    Link {
        name: name.into(),
        inertial,
        // The patient is drawn from its segments, not from URDF visuals, and collides
        // through its body capsules (crate::physics::contact), not URDF collisions.
        visuals: Vec::new(),
        collisions: Vec::new(),
    }
}

/// The arm multibody of `layout`, placed by `placement` (see the module documentation).
pub fn arm_model(
    segments: &[SegmentParams; 3],
    placement: &Placement,
    layout: ArmLayout,
) -> ArmModel {
    let shoulder_m = [0.0; 3];
    let (mut links, mut joints) = match layout {
        ArmLayout::Planar => planar_parts(segments, shoulder_m),
        ArmLayout::Spatial => {
            let c = JointKind::Continuous;
            let (lu, lf) = (segments[0].length_m, segments[1].length_m);
            (
                vec![
                    link("thorax", None),
                    link("shoulder_abduction_link", Some(token_inertial())),
                    link("shoulder_flexion_link", Some(token_inertial())),
                    link("upper_arm", Some(inertial(&segments[0], layout))),
                    link("forearm", Some(inertial(&segments[1], layout))),
                    link("hand", Some(inertial(&segments[2], layout))),
                ],
                vec![
                    joint("shoulder_abduction", c, 0, 1, shoulder_m, -Vector3::x()),
                    joint("shoulder_flexion", c, 1, 2, [0.0; 3], -Vector3::y()),
                    joint("shoulder_rotation", c, 2, 3, [0.0; 3], Vector3::z()),
                    joint("elbow", c, 3, 4, [0.0, 0.0, -lu], -Vector3::y()),
                    joint(
                        "wrist",
                        JointKind::Fixed,
                        4,
                        5,
                        [0.0, 0.0, -lf],
                        Vector3::z(),
                    ),
                ],
            )
        }
    };
    if placement.side == Side::Left {
        mirror_y(&mut links, &mut joints);
    }
    // The first joint's origin (at the thorax origin so far) carries the placement; for the
    // default right arm at rpy 0 the product is exact, so such models are unchanged.
    joints[0].origin = placement.base_pose() * joints[0].origin;
    ArmModel {
        name: "patient_arm".into(),
        source: "(generated patient arm)".into(),
        links,
        joints,
        root: LinkId(0),
    }
}

/// Reflects the arm through the x–z plane (S = diag(1, −1, 1)): every link frame F
/// becomes S·F·S, a proper frame again, so world points map as S·p. A rotation R(a, q)
/// becomes S·R(a, q)·S = R(−S·a, q) (a reflection reverses the sense of rotation), so a
/// revolute axis a turns into −S·a and a prismatic one into S·a; translations, centres of
/// mass and inertia tensors (S·I·S) follow S.
fn mirror_y(links: &mut [Link], joints: &mut [Joint]) {
    let s = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, 1.0));
    for j in joints.iter_mut() {
        let t = s * j.origin.translation.vector;
        let q = j.origin.rotation.quaternion();
        // S·R·S for R about axis a: the rotation about −S·a by the same angle.
        let r = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q.w, -q.i, q.j, -q.k));
        j.origin = Isometry3::from_parts(Translation3::from(t), r);
        let a = j.axis.into_inner();
        j.axis = Unit::new_normalize(match j.kind {
            JointKind::Prismatic => s * a,
            _ => -(s * a),
        });
    }
    for l in links.iter_mut() {
        if let Some(i) = l.inertial.as_mut() {
            i.com_m = s * i.com_m;
            i.inertia_kgm2 = s * i.inertia_kgm2 * s;
        }
    }
}

/// The links and joints of the planar arm: thorax (fixed) → shoulder (z) → upper arm →
/// elbow (z) → forearm → wrist (fixed) → hand.
fn planar_parts(segments: &[SegmentParams; 3], shoulder_m: [f64; 3]) -> (Vec<Link>, Vec<Joint>) {
    let (c, z) = (JointKind::Continuous, Vector3::z());
    (
        vec![
            link("thorax", None),
            link("upper_arm", Some(inertial(&segments[0], ArmLayout::Planar))),
            link("forearm", Some(inertial(&segments[1], ArmLayout::Planar))),
            link("hand", Some(inertial(&segments[2], ArmLayout::Planar))),
        ],
        vec![
            joint("shoulder", c, 0, 1, shoulder_m, z),
            joint("elbow", c, 1, 2, [segments[0].length_m, 0.0, 0.0], z),
            joint(
                "wrist",
                JointKind::Fixed,
                2,
                3,
                [segments[1].length_m, 0.0, 0.0],
                z,
            ),
        ],
    )
}

/// The default passive joints: McCrea 2003 stiffness and damping at the given MAS (McCrea
/// gives elbow values only; the shoulder DoFs use the same MAS-0 law, within the
/// 0.5–2 N·m/rad healthy relaxed range reported in the literature); ROM planar shoulder −30…120°, elbow 0…150°;
/// spatial shoulder flexion −30…100°, abduction −70…120°, rotation −49…90° (the public
/// stroke-arm model of §3, which gives the elbow 0…170°);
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
            match name {
                "shoulder_flexion" => [(-30f64).to_radians(), 100f64.to_radians()],
                "shoulder_abduction" => [(-70f64).to_radians(), 120f64.to_radians()],
                "shoulder_rotation" => [(-49f64).to_radians(), 90f64.to_radians()],
                _ => [(-30f64).to_radians(), 120f64.to_radians()],
            },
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
    /// The model link of a segment.
    pub fn segment_link(&self, seg: Segment) -> LinkId {
        self.layout.segment_links()[seg as usize]
    }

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
        let l = self.segments[2].length_m;
        match self.layout {
            ArmLayout::Planar => Vector3::new(l, 0.0, 0.0),
            ArmLayout::Spatial => Vector3::new(0.0, 0.0, -l),
        }
    }
}
