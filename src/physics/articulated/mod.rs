//! An O(n) articulated-body engine for svasim's arms: Featherstone's algorithms on an
//! immutable [`ArticulatedModel`] and a mutable, preallocated [`ArticulatedData`] (the
//! split of MuJoCo's `mjModel`/`mjData` and Pinocchio's `Model`/`Data`).
//!
//! - [`ArticulatedModel::forward`]: forward dynamics by the articulated-body algorithm
//!   (ABA, Featherstone, *Rigid Body Dynamics Algorithms*, 2008, ch. 7), with joint
//!   damping, per-DoF armature and external link wrenches;
//! - [`ArticulatedModel::forward_implicit`]: the same with the run loop's affine loads
//!   `f = force − damping·q̇⁺` solved implicitly (the `h·D` term folded into the armature);
//! - [`ArticulatedModel::inverse`]: inverse dynamics by the recursive Newton–Euler
//!   algorithm (RNEA, ch. 5);
//! - [`ArticulatedModel::mass_matrix`]: the joint-space inertia by the composite-rigid-body
//!   algorithm (CRBA, ch. 6);
//! - [`ArticulatedModel::link_poses`], [`ArticulatedModel::energy`];
//! - [`ArticulatedModel::rk4_step`] and [`ArticulatedModel::rk4_step_with_error`]: classical
//!   RK4 on (q, q̇) for the arm alone.
//!
//! Every per-step function works in the buffers of [`ArticulatedData`], sized once by
//! [`ArticulatedData::new`]: none allocates (checked by `tests/alloc_articulated.rs`).
//!
//! Conventions are the URDF's, as in [`crate::physics::reference`] and
//! [`ArmModel::link_poses`](crate::model::ArmModel::link_poses): the root link is fixed at
//! the world origin; a moving joint's child frame is
//! `origin · Rot(axis, q)` (revolute, continuous) or `origin · Trans(axis·q)` (prismatic) in
//! its parent link's frame; gravity is a world vector. Fixed joints are merged into their
//! moving parent body (see [`MassProperties::merge`]); every URDF link keeps its pose.
//! Units are SI: rad and m, N·m and N, kg·m².
//!
//! See `docs/models/articulated.md` for the derivations and the measured figures.

mod aba;
mod build;
mod crba;
mod integrate;
mod kinematics;
mod rnea;
pub mod spatial;
mod world;

pub use integrate::StepError;
pub use world::ArticulatedWorld;

use crate::model::{JointId, LinkId};
use nalgebra::{Isometry3, Matrix3, Vector3};
use spatial::{Force, Inertia, Motion, Transform};

/// Why an [`ArmModel`](crate::model::ArmModel) (or the parameters given with it) cannot be
/// turned into an [`ArticulatedModel`]. Each variant displays as one line naming the robot.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ArticulatedError {
    /// A per-DoF parameter list has the wrong length.
    #[error("{robot}: {what}: {got} values for {expected} moving joints")]
    Length {
        /// Robot file.
        robot: String,
        /// Which list (`damping`, `armature`).
        what: &'static str,
        /// The number of moving joints.
        expected: usize,
        /// The number of values given.
        got: usize,
    },
    /// A parameter is not finite, or negative where it must not be.
    #[error("{robot}: {what}: {reason}")]
    Parameter {
        /// Robot file.
        robot: String,
        /// Which parameter.
        what: String,
        /// What is wrong with it.
        reason: String,
    },
    /// The joints and links do not form a tree rooted at the model's root in topological
    /// order, or a joint or inertial is not usable (an [`ArmModel`](crate::model::ArmModel)
    /// built by hand rather than by the URDF loader).
    #[error("{robot}: {element}: {reason}")]
    Structure {
        /// Robot file.
        robot: String,
        /// The offending element, e.g. `joint 'elbow'`.
        element: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A moving joint moves no inertia (its articulated inertia about the joint is zero at
    /// q = 0), so the joint-space mass matrix is singular.
    #[error("{robot}: joint '{joint}': moves no inertia (articulated inertia {d:e} about its axis at q = 0); the mass matrix is singular")]
    Singular {
        /// Robot file.
        robot: String,
        /// Joint name.
        joint: String,
        /// The articulated inertia found, kg·m² or kg.
        d: f64,
    },
}

/// Mass properties of a rigid body in one frame: mass, centre of mass and the full 3×3
/// rotational inertia about the centre of mass (never diagonalised).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MassProperties {
    /// Mass, kg.
    pub mass_kg: f64,
    /// Centre of mass in the frame, m.
    pub com_m: Vector3<f64>,
    /// Inertia tensor about the centre of mass, in the frame's axes, kg·m².
    pub inertia_com_kgm2: Matrix3<f64>,
}

impl MassProperties {
    /// No mass.
    pub fn zero() -> Self {
        MassProperties {
            mass_kg: 0.0,
            com_m: Vector3::zeros(),
            inertia_com_kgm2: Matrix3::zeros(),
        }
    }

    /// The same body described in a parent frame in which this frame sits at `pose`
    /// (`p_parent = pose · p_this`): the centre of mass is moved, the tensor rotated
    /// (`R·I·Rᵀ`); the mass is unchanged.
    pub fn transformed(&self, pose: &Isometry3<f64>) -> Self {
        let r = pose.rotation.to_rotation_matrix().into_inner();
        MassProperties {
            mass_kg: self.mass_kg,
            com_m: pose.transform_point(&self.com_m.into()).coords,
            inertia_com_kgm2: r * self.inertia_com_kgm2 * r.transpose(),
        }
    }

    /// Two bodies rigidly joined, both described in the same frame, as one body: masses
    /// add, the centre of mass is the mass-weighted mean, and each tensor is moved to the
    /// new centre of mass by the parallel-axis theorem (`I + m·(|d|²·1 − d·dᵀ)`, d the
    /// offset of its own centre of mass from the new one). Exact, not an approximation.
    pub fn merge(&self, other: &MassProperties) -> Self {
        // A massless side adds nothing; returning the other side as is keeps it bit-exact.
        if other.mass_kg == 0.0 {
            return *self;
        }
        if self.mass_kg == 0.0 {
            return *other;
        }
        let m = self.mass_kg + other.mass_kg;
        let com = (self.com_m * self.mass_kg + other.com_m * other.mass_kg) / m;
        let shifted = |p: &MassProperties| {
            let d = p.com_m - com;
            p.inertia_com_kgm2
                + (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * p.mass_kg
        };
        MassProperties {
            mass_kg: m,
            com_m: com,
            inertia_com_kgm2: shifted(self) + shifted(other),
        }
    }
}

/// The kind of motion of a moving joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DofKind {
    /// Rotation about the axis (URDF revolute or continuous), q in rad.
    Revolute,
    /// Translation along the axis (URDF prismatic), q in m.
    Prismatic,
}

/// One moving body: a moving joint's child link with every link fixed to it lumped in.
#[derive(Debug, Clone)]
struct Body {
    /// Parent body (`None`: the root, fixed to the world).
    parent: Option<usize>,
    /// The joint frame (the body frame at q = 0) in the parent body's frame, as the
    /// Plücker transform `ᴶX_λ`: the URDF origin with the offsets of any fixed links in
    /// between folded in.
    tree: Transform,
    /// `[a]×·ᴶE_λ` and `a·aᵀ·ᴶE_λ` (a the axis, ᴶE_λ the rotation of `tree`): with them a
    /// revolute joint's rotation `ⁱE_λ = Rot(a, q)ᵀ·ᴶE_λ` is `cos q·E − sin q·[a]×E +
    /// (1 − cos q)·a·aᵀE` by Rodrigues' formula, 27 multiply–adds instead of forming
    /// `Rot(a, q)ᵀ` and a 3×3 product (the forward kinematics run every substep).
    rot_skew: Matrix3<f64>,
    rot_axial: Matrix3<f64>,
    /// Unit joint axis in the joint (= body) frame.
    axis: Vector3<f64>,
    kind: DofKind,
    /// Motion subspace S in body coordinates (constant: the axis does not move in its own
    /// child frame).
    s: Motion,
    /// Spatial inertia about the body origin, from `mass`.
    inertia: Inertia,
    /// The lumped mass properties in the body frame.
    mass: MassProperties,
    /// `I_c·a`, the rotational inertia about the centre of mass times the joint axis, in
    /// the body frame, kg·m²: constant, so that a body's `I·S` needs no rotated tensor.
    ic_axis: Vector3<f64>,
    /// The root of a one-body tree (no parent, no children): its articulated inertia is
    /// its rigid one and is used only as `U = I·S`, which the ABA's first pass forms from
    /// the mass, centre of mass and `ic_axis` without the 6×6 inertia (the thesis bench
    /// rig and every other single-joint scenario).
    alone: bool,
    /// The body's equation of motion in closed form, when it is [`Body::alone`].
    lone: LoneDynamics,
    /// The URDF joint and its child link.
    joint: JointId,
    link: LinkId,
}

/// The joint-space dynamics of a body that is [`Body::alone`], in closed form: with no
/// parent and no child its ABA reduces to one scalar equation,
/// `(inertia + diag)·q̈ = τ + gravity_cos·cos q + gravity_sin·sin q + gravity_const`, because
/// its velocity product and the bias force's component along S are zero
/// (m·(m ×* f) = 0) and `Sᵀ·I·S` does not change as the body turns about (or slides along)
/// its own axis; only the base acceleration −g, seen in the turning body frame, depends
/// on q, and by Rodrigues' formula it does so as cos q and sin q.
#[derive(Debug, Clone, Copy, Default)]
struct LoneDynamics {
    /// `Sᵀ·I·S`: the moment of inertia about the joint axis, kg·m² (revolute), or the
    /// mass, kg (prismatic).
    inertia: f64,
    /// Gravity's generalised force `Uᵀ·(ⁱE₀·g)` (U = I·S, linear part) split into its
    /// cos q, sin q and constant parts, N·m or N.
    gravity_cos: f64,
    gravity_sin: f64,
    gravity_const: f64,
}

/// Where a URDF link sits: on which body, at which fixed pose in that body's frame.
#[derive(Debug, Clone, Copy)]
struct LinkPlacement {
    /// `None`: welded to the root, i.e. to the world.
    body: Option<usize>,
    offset: Isometry3<f64>,
    /// `offset`'s rotation as a matrix (for [`ArticulatedModel::link_frame`]).
    offset_rot: Matrix3<f64>,
    /// Whether `offset` is the identity (the body's own link), so its frame is the body's.
    offset_identity: bool,
}

impl LinkPlacement {
    fn new(body: Option<usize>, offset: Isometry3<f64>) -> Self {
        LinkPlacement {
            body,
            offset,
            offset_rot: offset.rotation.to_rotation_matrix().into_inner(),
            offset_identity: offset == Isometry3::identity(),
        }
    }
}

/// The immutable articulated model of one arm (a tree whose root is fixed to the world):
/// one body per moving joint, in topological order, so body i carries DoF i (the order of
/// [`ArmModel::moving_joints`](crate::model::ArmModel::moving_joints)).
#[derive(Debug, Clone)]
pub struct ArticulatedModel {
    bodies: Vec<Body>,
    links: Vec<LinkPlacement>,
    gravity: Vector3<f64>,
    /// Viscous joint damping per DoF, N·m·s/rad or N·s/m.
    damping: Vec<f64>,
    /// Armature (reflected rotor inertia) per DoF, kg·m² or kg.
    armature: Vec<f64>,
    /// Whether every body is [`Body::alone`] (a one-joint arm: the thesis bench rig and
    /// every other single-joint scenario), so that forward dynamics without wrenches is
    /// each body's [`LoneDynamics`], without the ABA's passes.
    all_alone: bool,
    /// The robot file, for error messages.
    robot: String,
}

/// A world-frame wrench on one link, as [`crate::physics::LinkWrench`] states it: the force
/// acts at `point_m` (world), the torque is a free couple.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExternalWrench {
    /// The link (a `LinkId` index of the model); a link welded to the root takes nothing.
    pub link: usize,
    /// Application point in the world, m.
    pub point_m: [f64; 3],
    /// Force, N (world frame).
    pub force_n: [f64; 3],
    /// Couple, N·m (world frame).
    pub torque_nm: [f64; 3],
}

impl From<&crate::physics::LinkWrench> for ExternalWrench {
    /// The wrench of a [`crate::physics::LinkWrench`] (its arm is the caller's business).
    fn from(w: &crate::physics::LinkWrench) -> Self {
        ExternalWrench {
            link: w.link,
            point_m: w.point_m,
            force_n: w.force_n,
            torque_nm: w.torque_nm,
        }
    }
}

/// The mutable working memory of the algorithms for one [`ArticulatedModel`]: every
/// per-body and per-DoF buffer, allocated once by [`ArticulatedData::new`]. Its contents
/// between calls are scratch, except what the accessors document.
#[derive(Debug, Clone)]
pub struct ArticulatedData {
    /// `ⁱX_λ(i)`: parent-body to body coordinates.
    x: Vec<Transform>,
    /// `ⁱX_0`: world to body coordinates (its `r` is the body origin in the world), only
    /// where a pose in the world is needed.
    world: Vec<Transform>,
    /// The q that `x` was computed for (valid when `x_valid`), and whether `world` is
    /// up to date with `x`: the run loop asks for link poses (the cuffs) at the q the next
    /// substep's ABA starts from, so the joint transforms (a sin_cos per joint) are
    /// computed once per substep, not twice.
    x_q: Vec<f64>,
    x_valid: bool,
    world_valid: bool,
    /// Which entries of `link_poses` are up to date with `world` (the cuffs ask for the
    /// same two links several times per substep).
    link_valid: Vec<bool>,
    /// Body velocities: body coordinates (RNEA, energy), world coordinates after the ABA.
    v: Vec<Motion>,
    /// Motion subspaces S in world coordinates (the ABA's, reused by
    /// [`ArticulatedModel::solve_factored`]).
    sw: Vec<Motion>,
    /// Velocity-product accelerations `v × S·q̇`.
    c: Vec<Motion>,
    /// Body accelerations (gravity included as a base acceleration −g).
    a: Vec<Motion>,
    /// Articulated (ABA) or composite (CRBA) inertias.
    ia: Vec<Inertia>,
    /// Articulated bias forces (ABA), body forces (RNEA).
    pa: Vec<Force>,
    /// `U = Iᴬ·S`.
    u: Vec<Force>,
    /// `D = Sᵀ·Iᴬ·S + armature`.
    d: Vec<f64>,
    /// `u = τ − Sᵀ·pᴬ`.
    uu: Vec<f64>,
    /// External wrenches in body coordinates.
    fext: Vec<Force>,
    /// Effective joint-space diagonal (armature, + h·damping when implicit).
    diag: Vec<f64>,
    /// Effective generalised force.
    tau: Vec<f64>,
    /// World pose of every URDF link (by `LinkId` index).
    link_poses: Vec<Isometry3<f64>>,
    /// Scratch of [`ArticulatedModel::solve_factored`]: bias forces, accelerations and
    /// joint forces of the unit responses.
    sb: Vec<Force>,
    sa: Vec<Motion>,
    su: Vec<f64>,
    /// RK4 stages: accelerations k1..k5 and the stage state.
    rk_a: [Vec<f64>; 5],
    rk_q: Vec<f64>,
    rk_v: Vec<f64>,
    /// The ABA's first pass kept for one state (see [`ArticulatedData::pin_next_pass`]).
    pin: Pinned,
    pin_next: bool,
}

/// What the ABA's first pass computes from (q, q̇, wrenches) alone — the joint transforms,
/// the world frames, S, the velocities, the velocity products, the rigid inertias and the
/// bias forces — with the inputs it was computed from. An extrapolated step starts each
/// of its K runs from the same state, so the runs after the first take these instead of
/// computing them again (with the implicit damping h·d folded into the pivots, the later
/// passes depend on the run's substep and are always computed). The key is the inputs
/// themselves, compared exactly, so a reuse returns what the computation would.
#[derive(Debug, Clone, Default)]
struct Pinned {
    valid: bool,
    q: Vec<f64>,
    qd: Vec<f64>,
    wrenches: Vec<ExternalWrench>,
    x: Vec<Transform>,
    world: Vec<Transform>,
    sw: Vec<Motion>,
    v: Vec<Motion>,
    c: Vec<Motion>,
    ia: Vec<Inertia>,
    pa: Vec<Force>,
    /// `U` of the bodies that are [`Body::alone`], which the first pass forms.
    u: Vec<Force>,
}

impl ArticulatedData {
    /// Working memory sized for `model`: the only allocation of the engine after the model.
    pub fn new(model: &ArticulatedModel) -> Self {
        let n = model.bodies.len();
        let zeros = || vec![0.0; n];
        ArticulatedData {
            x: vec![Transform::identity(); n],
            world: vec![Transform::identity(); n],
            x_q: zeros(),
            x_valid: false,
            world_valid: false,
            link_valid: vec![false; model.links.len()],
            v: vec![Motion::zero(); n],
            sw: vec![Motion::zero(); n],
            c: vec![Motion::zero(); n],
            a: vec![Motion::zero(); n],
            ia: vec![Inertia::zero(); n],
            pa: vec![Force::zero(); n],
            u: vec![Force::zero(); n],
            d: zeros(),
            uu: zeros(),
            fext: vec![Force::zero(); n],
            diag: zeros(),
            tau: zeros(),
            link_poses: vec![Isometry3::identity(); model.links.len()],
            sb: vec![Force::zero(); n],
            sa: vec![Motion::zero(); n],
            su: zeros(),
            rk_a: [zeros(), zeros(), zeros(), zeros(), zeros()],
            rk_q: zeros(),
            rk_v: zeros(),
            pin: Pinned {
                valid: false,
                q: zeros(),
                qd: zeros(),
                // Two per cuff and contact pair: grown (once) if a run has more.
                wrenches: Vec::with_capacity(8),
                x: vec![Transform::identity(); n],
                world: vec![Transform::identity(); n],
                sw: vec![Motion::zero(); n],
                v: vec![Motion::zero(); n],
                c: vec![Motion::zero(); n],
                ia: vec![Inertia::zero(); n],
                pa: vec![Force::zero(); n],
                u: vec![Force::zero(); n],
            },
            pin_next: false,
        }
    }

    /// Asks the next forward-dynamics call to keep its first pass for reuse: the run loop
    /// calls this when it sets a state from outside (a stepper restoring the start of a
    /// step), which the following runs will start from again. A later call at the same
    /// (q, q̇, wrenches) then skips the first pass, and a call at the same q the joint
    /// transforms and world frames; anything else computes as usual.
    pub fn pin_next_pass(&mut self) {
        self.pin_next = true;
    }

    /// Undoes [`Self::pin_next_pass`]: the next pass is not kept.
    pub fn unpin_next_pass(&mut self) {
        self.pin_next = false;
    }

    /// The world pose of every URDF link (by `LinkId` index) as of the last
    /// [`ArticulatedModel::link_poses`] call.
    pub fn link_poses(&self) -> &[Isometry3<f64>] {
        &self.link_poses
    }

    /// The articulated inertia `D_i = Sᵢᵀ·Iᴬᵢ·Sᵢ + armatureᵢ (+ h·dᵢ)` of each DoF from the
    /// last forward call, kg·m² or kg: the pivots of the mass matrix's factorisation.
    pub fn pivots(&self) -> &[f64] {
        &self.d
    }
}

impl ArticulatedModel {
    /// Number of degrees of freedom (= moving bodies).
    pub fn ndofs(&self) -> usize {
        self.bodies.len()
    }

    /// Number of URDF links (fixed ones included).
    pub fn nlinks(&self) -> usize {
        self.links.len()
    }

    /// The URDF joint of DoF `i`.
    pub fn dof_joint(&self, i: usize) -> JointId {
        self.bodies[i].joint
    }

    /// The URDF link that is the frame of DoF `i`'s body (the moving joint's child).
    pub fn dof_link(&self, i: usize) -> LinkId {
        self.bodies[i].link
    }

    /// The kind of DoF `i`.
    pub fn dof_kind(&self, i: usize) -> DofKind {
        self.bodies[i].kind
    }

    /// The parent body of body `i` (`None`: the root).
    pub fn parent(&self, i: usize) -> Option<usize> {
        self.bodies[i].parent
    }

    /// The lumped mass properties of body `i` (its link and every link fixed to it), in
    /// the body frame.
    pub fn body_mass(&self, i: usize) -> &MassProperties {
        &self.bodies[i].mass
    }

    /// The body a URDF link is welded to (`None`: the root) and its pose in that body's
    /// frame.
    pub fn link_placement(&self, link: LinkId) -> (Option<usize>, Isometry3<f64>) {
        let p = &self.links[link.0];
        (p.body, p.offset)
    }

    /// Gravity, m/s² (world frame).
    pub fn gravity_m_s2(&self) -> [f64; 3] {
        self.gravity.into()
    }

    /// Viscous joint damping per DoF, N·m·s/rad or N·s/m.
    pub fn damping(&self) -> &[f64] {
        &self.damping
    }

    /// Armature per DoF, kg·m² or kg.
    pub fn armature(&self) -> &[f64] {
        &self.armature
    }
}
