//! The rigid-body dynamics of the arms, behind one interface with two engines.
//!
//! [`Physics`] is what the run loop holds: the robot and, optionally, further independent
//! arms (the patient), each a tree of moving joints with its root fixed to the world. Every
//! call of the run loop goes through the [`Engine`] trait, which both engines implement:
//!
//! - [`articulated`] (the default, `[integration] engine = "articulated"`): Featherstone's
//!   articulated-body algorithm on svasim's own O(n) model, no allocation per step;
//! - [`rapier`] (`engine = "rapier"`): rapier3d-f64's reduced-coordinate multibodies, the
//!   path svasim started on, kept as a second, independent engine (and the collision world
//!   contact will build on).
//!
//! Everything an actuator does to its joint reaches either engine through one affine law per
//! degree of freedom (see [`DofLoad`]): an explicit generalised force plus an implicit
//! viscous coefficient, so the actuator–link coupling is implicit and stable for any
//! B1·h/J. Both engines take the same base substep — symplectic Euler with that damping
//! implicit, `(M + h·D)·q̈ = f − D·q̇ − C(q, q̇)`, `q̇⁺ = q̇ + h·q̈`, `q⁺ = q + h·q̇⁺` — and the
//! same rigid, inelastic end stops and bounded dry-friction impulses, so the stepper in
//! [`crate::sim::stepping`] raises either to the same order.

pub mod articulated;
pub mod contact;
pub mod rapier;
pub mod reference;

use crate::model::{ArmModel, JointId};
use nalgebra::{Isometry3, Matrix3, Vector3};

/// Errors building the multibody.
#[derive(Debug, thiserror::Error)]
pub enum PhysicsError {
    /// rapier refused a joint (it would make a loop or reattach a child).
    #[error("{robot}: joint '{joint}': rapier refused to insert it into the multibody")]
    InsertRefused {
        /// Robot file.
        robot: String,
        /// Joint name.
        joint: String,
    },
    /// An initial joint state names a joint that does not move.
    #[error("{robot}: joint '{joint}': cannot set an initial state on a fixed joint")]
    FixedInitialState {
        /// Robot file.
        robot: String,
        /// Joint name.
        joint: String,
    },
    /// The articulated engine cannot take the model.
    #[error(transparent)]
    Articulated(#[from] articulated::ArticulatedError),
}

/// What the actuators and joint dynamics do to one degree of freedom during the next substep:
/// generalised force `f = force − damping·q̇⁺`, with q̇⁺ the velocity at the end of the substep
/// (N·m and N·m·s/rad for revolute joints, N and N·s/m for prismatic).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct DofLoad {
    /// Explicit part, N·m or N.
    pub force: f64,
    /// Implicit viscous coefficient (≥ 0), N·m·s/rad or N·s/m.
    pub damping: f64,
}

/// Half-width of the band around a joint limit (rad, or m for a prismatic joint) inside
/// which a degree of freedom counts as touching its end stop.
///
/// rapier enforces a multibody joint limit only once a step *starts* past it (the joint
/// overshoots by up to v·h, then the constraint drives the overshoot back), so an impact
/// would happen up to one substep late, with a penetration and a rebound that depend on
/// the step. Inside this band [`Physics::step_arms`] moves rapier's limit to one ulp
/// inside the current position, so the constraint acts from this substep on, with a bias
/// velocity of an ulp per substep; the stepper locates each impact into the band (see
/// [`crate::sim::stepping`]). 10 nrad is far above the round-off of an angle and far below
/// anything a stop's position is known to.
pub const STOP_CONTACT_BAND: f64 = 1e-8;

/// Which articulated body of a [`Physics`] world: the robot is `ArmId(0)` (built by
/// [`Physics::build`]); further arms (the patient) come from [`Physics::add_arm`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ArmId(pub usize);

impl ArmId {
    /// The first arm, the robot.
    pub const ROBOT: ArmId = ArmId(0);
}

/// A world-frame force and torque on one link of one arm for the next step: the force acts
/// at `point_m` (world), the torque is a free couple.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkWrench {
    /// The arm.
    pub arm: ArmId,
    /// The link (a `LinkId` index of that arm's model).
    pub link: usize,
    /// Application point in the world, m.
    pub point_m: [f64; 3],
    /// Force, N (world frame).
    pub force_n: [f64; 3],
    /// Couple, N·m (world frame).
    pub torque_nm: [f64; 3],
}

/// Which engine integrates the arms (`[integration] engine` in a scenario).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum EngineKind {
    /// svasim's articulated-body engine ([`articulated::ArticulatedWorld`]).
    #[default]
    Articulated,
    /// rapier3d-f64's multibodies ([`rapier::RapierWorld`]).
    Rapier,
}

impl EngineKind {
    /// The name used in scenario files and summaries.
    pub fn name(self) -> &'static str {
        match self {
            EngineKind::Articulated => "articulated",
            EngineKind::Rapier => "rapier",
        }
    }

    /// The engine of that name (`articulated`, `rapier`).
    pub fn from_name(name: &str) -> Option<Self> {
        [EngineKind::Articulated, EngineKind::Rapier]
            .into_iter()
            .find(|k| k.name() == name)
    }
}

/// What the run loop needs from a multibody engine. Arms are independent trees with their
/// roots fixed to the world ([`ArmId::ROBOT`] first); they interact only through the
/// [`LinkWrench`]es the caller applies (the cuffs). DoF `i` of an arm is its `i`-th moving
/// joint in [`ArmModel::moving_joints`] order; q in rad or m, q̇ in rad/s or m/s.
pub trait Engine: Send {
    /// Adds an arm (root fixed at the world origin; place it with the first joint's
    /// origin) with its moving joints at `q0`, `qd0`.
    fn add_arm(&mut self, model: &ArmModel, q0: &[f64], qd0: &[f64])
        -> Result<ArmId, PhysicsError>;
    /// Number of arms.
    fn n_arms(&self) -> usize;
    /// Number of degrees of freedom of `arm`.
    fn arm_ndofs(&self, arm: ArmId) -> usize;
    /// The model joint of DoF `i` of `arm`.
    fn dof_joint(&self, arm: ArmId, i: usize) -> JointId;
    /// Sets the joint positions and velocities of `arm`, one per DoF. Must not allocate:
    /// the extrapolating stepper restores states several times per step.
    fn set_arm_state(&mut self, arm: ArmId, q: &[f64], qd: &[f64]);
    /// Joint coordinate of DoF `i` of `arm`.
    fn arm_q(&self, arm: ArmId, i: usize) -> f64;
    /// Joint velocity of DoF `i` of `arm`.
    fn arm_qd(&self, arm: ArmId, i: usize) -> f64;
    /// The end stops [lower, upper] of the robot's DoF `i` (the URDF limits), if any.
    fn limits(&self, i: usize) -> Option<[f64; 2]>;
    /// Which robot DoFs (bit i: DoF i; DoFs past 63 share bit 63) started a substep past a
    /// stop by more than [`STOP_CONTACT_BAND`] since the last call: an impact resolved
    /// late. Clears the record.
    fn take_stop_penetrations(&mut self) -> u64;
    /// World pose of a link of `arm` (by `LinkId` index of its model).
    fn arm_link_pose(&self, arm: ArmId, link: usize) -> Isometry3<f64>;
    /// The same pose as a rotation matrix (link to world) and a translation (the link
    /// origin in the world, m): what the cuffs and the patient's interaction torques use
    /// every substep, so an engine that keeps matrices need not build a quaternion.
    fn arm_link_frame(&self, arm: ArmId, link: usize) -> (Matrix3<f64>, Vector3<f64>) {
        let p = self.arm_link_pose(arm, link);
        (
            p.rotation.to_rotation_matrix().into_inner(),
            p.translation.vector,
        )
    }
    /// Dry (Coulomb) friction on each robot DoF, N·m or N: a bounded impulse per substep
    /// that holds the joint when it can (MuJoCo's `frictionloss`).
    fn set_dry_friction(&mut self, friction: &[f64]);
    /// Extra inertia on each robot DoF, kg·m² or kg: the reflected rotor inertia of a
    /// rigidly geared actuator (MuJoCo's `armature`). Errors for a negative or non-finite
    /// value.
    fn set_armature(&mut self, armature: &[f64]) -> Result<(), PhysicsError>;
    /// One base substep of `h` seconds: `loads[a][i]` acts on DoF `i` of arm `a` (arms past
    /// `loads.len()` get none), every wrench on its link; symplectic Euler with each load's
    /// damping implicit, end stops as rigid inelastic constraints that act once a DoF is
    /// within [`STOP_CONTACT_BAND`] of its stop (or past it).
    fn step_arms(&mut self, h: f64, loads: &[&[DofLoad]], wrenches: &[LinkWrench]);
}

/// The arms of a run, integrated by the engine the scenario chose.
pub struct Physics {
    kind: EngineKind,
    engine: AnyEngine,
}

/// The engines by value, dispatched by `match` rather than through a `dyn Engine`: the run
/// loop reads q and q̇ of every joint several times per substep, and a match on the
/// variant lets those reads inline where a virtual call cannot.
enum AnyEngine {
    Articulated(articulated::ArticulatedWorld),
    Rapier(Box<rapier::RapierWorld>),
}

/// `on_engine!(&self.engine, e => e.method(…))`: calls the method on whichever engine it is.
macro_rules! on_engine {
    ($engine:expr, $e:ident => $body:expr) => {
        match $engine {
            AnyEngine::Articulated($e) => $body,
            AnyEngine::Rapier($e) => $body,
        }
    };
}

impl Physics {
    /// Builds the robot (`model`, [`ArmId::ROBOT`]) on engine `kind` under `gravity_m_s2`
    /// (world frame), with every moving joint at `q0[i]`, `qd0[i]` (in the order of
    /// [`ArmModel::moving_joints`]).
    pub fn build(
        kind: EngineKind,
        model: &ArmModel,
        gravity_m_s2: [f64; 3],
        q0: &[f64],
        qd0: &[f64],
    ) -> Result<Self, PhysicsError> {
        let engine = match kind {
            EngineKind::Articulated => {
                AnyEngine::Articulated(articulated::ArticulatedWorld::new(gravity_m_s2))
            }
            EngineKind::Rapier => {
                AnyEngine::Rapier(Box::new(rapier::RapierWorld::new(gravity_m_s2)))
            }
        };
        let mut physics = Physics { kind, engine };
        on_engine!(&mut physics.engine, e => e.add_arm(model, q0, qd0))?;
        Ok(physics)
    }

    /// The engine this world runs on.
    pub fn kind(&self) -> EngineKind {
        self.kind
    }

    /// The robot's joint accelerations at (q, q̇) under generalised forces `tau` alone (no
    /// wrench, every damping in `tau`), by the articulated engine's ABA, into `qdd`:
    /// the right-hand side of an explicit method. `false` (and `qdd` untouched) on rapier,
    /// whose step is not an evaluation.
    pub fn robot_accelerations(&self, q: &[f64], qd: &[f64], tau: &[f64], qdd: &mut [f64]) -> bool {
        match &self.engine {
            AnyEngine::Articulated(w) => {
                w.robot_accelerations(q, qd, tau, qdd);
                true
            }
            AnyEngine::Rapier(_) => false,
        }
    }

    /// Adds a further, independent arm (the patient): see [`Engine::add_arm`].
    pub fn add_arm(
        &mut self,
        model: &ArmModel,
        q0: &[f64],
        qd0: &[f64],
    ) -> Result<ArmId, PhysicsError> {
        on_engine!(&mut self.engine, e => e.add_arm(model, q0, qd0))
    }

    /// Number of degrees of freedom (moving joints) of the robot.
    pub fn ndofs(&self) -> usize {
        on_engine!(&self.engine, e => e.arm_ndofs(ArmId::ROBOT))
    }

    /// Number of degrees of freedom of `arm`.
    pub fn arm_ndofs(&self, arm: ArmId) -> usize {
        on_engine!(&self.engine, e => e.arm_ndofs(arm))
    }

    /// The model joint of each degree of freedom of the robot, in order.
    pub fn dof_joints(&self) -> impl Iterator<Item = JointId> + '_ {
        (0..self.ndofs()).map(|i| on_engine!(&self.engine, e => e.dof_joint(ArmId::ROBOT, i)))
    }

    /// Sets the robot's joint positions and velocities, one per DoF.
    pub fn set_state(&mut self, q: &[f64], qd: &[f64]) {
        on_engine!(&mut self.engine, e => e.set_arm_state(ArmId::ROBOT, q, qd));
    }

    /// Sets the joint positions and velocities of `arm`: see [`Engine::set_arm_state`].
    pub fn set_arm_state(&mut self, arm: ArmId, q: &[f64], qd: &[f64]) {
        on_engine!(&mut self.engine, e => e.set_arm_state(arm, q, qd));
    }

    /// Number of arms (the robot first).
    pub fn n_arms(&self) -> usize {
        on_engine!(&self.engine, e => e.n_arms())
    }

    /// Joint coordinate of the robot's DoF `i`: rad (revolute) or m (prismatic).
    pub fn q(&self, i: usize) -> f64 {
        on_engine!(&self.engine, e => e.arm_q(ArmId::ROBOT, i))
    }

    /// Joint velocity of the robot's DoF `i`: rad/s or m/s.
    pub fn qd(&self, i: usize) -> f64 {
        on_engine!(&self.engine, e => e.arm_qd(ArmId::ROBOT, i))
    }

    /// Joint coordinate of DoF `i` of `arm`.
    pub fn arm_q(&self, arm: ArmId, i: usize) -> f64 {
        on_engine!(&self.engine, e => e.arm_q(arm, i))
    }

    /// Joint velocity of DoF `i` of `arm`.
    pub fn arm_qd(&self, arm: ArmId, i: usize) -> f64 {
        on_engine!(&self.engine, e => e.arm_qd(arm, i))
    }

    /// The end stops of the robot's DoF `i`: see [`Engine::limits`].
    pub fn limits(&self, i: usize) -> Option<[f64; 2]> {
        on_engine!(&self.engine, e => e.limits(i))
    }

    /// See [`Engine::take_stop_penetrations`].
    pub fn take_stop_penetrations(&mut self) -> u64 {
        on_engine!(&mut self.engine, e => e.take_stop_penetrations())
    }

    /// World pose of a robot link (by `LinkId` index).
    pub fn link_pose(&self, link: usize) -> Isometry3<f64> {
        on_engine!(&self.engine, e => e.arm_link_pose(ArmId::ROBOT, link))
    }

    /// World pose of a link of `arm` (by `LinkId` index of its model).
    pub fn arm_link_pose(&self, arm: ArmId, link: usize) -> Isometry3<f64> {
        on_engine!(&self.engine, e => e.arm_link_pose(arm, link))
    }

    /// World frame of a link of `arm`: see [`Engine::arm_link_frame`].
    pub fn arm_link_frame(&self, arm: ArmId, link: usize) -> (Matrix3<f64>, Vector3<f64>) {
        on_engine!(&self.engine, e => e.arm_link_frame(arm, link))
    }

    /// Dry friction on each robot DoF: see [`Engine::set_dry_friction`].
    pub fn set_dry_friction(&mut self, friction: &[f64]) {
        on_engine!(&mut self.engine, e => e.set_dry_friction(friction));
    }

    /// Armature on each robot DoF: see [`Engine::set_armature`].
    pub fn set_armature(&mut self, armature: &[f64]) -> Result<(), PhysicsError> {
        on_engine!(&mut self.engine, e => e.set_armature(armature))
    }

    /// Advances the robot alone by `h` seconds with `loads[i]` acting on DoF `i` (every
    /// other arm gets no load).
    pub fn step(&mut self, h: f64, loads: &[DofLoad]) {
        on_engine!(&mut self.engine, e => e.step_arms(h, &[loads], &[]));
    }

    /// One base substep of the whole world: see [`Engine::step_arms`].
    pub fn step_arms(&mut self, h: f64, loads: &[&[DofLoad]], wrenches: &[LinkWrench]) {
        on_engine!(&mut self.engine, e => e.step_arms(h, loads, wrenches));
    }
}
