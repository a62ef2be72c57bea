//! Scenario files (TOML): the raw file types, and their resolution into a validated
//! [`Scenario`] ("parse, don't validate": everything after this module trusts it).
//!
//! Unknown keys are rejected. Every error names the file, the key and the reason on one line.
//!
//! This module holds the resolved types and the entry points (`load`, `read_table`,
//! `resolve_table`); the file types are in `file`, the shared value checks in `validate`,
//! the resolution in `resolve` (per joint in `joint`, the joint controllers in
//! `controller`), the sweep override in `set_key`. Everything public is re-exported here.

pub mod actuator;
pub mod bounds;
pub mod contact;
mod controller;
pub mod faults;
mod file;
pub mod integration;
mod joint;
pub mod limits;
pub mod patient;
pub mod population;
mod resolve;
mod set_key;
mod validate;

pub use file::{
    BackdriveFile, CommandFile, ControllerKind, CouplingFile, DistributionKind, DriveSettingsFile,
    IntegrationFile, JointControllerFile, JointFile, LimitsFile, MethodFile, OutputFile,
    PopulationFile, PopulationParameterFile, ScenarioFile, SweepAxisFile, SweepFile, TaskFile,
};
pub use resolve::resolve;
pub use set_key::{set_key, set_key_at};

use crate::actuator::{ActuatorModel, CouplingScheme};
use crate::control::ControllerSpec;
use crate::model::{ArmModel, JointId};
use crate::signal::profile::Profile;
use actuator::ActuatorSpec;
use integration::{Method, Stepping};
use limits::JointLimits;
use std::path::{Path, PathBuf};
use validate::err;

/// A scenario error: file, key path and reason.
#[derive(Debug, thiserror::Error)]
#[error("{file}: {key}: {reason}")]
pub struct ScenarioError {
    /// The scenario (or robot) file.
    pub file: String,
    /// The key (dotted path) or element at fault.
    pub key: String,
    /// What is wrong.
    pub reason: String,
}

/// The resolved environment on a joint.
#[derive(Debug, Clone, PartialEq)]
pub enum Backdrive {
    /// Nothing acts from outside.
    None,
    /// A speed source: the environment torque is `servo·(ω_ref − ω2⁺)`.
    Speed {
        /// ω_ref(t), rad/s.
        profile: Profile,
        /// Servo damping, N·m·s/rad.
        servo_nms_per_rad: f64,
    },
    /// A torque source, N·m.
    Torque(Profile),
}

/// The resolved setup of one moving joint.
#[derive(Debug, Clone, PartialEq)]
pub struct JointSetup {
    /// The model joint.
    pub joint: JointId,
    /// Its name.
    pub name: String,
    /// Initial position, rad or m.
    pub q0: f64,
    /// Initial speed, rad/s or m/s.
    pub qd0: f64,
    /// Viscous joint damping (URDF or scenario override), N·m·s/rad.
    pub damping_nms_per_rad: f64,
    /// Dry joint friction from the URDF, N·m.
    pub friction_nm: f64,
    /// The actuator `run` uses.
    pub actuator: ActuatorModel,
    /// Everything the scenario says about actuators on this joint, to build the others
    /// (`svasim compare`).
    pub spec: ActuatorSpec,
    /// Initial ω1 of the actuator, rad/s.
    pub omega1_0_rad_s: f64,
    /// The Vin profile, V.
    pub command: Profile,
    /// The environment.
    pub backdrive: Backdrive,
    /// What `svasim drive` runs on this joint.
    pub controller: ControllerSpec,
    /// What the safety layer enforces on it.
    pub limits: JointLimits,
}

/// A validated scenario.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// Run name.
    pub name: String,
    /// Free text.
    pub description: String,
    /// The scenario file.
    pub source: PathBuf,
    /// The robot model.
    pub robot: ArmModel,
    /// Simulated time, s.
    pub duration_s: f64,
    /// Gravity, m/s².
    pub gravity_m_s2: [f64; 3],
    /// Control/log period, s.
    pub dt_s: f64,
    /// Substeps per period.
    pub substeps: u32,
    /// Coupling scheme of the Euler method's substep (see [`Scenario::base_coupling`]).
    pub coupling: CouplingScheme,
    /// Stepping method and its error report.
    pub stepping: Stepping,
    /// The multibody engine (`[integration] engine`).
    pub engine: crate::physics::EngineKind,
    /// Output settings.
    pub output: OutputFile,
    /// One entry per moving joint, in model order.
    pub joints: Vec<JointSetup>,
    /// The sweep grid, if declared.
    pub sweep: Option<SweepFile>,
    /// The sampled population of `svasim population`, if declared.
    pub population: Option<population::PopulationSpec>,
    /// Settings of `svasim drive`.
    pub drive: DriveSettingsFile,
    /// The patient and the cuffs, if any.
    pub patient: Option<patient::PatientSetup>,
    /// The robot controller, if any (it replaces the `command.vin_v` profiles).
    pub controller: Option<crate::control::rehab::Controller>,
    /// Safety limits for the verdict.
    pub safety: limits::SafetyLimits,
    /// What counts as doing the task.
    pub task: limits::TaskLimits,
    /// Body contact, if the scenario has `[contact]` or `[[environment]]`.
    pub contact: Option<contact::ContactSetup>,
    /// `[[faults]]`, in file order.
    pub faults: Vec<faults::Fault>,
}

impl Scenario {
    /// Whether this is a bench-rig run, the only kind eqs. 14–17 speak of: one joint, no
    /// patient and no controller (the voltage is the scenario's command profile).
    pub fn is_bench(&self) -> bool {
        self.joints.len() == 1 && self.patient.is_none() && self.controller.is_none()
    }

    /// Whether a run has safety limits to be judged by: a patient, or a contact on an
    /// ISO/TS 15066 body region (a region fixture in the environment).
    pub fn judges_safety(&self) -> bool {
        self.patient.is_some()
            || self
                .contact
                .as_ref()
                .is_some_and(|c| c.pairs.iter().any(|p| p.region.is_some()))
    }

    /// The same scenario with the patient unstrapped (no cuffs): the patient's unassisted
    /// movement, the reference of the transparency figures.
    pub fn without_cuffs(&self) -> Scenario {
        let mut s = self.clone();
        if let Some(p) = s.patient.as_mut() {
            p.cuffs.clear();
        }
        s.safety.cuffs.clear();
        s
    }
}

impl Scenario {
    /// The coupling the base substep uses: `coupling` under the Euler method; backward
    /// Euler under the extrapolating methods, whose tableau is stable on a stiff damper
    /// only over an L-stable base (the trapezoidal rule's R(∞) = −1 would be amplified by
    /// the extrapolation weights).
    pub fn base_coupling(&self) -> CouplingScheme {
        match self.stepping.method {
            Method::Euler => self.coupling,
            _ => CouplingScheme::BackwardEuler,
        }
    }

    /// Number of steps of length `dt_s` in the run.
    pub fn n_steps(&self) -> usize {
        (self.duration_s / self.dt_s).round() as usize
    }
}

/// Reads a scenario file into a TOML table (syntax errors with line and column).
pub fn read_table(path: &Path) -> Result<toml::Table, ScenarioError> {
    let text = crate::util::files::read_text_bounded(
        path,
        crate::util::files::MAX_SCENARIO_BYTES,
        "a scenario file",
    )
    .map_err(|e| err(path, "(file)", e.to_string()))?;
    parse_table(path, &text)
}

/// Parses TOML text read from `path` (which names it in errors) into a table; a syntax
/// error names its line and column.
pub fn parse_table(path: &Path, text: &str) -> Result<toml::Table, ScenarioError> {
    text.parse::<toml::Table>().map_err(|e| {
        let (line, col) = e.span().map(|s| line_col(text, s.start)).unwrap_or((0, 0));
        err(
            path,
            format!("line {line}, column {col}"),
            e.message().replace('\n', " "),
        )
    })
}

fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
    (line, col)
}

/// Loads and resolves a scenario file.
pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
    let table = read_table(path)?;
    resolve_table(path, table)
}

/// Resolves a TOML table (as read from `path`) into a scenario.
pub fn resolve_table(path: &Path, table: toml::Table) -> Result<Scenario, ScenarioError> {
    let file: ScenarioFile =
        serde_path_to_error::deserialize(toml::Value::Table(table)).map_err(|e| {
            let key = e.path().to_string();
            err(
                path,
                if key == "." {
                    "(top level)".into()
                } else {
                    key
                },
                e.inner().to_string(),
            )
        })?;
    resolve(path, file)
}
