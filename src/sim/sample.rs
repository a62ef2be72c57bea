//! What a run reports of itself at one instant: one sample per robot joint, per cuff and
//! per patient joint. Plain values; the runner fills them, the monitors, metrics and
//! writers read them.

use nalgebra::Vector3;

/// The per-joint quantities logged at each sample.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct JointSample {
    /// Motor terminal voltage after the supply limit, V.
    pub vin_v: f64,
    /// The voltage the command or controller asked for, before the supply limit, V.
    pub vin_cmd_v: f64,
    /// Whether the drive is at its supply limit (|command| above the supply voltage).
    pub at_supply_limit: bool,
    /// Whether the motor current is at the drive's current limit.
    pub at_current_limit: bool,
    /// Gearbox output speed ω1, rad/s.
    pub omega1_rad_s: f64,
    /// Joint speed ω2, rad/s.
    pub omega2_rad_s: f64,
    /// Actuator torque on the joint, N·m.
    pub tau_nm: f64,
    /// Gearbox output angle θ1, rad.
    pub theta1_rad: f64,
    /// Joint angle θ2, rad.
    pub theta2_rad: f64,
    /// Motor current, A.
    pub current_a: f64,
    /// Dry drive friction torque on the rotor, N·m.
    pub friction_nm: f64,
    /// Torque the environment (backdrive) puts on the joint, N·m.
    pub env_tau_nm: f64,
    /// The environment's speed reference, rad/s (NaN without a speed backdrive).
    pub env_speed_ref_rad_s: f64,
    /// Electrical power into the actuator, W.
    pub electrical_w: f64,
    /// Mechanical power from the actuator into the joint, W.
    pub mechanical_w: f64,
    /// Power dissipated inside the actuator, W.
    pub dissipated_w: f64,
    /// Energy stored in the actuator, J.
    pub stored_j: f64,
}

/// What one cuff does at a sample.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct CuffSample {
    /// Force on the patient segment, N (world; the robot gets the opposite).
    pub force_n: [f64; 3],
    /// Couple on the patient segment, N·m (world).
    pub torque_nm: [f64; 3],
    /// Power the cuff force puts into the patient segment, F·v_p, W.
    pub power_w: f64,
    /// Where the force acts: the patient attachment point now, m (world).
    pub point_m: [f64; 3],
}

impl CuffSample {
    /// |F|, N.
    pub fn force_magnitude_n(&self) -> f64 {
        Vector3::from(self.force_n).norm()
    }
}

/// One patient joint at a sample.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PatientSample {
    /// Angle, rad.
    pub q_rad: f64,
    /// Speed, rad/s.
    pub qd_rad_s: f64,
    /// Torque the cuffs put on this joint (Jᵀ of the cuff wrenches), N·m.
    pub interaction_nm: f64,
    /// Torque of the patient's behaviours (voluntary, reflex, spasm, tremor), N·m.
    pub behaviour_nm: f64,
}
