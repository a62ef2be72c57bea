//! The control loop of `svasim drive`: read → control → write → record, once per control
//! period, against any [`Driver`].
//!
//! The loop knows nothing of the hardware behind the driver: the simulator and a replayed
//! log advance in `write` (as fast as possible), a udp drive paces the loop on its own
//! clock (real time). The safety layer, when the driver is wrapped in one, trips inside
//! `read` and overrides the commands in `write` of the same period. The session guard
//! deactivates the driver on every exit path.

use crate::control::{ControllerSpec, JointControlState, JointControllers};
use crate::format::spool::{Spool, SpoolError};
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
    /// What the periods were handed to failed (a file could not be written, or the run was
    /// interrupted); the driver was deactivated before returning.
    #[error("{0}")]
    Sink(crate::sim::runner::SinkError),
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
    let mut kept = DriveLog::default();
    let mut log = run_into(driver, law, periods, faults, &mut kept)?;
    log.times_s = kept.times_s;
    log.fresh = kept.fresh;
    log.samples = kept.samples;
    Ok(log)
}

/// Receives each period of a drive session as it runs (a file writer keeps memory flat in
/// the session's length; [`DriveLog`] keeps every period).
pub trait PeriodSink {
    /// Period at drive time `t_s`, whether its measurement was fresh, one sample per joint.
    fn period(
        &mut self,
        t_s: f64,
        fresh: bool,
        samples: &[DriveSample],
    ) -> Result<(), crate::sim::runner::SinkError>;
}

impl PeriodSink for DriveLog {
    fn period(
        &mut self,
        t_s: f64,
        fresh: bool,
        samples: &[DriveSample],
    ) -> Result<(), crate::sim::runner::SinkError> {
        self.times_s.push(t_s);
        self.fresh.push(fresh);
        self.samples.push(samples.to_vec());
        Ok(())
    }
}

/// [`run_with_faults`], each period handed to `sink` instead of kept: the returned log has
/// the session's counts, events and report, and no samples.
pub fn run_into(
    driver: &mut Driver,
    law: &mut JointControllers,
    periods: usize,
    faults: &[Fault],
    sink: &mut dyn PeriodSink,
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
    let mut samples = Vec::with_capacity(names.len());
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
        samples.clear();
        samples.extend((0..names.len()).map(|j| DriveSample {
            measured: m.joints[j],
            command: commands[j],
            written: written[j],
            control: law.state(j),
            truth: truth.as_ref().map(|t| t[j]),
        }));
        sink.period(m.t_s, m.fresh, &samples)
            .map_err(DriveError::Sink)?;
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

/// The step metrics of `y` (sampled at `t`) for a step from `y0` to `y1` at `t_step`
/// ([`StepAccumulator`] over the samples in memory).
pub fn step_metrics(t: &[f64], y: &[f64], t_step: f64, y0: f64, y1: f64) -> StepMetrics {
    let mut acc = StepAccumulator::new(t_step, y0, y1, Spool::in_memory(1));
    let nan = StepMetrics {
        step: y1 - y0,
        rise_time_s: f64::NAN,
        overshoot_percent: f64::NAN,
        steady_error: f64::NAN,
    };
    // An in-memory spool fails only if misused, which this does not do.
    for (&tt, &v) in t.iter().zip(y) {
        if acc.push(tt, v).is_err() {
            return nan;
        }
    }
    acc.metrics().unwrap_or(nan)
}

/// [`StepMetrics`] gathered sample by sample: the 10 % and 90 % crossings and the peak as
/// they come, the samples after the step in a [`Spool`] (a file, so memory stays flat in
/// the run's length) for the mean over their last tenth, read back once at the end.
pub struct StepAccumulator {
    t_step: f64,
    y0: f64,
    y1: f64,
    /// Samples at or after the step.
    n: usize,
    cross_10: Option<f64>,
    cross_90: Option<f64>,
    /// Largest fraction of the step reached.
    peak: f64,
    after: Spool,
}

impl StepAccumulator {
    /// A step from `y0` to `y1` at `t_step`; `after` (one value a row) takes the samples
    /// from the step on.
    pub fn new(t_step: f64, y0: f64, y1: f64, after: Spool) -> Self {
        StepAccumulator {
            t_step,
            y0,
            y1,
            n: 0,
            cross_10: None,
            cross_90: None,
            peak: f64::MIN,
            after,
        }
    }

    /// Adds the sample `y` at `t`.
    pub fn push(&mut self, t: f64, y: f64) -> Result<(), SpoolError> {
        if t < self.t_step {
            return Ok(());
        }
        let frac = (y - self.y0) / (self.y1 - self.y0);
        if frac >= 0.1 && self.cross_10.is_none() {
            self.cross_10 = Some(t);
        }
        if frac >= 0.9 && self.cross_90.is_none() {
            self.cross_90 = Some(t);
        }
        self.peak = self.peak.max(frac);
        self.n += 1;
        self.after.row(t, &[y])
    }

    /// The metrics of the samples so far: the steady error is the mean over the last tenth
    /// (at least one) of the samples after the step, NaN if there were none.
    pub fn metrics(&mut self) -> Result<StepMetrics, SpoolError> {
        let tail = (self.n / 10).max(1);
        let mut steady_error = f64::NAN;
        if self.n > 0 {
            self.after.rewind()?;
            let mut v = [0.0];
            let mut sum = 0.0;
            for k in 0..self.n {
                if self.after.next(&mut v)?.is_none() {
                    break;
                }
                if k >= self.n - tail {
                    sum += v[0] - self.y1;
                }
            }
            steady_error = sum / tail as f64;
        }
        Ok(StepMetrics {
            step: self.y1 - self.y0,
            rise_time_s: match (self.cross_10, self.cross_90) {
                (Some(a), Some(b)) => b - a,
                _ => f64::NAN,
            },
            overshoot_percent: (100.0 * (self.peak - 1.0)).max(0.0),
            steady_error,
        })
    }
}

/// The largest |τ̂ − τ| over the samples from `t_from` on, and the RMS over the same span,
/// for joint `j` of a log with simulated truth (N·m); `None` without truth.
pub fn estimate_error(log: &DriveLog, j: usize, t_from: f64) -> Option<(f64, f64)> {
    let mut acc = EstimateError::new(t_from);
    for (t, s) in log.times_s.iter().zip(&log.samples) {
        acc.push(*t, &s[j]);
    }
    acc.value()
}

/// [`estimate_error`] gathered period by period.
#[derive(Debug, Clone, Copy)]
pub struct EstimateError {
    t_from: f64,
    max: f64,
    sq: f64,
    n: usize,
    without_truth: bool,
}

impl EstimateError {
    /// Nothing seen; samples before `t_from` will not count.
    pub fn new(t_from: f64) -> Self {
        EstimateError {
            t_from,
            max: 0.0,
            sq: 0.0,
            n: 0,
            without_truth: false,
        }
    }

    /// Adds the joint's sample at drive time `t_s`.
    pub fn push(&mut self, t_s: f64, s: &DriveSample) {
        if t_s < self.t_from {
            return;
        }
        match s.truth {
            Some(truth) => {
                let e = s.control.tau_nm - truth.tau_nm;
                self.max = self.max.max(e.abs());
                self.sq += e * e;
                self.n += 1;
            }
            None => self.without_truth = true,
        }
    }

    /// (max, RMS), N·m; `None` if a sample had no truth or none counted.
    pub fn value(&self) -> Option<(f64, f64)> {
        (!self.without_truth && self.n > 0).then(|| (self.max, (self.sq / self.n as f64).sqrt()))
    }
}

/// What a drive summary computes from the periods, gathered as they come: per joint the
/// estimate error and, for joints whose summary has step metrics, a [`StepAccumulator`]
/// (its samples spooled to a file where [`DriveStats::new`] is given a folder, so that
/// memory does not grow with the session's length).
#[derive(Default)]
pub struct DriveStats {
    t0_s: Option<f64>,
    errors: Vec<EstimateError>,
    /// Per joint: `Some` if its step response is measured.
    steps: Vec<Option<StepAccumulator>>,
    /// Per joint, after [`DriveStats::finish`]: its step metrics.
    step_metrics: Vec<Option<StepMetrics>>,
    /// Per joint: whether its first sample had simulated truth.
    first_has_truth: Vec<bool>,
}

/// A joint's step target: (step time, s; value before; value after), in the signal's unit.
pub type StepTarget = (f64, f64, f64);

impl DriveStats {
    /// For joints with a step target (`targets[j]`, times from the first period) whose
    /// summary measures the step response. With `spool` (a folder and a name), their samples
    /// are spooled to hidden files there, unlinked at once; without, kept in memory.
    pub fn new(
        targets: &[Option<StepTarget>],
        spool: Option<(&std::path::Path, &str)>,
    ) -> Result<Self, SpoolError> {
        let steps = targets
            .iter()
            .enumerate()
            .map(|(j, t)| {
                t.map(|(at_s, y0, y1)| {
                    let after = match spool {
                        Some((dir, name)) => Spool::create(dir, &format!("{name}.step-{j}"), 1)?,
                        None => Spool::in_memory(1),
                    };
                    Ok(StepAccumulator::new(at_s, y0, y1, after))
                })
                .transpose()
            })
            .collect::<Result<Vec<_>, SpoolError>>()?;
        Ok(DriveStats {
            t0_s: None,
            errors: vec![EstimateError::new(0.0); targets.len()],
            steps,
            step_metrics: Vec::new(),
            first_has_truth: Vec::new(),
        })
    }

    /// Computes the step metrics of every joint that has them (reading back its spool).
    pub fn finish(&mut self) -> Result<(), SpoolError> {
        self.step_metrics = self
            .steps
            .iter_mut()
            .map(|s| s.as_mut().map(StepAccumulator::metrics).transpose())
            .collect::<Result<_, _>>()?;
        Ok(())
    }

    /// Joint `j`'s estimate error (max, RMS), N·m; `None` without simulated truth.
    pub fn estimate_error(&self, j: usize) -> Option<(f64, f64)> {
        self.errors.get(j).and_then(EstimateError::value)
    }

    /// Joint `j`'s step metrics (of the simulated truth's torque where there is one, else
    /// of the controller's estimate), once [`DriveStats::finish`] ran; `None` if it has no
    /// step target or no period came.
    pub fn step_metrics(&self, j: usize) -> Option<StepMetrics> {
        self.step_metrics
            .get(j)
            .copied()
            .flatten()
            .filter(|_| self.t0_s.is_some())
    }

    /// Whether joint `j`'s first sample had simulated truth.
    pub fn measured_by_truth(&self, j: usize) -> bool {
        self.first_has_truth.get(j).copied().unwrap_or(false)
    }
}

impl PeriodSink for DriveStats {
    fn period(
        &mut self,
        t_s: f64,
        _fresh: bool,
        samples: &[DriveSample],
    ) -> Result<(), crate::sim::runner::SinkError> {
        let t0 = *self.t0_s.get_or_insert(t_s);
        if self.first_has_truth.is_empty() {
            self.first_has_truth = samples.iter().map(|s| s.truth.is_some()).collect();
        }
        for (j, s) in samples.iter().enumerate() {
            if let Some(e) = self.errors.get_mut(j) {
                e.push(t_s, s);
            }
            if let Some(Some(acc)) = self.steps.get_mut(j) {
                acc.push(t_s - t0, s.truth.map_or(s.control.tau_nm, |t| t.tau_nm))?;
            }
        }
        Ok(())
    }
}
