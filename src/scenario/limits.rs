//! The limits a scenario states: what the verdict (patient safety), the task check and the
//! hardware safety layer judge a run against. Plain values, resolved and validated by the
//! scenario; the modules that apply them ([`crate::analysis::metrics`], [`crate::sim::task`],
//! [`crate::hw::safety`]) re-export them.

/// Limits of one cuff.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CuffLimits {
    /// Quasi-static force limit, N (transient: 2×).
    pub force_limit_n: f64,
    /// Quasi-static pressure limit, N/cm² (transient: 2×).
    pub pressure_limit_n_per_cm2: f64,
    /// Limit on the peak contact energy |F|²/(2k), J.
    pub contact_energy_limit_j: f64,
}

/// The safety limits of a scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct SafetyLimits {
    /// Patient joint speed limit, rad/s.
    pub joint_speed_limit_rad_s: f64,
    /// Tolerated excursion past the range of motion, rad.
    pub rom_tolerance_rad: f64,
    /// Interaction torque limit, N·m (none by default).
    pub interaction_torque_limit_nm: Option<f64>,
    /// Duration above the quasi-static limit that counts as a violation, s.
    pub quasi_static_after_s: f64,
    /// Per cuff, in scenario order.
    pub cuffs: Vec<CuffLimits>,
}

impl Default for SafetyLimits {
    fn default() -> Self {
        SafetyLimits {
            joint_speed_limit_rad_s: 270f64.to_radians(),
            rom_tolerance_rad: 5f64.to_radians(),
            interaction_torque_limit_nm: None,
            quasi_static_after_s: 0.5,
            cuffs: Vec::new(),
        }
    }
}

/// The `[task]` thresholds, resolved.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaskLimits {
    /// Largest tolerated |q_ref − q| inside the window, rad.
    pub tracking_error_limit_rad: f64,
    /// Largest tolerated fraction of the window at the supply or current limit (0–1).
    pub saturation_limit_fraction: f64,
    /// The window the task is judged over, s (`None`: the whole run).
    pub window_s: Option<[f64; 2]>,
}

impl Default for TaskLimits {
    fn default() -> Self {
        TaskLimits {
            tracking_error_limit_rad: 5f64.to_radians(),
            saturation_limit_fraction: 0.05,
            window_s: None,
        }
    }
}

/// The limits of one joint; `None` is no limit.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JointLimits {
    /// |Vin| command limit (clamped), V.
    pub max_voltage_v: Option<f64>,
    /// |current| command limit (clamped) and measured limit (trips), A.
    pub max_current_a: Option<f64>,
    /// Allowed measured joint position θ2 [lower, upper], rad.
    pub position_rad: Option<(f64, f64)>,
    /// |ω̂2| limit on the estimated joint speed, rad/s.
    pub max_speed_rad_s: Option<f64>,
    /// |τ̂| limit on the estimated damper torque, N·m (needs `b1_nms_per_rad`).
    pub max_torque_nm: Option<f64>,
    /// B1 for the torque estimate, N·m·s/rad (`None`: no torque check on this joint).
    pub b1_nms_per_rad: Option<f64>,
}
