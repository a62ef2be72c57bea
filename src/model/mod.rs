//! The immutable robot model: what a URDF says about links and joints, checked once.
//!
//! Nothing in here changes while a simulation runs; the mutable state lives in
//! [`crate::physics`] and [`crate::actuator`] state types. This module (with its
//! `urdf` submodule) is the only reader of `urdf-rs` types.

pub mod mesh;
mod urdf;
mod visual;

pub use urdf::{load_urdf, parse_urdf_str, ModelError};

/// Most bytes of a robot, link or joint name: names end up in file names, table columns
/// and messages (a padding width over 65 535 used to panic the joint table).
pub const MAX_NAME_BYTES: usize = 256;
pub use visual::{
    resolve_mesh_uri, DrawnShape, DrawnVisual, Geometry, MeshFormat, MeshProblem, MeshWarning,
    PackagePath, Visual,
};

use nalgebra::{Isometry3, Matrix3, Translation3, Unit, UnitQuaternion, Vector3};
use std::path::PathBuf;

/// Index of a link in [`ArmModel::links`], resolved once from its name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct LinkId(pub usize);

/// Index of a joint in [`ArmModel::joints`], resolved once from its name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct JointId(pub usize);

/// Mass properties of a link, in the link frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Inertial {
    /// Mass in kg (strictly positive).
    pub mass_kg: f64,
    /// Centre of mass position in the link frame, m.
    pub com_m: Vector3<f64>,
    /// Inertia tensor about the centre of mass, expressed in the **link** frame
    /// (the URDF inertial `rpy` already applied: I_link = R·I·Rᵀ), kg·m².
    pub inertia_kgm2: Matrix3<f64>,
}

/// A rigid link of the arm.
#[derive(Debug, Clone, PartialEq)]
pub struct Link {
    /// URDF link name.
    pub name: String,
    /// Mass properties; `None` for a link with no `<inertial>`: allowed where the group
    /// of links welded to it by fixed joints has mass, where links below it do (a massless
    /// virtual link between joints), or where it is fixed to the root.
    pub inertial: Option<Inertial>,
    /// What the link looks like (its `<visual>` elements, in URDF order).
    pub visuals: Vec<Visual>,
    /// What the link collides with (its `<collision>` elements, in URDF order; a collision's
    /// `rgba` is always `None`). Only contact uses them.
    pub collisions: Vec<Visual>,
}

/// Joint types svasim simulates.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    /// Rotation about `axis` between position limits.
    Revolute,
    /// Rotation about `axis` with no position limits.
    Continuous,
    /// Translation along `axis` between position limits.
    Prismatic,
    /// No relative motion.
    Fixed,
}

impl JointKind {
    /// Number of degrees of freedom (0 or 1).
    pub fn ndofs(self) -> usize {
        match self {
            JointKind::Fixed => 0,
            _ => 1,
        }
    }

    /// The URDF spelling of this type.
    pub fn as_str(self) -> &'static str {
        match self {
            JointKind::Revolute => "revolute",
            JointKind::Continuous => "continuous",
            JointKind::Prismatic => "prismatic",
            JointKind::Fixed => "fixed",
        }
    }
}

/// Position limits of a revolute or prismatic joint (rad or m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PositionLimit {
    /// Lower bound, rad (revolute) or m (prismatic).
    pub lower: f64,
    /// Upper bound, rad (revolute) or m (prismatic).
    pub upper: f64,
}

/// A joint between a parent and a child link.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    /// URDF joint name.
    pub name: String,
    /// Joint type.
    pub kind: JointKind,
    /// Parent link.
    pub parent: LinkId,
    /// Child link.
    pub child: LinkId,
    /// Pose of the joint frame (= child link frame at q = 0) in the parent link frame.
    pub origin: Isometry3<f64>,
    /// Unit joint axis in the joint frame.
    pub axis: Unit<Vector3<f64>>,
    /// Position limits (revolute and prismatic joints only).
    pub limit: Option<PositionLimit>,
    /// Effort limit, N·m (revolute) or N (prismatic), if the URDF states one (> 0).
    pub effort_limit: Option<f64>,
    /// Velocity limit, rad/s or m/s, if the URDF states one (> 0).
    pub velocity_limit: Option<f64>,
    /// Viscous joint damping from `<dynamics damping>`, N·m·s/rad or N·s/m.
    pub damping: f64,
    /// Dry (Coulomb) joint friction from `<dynamics friction>`, N·m or N.
    pub friction: f64,
}

impl Joint {
    /// The end stops [lower, upper] (rad or m) the dynamics enforce: the URDF limits of a
    /// revolute or prismatic joint; none for a continuous joint (whose `<limit>` carries
    /// effort and velocity only) or a joint without limits.
    pub fn end_stops(&self) -> Option<[f64; 2]> {
        self.limit
            .filter(|_| self.kind != JointKind::Continuous)
            .map(|l| [l.lower, l.upper])
    }
}

/// A validated robot model loaded from a URDF.
///
/// Invariants (checked by [`load_urdf`]): exactly one root link; every joint's parent and
/// child exist; the links form a tree; `joints` is in topological order (a joint's parent
/// link is the root or the child of an earlier joint); every moving link has positive mass
/// on itself, on the links welded to it by fixed joints or on the links below it, and every
/// stated inertial is valid.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmModel {
    /// Robot name from the URDF.
    pub name: String,
    /// The file it was loaded from.
    pub source: PathBuf,
    /// All links, in URDF order.
    pub links: Vec<Link>,
    /// All joints, in topological order (parents before children).
    pub joints: Vec<Joint>,
    /// The root link, fixed to the world.
    pub root: LinkId,
}

impl ArmModel {
    /// The joint with this name, if any.
    pub fn joint_id(&self, name: &str) -> Option<JointId> {
        self.joints.iter().position(|j| j.name == name).map(JointId)
    }

    /// The link with this name, if any.
    pub fn link_id(&self, name: &str) -> Option<LinkId> {
        self.links.iter().position(|l| l.name == name).map(LinkId)
    }

    /// The joint by id.
    pub fn joint(&self, id: JointId) -> &Joint {
        &self.joints[id.0]
    }

    /// The link by id.
    pub fn link(&self, id: LinkId) -> &Link {
        &self.links[id.0]
    }

    /// Whether a link moves relative to the root: some joint on its path to the root has a
    /// degree of freedom. Indexed by `LinkId`.
    pub fn moving_links(&self) -> Vec<bool> {
        let mut moving = vec![false; self.links.len()];
        // Joints are in topological order, so a parent is settled before its children.
        for j in &self.joints {
            moving[j.child.0] = moving[j.parent.0] || j.kind.ndofs() == 1;
        }
        moving
    }

    /// Forward kinematics: the world pose of every link (indexed by `LinkId`) with the root
    /// at the world origin and `q[i]` the coordinate of the i-th moving joint (in
    /// [`ArmModel::moving_joints`] order), by the URDF convention `origin · motion(axis, q)`,
    /// the same one the multibody is built with.
    ///
    /// # Panics
    /// If `q` has fewer entries than the model has moving joints.
    pub fn link_poses(&self, q: &[f64]) -> Vec<Isometry3<f64>> {
        let mut poses = vec![Isometry3::identity(); self.links.len()];
        let mut dof = 0;
        // Joints are in topological order, so the parent's pose is already known.
        for j in &self.joints {
            let motion = match j.kind {
                JointKind::Fixed => Isometry3::identity(),
                JointKind::Revolute | JointKind::Continuous => {
                    dof += 1;
                    Isometry3::from_parts(
                        Translation3::identity(),
                        UnitQuaternion::from_axis_angle(&j.axis, q[dof - 1]),
                    )
                }
                JointKind::Prismatic => {
                    dof += 1;
                    Isometry3::from_parts(
                        Translation3::from(j.axis.into_inner() * q[dof - 1]),
                        UnitQuaternion::identity(),
                    )
                }
            };
            poses[j.child.0] = poses[j.parent.0] * j.origin * motion;
        }
        poses
    }

    /// Ids of the joints that have a degree of freedom, in model order.
    pub fn moving_joints(&self) -> impl Iterator<Item = JointId> + '_ {
        self.joints
            .iter()
            .enumerate()
            .filter(|(_, j)| j.kind.ndofs() == 1)
            .map(|(i, _)| JointId(i))
    }
}
