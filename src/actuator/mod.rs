//! Actuator models: what drives each joint.
//!
//! Each actuator is an immutable parameter set ([`ActuatorModel`]) and a mutable state
//! ([`ActuatorState`]) that a step advances. An actuator meets the multibody through one
//! affine law per substep, [`JointLoad`]: the torque it puts on its joint is
//! `force − damping·ω2⁺`, where ω2⁺ is the joint speed at the end of the substep. The
//! multibody solves ω2⁺ with that damping implicit, and the actuator then finishes its own
//! state from the ω2⁺ it got, so actuator and link are advanced as one implicit system.

pub mod sva;

use sva::{SvaParams, SvaPending, SvaState};

/// How the actuator–joint coupling (and the joint's own viscous damping) is integrated over
/// a substep: the θ-method on the linear coupling terms.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CouplingScheme {
    /// θ = 1/2 (Crank–Nicolson): second order, A-stable. A very stiff coupling
    /// (B1·h/J ≫ 1) is damped slowly from step to step, but stays bounded.
    #[default]
    Trapezoidal,
    /// θ = 1: first order, L-stable: stiff modes are removed in one step.
    BackwardEuler,
}

impl CouplingScheme {
    /// The θ of the θ-method.
    pub fn theta(self) -> f64 {
        match self {
            CouplingScheme::Trapezoidal => 0.5,
            CouplingScheme::BackwardEuler => 1.0,
        }
    }

    /// The scheme's order of accuracy in h for a linear coupling.
    pub fn order(self) -> u32 {
        match self {
            CouplingScheme::Trapezoidal => 2,
            CouplingScheme::BackwardEuler => 1,
        }
    }
}

/// The torque an actuator puts on its joint over the next substep,
/// `τ = force − damping·ω2⁺` (N·m, N·m·s/rad; or N, N·s/m on a prismatic joint).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct JointLoad {
    /// Explicit part, N·m.
    pub force: f64,
    /// Implicit viscous coefficient, N·m·s/rad (≥ 0).
    pub damping: f64,
}

/// The actuator on one joint (immutable parameters).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ActuatorModel {
    /// No actuator: the joint is passive.
    None,
    /// A series viscous actuator (thesis eqs. 5–8).
    Sva(SvaParams),
}

impl ActuatorModel {
    /// A short name for tables and logs.
    pub fn kind_name(&self) -> &'static str {
        match self {
            ActuatorModel::None => "none",
            ActuatorModel::Sva(_) => "sva",
        }
    }
}

/// The mutable state of one actuator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ActuatorState {
    /// A passive joint has no state.
    None,
    /// SVA state.
    Sva(SvaState),
}

/// What an actuator remembers between preparing a substep and finishing it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Pending {
    /// Nothing to finish.
    None,
    /// SVA affine response.
    Sva(SvaPending),
}

/// Quantities an actuator reports after a substep, for logging and metrics.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ActuatorOutputs {
    /// Motor terminal voltage after the supply limit, V.
    pub vin_v: f64,
    /// Gearbox output (damper casing) speed ω1, rad/s.
    pub omega1_rad_s: f64,
    /// Gearbox output angle θ1, rad.
    pub theta1_rad: f64,
    /// Torque the actuator puts on its joint at the end of the substep, N·m.
    pub tau_nm: f64,
    /// Motor current, A.
    pub current_a: f64,
}

impl ActuatorModel {
    /// The initial state with gearbox output speed `omega1_rad_s` and angle `theta1_rad`.
    pub fn initial_state(&self, omega1_rad_s: f64, theta1_rad: f64) -> ActuatorState {
        match self {
            ActuatorModel::None => ActuatorState::None,
            ActuatorModel::Sva(p) => {
                ActuatorState::Sva(SvaState::at_rest_current(p, omega1_rad_s, theta1_rad))
            }
        }
    }

    /// Prepares a substep of length `h` from the joint speed `omega2` now and the command
    /// `vin_v` (already weighted for the scheme); returns the joint load and what
    /// [`ActuatorModel::finish`] needs.
    pub fn prepare(
        &self,
        state: &ActuatorState,
        vin_v: f64,
        omega2: f64,
        h: f64,
        scheme: CouplingScheme,
    ) -> (JointLoad, Pending) {
        match (self, state) {
            (ActuatorModel::Sva(p), ActuatorState::Sva(s)) => {
                let (load, pending) = sva::prepare(p, s, vin_v, omega2, h, scheme.theta());
                (load, Pending::Sva(pending))
            }
            _ => (JointLoad::default(), Pending::None),
        }
    }

    /// Finishes the substep once the joint speed at its end, `omega2_new`, is known.
    pub fn finish(
        &self,
        state: &mut ActuatorState,
        pending: &Pending,
        omega2_new: f64,
        vin_end_v: f64,
        h: f64,
        scheme: CouplingScheme,
    ) {
        if let (ActuatorModel::Sva(p), ActuatorState::Sva(s), Pending::Sva(pe)) =
            (self, state, pending)
        {
            sva::finish(p, s, pe, omega2_new, vin_end_v, h, scheme.theta());
        }
    }

    /// Reported quantities for the state, with the joint at speed `omega2` and command `vin_v`.
    pub fn outputs(&self, state: &ActuatorState, vin_v: f64, omega2: f64) -> ActuatorOutputs {
        match (self, state) {
            (ActuatorModel::Sva(p), ActuatorState::Sva(s)) => ActuatorOutputs {
                vin_v: p.drive.saturate(vin_v),
                omega1_rad_s: s.omega1_rad_s,
                theta1_rad: s.theta1_rad,
                tau_nm: p.b1_nms_per_rad * (s.omega1_rad_s - omega2),
                current_a: s.current_a,
            },
            _ => ActuatorOutputs::default(),
        }
    }
}
