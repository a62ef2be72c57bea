//! The `[integration]` choices of a scenario, resolved: the stepping method and its error
//! report. [`crate::sim::stepping`] carries them out.

/// The integration method of a run (see [`crate::sim::stepping`] for orders and stability).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Method {
    /// The base substep: the engine's symplectic Euler with the θ-method actuators. Order 1.
    Euler,
    /// Extrapolation of the base over 1, 2, …, `order` substeps. Order `order`.
    Extrapolated {
        /// Number of tableau rows K (2–8), the order of the result.
        order: u32,
    },
    /// Extrapolation with order control and step splitting.
    Adaptive {
        /// Accepted local error per step, rad.
        tolerance_rad: f64,
        /// Most tableau rows tried before the step is split (2–8).
        max_order: u32,
    },
    /// Dormand–Prince 5(4), explicit, on the robot and its SVA rotors written as one ODE:
    /// order 5 for six evaluations a step, for scenarios whose linear terms are not stiff
    /// at the step (checked when the run starts; see [`crate::sim::dopri5`]).
    Dopri5,
}

impl Method {
    /// The name used in scenario files and summaries.
    pub fn name(&self) -> &'static str {
        match self {
            Method::Euler => "euler",
            Method::Extrapolated { .. } => "extrapolated",
            Method::Adaptive { .. } => "adaptive",
            Method::Dopri5 => "dopri5",
        }
    }

    /// The order of accuracy claimed for the arm (the adaptive method's is variable; its
    /// top order is given).
    pub fn order(&self) -> u32 {
        match self {
            Method::Euler => 1,
            Method::Extrapolated { order } => *order,
            Method::Adaptive { max_order, .. } => *max_order,
            Method::Dopri5 => 5,
        }
    }
}

/// The validated `[integration]` choices about stepping and its error report.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stepping {
    /// The method.
    pub method: Method,
    /// Euler runs: estimate the local error on every n-th step (0: never).
    pub estimate_every_n_steps: u32,
    /// The accumulated error estimate past which the summary warns, rad.
    pub warn_error_rad: f64,
}

impl Default for Stepping {
    fn default() -> Self {
        Stepping {
            method: Method::Extrapolated {
                order: DEFAULT_ORDER,
            },
            estimate_every_n_steps: 10,
            warn_error_rad: 1e-3,
        }
    }
}

/// Smallest adaptive tolerance a scenario may ask for, rad: a few ulps of an angle of
/// order π (ulp(π) = 4.4e-16) summed over the tableau's weights; a step's estimate cannot
/// get below its round-off, so a smaller tolerance would split every step to the bottom.
pub const MIN_TOLERANCE_RAD: f64 = 1e-14;

/// The extrapolated method's default order (tableau rows). Five, not four: on the
/// articulated engine a base substep is cheap (ABA, O(n)), and order 5 takes the released
/// 7-link chain (`chain7_release`) at 1 ms from 2.3e-8 rad to 5e-11 rad of the independent
/// reference over 2 s for 15 base substeps a step instead of 10 (`svasim workprec`).
pub const DEFAULT_ORDER: u32 = 5;

/// Most tableau rows any method uses.
pub const MAX_ORDER: u32 = 8;
