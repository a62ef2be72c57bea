//! The series viscous actuator (SVA): a geared DC motor whose output drives the joint
//! through the rotary damper B1 (Wiltsie 2010, section 2; `shared/reference/sva-model.md`).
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
//! added. With a terminal inductance L > 0 the current i becomes a state:
//! `L·di/dt = Vin − R·i − g·KT·ω1`, `Jd·dω1/dt = g·KT·i − B1·(ω1 − ω2)`.
//! θ1 (gearbox output angle) integrates ω1 for logging and for encoder-style drivers.
//!
//! Jd = Jg + g²·Jm sits in this state only; it is never added to the joint as armature.
//!
//! # Integration
//! Over a substep h the linear actuator ODE `ẋ = A·x + b·Vin + e·ω2` is integrated by the
//! θ-method with ω2 entering at both ends: `x⁺ = p + q·ω2⁺`. The damper torque averaged the
//! same way is `force − damping·ω2⁺`, which the multibody solves implicitly
//! ([`crate::actuator::JointLoad`]). The pair is therefore the θ-method on the whole coupled
//! system: stable for any B1·h/J, second order with θ = 1/2 on the bench rig.
//!
//! Sign convention: positive Vin drives ω1 positive; τ > 0 accelerates the joint positively.

pub mod analytic;
mod params;

pub use params::{BenchLoad, MotorGearbox, SvaParams};

use super::JointLoad;

/// The mutable SVA state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SvaState {
    /// ω1: gearbox output (damper casing) speed, rad/s.
    pub omega1_rad_s: f64,
    /// θ1: gearbox output angle, rad.
    pub theta1_rad: f64,
    /// Motor current, A (a state when L > 0, else the quasi-static value).
    pub current_a: f64,
}

impl SvaState {
    /// A state with the given ω1 and θ1 and no current.
    pub fn at_rest_current(_p: &SvaParams, omega1_rad_s: f64, theta1_rad: f64) -> Self {
        SvaState {
            omega1_rad_s,
            theta1_rad,
            current_a: 0.0,
        }
    }
}

/// The affine response of the actuator state to the joint speed at the end of a substep:
/// `ω1⁺ = omega1_p + omega1_q·ω2⁺`, and likewise the current when it is a state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SvaPending {
    omega1_p: f64,
    omega1_q: f64,
    current_p: f64,
    current_q: f64,
    omega1_old: f64,
}

/// Prepares one substep of length `h` with the θ-weighted terminal voltage `vin_v`
/// (already limited by the supply) and the joint speed `omega2` at its start.
pub fn prepare(
    p: &SvaParams,
    s: &SvaState,
    vin_v: f64,
    omega2: f64,
    h: f64,
    theta: f64,
) -> (JointLoad, SvaPending) {
    let d = &p.drive;
    let jd = d.jd_kgm2();
    let b1 = p.b1_nms_per_rad;
    let gk = d.gear_ratio * d.torque_constant_nm_per_a;
    let (w1p, w1q, ip, iq);
    if d.inductance_h > 0.0 {
        // x = [i, ω1]; A = [[−R/L, −gKT/L], [gKT/Jd, −B1/Jd]]; b = [1/L, 0]; e = [0, B1/Jd].
        let l = d.inductance_h;
        let a = nalgebra::Matrix2::new(-d.resistance_ohm / l, -gk / l, gk / jd, -b1 / jd);
        let x = nalgebra::Vector2::new(s.current_a, s.omega1_rad_s);
        let bv = nalgebra::Vector2::new(1.0 / l, 0.0);
        let e = nalgebra::Vector2::new(0.0, b1 / jd);
        let id = nalgebra::Matrix2::identity();
        let m = id - a * (theta * h);
        // M = I − θhA is invertible for θ > 0, h > 0 and a passive drive (A is Hurwitz).
        let minv = m.try_inverse().unwrap_or(id);
        let rhs = (id + a * ((1.0 - theta) * h)) * x
            + bv * (h * vin_v)
            + e * (h * (1.0 - theta) * omega2);
        let xp = minv * rhs;
        let xq = minv * e * (h * theta);
        ip = xp[0];
        iq = xq[0];
        w1p = xp[1];
        w1q = xq[1];
    } else {
        let a = -(b1 + d.beff_nms_per_rad()) / jd;
        let bv = d.torque_per_volt_nm_per_v() / jd;
        let e = b1 / jd;
        let m = 1.0 - theta * h * a;
        w1p = ((1.0 + (1.0 - theta) * h * a) * s.omega1_rad_s
            + h * bv * vin_v
            + h * (1.0 - theta) * e * omega2)
            / m;
        w1q = h * theta * e / m;
        ip = 0.0;
        iq = 0.0;
    }
    // τ̄ = B1·[(1−θ)(ω1 − ω2) + θ(ω1⁺ − ω2⁺)] with ω1⁺ = p + q·ω2⁺.
    let load = JointLoad {
        force: b1 * ((1.0 - theta) * (s.omega1_rad_s - omega2) + theta * w1p),
        damping: b1 * theta * (1.0 - w1q),
    };
    (
        load,
        SvaPending {
            omega1_p: w1p,
            omega1_q: w1q,
            current_p: ip,
            current_q: iq,
            omega1_old: s.omega1_rad_s,
        },
    )
}

/// Finishes the substep from the joint speed `omega2_new` at its end; `vin_end_v` is the
/// limited voltage at the end of the substep (for the quasi-static current).
pub fn finish(
    p: &SvaParams,
    s: &mut SvaState,
    pe: &SvaPending,
    omega2_new: f64,
    vin_end_v: f64,
    h: f64,
    theta: f64,
) {
    let w1 = pe.omega1_p + pe.omega1_q * omega2_new;
    s.theta1_rad += h * ((1.0 - theta) * pe.omega1_old + theta * w1);
    s.omega1_rad_s = w1;
    let d = &p.drive;
    s.current_a = if d.inductance_h > 0.0 {
        pe.current_p + pe.current_q * omega2_new
    } else {
        (vin_end_v - d.gear_ratio * d.torque_constant_nm_per_a * w1) / d.resistance_ohm
    };
}
