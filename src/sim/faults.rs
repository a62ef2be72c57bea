//! What the faults and the protective stop do to a run's command path now, per joint: the
//! terminal voltage imposed instead of the controller's, the encoder readings frozen, the
//! factor on the controller's gains, and the latched stop. Plain data that
//! [`crate::sim::state::SimState`] consults; [`crate::sim::protection`] changes it between
//! control periods. (What holds the motor terminals, open or braked, is in the actuator
//! state: [`crate::actuator::motor::Terminals`].)

/// The command-path effects on one joint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointFaults {
    /// The terminal voltage applied instead of the controller's command, before the
    /// supply limit, V (a runaway: ± the supply; a power loss or a brake: 0 V).
    pub vin_v: Option<f64>,
    /// (θ1, θ2) as the encoders read them, frozen when an encoder loss fired, rad.
    pub encoders_rad: Option<(f64, f64)>,
    /// The factor on the controller's gains on this joint (1: nominal).
    pub gain: f64,
}

impl Default for JointFaults {
    fn default() -> Self {
        JointFaults {
            vin_v: None,
            encoders_rad: None,
            gain: 1.0,
        }
    }
}

/// The command-path effects on every joint of a run.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CommandFaults {
    /// Per scenario joint.
    pub joints: Vec<JointFaults>,
    /// The protective stop is latched: every motor's terminals are shorted (0 V), whatever
    /// a fault or the controller would apply.
    pub stopped: bool,
}

impl CommandFaults {
    /// No fault on any of `n` joints.
    pub fn new(n: usize) -> Self {
        CommandFaults {
            joints: vec![JointFaults::default(); n],
            stopped: false,
        }
    }

    /// The terminal voltage joint `j` gets when `commanded_v` is commanded, V.
    pub fn vin(&self, j: usize, commanded_v: f64) -> f64 {
        if self.stopped {
            return 0.0;
        }
        self.joints
            .get(j)
            .and_then(|f| f.vin_v)
            .unwrap_or(commanded_v)
    }
}
