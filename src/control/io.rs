//! What a controller reads from the drive and writes to it, whatever the drive is
//! (simulation, mock, replay, UDP): the measurement of every joint and the motor command.

/// What one joint's sensors reported in one sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointMeasurement {
    /// θ1: gearbox output (damper casing) encoder angle, rad.
    pub theta1_rad: f64,
    /// θ2: joint (damper rotor, load) encoder angle, rad.
    pub theta2_rad: f64,
    /// Torque-gage reading after its calibration, N·m, if the joint has one.
    pub gage_nm: Option<f64>,
    /// Motor current, A, if the drive measures it.
    pub current_a: Option<f64>,
    /// The terminal voltage the drive reports applying, V, if it reports it.
    pub applied_vin_v: Option<f64>,
}

impl JointMeasurement {
    /// A sample with only the two encoder angles.
    pub fn encoders(theta1_rad: f64, theta2_rad: f64) -> Self {
        JointMeasurement {
            theta1_rad,
            theta2_rad,
            gage_nm: None,
            current_a: None,
            applied_vin_v: None,
        }
    }
}

/// One sample of every joint, as `read` returns it.
#[derive(Debug, Clone, PartialEq)]
pub struct Measurement {
    /// When the sample was taken, on the drive's clock, s.
    pub t_s: f64,
    /// The drive's sample counter (increases by one per sample it takes).
    pub seq: u64,
    /// Whether this sample is new since the previous `read`. A drive that has nothing new
    /// repeats its last sample with `fresh = false`; the watchdog counts those.
    pub fresh: bool,
    /// Per joint, in the scenario's joint order.
    pub joints: Vec<JointMeasurement>,
}

/// A command to one joint's motor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum JointCommand {
    /// Terminal voltage, V. `Voltage(0.0)` is the safe state: terminals shorted.
    Voltage(f64),
    /// Motor current through a current amplifier, A.
    Current(f64),
}

impl JointCommand {
    /// The safe state: motor terminals shorted, so the patient feels only the damper
    /// (thesis eq. 21).
    pub const SAFE: JointCommand = JointCommand::Voltage(0.0);

    /// The commanded value (V or A).
    pub fn value(&self) -> f64 {
        match *self {
            JointCommand::Voltage(v) | JointCommand::Current(v) => v,
        }
    }

    /// The voltage, if this is a voltage command.
    pub fn voltage_v(&self) -> Option<f64> {
        match *self {
            JointCommand::Voltage(v) => Some(v),
            JointCommand::Current(_) => None,
        }
    }

    /// The current, if this is a current command.
    pub fn current_a(&self) -> Option<f64> {
        match *self {
            JointCommand::Current(a) => Some(a),
            JointCommand::Voltage(_) => None,
        }
    }
}
