//! A speed-dependent damper law B(ω) for the silicone-fluid dampers of the thesis rig.
//!
//! The thesis fits one linear B per damper (Table 3), but its own characterisation shows the
//! torque–speed curve bending down (figure 7; Table 2's B falls from 4 V to 10 V): the
//! fluid shear-thins. [`DamperLaw::PowerLaw`] is τ = B·ω_ref·(|ω|/ω_ref)ⁿ·sgn ω, the power
//! law `svasim identify` fits, normalised so that the catalogued linear B (Table 3) is the
//! secant τ/ω at the reference speed ω_ref. n = 1 is the linear damper of eq. 4.
//!
//! A stepper uses the law through its secant: over a substep the damper is the linear
//! damper `secant(B, ω)` with ω the slip speed at the start of the substep (a frozen
//! coefficient, implicit in the speed). At a steady state the slip does not change, so the
//! frozen secant is the law itself and the steady state is exact.

/// Below this slip speed the power law's secant is held constant, rad/s: for n < 1 the
/// secant grows without bound as ω → 0 (a dry-friction-like law), which a frozen-coefficient
/// step cannot represent. 1 mrad/s is far below every speed of the thesis's experiments.
pub const MIN_SECANT_SPEED_RAD_S: f64 = 1e-3;

/// How a damper's torque depends on its slip speed.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum DamperLaw {
    /// τ = B·ω (thesis eq. 4).
    #[default]
    Linear,
    /// τ = B·ω_ref·(|ω|/ω_ref)ⁿ·sgn ω.
    PowerLaw {
        /// n in (0, 1]: 1 is linear, below 1 the fluid shear-thins.
        exponent: f64,
        /// ω_ref: the speed at which the secant τ/ω equals the catalogued B, rad/s.
        reference_speed_rad_s: f64,
    },
}

impl DamperLaw {
    /// The secant τ/ω at slip speed `omega_rad_s` of a damper catalogued as `b_nms_per_rad`
    /// (N·m·s/rad).
    pub fn secant_nms_per_rad(&self, b_nms_per_rad: f64, omega_rad_s: f64) -> f64 {
        match *self {
            DamperLaw::Linear => b_nms_per_rad,
            DamperLaw::PowerLaw {
                exponent,
                reference_speed_rad_s,
            } => {
                let w = omega_rad_s.abs().max(MIN_SECANT_SPEED_RAD_S);
                b_nms_per_rad * (w / reference_speed_rad_s).powf(exponent - 1.0)
            }
        }
    }

    /// The torque at slip speed `omega_rad_s`, N·m.
    pub fn torque_nm(&self, b_nms_per_rad: f64, omega_rad_s: f64) -> f64 {
        self.secant_nms_per_rad(b_nms_per_rad, omega_rad_s) * omega_rad_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn power_law_is_normalised_at_the_reference_speed_and_thins() {
        let law = DamperLaw::PowerLaw {
            exponent: 0.6,
            reference_speed_rad_s: 2.0,
        };
        let b = 4.73e-3;
        assert!((law.secant_nms_per_rad(b, 2.0) - b).abs() < 1e-18);
        assert!((law.secant_nms_per_rad(b, -2.0) - b).abs() < 1e-18);
        // τ ∝ ωⁿ: doubling the speed multiplies the torque by 2ⁿ.
        let r = law.torque_nm(b, 4.0) / law.torque_nm(b, 2.0);
        assert!((r - 2f64.powf(0.6)).abs() < 1e-12);
        assert!(law.torque_nm(b, -3.0) < 0.0);
        assert_eq!(DamperLaw::Linear.secant_nms_per_rad(b, 17.0), b);
        let linear = DamperLaw::PowerLaw {
            exponent: 1.0,
            reference_speed_rad_s: 2.0,
        };
        assert_eq!(linear.secant_nms_per_rad(b, 0.3), b);
    }
}
