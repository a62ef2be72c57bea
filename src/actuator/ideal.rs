//! The ideal torque source: the commanded torque and nothing else — no inertia, no
//! back-EMF, no friction. It is the unreachable reference: Z(s) = 0.
//!
//! The scenario commands voltages, so for a like-for-like comparison the ideal source
//! delivers the torque the same drive would give at stall for that voltage:
//! `τ = (g·KT/R)·Vin` (after the supply limit).

use super::motor::MotorGearbox;
use nalgebra::Complex;

/// Ideal torque source parameters: the drive only sets the volts-to-torque gain.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IdealParams {
    /// The drive whose stall gain g·KT/R maps Vin to torque.
    pub drive: MotorGearbox,
}

impl IdealParams {
    /// Torque for the (limited) voltage, N·m.
    pub fn torque_nm(&self, vin_v: f64) -> f64 {
        self.drive.torque_per_volt_nm_per_v() * vin_v
    }

    /// (ω2/Vin, τ/Vin) on a bench load (Jl, B2).
    pub fn transfer(&self, jl_kgm2: f64, b2: f64, s: Complex<f64>) -> (Complex<f64>, Complex<f64>) {
        let kv = self.drive.torque_per_volt_nm_per_v();
        (
            Complex::new(kv, 0.0) / (s * jl_kgm2 + b2),
            Complex::new(kv, 0.0),
        )
    }

    /// Z(s) = 0.
    pub fn impedance_shorted(&self, _s: Complex<f64>) -> Complex<f64> {
        Complex::new(0.0, 0.0)
    }
}
