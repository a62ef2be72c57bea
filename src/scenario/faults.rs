//! `[[faults]]`: faults injected at a time on one actuated joint, and their validation.
//!
//! Each fault acts from the first control period that starts at or after its `t_s` (the
//! command path changes only between control periods, like a drive's PWM update) and lasts
//! to the end of the run; the kinds and what they do are in `docs/models/faults.md`.

use super::validate::{err, finite};
use super::{JointSetup, ScenarioError};
use crate::actuator::ActuatorModel;
use crate::control::ControllerSpec;
use serde::Deserialize;
use std::path::Path;

/// The kinds of fault, as spelled in a file.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum FaultKindFile {
    /// The terminal voltage driven to the supply limit.
    Runaway,
    /// The joint's encoders freeze.
    EncoderLoss,
    /// The controller's gains on the joint multiplied.
    Gain,
    /// The drive loses power.
    PowerLoss,
    /// The protective stop engages on the joint.
    Brake,
}

/// The terminals after a power loss, as spelled in a file.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum TerminalsFile {
    /// No current can flow.
    Open,
    /// 0 V across the terminals.
    Shorted,
}

/// The brake of a `brake` fault, as spelled in a file.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum BrakeFile {
    /// Motor terminals shorted.
    Shorted,
    /// A mechanical brake locks the gearbox output.
    Mechanical,
}

/// One `[[faults]]` entry as written. One table for all kinds; a key that the kind does
/// not use is an error.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultFile {
    /// `runaway`, `encoder_loss`, `gain`, `power_loss` or `brake`.
    pub kind: FaultKindFile,
    /// The robot joint (with an actuator) it strikes.
    pub joint: String,
    /// When, s (0 ≤ t_s < duration_s).
    pub t_s: f64,
    /// Runaway: the sign of the voltage, 1 or −1 (default 1).
    pub direction: Option<i64>,
    /// Gain: the factor on the controller's gains (finite, ≠ 1; 0 loses the loop, a
    /// negative factor inverts it).
    pub factor: Option<f64>,
    /// Power loss: `open` (default: no current, no back-EMF braking) or `shorted` (0 V).
    pub terminals: Option<TerminalsFile>,
    /// Brake: `shorted` (default: the motor terminals shorted, the drives' safe state) or
    /// `mechanical` (the gearbox output locked).
    pub brake: Option<BrakeFile>,
}

/// What a power loss leaves at the terminals.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PowerLossTerminals {
    /// Open: the current is zero, the motor free-wheels.
    Open,
    /// Shorted: 0 V, the back-EMF brakes the motor.
    Shorted,
}

/// How a `brake` fault stops the joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BrakeKind {
    /// Motor terminals shorted (0 V).
    Shorted,
    /// The gearbox output locked (ω1 = 0), terminals shorted.
    Mechanical,
}

/// A resolved fault kind with its parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FaultKind {
    /// Terminal voltage = `direction` × the supply limit, whatever the controller commands.
    Runaway {
        /// +1 or −1.
        direction: f64,
    },
    /// θ1 and θ2 as the controller and the safety layer read them freeze at their values
    /// when the fault fires.
    EncoderLoss,
    /// The controller's gains on the joint are `factor` × their nominal values.
    Gain {
        /// The factor.
        factor: f64,
    },
    /// The drive loses power.
    PowerLoss {
        /// What is left at the terminals.
        terminals: PowerLossTerminals,
    },
    /// The protective stop engages on this joint (not a trip of the safety layer).
    Brake {
        /// Shorted or mechanical.
        brake: BrakeKind,
    },
}

impl FaultKind {
    /// The scenario spelling of the kind.
    pub fn name(&self) -> &'static str {
        match self {
            FaultKind::Runaway { .. } => "runaway",
            FaultKind::EncoderLoss => "encoder_loss",
            FaultKind::Gain { .. } => "gain",
            FaultKind::PowerLoss { .. } => "power_loss",
            FaultKind::Brake { .. } => "brake",
        }
    }

    /// The kind with its parameters, for events and tables: `runaway (direction +1)`.
    pub fn describe(&self) -> String {
        match self {
            FaultKind::Runaway { direction } => format!("runaway (direction {direction:+})"),
            FaultKind::EncoderLoss => "encoder_loss".into(),
            FaultKind::Gain { factor } => format!("gain (factor {factor})"),
            FaultKind::PowerLoss { terminals } => format!(
                "power_loss (terminals {})",
                match terminals {
                    PowerLossTerminals::Open => "open",
                    PowerLossTerminals::Shorted => "shorted",
                }
            ),
            FaultKind::Brake { brake } => format!(
                "brake ({})",
                match brake {
                    BrakeKind::Shorted => "shorted",
                    BrakeKind::Mechanical => "mechanical",
                }
            ),
        }
    }
}

/// A resolved `[[faults]]` entry.
#[derive(Debug, Clone, PartialEq)]
pub struct Fault {
    /// What happens.
    pub kind: FaultKind,
    /// The scenario joint index.
    pub joint: usize,
    /// Its name.
    pub joint_name: String,
    /// When, as declared, s.
    pub t_s: f64,
}

/// `[[faults]]`, each on an actuated joint of `joints`, inside the run;
/// `has_controller`: the scenario has a robot `[controller]`.
pub(super) fn resolve_faults(
    path: &Path,
    faults: &[FaultFile],
    joints: &[JointSetup],
    duration_s: f64,
    has_controller: bool,
) -> Result<Vec<Fault>, ScenarioError> {
    faults
        .iter()
        .enumerate()
        .map(|(i, f)| resolve_fault(path, i, f, joints, duration_s, has_controller))
        .collect()
}

fn resolve_fault(
    path: &Path,
    i: usize,
    f: &FaultFile,
    joints: &[JointSetup],
    duration_s: f64,
    file_has_controller: bool,
) -> Result<Fault, ScenarioError> {
    let key = |k: &str| format!("faults[{i}].{k}");
    let Some(j) = joints.iter().position(|js| js.name == f.joint) else {
        let names: Vec<&str> = joints.iter().map(|js| js.name.as_str()).collect();
        return Err(err(
            path,
            key("joint"),
            format!(
                "'{}' is not a moving joint of the robot (moving joints: {})",
                f.joint,
                names.join(", ")
            ),
        ));
    };
    let js = &joints[j];
    if js.actuator == ActuatorModel::None {
        return Err(err(
            path,
            key("joint"),
            format!(
                "'{}' has no actuator (give it joints.{}.actuator, or strike an actuated joint)",
                f.joint, f.joint
            ),
        ));
    }
    let t_s = finite(path, &key("t_s"), f.t_s)?;
    if !(0.0..duration_s).contains(&t_s) {
        return Err(err(
            path,
            key("t_s"),
            format!("{t_s} s is outside the run: a fault fires at 0 <= t_s < duration_s = {duration_s} s"),
        ));
    }
    let kind_name = match f.kind {
        FaultKindFile::Runaway => "runaway",
        FaultKindFile::EncoderLoss => "encoder_loss",
        FaultKindFile::Gain => "gain",
        FaultKindFile::PowerLoss => "power_loss",
        FaultKindFile::Brake => "brake",
    };
    // A key given for another kind is a mistake the file's author should hear of.
    let only = |name: &str, given: bool, for_kind: FaultKindFile| -> Result<(), ScenarioError> {
        if given && f.kind != for_kind {
            return Err(err(
                path,
                key(name),
                format!(
                    "does not apply to kind = \"{kind_name}\" (only to kind = \"{}\")",
                    match for_kind {
                        FaultKindFile::Runaway => "runaway",
                        FaultKindFile::Gain => "gain",
                        FaultKindFile::PowerLoss => "power_loss",
                        _ => "brake",
                    }
                ),
            ));
        }
        Ok(())
    };
    only("direction", f.direction.is_some(), FaultKindFile::Runaway)?;
    only("factor", f.factor.is_some(), FaultKindFile::Gain)?;
    only("terminals", f.terminals.is_some(), FaultKindFile::PowerLoss)?;
    only("brake", f.brake.is_some(), FaultKindFile::Brake)?;
    let kind = match f.kind {
        FaultKindFile::Runaway => {
            let direction = match f.direction.unwrap_or(1) {
                1 => 1.0,
                -1 => -1.0,
                d => {
                    return Err(err(
                        path,
                        key("direction"),
                        format!("must be 1 or -1 (the sign of the runaway voltage), got {d}"),
                    ))
                }
            };
            if js
                .actuator
                .drive()
                .is_some_and(|d| d.supply_voltage_v.is_none())
            {
                return Err(err(
                    path,
                    key("kind"),
                    format!(
                        "a runaway drives the terminals to the supply limit, but joints.{}.actuator.drive has no supply_voltage_v",
                        f.joint
                    ),
                ));
            }
            FaultKind::Runaway { direction }
        }
        FaultKindFile::EncoderLoss => FaultKind::EncoderLoss,
        FaultKindFile::Gain => {
            let Some(factor) = f.factor else {
                return Err(err(
                    path,
                    key("factor"),
                    "a gain fault needs the factor on the controller's gains",
                ));
            };
            let factor = finite(path, &key("factor"), factor)?;
            if factor == 1.0 {
                return Err(err(
                    path,
                    key("factor"),
                    "1 leaves the gains as they are: no fault",
                ));
            }
            let closed_loop = matches!(
                js.controller,
                ControllerSpec::Torque { .. } | ControllerSpec::Impedance { .. }
            );
            if !file_has_controller && !closed_loop {
                return Err(err(
                    path,
                    key("kind"),
                    format!(
                        "a gain fault multiplies a controller's gains, but '{}' runs open loop (no [controller] and no closed-loop joints.{}.controller)",
                        f.joint, f.joint
                    ),
                ));
            }
            FaultKind::Gain { factor }
        }
        FaultKindFile::PowerLoss => FaultKind::PowerLoss {
            terminals: match f.terminals.unwrap_or(TerminalsFile::Open) {
                TerminalsFile::Open => PowerLossTerminals::Open,
                TerminalsFile::Shorted => PowerLossTerminals::Shorted,
            },
        },
        FaultKindFile::Brake => FaultKind::Brake {
            brake: match f.brake.unwrap_or(BrakeFile::Shorted) {
                BrakeFile::Shorted => BrakeKind::Shorted,
                BrakeFile::Mechanical => BrakeKind::Mechanical,
            },
        },
    };
    Ok(Fault {
        kind,
        joint: j,
        joint_name: js.name.clone(),
        t_s,
    })
}
