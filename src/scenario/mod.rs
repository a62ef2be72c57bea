//! Scenario files (TOML): the raw file types, and their resolution into a validated
//! [`Scenario`] ("parse, don't validate": everything after this module trusts it).
//!
//! Unknown keys are rejected. Every error names the file, the key and the reason on one line.

pub mod actuator;
pub mod integration;
pub mod limits;
pub mod patient;

use crate::actuator::thesis;
use crate::actuator::{ActuatorModel, CouplingScheme};
use crate::control::{ControllerSpec, ImpedanceParams, MotorModel, TorqueLoopParams};
use crate::model::{load_urdf, ArmModel, JointId, JointKind};
use crate::signal::profile::{Profile, ProfileFile};
use actuator::{ActuatorFile, ActuatorSpec};
use integration::{Method, Stepping, MAX_ORDER, MIN_TOLERANCE_RAD};
use limits::JointLimits;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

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

/// `[integration]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IntegrationFile {
    /// Control and logging period, s (default 0.001).
    #[serde(default = "default_dt")]
    pub dt_s: f64,
    /// Physics substeps per `dt_s` (default 1); the command is sampled at each substep.
    #[serde(default = "default_substeps")]
    pub substeps: u32,
    /// `"trapezoidal"` (default) or `"backward_euler"`; `method = "euler"` only (the
    /// extrapolating methods use backward Euler as their base).
    pub coupling: Option<CouplingFile>,
    /// `"extrapolated"` (default), `"adaptive"` or `"euler"`: see [`crate::sim::stepping`].
    pub method: Option<MethodFile>,
    /// Extrapolated: the order (tableau rows, 2–8, default 4); adaptive: the top order
    /// (default 6).
    pub order: Option<u32>,
    /// Adaptive: the local error accepted per step, rad (default 1e-7).
    pub tolerance_rad: Option<f64>,
    /// Euler: estimate the local error by step doubling on every n-th step (default 10;
    /// 0 turns the estimate off).
    pub estimate_every_n_steps: Option<u32>,
    /// The accumulated error estimate past which the summary warns, rad (default 1e-3).
    pub warn_error_rad: Option<f64>,
}

/// `[integration] method` as spelled in a file.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum MethodFile {
    /// The base substep alone.
    Euler,
    /// Fixed-order extrapolation.
    Extrapolated,
    /// Extrapolation with order and step control.
    Adaptive,
}

/// The coupling of the base substep and the stepping, validated.
fn resolve_stepping(
    path: &Path,
    i: &IntegrationFile,
) -> Result<(CouplingScheme, Stepping), ScenarioError> {
    let d = Stepping::default();
    let method = i.method.unwrap_or(match d.method {
        Method::Euler => MethodFile::Euler,
        Method::Extrapolated { .. } => MethodFile::Extrapolated,
        Method::Adaptive { .. } => MethodFile::Adaptive,
    });
    let order = |default: u32| -> Result<u32, ScenarioError> {
        let o = i.order.unwrap_or(default);
        if !(2..=MAX_ORDER).contains(&o) {
            return Err(err(
                path,
                "integration.order",
                format!("{o} is outside 2..={MAX_ORDER}"),
            ));
        }
        Ok(o)
    };
    let only = |key: &str, given: bool, methods: &str| -> Result<(), ScenarioError> {
        if given {
            return Err(err(
                path,
                format!("integration.{key}"),
                format!("applies to method = {methods} only"),
            ));
        }
        Ok(())
    };
    let method = match method {
        MethodFile::Euler => {
            only(
                "order",
                i.order.is_some(),
                "\"extrapolated\" or \"adaptive\"",
            )?;
            only("tolerance_rad", i.tolerance_rad.is_some(), "\"adaptive\"")?;
            Method::Euler
        }
        MethodFile::Extrapolated => {
            only("tolerance_rad", i.tolerance_rad.is_some(), "\"adaptive\"")?;
            Method::Extrapolated { order: order(4)? }
        }
        MethodFile::Adaptive => {
            let tol = positive(
                path,
                "integration.tolerance_rad",
                i.tolerance_rad.unwrap_or(1e-7),
            )?;
            if tol < MIN_TOLERANCE_RAD {
                return Err(err(
                    path,
                    "integration.tolerance_rad",
                    format!("{tol:e} rad is below what double precision resolves on a joint angle: it must be ≥ {MIN_TOLERANCE_RAD:e} rad"),
                ));
            }
            Method::Adaptive {
                tolerance_rad: tol,
                max_order: order(6)?,
            }
        }
    };
    if method != Method::Euler {
        only("coupling", i.coupling.is_some(), "\"euler\"")?;
        only(
            "estimate_every_n_steps",
            i.estimate_every_n_steps.is_some(),
            "\"euler\" (the extrapolating methods estimate every step)",
        )?;
    }
    // Kept as given even under an extrapolating method (which uses backward Euler, see
    // `Scenario::base_coupling`), so that switching a loaded scenario to Euler restores it.
    let coupling = match i.coupling.unwrap_or_default() {
        CouplingFile::Trapezoidal => CouplingScheme::Trapezoidal,
        CouplingFile::BackwardEuler => CouplingScheme::BackwardEuler,
    };
    let stepping = Stepping {
        method,
        estimate_every_n_steps: i.estimate_every_n_steps.unwrap_or(d.estimate_every_n_steps),
        warn_error_rad: positive(
            path,
            "integration.warn_error_rad",
            i.warn_error_rad.unwrap_or(d.warn_error_rad),
        )?,
    };
    Ok((coupling, stepping))
}

fn default_dt() -> f64 {
    1e-3
}
fn default_substeps() -> u32 {
    1
}

impl Default for IntegrationFile {
    fn default() -> Self {
        IntegrationFile {
            dt_s: default_dt(),
            substeps: default_substeps(),
            coupling: None,
            method: None,
            order: None,
            tolerance_rad: None,
            estimate_every_n_steps: None,
            warn_error_rad: None,
        }
    }
}

/// The coupling scheme as spelled in a file.
#[derive(Debug, Clone, Copy, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum CouplingFile {
    /// θ = 1/2.
    #[default]
    Trapezoidal,
    /// θ = 1.
    BackwardEuler,
}

/// `[output]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputFile {
    /// Log one row every this many steps (default 1: every `dt_s`).
    #[serde(default = "default_one")]
    pub log_every_n_steps: u32,
    /// Write `<name>.rrd` (default true).
    #[serde(default = "default_true")]
    pub rrd: bool,
    /// Write `<name>.csv` (default true).
    #[serde(default = "default_true")]
    pub csv: bool,
}

fn default_one() -> u32 {
    1
}
fn default_true() -> bool {
    true
}

impl Default for OutputFile {
    fn default() -> Self {
        OutputFile {
            log_every_n_steps: 1,
            rrd: true,
            csv: true,
        }
    }
}

/// `[joints.NAME.command]`: what the controller commands.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CommandFile {
    /// The motor terminal voltage profile, V.
    pub vin_v: ProfileFile,
}

/// `[joints.NAME.backdrive]`: the environment moving the joint (a patient, a test rig).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BackdriveFile {
    /// Impose the joint speed (rad/s) through a stiff velocity servo.
    pub speed_rad_s: Option<ProfileFile>,
    /// Apply an external torque (N·m).
    pub torque_nm: Option<ProfileFile>,
    /// The speed servo's damping, N·m·s/rad (default 1e4: the servo's speed error is the
    /// joint's other torques over this).
    pub servo_damping_nms_per_rad: Option<f64>,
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

/// `[joints.NAME]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointFile {
    /// Initial position, rad or m (default 0).
    #[serde(default)]
    pub q0_rad: f64,
    /// Initial speed, rad/s or m/s (default 0).
    #[serde(default)]
    pub qd0_rad_s: f64,
    /// Replaces the URDF `<dynamics damping>` (on the bench rig: B2), N·m·s/rad.
    pub damping_nms_per_rad: Option<f64>,
    /// Replaces the URDF damping by a thesis Table 3 damper: "B2H", "B2M", "B2L".
    pub damping_preset: Option<String>,
    /// The actuator (default: none).
    pub actuator: Option<ActuatorFile>,
    /// The command (default: Vin = 0 V, the motor terminals shorted).
    pub command: Option<CommandFile>,
    /// The environment back-driving the joint (default: none).
    pub backdrive: Option<BackdriveFile>,
    /// The closed-loop controller of `svasim drive` (default: open loop on `command`).
    pub controller: Option<JointControllerFile>,
    /// Safety limits of `svasim drive` (defaults from the URDF and the actuator).
    pub limits: Option<LimitsFile>,
}

/// The kinds of `[joints.NAME.controller]`.
#[derive(Debug, Clone, Copy, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ControllerKind {
    /// The joint's `command` profile, open loop (the default).
    #[default]
    OpenLoop,
    /// Damper-torque feedback (PI with anti-windup) to `target_nm`.
    Torque,
    /// Joint impedance τ_ref = K·(θ_ref − θ2) − D·ω̂2 on the damper-torque loop.
    Impedance,
}

/// `[joints.NAME.controller]`: what `svasim drive` runs on this joint. One table for all
/// kinds (the torque-loop keys are shared by `torque` and `impedance`); a key that the
/// kind does not use is an error.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointControllerFile {
    /// `"open_loop"`, `"torque"` or `"impedance"`.
    #[serde(rename = "type")]
    pub kind: ControllerKind,
    /// Torque loop: proportional gain, V/(N·m) (required for closed loops).
    pub kp_v_per_nm: Option<f64>,
    /// Torque loop: integral gain, V/(N·m·s) (default 0).
    pub ki_v_per_nm_s: Option<f64>,
    /// Torque loop: output limit |Vin|, V (default `limits.max_voltage_v`, else the supply).
    pub max_voltage_v: Option<f64>,
    /// B1 the estimate assumes, N·m·s/rad (default: the actuator's).
    pub b1_nms_per_rad: Option<f64>,
    /// Model feedforward from the actuator's drive (default true).
    pub feedforward: Option<bool>,
    /// Encoder differentiator bandwidth, Hz (default `drive.estimator_bandwidth_hz`).
    pub estimator_bandwidth_hz: Option<f64>,
    /// Torque: τ_ref(t), N·m.
    pub target_nm: Option<ProfileFile>,
    /// Impedance: K, N·m/rad.
    pub stiffness_nm_per_rad: Option<f64>,
    /// Impedance: D, N·m·s/rad (default 0).
    pub damping_nms_per_rad: Option<f64>,
    /// Impedance: |τ_ref| limit, N·m (default `limits.max_torque_nm`).
    pub max_torque_nm: Option<f64>,
    /// Impedance: θ_ref(t), rad.
    pub target_rad: Option<ProfileFile>,
}

/// `[joints.NAME.limits]`: what the safety layer enforces on this joint.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LimitsFile {
    /// |Vin| command limit (clamped), V (default: the actuator's supply voltage, if set).
    pub max_voltage_v: Option<f64>,
    /// |current| limit, A: commands clamped, measurements trip (default none).
    pub max_current_a: Option<f64>,
    /// Lowest allowed joint position, rad (default: the URDF lower limit).
    pub min_position_rad: Option<f64>,
    /// Highest allowed joint position, rad (default: the URDF upper limit).
    pub max_position_rad: Option<f64>,
    /// |ω̂2| limit, rad/s (default: the URDF velocity limit).
    pub max_speed_rad_s: Option<f64>,
    /// |τ̂| limit on the estimated damper torque, N·m (default: the URDF effort limit).
    pub max_torque_nm: Option<f64>,
}

/// `[drive]`: settings of `svasim drive` shared by all joints.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DriveSettingsFile {
    /// Consecutive control periods without a fresh measurement that trip the watchdog
    /// (default 1).
    #[serde(default = "default_one")]
    pub watchdog_missed_periods: u32,
    /// Bandwidth of the encoder differentiators (controllers and safety layer), Hz
    /// (default 30).
    #[serde(default = "default_bandwidth")]
    pub estimator_bandwidth_hz: f64,
    /// Sim driver: encoder counts per revolution (default: exact angles).
    pub encoder_counts_per_rev: Option<u32>,
    /// Sim driver: torque-gage noise standard deviation, N·m (default 0).
    #[serde(default)]
    pub gage_noise_nm: f64,
    /// Sim driver: noise seed (default 1).
    #[serde(default = "default_seed")]
    pub noise_seed: u64,
    /// Udp driver: a state packet older than this many periods is stale (default 2).
    #[serde(default = "default_stale")]
    pub stale_after_periods: u32,
    /// Mock driver: θ1 speed per volt of command, rad/s/V (default 1).
    #[serde(default = "default_mock_gain")]
    pub mock_rad_s_per_v: f64,
}

fn default_bandwidth() -> f64 {
    30.0
}
fn default_seed() -> u64 {
    1
}
fn default_stale() -> u32 {
    2
}
fn default_mock_gain() -> f64 {
    1.0
}

impl Default for DriveSettingsFile {
    fn default() -> Self {
        DriveSettingsFile {
            watchdog_missed_periods: 1,
            estimator_bandwidth_hz: default_bandwidth(),
            encoder_counts_per_rev: None,
            gage_noise_nm: 0.0,
            noise_seed: default_seed(),
            stale_after_periods: default_stale(),
            mock_rad_s_per_v: default_mock_gain(),
        }
    }
}

/// One axis of a `[sweep]` grid.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepAxisFile {
    /// Dotted key into this scenario file, e.g. `joints.output_shaft.actuator.sva.b1_preset`.
    pub key: String,
    /// The values it takes (strings or numbers, as the key expects).
    pub values: Vec<toml::Value>,
}

/// `[sweep]`: a grid over keys of the scenario itself.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepFile {
    /// The axes; the grid is their Cartesian product, the first axis slowest.
    pub axis: Vec<SweepAxisFile>,
    /// Print a reference table beside the result: `"thesis_table4"` (Wiltsie Tables 4–6,
    /// for a 3 × 3 grid of B1 × B2 presets).
    pub reference: Option<String>,
}

/// A scenario file as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    /// Name of the run and its output files (default: the file stem).
    pub name: Option<String>,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// The robot URDF, relative to this file.
    pub robot: String,
    /// Simulated time, s.
    pub duration_s: f64,
    /// Gravity vector in the world (= robot root) frame, m/s² (default [0, 0, −9.81]).
    #[serde(default = "default_gravity")]
    pub gravity_m_s2: [f64; 3],
    /// Stepping.
    #[serde(default)]
    pub integration: IntegrationFile,
    /// Outputs.
    #[serde(default)]
    pub output: OutputFile,
    /// Per joint, by URDF joint name.
    #[serde(default)]
    pub joints: BTreeMap<String, JointFile>,
    /// An optional parameter grid for `svasim sweep`.
    pub sweep: Option<SweepFile>,
    /// Settings of `svasim drive`.
    #[serde(default)]
    pub drive: DriveSettingsFile,
    /// The patient's arm (default: none).
    pub patient: Option<patient::PatientFile>,
    /// Straps between robot links and patient segments.
    #[serde(default)]
    pub cuffs: Vec<patient::CuffFile>,
    /// The robot's controller (default: none, each joint follows its `command.vin_v`).
    pub controller: Option<patient::RobotControllerFile>,
    /// Safety-limit overrides.
    pub safety: Option<patient::SafetyFile>,
    /// What counts as doing the task (see [`crate::sim::task`]).
    #[serde(default)]
    pub task: TaskFile,
}

/// `[task]`: when a run counts as having done its task (see [`crate::sim::task`]).
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskFile {
    /// Largest tolerated |q_ref − q| in the window, rad (default 5° = 0.0873 rad).
    pub tracking_error_limit_rad: Option<f64>,
    /// Largest tolerated fraction of the window at the supply or current limit, 0–1
    /// (default 0.05).
    pub saturation_limit_fraction: Option<f64>,
    /// `[t0, t1]`, s: the part of the run the task is judged over (default the whole run).
    pub window_s: Option<[f64; 2]>,
}

fn resolve_task(
    path: &Path,
    f: &TaskFile,
    duration_s: f64,
) -> Result<limits::TaskLimits, ScenarioError> {
    let d = limits::TaskLimits::default();
    let tracking = match f.tracking_error_limit_rad {
        Some(v) => positive(path, "task.tracking_error_limit_rad", v)?,
        None => d.tracking_error_limit_rad,
    };
    let sat = match f.saturation_limit_fraction {
        Some(v) if v.is_finite() && (0.0..=1.0).contains(&v) => v,
        Some(v) => {
            return Err(err(
                path,
                "task.saturation_limit_fraction",
                format!("must be a fraction from 0 to 1, got {v}"),
            ))
        }
        None => d.saturation_limit_fraction,
    };
    if let Some([t0, t1]) = f.window_s {
        if !(t0.is_finite() && t1.is_finite() && 0.0 <= t0 && t0 < t1 && t1 <= duration_s) {
            return Err(err(
                path,
                "task.window_s",
                format!("must be [t0, t1] with 0 <= t0 < t1 <= duration_s = {duration_s} s, got [{t0}, {t1}]"),
            ));
        }
    }
    Ok(limits::TaskLimits {
        tracking_error_limit_rad: tracking,
        saturation_limit_fraction: sat,
        window_s: f.window_s,
    })
}

fn default_gravity() -> [f64; 3] {
    [0.0, 0.0, -9.81]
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
    /// Output settings.
    pub output: OutputFile,
    /// One entry per moving joint, in model order.
    pub joints: Vec<JointSetup>,
    /// The sweep grid, if declared.
    pub sweep: Option<SweepFile>,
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
}

impl Scenario {
    /// Whether this is a bench-rig run, the only kind eqs. 14–17 speak of: one joint, no
    /// patient and no controller (the voltage is the scenario's command profile).
    pub fn is_bench(&self) -> bool {
        self.joints.len() == 1 && self.patient.is_none() && self.controller.is_none()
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

pub(crate) fn err(file: &Path, key: impl Into<String>, reason: impl Into<String>) -> ScenarioError {
    // Messages from serde, toml and the URDF loader may carry line breaks; errors are one line.
    let one_line = |s: String| s.split_whitespace().collect::<Vec<_>>().join(" ");
    ScenarioError {
        file: file.display().to_string(),
        key: one_line(key.into()),
        reason: one_line(reason.into()),
    }
}

/// Reads a scenario file into a TOML table (syntax errors with line and column).
pub fn read_table(path: &Path) -> Result<toml::Table, ScenarioError> {
    let text = std::fs::read_to_string(path).map_err(|e| err(path, "(file)", e.to_string()))?;
    text.parse::<toml::Table>().map_err(|e| {
        let (line, col) = e.span().map(|s| line_col(&text, s.start)).unwrap_or((0, 0));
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

pub(crate) fn positive(path: &Path, key: &str, v: f64) -> Result<f64, ScenarioError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(err(
            path,
            key,
            format!("must be a positive finite number, got {v}"),
        ))
    }
}

pub(crate) fn non_negative(path: &Path, key: &str, v: f64) -> Result<f64, ScenarioError> {
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(err(
            path,
            key,
            format!("must be a finite number ≥ 0, got {v}"),
        ))
    }
}

pub(crate) fn finite(path: &Path, key: &str, v: f64) -> Result<f64, ScenarioError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(err(path, key, format!("must be a finite number, got {v}")))
    }
}

pub(crate) fn damper(path: &Path, key: &str, name: &str) -> Result<f64, ScenarioError> {
    thesis::damper_preset(name).ok_or_else(|| {
        err(
            path,
            key,
            format!(
                "unknown damper preset '{name}' (thesis Table 3 names: {})",
                thesis::DAMPER_NAMES.join(", ")
            ),
        )
    })
}

/// Resolves a parsed scenario file: loads the robot, applies defaults, checks every value.
pub fn resolve(path: &Path, file: ScenarioFile) -> Result<Scenario, ScenarioError> {
    let name = match file.name {
        Some(n) => {
            if n.is_empty()
                || !n
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-' || c == '.')
            {
                return Err(err(
                    path,
                    "name",
                    format!("'{n}' must be non-empty and use only letters, digits, '_', '-', '.' (it names output files)"),
                ));
            }
            n
        }
        None => path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "run".into()),
    };
    let duration_s = positive(path, "duration_s", file.duration_s)?;
    for (i, g) in file.gravity_m_s2.iter().enumerate() {
        finite(path, &format!("gravity_m_s2[{i}]"), *g)?;
    }
    let dt_s = positive(path, "integration.dt_s", file.integration.dt_s)?;
    if dt_s > duration_s {
        return Err(err(
            path,
            "integration.dt_s",
            format!("{dt_s} s is longer than duration_s = {duration_s} s"),
        ));
    }
    if file.integration.substeps == 0 {
        return Err(err(path, "integration.substeps", "must be at least 1"));
    }
    if file.output.log_every_n_steps == 0 {
        return Err(err(path, "output.log_every_n_steps", "must be at least 1"));
    }
    let (coupling, stepping) = resolve_stepping(path, &file.integration)?;

    let base = path.parent().unwrap_or(Path::new("."));
    let robot_path = base.join(&file.robot);
    let robot = load_urdf(&robot_path).map_err(|e| err(path, "robot", e.to_string()))?;

    for name in file.joints.keys() {
        match robot.joint_id(name) {
            None => {
                let names: Vec<&str> = robot
                    .moving_joints()
                    .map(|j| robot.joint(j).name.as_str())
                    .collect();
                return Err(err(
                    path,
                    format!("joints.{name}"),
                    format!(
                        "no joint of that name in {} (moving joints: {})",
                        robot_path.display(),
                        names.join(", ")
                    ),
                ));
            }
            Some(id) if robot.joint(id).kind == JointKind::Fixed => {
                return Err(err(
                    path,
                    format!("joints.{name}"),
                    "is a fixed joint: it has no state, actuator or command",
                ));
            }
            Some(_) => {}
        }
    }

    let mut joints = Vec::new();
    for id in robot.moving_joints() {
        let j = robot.joint(id);
        let k = |s: &str| format!("joints.{}.{s}", j.name);
        let jf = file.joints.get(&j.name);
        let q0 = finite(path, &k("q0_rad"), jf.map_or(0.0, |f| f.q0_rad))?;
        let qd0 = finite(path, &k("qd0_rad_s"), jf.map_or(0.0, |f| f.qd0_rad_s))?;
        if let Some(lim) = j.limit {
            if j.kind != JointKind::Continuous && (q0 < lim.lower || q0 > lim.upper) {
                return Err(err(
                    path,
                    k("q0_rad"),
                    format!(
                        "{q0} is outside the joint's limits [{}, {}] in the URDF",
                        lim.lower, lim.upper
                    ),
                ));
            }
        }
        let damping = match jf.map(|f| (&f.damping_nms_per_rad, &f.damping_preset)) {
            Some((Some(_), Some(_))) => {
                return Err(err(
                    path,
                    k("damping_preset"),
                    "give damping_nms_per_rad or damping_preset, not both",
                ))
            }
            Some((Some(b), None)) => non_negative(path, &k("damping_nms_per_rad"), *b)?,
            Some((None, Some(p))) => damper(path, &k("damping_preset"), p)?,
            _ => j.damping,
        };
        let spec =
            ActuatorSpec::resolve(path, &k("actuator"), jf.and_then(|f| f.actuator.as_ref()))?;
        let actuator = spec
            .model(spec.kind)
            .map_err(|reason| err(path, k("actuator"), reason))?;
        let omega1_0 = spec.omega1_0_rad_s;
        if actuator == ActuatorModel::None && jf.is_some_and(|f| f.command.is_some()) {
            return Err(err(
                path,
                k("command"),
                "this joint has no actuator to command (add [joints.NAME.actuator])",
            ));
        }
        let command = match jf.and_then(|f| f.command.clone()) {
            Some(c) => Profile::new(c.vin_v)
                .map_err(|(key, why)| err(path, k(&format!("command.vin_v.{key}")), why))?,
            None => Profile::zero(),
        };
        let limits = resolve_limits(path, &k, jf.and_then(|f| f.limits.clone()), j, &actuator)?;
        let controller = resolve_controller(
            path,
            &k,
            jf,
            &actuator,
            &command,
            &limits,
            file.drive.estimator_bandwidth_hz,
        )?;
        let backdrive = match jf.and_then(|f| f.backdrive.clone()) {
            None => Backdrive::None,
            Some(b) => {
                let prof = |p: ProfileFile, name: &str| {
                    Profile::new(p)
                        .map_err(|(key, why)| err(path, k(&format!("backdrive.{name}.{key}")), why))
                };
                match (b.speed_rad_s, b.torque_nm) {
                    (Some(_), Some(_)) => {
                        return Err(err(
                            path,
                            k("backdrive"),
                            "give speed_rad_s or torque_nm, not both",
                        ))
                    }
                    (None, None) => {
                        return Err(err(path, k("backdrive"), "needs speed_rad_s or torque_nm"))
                    }
                    (Some(sp), None) => Backdrive::Speed {
                        profile: prof(sp, "speed_rad_s")?,
                        servo_nms_per_rad: positive(
                            path,
                            &k("backdrive.servo_damping_nms_per_rad"),
                            b.servo_damping_nms_per_rad.unwrap_or(1e4),
                        )?,
                    },
                    (None, Some(tq)) => {
                        if b.servo_damping_nms_per_rad.is_some() {
                            return Err(err(
                                path,
                                k("backdrive.servo_damping_nms_per_rad"),
                                "only a speed backdrive has a servo",
                            ));
                        }
                        Backdrive::Torque(prof(tq, "torque_nm")?)
                    }
                }
            }
        };
        joints.push(JointSetup {
            joint: id,
            name: j.name.clone(),
            q0,
            qd0,
            damping_nms_per_rad: damping,
            friction_nm: j.friction,
            actuator,
            spec,
            omega1_0_rad_s: omega1_0,
            command,
            backdrive,
            controller,
            limits,
        });
    }

    if file.drive.watchdog_missed_periods == 0 {
        return Err(err(
            path,
            "drive.watchdog_missed_periods",
            "must be at least 1",
        ));
    }
    if file.drive.stale_after_periods == 0 {
        return Err(err(path, "drive.stale_after_periods", "must be at least 1"));
    }
    positive(
        path,
        "drive.estimator_bandwidth_hz",
        file.drive.estimator_bandwidth_hz,
    )?;
    non_negative(path, "drive.gage_noise_nm", file.drive.gage_noise_nm)?;
    finite(path, "drive.mock_rad_s_per_v", file.drive.mock_rad_s_per_v)?;
    if file.drive.encoder_counts_per_rev == Some(0) {
        return Err(err(
            path,
            "drive.encoder_counts_per_rev",
            "must be at least 1 (leave it out for exact angles)",
        ));
    }

    if !file.cuffs.is_empty() && file.patient.is_none() {
        return Err(err(path, "cuffs", "cuffs need a [patient] to strap to"));
    }
    let q0_of = |name: &str| joints.iter().find(|j| j.name == name).map(|j| j.q0);
    let patient = match &file.patient {
        Some(pf) => Some(patient::resolve_patient(
            path,
            pf,
            &file.cuffs,
            &robot,
            &q0_of,
        )?),
        None => None,
    };
    let controller = match &file.controller {
        Some(cf) => {
            if let Some(j) = file.joints.iter().find(|(_, j)| j.command.is_some()) {
                return Err(err(
                    path,
                    format!("joints.{}.command", j.0),
                    "a [controller] sets the voltages: remove the command profile",
                ));
            }
            let names: Vec<(String, f64)> = joints.iter().map(|j| (j.name.clone(), j.q0)).collect();
            Some(patient::resolve_controller(path, cf, &names)?)
        }
        None => None,
    };
    let safety = patient::resolve_safety(
        path,
        &file.safety.clone().unwrap_or_default(),
        patient.as_ref().map_or(&[][..], |p| &p.cuffs[..]),
    )?;
    let task = resolve_task(path, &file.task, duration_s)?;
    Ok(Scenario {
        patient,
        controller,
        safety,
        task,
        name,
        description: file.description,
        source: path.to_path_buf(),
        robot,
        duration_s,
        gravity_m_s2: file.gravity_m_s2,
        dt_s,
        substeps: file.integration.substeps,
        coupling,
        stepping,
        output: file.output,
        joints,
        sweep: file.sweep,
        drive: file.drive,
    })
}

fn optional_positive(path: &Path, key: &str, v: Option<f64>) -> Result<Option<f64>, ScenarioError> {
    v.map(|v| positive(path, key, v)).transpose()
}

/// `[joints.NAME.limits]` with the URDF's limits and the actuator's supply as defaults.
fn resolve_limits(
    path: &Path,
    k: &dyn Fn(&str) -> String,
    file: Option<LimitsFile>,
    joint: &crate::model::Joint,
    actuator: &ActuatorModel,
) -> Result<JointLimits, ScenarioError> {
    let f = file.unwrap_or_default();
    let kl = |s: &str| k(&format!("limits.{s}"));
    let supply = actuator.drive().and_then(|d| d.supply_voltage_v);
    let b1 = match actuator {
        ActuatorModel::Sva(p) => Some(p.b1_nms_per_rad),
        _ => None,
    };
    let urdf = if joint.kind == JointKind::Continuous {
        None
    } else {
        joint.limit.map(|l| (l.lower, l.upper))
    };
    let lower = f.min_position_rad.or(urdf.map(|u| u.0));
    let upper = f.max_position_rad.or(urdf.map(|u| u.1));
    let position_rad = match (lower, upper) {
        (None, None) => None,
        (lo, hi) => {
            let lo = finite(
                path,
                &kl("min_position_rad"),
                lo.unwrap_or(f64::NEG_INFINITY).max(-1e300),
            )?;
            let hi = finite(
                path,
                &kl("max_position_rad"),
                hi.unwrap_or(f64::INFINITY).min(1e300),
            )?;
            if lo >= hi {
                return Err(err(
                    path,
                    kl("min_position_rad"),
                    format!("the position range [{lo}, {hi}] is empty"),
                ));
            }
            Some((lo, hi))
        }
    };
    Ok(JointLimits {
        max_voltage_v: optional_positive(path, &kl("max_voltage_v"), f.max_voltage_v.or(supply))?,
        max_current_a: optional_positive(path, &kl("max_current_a"), f.max_current_a)?,
        position_rad,
        max_speed_rad_s: optional_positive(
            path,
            &kl("max_speed_rad_s"),
            f.max_speed_rad_s.or(joint.velocity_limit),
        )?,
        max_torque_nm: optional_positive(
            path,
            &kl("max_torque_nm"),
            f.max_torque_nm.or(joint.effort_limit),
        )?,
        b1_nms_per_rad: b1,
    })
}

/// `[joints.NAME.controller]` checked against the joint's actuator, command and limits.
fn resolve_controller(
    path: &Path,
    k: &dyn Fn(&str) -> String,
    jf: Option<&JointFile>,
    actuator: &ActuatorModel,
    command: &Profile,
    limits: &JointLimits,
    default_bandwidth_hz: f64,
) -> Result<ControllerSpec, ScenarioError> {
    let kc = |s: &str| k(&format!("controller.{s}"));
    let given = jf.and_then(|f| f.controller.clone());
    let f = given.clone().unwrap_or_default();
    // Keys each kind leaves unused: an error rather than silently ignored.
    let torque_keys = [
        ("kp_v_per_nm", f.kp_v_per_nm.is_some()),
        ("ki_v_per_nm_s", f.ki_v_per_nm_s.is_some()),
        ("max_voltage_v", f.max_voltage_v.is_some()),
        ("b1_nms_per_rad", f.b1_nms_per_rad.is_some()),
        ("feedforward", f.feedforward.is_some()),
    ];
    let impedance_keys = [
        ("stiffness_nm_per_rad", f.stiffness_nm_per_rad.is_some()),
        ("damping_nms_per_rad", f.damping_nms_per_rad.is_some()),
        ("max_torque_nm", f.max_torque_nm.is_some()),
        ("target_rad", f.target_rad.is_some()),
    ];
    let unused: Vec<&str> = match f.kind {
        ControllerKind::OpenLoop => torque_keys
            .iter()
            .chain(&impedance_keys)
            .chain(&[("target_nm", f.target_nm.is_some())])
            .filter(|k| k.1)
            .map(|k| k.0)
            .collect(),
        ControllerKind::Torque => impedance_keys.iter().filter(|k| k.1).map(|k| k.0).collect(),
        ControllerKind::Impedance => [("target_nm", f.target_nm.is_some())]
            .iter()
            .filter(|k| k.1)
            .map(|k| k.0)
            .collect(),
    };
    if let Some(key) = unused.first() {
        return Err(err(
            path,
            kc(key),
            format!("is not a key of a controller of type {:?}", f.kind),
        ));
    }
    if f.kind != ControllerKind::OpenLoop && jf.is_some_and(|f| f.command.is_some()) {
        return Err(err(
            path,
            k("command"),
            "a torque or impedance controller computes Vin itself: remove the command profile or use type = \"open_loop\"",
        ));
    }
    let bandwidth = positive(
        path,
        &kc("estimator_bandwidth_hz"),
        f.estimator_bandwidth_hz.unwrap_or(default_bandwidth_hz),
    )?;
    let ActuatorModel::Sva(p) = actuator else {
        if given.is_some() {
            return Err(err(
                path,
                k("controller"),
                format!(
                    "the damper-torque controllers need an SVA on this joint (its actuator is '{}')",
                    actuator.kind_name()
                ),
            ));
        }
        return Ok(match actuator {
            ActuatorModel::None => ControllerSpec::Passive,
            _ => ControllerSpec::OpenLoop {
                vin: command.clone(),
                estimate: None,
            },
        });
    };
    if f.kind == ControllerKind::OpenLoop {
        return Ok(ControllerSpec::OpenLoop {
            vin: command.clone(),
            estimate: Some((p.b1_nms_per_rad, bandwidth)),
        });
    }
    let required = |key: &str, v: Option<f64>| {
        v.ok_or_else(|| {
            err(
                path,
                kc(key),
                format!("is required for a {:?} controller", f.kind),
            )
        })
    };
    let max_voltage_v = match f.max_voltage_v.or(limits.max_voltage_v) {
        Some(v) => positive(path, &kc("max_voltage_v"), v)?,
        None => {
            return Err(err(
                path,
                kc("max_voltage_v"),
                "the torque loop needs an output limit for its anti-windup: set controller.max_voltage_v, limits.max_voltage_v or actuator.drive.supply_voltage_v",
            ))
        }
    };
    let d = &p.drive;
    let params = TorqueLoopParams {
        b1_nms_per_rad: positive(
            path,
            &kc("b1_nms_per_rad"),
            f.b1_nms_per_rad.unwrap_or(p.b1_nms_per_rad),
        )?,
        kp_v_per_nm: non_negative(
            path,
            &kc("kp_v_per_nm"),
            required("kp_v_per_nm", f.kp_v_per_nm)?,
        )?,
        ki_v_per_nm_s: non_negative(path, &kc("ki_v_per_nm_s"), f.ki_v_per_nm_s.unwrap_or(0.0))?,
        max_voltage_v,
        estimator_bandwidth_hz: bandwidth,
        feedforward: f.feedforward.unwrap_or(true).then_some(MotorModel {
            gkt_nm_per_a: d.gear_ratio * d.torque_constant_nm_per_a,
            resistance_ohm: d.resistance_ohm,
        }),
    };
    let target = |key: &str, t: Option<ProfileFile>| -> Result<Profile, ScenarioError> {
        let t = t.ok_or_else(|| {
            err(
                path,
                kc(key),
                format!("is required for a {:?} controller", f.kind),
            )
        })?;
        Profile::new(t).map_err(|(sub, why)| err(path, kc(&format!("{key}.{sub}")), why))
    };
    Ok(match f.kind {
        ControllerKind::Torque => ControllerSpec::Torque {
            target_nm: target("target_nm", f.target_nm.clone())?,
            params,
        },
        _ => ControllerSpec::Impedance {
            law: ImpedanceParams {
                stiffness_nm_per_rad: non_negative(
                    path,
                    &kc("stiffness_nm_per_rad"),
                    required("stiffness_nm_per_rad", f.stiffness_nm_per_rad)?,
                )?,
                damping_nms_per_rad: non_negative(
                    path,
                    &kc("damping_nms_per_rad"),
                    f.damping_nms_per_rad.unwrap_or(0.0),
                )?,
                max_torque_nm: optional_positive(
                    path,
                    &kc("max_torque_nm"),
                    f.max_torque_nm.or(limits.max_torque_nm),
                )?,
                target_rad: target("target_rad", f.target_rad.clone())?,
            },
            params,
        },
    })
}

/// Sets the dotted `key` of a scenario table to `value`, creating tables on the way
/// (used by sweeps; the result is resolved again, so a bad value gets the usual error).
pub fn set_key(
    path: &Path,
    table: &mut toml::Table,
    key: &str,
    value: toml::Value,
) -> Result<(), ScenarioError> {
    let parts: Vec<&str> = key.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(err(
            path,
            format!("sweep.axis.key '{key}'"),
            "empty component in dotted key",
        ));
    }
    let mut t = table;
    for p in &parts[..parts.len() - 1] {
        let entry = t
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        t = entry.as_table_mut().ok_or_else(|| {
            err(
                path,
                format!("sweep.axis.key '{key}'"),
                format!("'{p}' is not a table in the scenario"),
            )
        })?;
    }
    t.insert(parts[parts.len() - 1].to_string(), value);
    Ok(())
}
