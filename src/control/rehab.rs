//! Robot controllers: they see only what a real robot measures (its joint angles and
//! speeds, and each actuator's own encoder ω1) and produce motor voltages.
//!
//! Every law computes a desired joint torque τ_d; the actuator turns it into a voltage
//! from its own model ([`crate::actuator::ActuatorModel::voltage_for_torque`]: the voltage
//! at which that actuator puts τ_d on its joint in steady state — τ_d/(g·KT/R) for the
//! ideal source, the stall voltage plus the back-EMF of the motor-side speed and the
//! viscous drive friction for the geared ones), then the supply limit. So the laws are
//! actuator-agnostic. Laws (e = q_ref(t) − q, ė = q̇_ref(t) − q̇):
//! - `zero`: V = 0 (terminals shorted): the drive as built, back-EMF damping included;
//! - `zero_torque`: τ_d = 0: the usual transparency mode; the joint feels the actuator
//!   without its motor's damping (0 for the ideal source);
//! - `impedance` and `passive_rom`: τ_d = K·e + D·ė (passive range of motion is the same law
//!   tracking a slow reference);
//! - `assist_as_needed`: τ_d = K·(|e| − w)⁺·sign(e) + D·ė when |e| > w, else 0: the robot
//!   only helps when the patient's tracking error leaves the band w.
//!
//! The controller runs once per `integration.dt_s` (zero-order hold over the substeps).

use crate::signal::profile::Profile;

/// The law.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ControlLaw {
    /// V = 0.
    Zero,
    /// τ_d = 0 (the actuator's motor damping compensated).
    ZeroTorque,
    /// Joint impedance about a reference.
    Impedance,
    /// Joint impedance along a slow range-of-motion reference.
    PassiveRom,
    /// Impedance outside an error band only.
    AssistAsNeeded,
}

impl ControlLaw {
    /// The scenario spelling.
    pub fn name(self) -> &'static str {
        match self {
            ControlLaw::Zero => "zero",
            ControlLaw::ZeroTorque => "zero_torque",
            ControlLaw::Impedance => "impedance",
            ControlLaw::PassiveRom => "passive_rom",
            ControlLaw::AssistAsNeeded => "assist_as_needed",
        }
    }

    /// The law with this name.
    pub fn from_name(s: &str) -> Option<Self> {
        [
            ControlLaw::Zero,
            ControlLaw::ZeroTorque,
            ControlLaw::Impedance,
            ControlLaw::PassiveRom,
            ControlLaw::AssistAsNeeded,
        ]
        .into_iter()
        .find(|l| l.name() == s)
    }
}

/// Gains and reference of one robot joint.
#[derive(Debug, Clone, PartialEq)]
pub struct JointGains {
    /// K, N·m/rad.
    pub stiffness_nm_per_rad: f64,
    /// D, N·m·s/rad.
    pub damping_nms_per_rad: f64,
    /// q_ref(t), rad.
    pub reference_rad: Profile,
    /// w, rad (assist-as-needed only).
    pub band_rad: f64,
}

/// A controller (immutable).
#[derive(Debug, Clone, PartialEq)]
pub struct Controller {
    /// The law.
    pub law: ControlLaw,
    /// Per robot joint (scenario joint order); `None`: V = 0 on that joint.
    pub joints: Vec<Option<JointGains>>,
}

/// What the controller reads from one joint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointReading {
    /// Joint angle, rad.
    pub q_rad: f64,
    /// Joint speed, rad/s.
    pub qd_rad_s: f64,
    /// The actuator's gearbox-output speed ω1 (encoder), rad/s.
    pub omega1_rad_s: f64,
}

impl Controller {
    /// The desired joint torque of joint `j` at `t`, N·m.
    pub fn desired_torque(&self, j: usize, t: f64, m: &JointReading) -> f64 {
        let Some(g) = self.joints.get(j).and_then(|g| g.as_ref()) else {
            // A joint without gains gets no torque (zero_torque still compensates).
            return 0.0;
        };
        let r = g.reference_rad.value(t);
        // The reference speed by a central difference (profiles have no derivative API).
        let h = 1e-4;
        let rd = (g.reference_rad.value(t + h) - g.reference_rad.value(t - h)) / (2.0 * h);
        let e = r - m.q_rad;
        let ed = rd - m.qd_rad_s;
        match self.law {
            ControlLaw::Zero | ControlLaw::ZeroTorque => 0.0,
            ControlLaw::Impedance | ControlLaw::PassiveRom => {
                g.stiffness_nm_per_rad * e + g.damping_nms_per_rad * ed
            }
            ControlLaw::AssistAsNeeded => {
                if e.abs() > g.band_rad {
                    g.stiffness_nm_per_rad * (e.abs() - g.band_rad) * e.signum()
                        + g.damping_nms_per_rad * ed
                } else {
                    0.0
                }
            }
        }
    }
}
