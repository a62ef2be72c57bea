//! The control loop of `svasim drive`: read → control → write → record, once per control
//! period, against any [`Driver`].
//!
//! The loop knows nothing of the hardware behind the driver: the simulator and a replayed
//! log advance in `write` (as fast as possible), a udp drive paces the loop on its own
//! clock (real time). The safety layer, when the driver is wrapped in one, trips inside
//! `read` and overrides the commands in `write` of the same period. The session guard
//! deactivates the driver on every exit path.

use crate::control::{ControllerSpec, JointControlState, JointControllers};
use crate::hw::mock::{MockFaults, MockHardware};
use crate::hw::replay::ReplayHardware;
use crate::hw::safety::{SafetyConfig, SafetyLayer};
use crate::hw::simulated::{SimHardware, SimSensors};
use crate::hw::udp::{UdpConfig, UdpHardware};
use crate::hw::{
    Driver, DriverError, DriverSpec, Hardware, JointCommand, Measurement, SafetyEvent,
};
use crate::scenario::faults::{Fault, FaultKind};
use crate::scenario::Scenario;
use crate::sim::runner::JointSample;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

/// One logged period of one joint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveSample {
    /// The measurement read this period.
    pub measured: crate::hw::JointMeasurement,
    /// The controller's command (before the safety layer).
    pub command: JointCommand,
    /// What the hardware was sent (after limits and the safe state).
    pub written: JointCommand,
    /// The controller's estimates and target.
    pub control: JointControlState,
    /// The simulated truth, if the hardware has one.
    pub truth: Option<JointSample>,
}

/// Everything one drive run logged.
#[derive(Debug, Clone, Default)]
pub struct DriveLog {
    /// Joint names.
    pub joint_names: Vec<String>,
    /// Drive time of each period's measurement, s.
    pub times_s: Vec<f64>,
    /// Whether each period's measurement was fresh.
    pub fresh: Vec<bool>,
    /// `samples[k][j]`: period k, joint j.
    pub samples: Vec<Vec<DriveSample>>,
    /// Periods run.
    pub periods: usize,
    /// Safety events in order.
    pub events: Vec<SafetyEvent>,
    /// The driver's report (counters, replay errors, safety summary).
    pub report: crate::hw::report::HardwareReport,
    /// Whether the loop ended early on Ctrl-C.
    pub interrupted: bool,
}

/// Why a drive run stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum DriveError {
    /// The driver failed; the driver was deactivated (motors shorted) before returning.
    #[error("{0}")]
    Driver(#[from] DriverError),
}

/// The controller specs of a scenario, one per joint.
pub fn controller_specs(scn: &Scenario) -> Vec<ControllerSpec> {
    scn.joints.iter().map(|j| j.controller.clone()).collect()
}

/// Runs `law` against `driver` for `periods` control periods (fewer if the hardware is
/// bounded, e.g. a log, or on Ctrl-C): configure → activate → loop → deactivate.
///
/// On an error mid-run the session guard deactivates the driver (safe state, release)
/// before the error is returned; the log up to the error is lost with it, as a failed run
/// must not look complete.
pub fn run(
    driver: &mut Driver,
    law: &mut JointControllers,
    periods: usize,
) -> Result<DriveLog, DriveError> {
    run_with_faults(driver, law, periods, &[])
}

/// [`run`] with the scenario's faults: the gain faults act on the controllers here (from
/// the first period whose measurement is at or after their `t_s`, as in a run); the other
/// kinds act in the simulated hardware itself.
pub fn run_with_faults(
    driver: &mut Driver,
    law: &mut JointControllers,
    periods: usize,
    faults: &[Fault],
) -> Result<DriveLog, DriveError> {
    let mut gain_faults: Vec<(f64, usize, f64)> = faults
        .iter()
        .filter_map(|f| match f.kind {
            FaultKind::Gain { factor } => Some((f.t_s, f.joint, factor)),
            _ => None,
        })
        .collect();
    driver.configure()?;
    let names = driver.hardware().joint_names();
    let periods = driver
        .hardware()
        .periods_available()
        .map_or(periods, |p| p.min(periods));
    let mut log = DriveLog {
        joint_names: names.clone(),
        ..Default::default()
    };
    // No reserve from `periods`: it comes from the scenario (and a hostile one could ask
    // for more than memory holds); the vectors grow as the run does.
    let mut session = driver.activate()?;
    for _ in 0..periods {
        let m: Measurement = session.read()?;
        // Like `sim::protection`'s firing: due at the period reaching t_s, despite round-off.
        gain_faults.retain(|&(t_s, j, factor)| {
            let due = t_s <= m.t_s + 1e-9;
            if due {
                law.scale_gains(j, factor);
            }
            !due
        });
        let commands = law.update(&m);
        let truth = session.hardware().truth();
        session.write(&commands)?;
        let written = session
            .hardware()
            .last_written()
            .unwrap_or_else(|| commands.clone());
        log.times_s.push(m.t_s);
        log.fresh.push(m.fresh);
        log.samples.push(
            (0..names.len())
                .map(|j| DriveSample {
                    measured: m.joints[j],
                    command: commands[j],
                    written: written[j],
                    control: law.state(j),
                    truth: truth.as_ref().map(|t| t[j]),
                })
                .collect(),
        );
        log.periods += 1;
        // Ctrl-C (the safety layer's flag) or SIGTERM (util::interrupt).
        if session.hardware().stop_requested() || crate::util::interrupt::requested() {
            log.interrupted = true;
            break;
        }
    }
    log.events = session.hardware().safety_events();
    session.deactivate()?;
    log.report = driver.hardware().report();
    Ok(log)
}

/// How `svasim drive` builds its driver.
#[derive(Debug, Clone)]
pub struct DriveOptions {
    /// Which hardware.
    pub spec: DriverSpec,
    /// Udp: local address to bind (default 127.0.0.1, any port).
    pub bind: Option<std::net::SocketAddr>,
    /// Replay: the torque-gage calibration table (default `<LOG>.calibration.csv` if present).
    pub calibration: Option<std::path::PathBuf>,
    /// Ctrl-C flag for the safety layer.
    pub interrupt: Option<Arc<AtomicBool>>,
}

/// The safety layer's settings from a scenario.
pub fn safety_config(scn: &Scenario) -> SafetyConfig {
    SafetyConfig {
        joints: scn.joints.iter().map(|j| j.limits).collect(),
        watchdog_missed_periods: scn.drive.watchdog_missed_periods,
        estimator_bandwidth_hz: scn.drive.estimator_bandwidth_hz,
    }
}

/// The sim driver's sensors from a scenario.
pub fn sim_sensors(scn: &Scenario) -> SimSensors {
    SimSensors {
        encoder_counts_per_rev: scn.drive.encoder_counts_per_rev,
        gage_noise_nm: scn.drive.gage_noise_nm,
        noise_seed: scn.drive.noise_seed,
    }
}

/// The hardware `opts` names for `scn`, without the safety layer.
pub fn build_hardware(
    scn: &Scenario,
    opts: &DriveOptions,
) -> Result<Box<dyn Hardware>, DriverError> {
    let names: Vec<String> = scn.joints.iter().map(|j| j.name.clone()).collect();
    Ok(match &opts.spec {
        DriverSpec::Sim => Box::new(SimHardware::new(scn.clone(), sim_sensors(scn))),
        DriverSpec::Mock => Box::new(
            MockHardware::new(
                names,
                scn.dt_s,
                scn.drive.mock_rad_s_per_v,
                MockFaults::default(),
            )
            .0,
        ),
        DriverSpec::Replay(log) => Box::new(ReplayHardware::open(
            scn.clone(),
            log,
            opts.calibration.as_deref(),
        )?),
        DriverSpec::Udp(peer) => Box::new(UdpHardware::new(UdpConfig {
            peer: *peer,
            bind: opts.bind.unwrap_or_else(|| ([127, 0, 0, 1], 0).into()),
            period_s: scn.dt_s,
            stale_after_periods: scn.drive.stale_after_periods,
            joint_names: names,
        })),
    })
}

/// `svasim drive` runs each joint's `[joints.NAME.controller]` against the robot alone;
/// a scenario with `[patient]`, `[[cuffs]]` or a robot `[controller]` would lose them (the
/// joints open loop at 0 V, no patient, no verdict), so it is refused, naming what would be
/// dropped.
pub fn refuse_dropped_sections(scn: &Scenario) -> Result<(), DriverError> {
    let mut dropped = Vec::new();
    if let Some(p) = &scn.patient {
        dropped.push("[patient]");
        if !p.cuffs.is_empty() {
            dropped.push("[[cuffs]]");
        }
    }
    if scn.controller.is_some() {
        dropped.push("[controller]");
    }
    if dropped.is_empty() {
        return Ok(());
    }
    Err(DriverError::Scenario(format!(
        "{}: {}: svasim drive does not run the patient, the cuffs or the robot [controller] (only each joint's [joints.NAME.controller]), so it would drive the arm without them and give no verdict; use svasim run",
        scn.source.display(),
        dropped.join(", ")
    )))
}

/// The driver `opts` names for `scn`, wrapped in the scenario's safety layer; refuses a
/// scenario whose patient, cuffs or robot controller it would drop
/// ([`refuse_dropped_sections`]).
pub fn build_driver(scn: &Scenario, opts: &DriveOptions) -> Result<Driver, DriverError> {
    refuse_dropped_sections(scn)?;
    if !scn.faults.is_empty() && !matches!(opts.spec, DriverSpec::Sim) {
        return Err(DriverError::Scenario(format!(
            "{}: faults: [[faults]] are injected into the simulated arm only; drive it with --driver sim",
            scn.source.display()
        )));
    }
    let hw = build_hardware(scn, opts)?;
    Ok(Driver::new(Box::new(SafetyLayer::new(
        hw,
        safety_config(scn),
        opts.interrupt.clone(),
    ))))
}

/// Rise time, overshoot and steady error of a step response.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StepMetrics {
    /// Step size (final minus initial target), in the signal's unit.
    pub step: f64,
    /// 10 % → 90 % rise time, s (NaN if it never gets there).
    pub rise_time_s: f64,
    /// Peak beyond the final target, % of the step (0 if none).
    pub overshoot_percent: f64,
    /// Mean error over the last 10 % of the run, in the signal's unit.
    pub steady_error: f64,
}

/// The step metrics of `y` (sampled at `t`) for a step from `y0` to `y1` at `t_step`.
pub fn step_metrics(t: &[f64], y: &[f64], t_step: f64, y0: f64, y1: f64) -> StepMetrics {
    let step = y1 - y0;
    let frac = |v: f64| (v - y0) / step;
    let after: Vec<(f64, f64)> = t
        .iter()
        .zip(y)
        .filter(|(&tt, _)| tt >= t_step)
        .map(|(&tt, &v)| (tt, v))
        .collect();
    let cross = |level: f64| after.iter().find(|(_, v)| frac(*v) >= level).map(|p| p.0);
    let rise_time_s = match (cross(0.1), cross(0.9)) {
        (Some(a), Some(b)) => b - a,
        _ => f64::NAN,
    };
    let peak = after.iter().map(|(_, v)| frac(*v)).fold(f64::MIN, f64::max);
    let tail = &after[after.len() - (after.len() / 10).max(1)..];
    let steady_error = tail.iter().map(|(_, v)| v - y1).sum::<f64>() / tail.len() as f64;
    StepMetrics {
        step,
        rise_time_s,
        overshoot_percent: (100.0 * (peak - 1.0)).max(0.0),
        steady_error,
    }
}

/// The largest |τ̂ − τ| over the samples from `t_from` on, and the RMS over the same span,
/// for joint `j` of a log with simulated truth (N·m); `None` without truth.
pub fn estimate_error(log: &DriveLog, j: usize, t_from: f64) -> Option<(f64, f64)> {
    let mut max = 0.0f64;
    let mut sq = 0.0;
    let mut n = 0usize;
    for (t, s) in log.times_s.iter().zip(&log.samples) {
        if *t < t_from {
            continue;
        }
        let e = s[j].control.tau_nm - s[j].truth?.tau_nm;
        max = max.max(e.abs());
        sq += e * e;
        n += 1;
    }
    (n > 0).then(|| (max, (sq / n as f64).sqrt()))
}
