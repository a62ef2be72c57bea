//! The scenario file as written: the serde types of every table (`[integration]`,
//! `[output]`, `[joints.NAME]` and its sub-tables, `[drive]`, `[sweep]`, `[task]`) and
//! their defaults. Unknown keys are rejected here; values are checked by the resolution.

use super::actuator::ActuatorFile;
use super::patient;
use crate::signal::profile::ProfileFile;
use serde::Deserialize;
use std::collections::BTreeMap;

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
    /// `"articulated"` (default) or `"rapier"`: the multibody engine (see
    /// [`crate::physics`]).
    pub engine: Option<EngineFile>,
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

/// `[integration] engine` as spelled in a file.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum EngineFile {
    /// svasim's articulated-body engine.
    Articulated,
    /// rapier3d-f64's multibodies.
    Rapier,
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
    /// Dormand–Prince 5(4) on the arm and its rotors (non-stiff scenarios only).
    Dopri5,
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
            engine: None,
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

/// `distribution` of a `[[population.parameter]]`.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum DistributionKind {
    /// Uniform on `[low, high]`.
    Uniform,
    /// Normal of `mean` and `sd`, truncated to `[low, high]`.
    Normal,
    /// One of `values`, with `weights` (default equal).
    Choice,
    /// Always `value`.
    Fixed,
}

/// `[[population.parameter]]`: one sampled key. The keys a distribution does not use are
/// refused when the scenario is resolved (`scenario::population`).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PopulationParameterFile {
    /// Dotted key into this scenario file, as in `[[sweep.axis]]`; an array entry by its
    /// index, e.g. `patient.behaviours[0].peak_nm`.
    pub key: String,
    /// `"uniform"`, `"normal"`, `"choice"` or `"fixed"`.
    pub distribution: DistributionKind,
    /// Uniform, normal: the lower bound.
    pub low: Option<f64>,
    /// Uniform, normal: the upper bound.
    pub high: Option<f64>,
    /// Normal: the mean.
    pub mean: Option<f64>,
    /// Normal: the standard deviation (before truncation).
    pub sd: Option<f64>,
    /// Choice: the values (strings or numbers, as the key expects).
    pub values: Option<Vec<toml::Value>>,
    /// Choice: a weight per value (default equal).
    pub weights: Option<Vec<f64>>,
    /// Fixed: the value.
    pub value: Option<toml::Value>,
}

/// `[population]`: a sampled population of runs for `svasim population`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PopulationFile {
    /// The seed of the Latin hypercube (0 to 2^63 − 1).
    pub seed: i64,
    /// Patients sampled (each run once per grid cell).
    pub size: i64,
    /// The sampled keys.
    #[serde(default)]
    pub parameter: Vec<PopulationParameterFile>,
    /// Actuator kinds every patient is run with (every actuated joint swapped, as
    /// `svasim compare` does; default: the scenario's own).
    pub actuators: Option<Vec<String>>,
    /// Grid axes crossed with the population (as `[[sweep.axis]]`).
    #[serde(default)]
    pub grid: Vec<SweepAxisFile>,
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
    /// An optional sampled population for `svasim population`.
    pub population: Option<PopulationFile>,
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
    /// Body contact settings (see [`crate::scenario::contact`]).
    pub contact: Option<super::contact::ContactFile>,
    /// Fixed objects of the world (a table, a body-part fixture).
    #[serde(default)]
    pub environment: Vec<super::contact::EnvironmentFile>,
    /// Faults injected during the run (default: none).
    #[serde(default)]
    pub faults: Vec<super::faults::FaultFile>,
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

fn default_gravity() -> [f64; 3] {
    [0.0, 0.0, -9.81]
}
