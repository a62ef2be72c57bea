//! A PI controller with output limits and anti-windup by conditional integration.

/// u = u_ff + kp·e + ∫ki·e dt, clamped to [−u_max, u_max].
///
/// Anti-windup: the integral is not advanced in a step where the output is saturated and
/// the error would drive it further into saturation, so when the error changes sign the
/// output leaves the limit at once instead of first unwinding a stored integral.
#[derive(Debug, Clone, PartialEq)]
pub struct Pi {
    /// Proportional gain (output units per error unit).
    pub kp: f64,
    /// Integral gain (output units per error unit per second).
    pub ki: f64,
    /// Symmetric output limit (> 0).
    pub u_max: f64,
    integral: f64,
    saturated: bool,
}

impl Pi {
    /// A controller with zero integral.
    pub fn new(kp: f64, ki: f64, u_max: f64) -> Self {
        Pi {
            kp,
            ki,
            u_max,
            integral: 0.0,
            saturated: false,
        }
    }

    /// One step: error `e`, feedforward `u_ff`, step `dt_s`; returns the limited output.
    pub fn update(&mut self, e: f64, u_ff: f64, dt_s: f64) -> f64 {
        let candidate = self.integral + self.ki * e * dt_s.max(0.0);
        let u = u_ff + self.kp * e + candidate;
        let winding_up = (u > self.u_max && e > 0.0) || (u < -self.u_max && e < 0.0);
        if !winding_up {
            self.integral = candidate;
        }
        let u = u_ff + self.kp * e + self.integral;
        self.saturated = u.abs() > self.u_max;
        u.clamp(-self.u_max, self.u_max)
    }

    /// The stored integral (output units).
    pub fn integral(&self) -> f64 {
        self.integral
    }

    /// Whether the last output was limited.
    pub fn saturated(&self) -> bool {
        self.saturated
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn output_leaves_saturation_as_soon_as_the_error_reverses() {
        // A long saturation with a large positive error, then the error flips sign.
        let mut pi = Pi::new(1.0, 100.0, 5.0);
        for _ in 0..10_000 {
            assert_eq!(pi.update(10.0, 0.0, 1e-3), 5.0);
        }
        // Without anti-windup the integral would be 100·10·10 = 1e4 and the output would
        // stay at +5 for ~10 s more; here one step of a negative error is enough.
        let u = pi.update(-1.0, 0.0, 1e-3);
        assert!(u < 5.0, "{u}");
        assert!(pi.integral() <= 5.0 + 1e-12, "{}", pi.integral());
    }

    #[test]
    fn integral_removes_a_constant_offset() {
        // Plant y = u − 2 (a constant disturbance), reference 1: the integral settles at 3.
        let mut pi = Pi::new(0.5, 20.0, 10.0);
        let mut y = 0.0;
        for _ in 0..5000 {
            let u = pi.update(1.0 - y, 0.0, 1e-3);
            y = u - 2.0;
        }
        assert!((y - 1.0).abs() < 1e-9, "{y}");
    }
}
