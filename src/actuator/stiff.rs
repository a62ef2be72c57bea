//! The stiff (rigid) geared motor: the gearbox output is the joint.
//!
//! # Equations
//! ```text
//! L = 0:  τm = e·(g·KT/R)·(Vin − g·KT·ω2) = e·((g·KT/R)·Vin − Beff·ω2)
//! L > 0:  L·i' = Vin − R·i − g·KT·ω2,   τm = e·g·KT·i
//! (J_link + Jd)·ω2' = τm − bv·ω2 − τf + (everything else on the joint)
//! ```
//! The motor and gearbox inertia Jd is reflected onto the joint (rapier's per-DoF armature)
//! — the comparison the thesis sets the SVA against. Dry drive friction is the joint's dry
//! friction in the multibody (rapier's velocity-level friction row: breakaway τs from rest,
//! τc while sliding), so it sticks without creep. The reported torque is what the actuator
//! exerts on the link: `τ = τm − bv·ω2 − Jd·ω2'` (friction excluded; rapier does not report
//! it).
//!
//! State: the current when L > 0. Sign: positive Vin drives the joint positively.
//!
//! # Closed form (bench load Jl, B2; lossless, no dry friction)
//! ```text
//! ω2/Vin = (g·KT/R) / (s·(Jd + Jl) + Beff + bv + B2)
//! τ/Vin  = (g·KT/R)·(s·Jl + B2) / (s·(Jd + Jl) + Beff + bv + B2)
//! Z(s)   = s·Jd + Beff + bv        (shorted: grows with frequency)
//! ```

use super::motor::{DriveFriction, MotorGearbox, Terminals};
use super::JointLoad;
use nalgebra::Complex;

/// Stiff actuator parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StiffParams {
    /// The motor and gearbox.
    pub drive: MotorGearbox,
    /// Drive friction at the gearbox output (= the joint).
    pub friction: DriveFriction,
}

/// Mutable state: the current and the efficiency regime of the last substep.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StiffState {
    /// Motor current, A.
    pub current_a: f64,
    /// The motor torque at the gearbox output at the end of the last substep, N·m.
    pub motor_torque_nm: f64,
    /// Joint acceleration at the end of the last substep, rad/s² (for the reported torque).
    pub accel_rad_s2: f64,
    /// ω2 at the start of the last substep and that substep's length, s (the history of
    /// the acceleration estimate; substeps differ in length under extrapolation).
    pub omega2_prev: Option<(f64, f64)>,
    /// The efficiency factor of the last substep.
    pub efficiency_factor: f64,
    /// What holds the terminals and the gearbox output (= the joint).
    pub terminals: Terminals,
}

/// The implicit damping that stands for a mechanical brake on a stiff drive, N·m·s/rad: the
/// gearbox output is the joint, so the brake locks the joint. A viscous lock, because the
/// multibody takes an actuator's load as `force − damping·ω2⁺`: at 1e6 N·m·s/rad a joint
/// pushed by 100 N·m creeps at 1e-4 rad/s, and the joint's own inertia (≥ 1e-3 kg·m² on the
/// arms here) is stopped within a substep under backward Euler.
pub const BRAKE_DAMPING_NMS_PER_RAD: f64 = 1e6;

/// What finishing a substep needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StiffPending {
    omega2_old: f64,
    current_p: f64,
    current_q: f64,
    efficiency_factor: f64,
    saturated: Option<f64>,
}

impl StiffParams {
    /// The inertia reflected onto the joint, kg·m².
    pub fn armature_kgm2(&self) -> f64 {
        self.drive.jd_kgm2()
    }

    /// Prepares a substep: the joint load `force − damping·ω2⁺`.
    pub fn prepare(
        &self,
        s: &StiffState,
        vin_v: (f64, f64),
        omega2: f64,
        h: f64,
        theta: f64,
    ) -> (JointLoad, StiffPending) {
        let d = &self.drive;
        let gk = d.gk();
        let bv = self.friction.viscous_nms_per_rad;
        let v_th = (1.0 - theta) * vin_v.0 + theta * vin_v.1;
        let open = s.terminals == Terminals::Open;
        let inductive = d.inductance_h > 0.0 && !open;
        let i_now = if open {
            0.0
        } else if inductive {
            s.current_a
        } else {
            d.quasi_static_current_a(vin_v.0, omega2)
        };
        let e = d.efficiency_factor(gk * i_now * omega2);
        // Open terminals: the current limit's branch at 0 A (no torque, no back-EMF).
        let saturated = match d.current_limit_a {
            _ if open => Some(0.0),
            Some(imax) if !inductive && i_now.abs() > imax => Some(imax.copysign(i_now)),
            _ => None,
        };
        let (mut force, mut damping, ip, iq);
        if inductive {
            // θ-method on L·i' = V − R·i − gk·ω2: i⁺ = ip + iq·ω2⁺.
            let l = d.inductance_h;
            let m = l + theta * h * d.resistance_ohm;
            ip = ((l - (1.0 - theta) * h * d.resistance_ohm) * s.current_a + h * v_th
                - (1.0 - theta) * h * gk * omega2)
                / m;
            iq = -theta * h * gk / m;
            force = e * gk * ((1.0 - theta) * s.current_a + theta * ip);
            damping = -e * gk * theta * iq;
        } else if let Some(isat) = saturated {
            ip = isat;
            iq = 0.0;
            force = e * gk * isat;
            damping = 0.0;
        } else {
            ip = 0.0;
            iq = 0.0;
            force = e
                * (d.torque_per_volt_nm_per_v() * v_th
                    - (1.0 - theta) * d.beff_nms_per_rad() * omega2);
            damping = e * theta * d.beff_nms_per_rad();
        }
        force -= (1.0 - theta) * bv * omega2;
        damping += theta * bv;
        if s.terminals == Terminals::Braked {
            damping += BRAKE_DAMPING_NMS_PER_RAD;
        }
        (
            JointLoad { force, damping },
            StiffPending {
                omega2_old: omega2,
                current_p: ip,
                current_q: iq,
                efficiency_factor: e,
                saturated,
            },
        )
    }

    /// Finishes the substep from the joint speed at its end.
    pub fn finish(
        &self,
        s: &mut StiffState,
        pe: &StiffPending,
        omega2_new: f64,
        vin_end_v: f64,
        h: f64,
    ) {
        let d = &self.drive;
        s.current_a = if s.terminals == Terminals::Open {
            0.0
        } else if d.inductance_h > 0.0 {
            pe.current_p + pe.current_q * omega2_new
        } else if let Some(isat) = pe.saturated {
            isat
        } else {
            d.quasi_static_current_a(vin_end_v, omega2_new)
        };
        s.efficiency_factor = pe.efficiency_factor;
        s.motor_torque_nm = pe.efficiency_factor * d.gk() * s.current_a;
        // The acceleration at the sample time, for the reflected-inertia reaction Jd·ω2':
        // the second-order backward difference (BDF2) once there is history, so the reported
        // torque is not half a step late (which would show as a phase lag of ω·h/2). The
        // variable-step form (the derivative of the parabola through the three points)
        // because the extrapolating stepper runs substeps of several lengths.
        s.accel_rad_s2 = match s.omega2_prev {
            Some((w_pp, h1)) => {
                let h2 = h;
                omega2_new * (2.0 * h2 + h1) / (h2 * (h1 + h2))
                    - pe.omega2_old * (h1 + h2) / (h1 * h2)
                    + w_pp * h2 / (h1 * (h1 + h2))
            }
            None => (omega2_new - pe.omega2_old) / h,
        };
        s.omega2_prev = Some((pe.omega2_old, h));
    }

    /// The torque the actuator exerts on the link, N·m (see the module docs).
    pub fn torque_nm(&self, s: &StiffState, omega2: f64) -> f64 {
        s.motor_torque_nm
            - self.friction.viscous_nms_per_rad * omega2
            - self.drive.jd_kgm2() * s.accel_rad_s2
    }

    /// The joint's dry friction this substep: breakaway from rest, Coulomb while sliding.
    pub fn dry_friction_nm(&self, omega2: f64) -> f64 {
        if omega2.abs() < 1e-9 {
            self.friction.static_nm.max(self.friction.coulomb_nm)
        } else {
            self.friction.coulomb_nm
        }
    }

    /// (ω2/Vin, τ/Vin) on a bench load (module docs).
    pub fn transfer(&self, jl_kgm2: f64, b2: f64, s: Complex<f64>) -> (Complex<f64>, Complex<f64>) {
        let d = &self.drive;
        let den = s * (d.jd_kgm2() + jl_kgm2)
            + d.beff_nms_per_rad()
            + self.friction.viscous_nms_per_rad
            + b2;
        let w2 = d.torque_per_volt_nm_per_v() / den;
        (w2, w2 * (s * jl_kgm2 + b2))
    }

    /// Shorted-motor output impedance Z(s) = s·Jd + Beff + bv.
    pub fn impedance_shorted(&self, s: Complex<f64>) -> Complex<f64> {
        s * self.drive.jd_kgm2() + self.drive.beff_nms_per_rad() + self.friction.viscous_nms_per_rad
    }
}
