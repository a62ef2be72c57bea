//! The series elastic actuator (SEA): the geared motor drives the joint through a torsional
//! spring k (with optional parallel damping c) — Pratt & Williamson's design, the usual
//! alternative to the SVA.
//!
//! # Equations
//! Rotor states θ1, ω1 (and i when L > 0) follow [`crate::actuator::motor`] with the series
//! torque `T_series = −k·(θ1 − θ2) − c·(ω1 − ω2)`; the joint gets
//! `τ = k·(θ1 − θ2) + c·(ω1 − ω2)`. θ2⁺ = θ2 + h·ω2⁺ (the multibody's position update) keeps
//! the spring torque affine in ω2⁺, so the coupling is implicit like the SVA's.
//!
//! # Closed form (lossless, no dry friction; ke(s) = k/s + c)
//! ```text
//! Z(s) = (k + c·s)·(s·Jd + Beff + bv) / (s²·Jd + s·(Beff + bv + c) + k)     (shorted)
//! ```
//! and the transfer functions from Vin of [`crate::actuator::motor::series_transfer`].
//! Sign: θ1 > θ2 winds the spring to push the joint positively.

use super::motor::{series_impedance, series_transfer, DriveFriction, MotorGearbox, SeriesElement};
use nalgebra::Complex;

/// SEA parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SeaParams {
    /// The motor and gearbox.
    pub drive: MotorGearbox,
    /// k: spring stiffness, N·m/rad.
    pub spring_nm_per_rad: f64,
    /// c: damping in parallel with the spring, N·m·s/rad.
    pub spring_damping_nms_per_rad: f64,
    /// Friction at the gearbox output.
    pub friction: DriveFriction,
}

impl SeaParams {
    /// The series element.
    pub fn series(&self) -> SeriesElement {
        SeriesElement::Spring {
            k: self.spring_nm_per_rad,
            c: self.spring_damping_nms_per_rad,
        }
    }

    fn ke(&self, s: Complex<f64>) -> Complex<f64> {
        Complex::new(self.spring_nm_per_rad, 0.0) / s + self.spring_damping_nms_per_rad
    }

    /// (ω2/Vin, τ/Vin) on a bench load (Jl, B2).
    pub fn transfer(&self, jl_kgm2: f64, b2: f64, s: Complex<f64>) -> (Complex<f64>, Complex<f64>) {
        let (_, w2, tau) = series_transfer(
            &self.drive,
            self.friction.viscous_nms_per_rad,
            self.ke(s),
            jl_kgm2,
            b2,
            s,
        );
        (w2, tau)
    }

    /// Shorted-motor output impedance (module docs).
    pub fn impedance_shorted(&self, s: Complex<f64>) -> Complex<f64> {
        series_impedance(
            &self.drive,
            self.friction.viscous_nms_per_rad,
            self.ke(s),
            s,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn impedance_is_the_textbook_form() {
        let p = SeaParams {
            drive: crate::actuator::thesis::drive(),
            spring_nm_per_rad: 0.8,
            spring_damping_nms_per_rad: 0.0,
            friction: DriveFriction::NONE,
        };
        let (jd, beff, k) = (p.drive.jd_kgm2(), p.drive.beff_nms_per_rad(), 0.8);
        for w in [0.3, 3.0, 30.0, 300.0] {
            let s = Complex::new(0.0, w);
            let textbook = k * (s * jd + beff) / (s * s * jd + s * beff + k);
            assert!((p.impedance_shorted(s) - textbook).norm() < 1e-12 * textbook.norm());
        }
    }
}
