//! Speed and damper-torque estimation from the two encoders.
//!
//! The thesis's proposed future work (section 5): "by characterizing the damper well and
//! measuring the speed on either side, the torque delivered to the load can be calculated
//! and controlled". The torque through the damper is τ = B1·(ω1 − ω2) (eq. 4 / eq. 9), so
//! the estimate needs the slip speed ω1 − ω2 from two angle readings. Differencing
//! quantised encoder angles at 1–2 kHz is very noisy (one count per period is a large
//! speed), so each speed comes from a tracking differentiator: a second-order observer of
//! the angle (an α–β filter) whose two poles sit together at bandwidth ωn. It tracks a
//! constant speed with no steady error (a type-2 loop), which is what a torque estimate
//! must get right, and attenuates encoder noise above ωn.

/// A critically damped α–β tracking filter on an angle: estimates the angle and its rate.
///
/// Per sample with spacing dt: predict x⁻ = x + v·dt, innovation e = θ − x⁻, then
/// x = x⁻ + α·e and v = v + (β/dt)·e. With both poles of the error dynamics at
/// p = exp(−ωn·dt) (characteristic polynomial z² − (2 − α − β)z + (1 − α)),
/// α = 1 − p² and β = (1 − p)². Stable for every dt > 0.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackingDifferentiator {
    omega_n_rad_s: f64,
    angle_rad: f64,
    rate_rad_s: f64,
    started: bool,
}

impl TrackingDifferentiator {
    /// A filter with bandwidth `bandwidth_hz` (ωn = 2π·bandwidth).
    pub fn new(bandwidth_hz: f64) -> Self {
        TrackingDifferentiator {
            omega_n_rad_s: std::f64::consts::TAU * bandwidth_hz,
            angle_rad: 0.0,
            rate_rad_s: 0.0,
            started: false,
        }
    }

    /// Takes the angle `theta_rad` measured `dt_s` after the previous one; returns the
    /// rate estimate, rad/s. The first sample only sets the angle (rate 0).
    pub fn update(&mut self, theta_rad: f64, dt_s: f64) -> f64 {
        if !self.started || dt_s <= 0.0 {
            if !self.started {
                self.angle_rad = theta_rad;
                self.started = true;
            }
            return self.rate_rad_s;
        }
        let p = (-self.omega_n_rad_s * dt_s).exp();
        let alpha = 1.0 - p * p;
        let beta = (1.0 - p) * (1.0 - p);
        let predicted = self.angle_rad + self.rate_rad_s * dt_s;
        let e = theta_rad - predicted;
        self.angle_rad = predicted + alpha * e;
        self.rate_rad_s += beta / dt_s * e;
        self.rate_rad_s
    }

    /// The current rate estimate, rad/s.
    pub fn rate_rad_s(&self) -> f64 {
        self.rate_rad_s
    }
}

/// Speeds and damper torque estimated from one joint's two encoders.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TorqueEstimate {
    /// ω̂1, gearbox output speed, rad/s.
    pub omega1_rad_s: f64,
    /// ω̂2, joint speed, rad/s.
    pub omega2_rad_s: f64,
    /// τ̂ = B1·(ω̂1 − ω̂2), N·m.
    pub tau_nm: f64,
}

/// τ̂ = B1·(ω̂1 − ω̂2) from θ1 and θ2 (thesis eq. 9 with estimated speeds).
///
/// The slip angle θ1 − θ2 is differentiated directly, rather than subtracting two separately
/// filtered speeds, so that the torque estimate has one filter's lag and noise; θ2 is
/// differentiated alone for the joint speed.
#[derive(Debug, Clone, PartialEq)]
pub struct DamperTorqueEstimator {
    b1_nms_per_rad: f64,
    slip: TrackingDifferentiator,
    joint: TrackingDifferentiator,
    last: TorqueEstimate,
}

impl DamperTorqueEstimator {
    /// An estimator for a damper `b1_nms_per_rad` with filter bandwidth `bandwidth_hz`.
    pub fn new(b1_nms_per_rad: f64, bandwidth_hz: f64) -> Self {
        DamperTorqueEstimator {
            b1_nms_per_rad,
            slip: TrackingDifferentiator::new(bandwidth_hz),
            joint: TrackingDifferentiator::new(bandwidth_hz),
            last: TorqueEstimate::default(),
        }
    }

    /// Takes one sample of both encoders, `dt_s` after the previous one.
    pub fn update(&mut self, theta1_rad: f64, theta2_rad: f64, dt_s: f64) -> TorqueEstimate {
        let slip = self.slip.update(theta1_rad - theta2_rad, dt_s);
        let omega2 = self.joint.update(theta2_rad, dt_s);
        self.last = TorqueEstimate {
            omega1_rad_s: omega2 + slip,
            omega2_rad_s: omega2,
            tau_nm: self.b1_nms_per_rad * slip,
        };
        self.last
    }

    /// The latest estimate.
    pub fn last(&self) -> TorqueEstimate {
        self.last
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tracks_a_constant_speed_exactly_and_a_ramp_with_the_type2_lag() {
        let dt = 1e-3;
        let mut f = TrackingDifferentiator::new(30.0);
        for k in 0..2000 {
            f.update(2.5 * k as f64 * dt + 0.3, dt);
        }
        assert!((f.rate_rad_s() - 2.5).abs() < 1e-9, "{}", f.rate_rad_s());
        // Constant acceleration a: the rate lags by a·(2/ωn) for a critically damped
        // type-2 loop (continuous limit); check to 10 %.
        let a = 4.0;
        let mut f = TrackingDifferentiator::new(30.0);
        let mut v = 0.0;
        for k in 0..3000 {
            let t = k as f64 * dt;
            v = f.update(0.5 * a * t * t, dt);
        }
        let lag = a * 2999.0 * dt - v;
        let expected = a * 2.0 / (std::f64::consts::TAU * 30.0);
        assert!(
            (lag / expected - 1.0).abs() < 0.1,
            "lag {lag} vs {expected}"
        );
    }

    #[test]
    fn damper_torque_is_b1_times_slip() {
        let mut e = DamperTorqueEstimator::new(4.73e-3, 40.0);
        let dt = 5e-4;
        let mut est = TorqueEstimate::default();
        for k in 0..4000 {
            let t = k as f64 * dt;
            est = e.update(3.0 * t, 1.2 * t, dt);
        }
        assert!((est.tau_nm - 4.73e-3 * 1.8).abs() < 1e-12);
        assert!((est.omega1_rad_s - 3.0).abs() < 1e-9);
        assert!((est.omega2_rad_s - 1.2).abs() < 1e-9);
    }
}
