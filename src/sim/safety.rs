//! The safety layer's limit checks on what a drive measures: one copy, used by the drivers'
//! layer ([`crate::hw::safety`]) and by the run loop's protective stop
//! ([`crate::sim::protection`]).
//!
//! Per joint, on each fresh measurement: the measured joint position θ2 against its range,
//! the estimated joint speed |ω̂2| (the encoder differentiator), the estimated damper
//! torque |τ̂| = B1·|ω̂1 − ω̂2| (when B1 is known) and the measured motor current against
//! their limits, and a non-finite encoder reading. Only measured quantities enter: a frozen
//! encoder reads a constant, so its speed and torque estimates decay to zero and its
//! position stays in range.

use crate::control::io::Measurement;
use crate::scenario::limits::JointLimits;
use crate::signal::estimator::DamperTorqueEstimator;

/// A limit a measurement crossed.
#[derive(Debug, Clone, PartialEq)]
pub struct LimitViolation {
    /// The joint, in measurement order.
    pub joint: usize,
    /// Which check: `position`, `speed`, `damper_torque`, `current` or `encoder`.
    pub check: &'static str,
    /// The measured or estimated value (rad, rad/s, N·m or A; NaN for `encoder`).
    pub value: f64,
    /// The limit it crossed (for `position`, the bound crossed).
    pub limit: f64,
    /// One line with the numbers.
    pub reason: String,
}

/// The per-joint checks with their estimators.
#[derive(Debug, Clone)]
pub struct LimitChecks {
    limits: Vec<JointLimits>,
    estimators: Vec<DamperTorqueEstimator>,
}

impl LimitChecks {
    /// The checks of `limits` (one per joint), their estimators at `bandwidth_hz`.
    pub fn new(limits: &[JointLimits], bandwidth_hz: f64) -> Self {
        let estimators = limits
            .iter()
            .map(|l| DamperTorqueEstimator::new(l.b1_nms_per_rad.unwrap_or(0.0), bandwidth_hz))
            .collect();
        LimitChecks {
            limits: limits.to_vec(),
            estimators,
        }
    }

    /// Updates every joint's estimator with the fresh measurement `m`, taken `dt_s` after
    /// the previous one (0 for the first), and returns the first joint's violation (of a
    /// joint's checks, the last in the order of the module docs), if any.
    pub fn check(&mut self, m: &Measurement, dt_s: f64) -> Option<LimitViolation> {
        let mut first = None;
        for j in 0..m.joints.len().min(self.limits.len()) {
            let lim = self.limits[j];
            let jm = m.joints[j];
            let est = self.estimators[j].update(jm.theta1_rad, jm.theta2_rad, dt_s);
            let mut violation = None;
            let mut found = |check, value, limit, reason| {
                violation = Some(LimitViolation {
                    joint: j,
                    check,
                    value,
                    limit,
                    reason,
                })
            };
            if let Some((lo, hi)) = lim.position_rad {
                if jm.theta2_rad < lo || jm.theta2_rad > hi {
                    found(
                        "position",
                        jm.theta2_rad,
                        if jm.theta2_rad < lo { lo } else { hi },
                        format!("position {:.6} rad outside [{lo}, {hi}] rad", jm.theta2_rad),
                    );
                }
            }
            if let Some(max) = lim.max_speed_rad_s {
                if est.omega2_rad_s.abs() > max {
                    found(
                        "speed",
                        est.omega2_rad_s,
                        max,
                        format!(
                            "speed {:.4} rad/s beyond the limit {max} rad/s",
                            est.omega2_rad_s
                        ),
                    );
                }
            }
            if let (Some(max), Some(_)) = (lim.max_torque_nm, lim.b1_nms_per_rad) {
                if est.tau_nm.abs() > max {
                    found(
                        "damper_torque",
                        est.tau_nm,
                        max,
                        format!(
                            "estimated damper torque {:.6} N·m beyond the limit {max} N·m",
                            est.tau_nm
                        ),
                    );
                }
            }
            if let (Some(max), Some(i)) = (lim.max_current_a, jm.current_a) {
                if i.abs() > max {
                    found(
                        "current",
                        i,
                        max,
                        format!("measured current {i:.4} A beyond the limit {max} A"),
                    );
                }
            }
            if !(jm.theta1_rad.is_finite() && jm.theta2_rad.is_finite()) {
                found(
                    "encoder",
                    f64::NAN,
                    f64::NAN,
                    "non-finite encoder reading".into(),
                );
            }
            if first.is_none() {
                first = violation;
            }
        }
        first
    }
}
