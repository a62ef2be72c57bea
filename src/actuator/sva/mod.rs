//! The series viscous actuator (SVA): a geared DC motor whose output drives the joint
//! through the rotary damper B1 (Wiltsie 2010, section 2, eqs. 5–9).
//!
//! # Equations
//! Without inductance (the thesis's model, eq. 6 eliminates the current), state ω1:
//!
//! ```text
//! Jd·dω1/dt = (g·KT/R)·Vin − (B1 + Beff)·ω1 + B1·ω2        (eq. 7)
//! τ         = B1·(ω1 − ω2)   on the joint                   (eq. 9)
//! ```
//!
//! and the joint (the load, eq. 5 on the bench rig) is whatever the multibody is, with τ
//! added. With a terminal inductance, drive friction, a current limit or a gearbox
//! efficiency below one, the rotor follows [`crate::actuator::motor`]'s equations, which
//! reduce to eq. 7 without them. θ1 (gearbox output angle) integrates ω1 for logging and for
//! encoder-style drivers. Jd = Jg + g²·Jm sits in this state only; it is never added to the
//! joint as armature.
//!
//! # Integration
//! Over a substep h the rotor ODE is integrated by the θ-method with ω2 entering at both
//! ends: `x⁺ = p + q·ω2⁺`. The damper torque averaged the same way is
//! `force − damping·ω2⁺`, which the multibody solves implicitly
//! ([`crate::actuator::JointLoad`]). The pair is therefore the θ-method on the whole coupled
//! system: stable for any B1·h/J, second order with θ = 1/2 on the bench rig.
//!
//! Sign convention: positive Vin drives ω1 positive; τ > 0 accelerates the joint positively.

pub mod analytic;
pub mod law;
mod params;

pub use params::{BenchLoad, DriveFriction, MotorGearbox, SvaParams};

use super::motor::SeriesElement;

impl SvaParams {
    /// The series element: the damper B1.
    pub fn series(&self) -> SeriesElement {
        SeriesElement::Damper {
            b1: self.b1_nms_per_rad,
        }
    }

    /// What takes this SVA's rotor out of one linear ODE (eq. 7), if anything: its
    /// drive's [`MotorGearbox::nonlinearity`], or dry drive friction (stick and slip).
    pub fn nonlinearity(&self) -> Option<&'static str> {
        self.drive
            .nonlinearity()
            .or(self.friction.has_dry().then_some("dry drive friction"))
    }
}
