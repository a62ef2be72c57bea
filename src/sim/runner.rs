//! The fixed-step loop: command → actuators → physics → actuators finish → record.
//!
//! [`Sim`] is the mutable state of one run (the multibody and every actuator state); the
//! [`Scenario`] is the immutable model it is stepped against. Nothing here does I/O: each
//! logged sample goes to a [`Sink`] as a [`Frame`], and what a sink does with it (keep it in
//! a [`RunLog`], stream it to files or a viewer) is decided at the edge.

use crate::scenario::Scenario;
use crate::sim::monitor::{Event, LimitMonitor};
pub use crate::sim::sample::{CuffSample, JointSample, PatientSample};
pub use crate::sim::state::{PatientSim, RunError, SimSnapshot, SimState, SinkError};
use crate::sim::stepping::{AccuracyReport, Stepper};
use nalgebra::Isometry3;

/// One logged sample of the whole arm.
#[derive(Debug, Clone, Copy)]
pub struct Frame<'a> {
    /// Step index: 0 is the initial state, k the state after k steps of `dt_s`.
    pub step: usize,
    /// Simulated time, s.
    pub t_s: f64,
    /// One sample per scenario joint, in scenario order.
    pub joints: &'a [JointSample],
    /// World pose of every link, by `LinkId` index (the root included); empty unless the
    /// sink asked for poses ([`Sink::wants_link_poses`]).
    pub link_poses: &'a [Isometry3<f64>],
    /// With a patient, the world pose of every link of the patient's arm (by `LinkId` index
    /// of its model); empty unless the sink asked for poses.
    pub patient_link_poses: &'a [Isometry3<f64>],
    /// With a patient: each cuff, each patient joint, and the hand position (m, world).
    pub patient: Option<(&'a [CuffSample], &'a [PatientSample], [f64; 3])>,
}

/// Receives what a run logs: frames at the logging rate and events when they happen.
pub trait Sink {
    /// Whether frames should carry link poses (costs a copy per link per frame).
    fn wants_link_poses(&self) -> bool {
        false
    }
    /// A logged sample.
    fn frame(&mut self, frame: &Frame) -> Result<(), SinkError>;
    /// Whether the sink wants [`Sink::observe`] at every substep (the full-rate safety and
    /// task checks); a sink that only writes files says no and costs nothing extra.
    fn observes(&self) -> bool {
        false
    }
    /// The state after every substep of the run (and the initial state), logged or not:
    /// `link_poses` and `patient_link_poses` are empty. Called before [`Sink::frame`] for
    /// a sample that is also logged.
    fn observe(&mut self, _frame: &Frame) -> Result<(), SinkError> {
        Ok(())
    }
    /// An event (a limit crossed, …) at the step it happened, logged or not.
    fn event(&mut self, _event: &Event) -> Result<(), SinkError> {
        Ok(())
    }
    /// The run's accuracy report, once, after the last frame.
    fn accuracy(&mut self, _report: &AccuracyReport) -> Result<(), SinkError> {
        Ok(())
    }
}

/// Everything a run logged: sample times and, per sample, one [`JointSample`] per joint
/// (and, with a patient, one [`CuffSample`] per cuff, one [`PatientSample`] per patient
/// joint and the hand position).
#[derive(Debug, Clone, Default)]
pub struct RunLog {
    /// Joint names, in the order of the samples.
    pub joint_names: Vec<String>,
    /// Sample times, s.
    pub times_s: Vec<f64>,
    /// `samples[k][j]`: sample k of joint j.
    pub samples: Vec<Vec<JointSample>>,
    /// Cuff names.
    pub cuff_names: Vec<String>,
    /// `cuffs[k][c]`: sample k of cuff c.
    pub cuffs: Vec<Vec<CuffSample>>,
    /// Patient joint names.
    pub patient_joint_names: Vec<String>,
    /// `patient[k][i]`: sample k of patient joint i.
    pub patient: Vec<Vec<PatientSample>>,
    /// The patient's hand end point (3rd metacarpale) at each sample, m (world).
    pub hand_m: Vec<[f64; 3]>,
    /// What the run estimated of its own error (set when the run completes).
    pub accuracy: Option<AccuracyReport>,
}

impl Sink for RunLog {
    fn frame(&mut self, frame: &Frame) -> Result<(), SinkError> {
        self.times_s.push(frame.t_s);
        self.samples.push(frame.joints.to_vec());
        if let Some((cuffs, patient, hand)) = frame.patient {
            self.cuffs.push(cuffs.to_vec());
            self.patient.push(patient.to_vec());
            self.hand_m.push(hand);
        }
        Ok(())
    }
    fn accuracy(&mut self, report: &AccuracyReport) -> Result<(), SinkError> {
        self.accuracy = Some(*report);
        Ok(())
    }
}

impl RunLog {
    /// An empty log for the joints of `scn`.
    pub fn for_scenario(scn: &Scenario) -> Self {
        let mut log = RunLog {
            joint_names: scn.joints.iter().map(|j| j.name.clone()).collect(),
            ..Default::default()
        };
        if let Some(p) = &scn.patient {
            log.cuff_names = p.cuffs.iter().map(|c| c.name.clone()).collect();
            log.patient_joint_names = p.model.joints.iter().map(|j| j.name.clone()).collect();
        }
        log
    }

    /// The last sample of joint `j`.
    pub fn last(&self, j: usize) -> Option<JointSample> {
        self.samples.last().map(|s| s[j])
    }
}

/// A run's state and its stepping method: what the loop, the drivers and the impedance
/// measurement advance. Reads and writes of the state go through [`SimState`] (`Deref`).
pub struct Sim {
    /// The multibody, actuators and patient.
    pub state: SimState,
    /// The method's working memory and accuracy report.
    pub stepper: Stepper,
}

impl std::ops::Deref for Sim {
    type Target = SimState;
    fn deref(&self) -> &SimState {
        &self.state
    }
}

impl std::ops::DerefMut for Sim {
    fn deref_mut(&mut self) -> &mut SimState {
        &mut self.state
    }
}

/// Which control period [`Sim::period`] advances, and so the end time of each substep.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Period {
    /// Step k (1-based) of the scenario's grid, from (k − 1)·dt to k·dt: the substep ends
    /// are recomputed from the step count so that they do not drift by round-off.
    Step(usize),
    /// From `t0` to `t1` (a replayed log's own sample times), in equal substeps.
    Span(f64, f64),
}

/// Where [`Sim::period`] takes the terminal voltages from.
pub enum PeriodCommand<'a> {
    /// The scenario's own: its `[controller]` (run once at the start of the period, the
    /// voltage held over it) or each joint's command profile.
    Scenario,
    /// A driver's: fills the voltage of every joint (before the supply limit) from the
    /// state at the start of each substep.
    PerSubstep(&'a mut dyn FnMut(&SimState, &mut Vec<f64>)),
}

impl Period {
    fn substep_end(self, scn: &Scenario, s: u32) -> f64 {
        match self {
            Period::Step(k) => {
                let h = scn.dt_s / scn.substeps as f64;
                (k - 1) as f64 * scn.dt_s + (s + 1) as f64 * h
            }
            Period::Span(t0, t1) => t0 + (t1 - t0) * (s + 1) as f64 / scn.substeps as f64,
        }
    }
}

impl Sim {
    /// Advances one control period by the scenario's substeps and stepping method: the one
    /// period every caller uses (the run loop, the impedance measurement, the simulated and
    /// replayed drives). `after(sim, s)` sees the state after substep `s`.
    pub fn period(
        &mut self,
        scn: &Scenario,
        period: Period,
        mut command: PeriodCommand,
        after: &mut dyn FnMut(&Sim, u32) -> Result<(), RunError>,
    ) -> Result<(), RunError> {
        if matches!(command, PeriodCommand::Scenario) {
            self.control(scn);
        }
        let mut vins = Vec::new();
        for s in 0..scn.substeps {
            let t_end = period.substep_end(scn, s);
            let h = t_end - self.t_s;
            match &mut command {
                PeriodCommand::Scenario => self.advance(scn, h)?,
                PeriodCommand::PerSubstep(fill) => {
                    fill(&self.state, &mut vins);
                    self.advance_with(scn, h, |j, _| vins[j])?;
                }
            }
            self.t_s = t_end;
            after(self, s)?;
        }
        Ok(())
    }

    /// The initial state of `scn`.
    pub fn new(scn: &Scenario) -> Result<Self, RunError> {
        Ok(Sim {
            state: SimState::new(scn)?,
            stepper: Stepper::default(),
        })
    }

    /// Advances `h` under the scenario's command profiles (or the controller's held
    /// voltages) by the scenario's stepping method.
    pub fn advance(&mut self, scn: &Scenario, h: f64) -> Result<(), RunError> {
        if scn.controller.is_some() {
            let held = std::mem::take(&mut self.state.vin_held);
            let r = self.advance_with(scn, h, |j, _| held[j]);
            self.state.vin_held = held;
            r
        } else {
            self.advance_with(scn, h, |j, t| scn.joints[j].command.value(t))
        }
    }

    /// Advances `h` with `vin(j, t)` the terminal voltages, by the scenario's stepping
    /// method (see [`crate::sim::stepping`]).
    pub fn advance_with(
        &mut self,
        scn: &Scenario,
        h: f64,
        vin: impl Fn(usize, f64) -> f64,
    ) -> Result<(), RunError> {
        self.stepper.advance(&mut self.state, scn, h, &vin)
    }
}

/// Whether and how densely a run keeps its samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Logging {
    /// Keep only the final sample (sweeps, benchmarks).
    FinalOnly,
    /// Keep every n-th step (and t = 0).
    Every(u32),
}

/// Runs `scn` from its initial state to `duration_s` and keeps the logged samples in memory.
pub fn run(scn: &Scenario, logging: Logging) -> Result<RunLog, RunError> {
    let mut log = RunLog::for_scenario(scn);
    if let Logging::Every(n) = logging {
        let capacity = scn.n_steps() / n as usize + 2;
        log.times_s.reserve(capacity);
        log.samples.reserve(capacity);
    }
    run_with(scn, logging, &mut log)?;
    Ok(log)
}

/// Runs `scn` from its initial state to `duration_s`, handing each logged sample to `sink`
/// as it is taken (so a long run needs no more memory than a short one) and every event at
/// the step it happens. With [`Logging::Every`]`(n)` the frames are steps 0, n, 2n, …; with
/// [`Logging::FinalOnly`] the final state alone. A sink that [`Sink::observes`] also sees
/// the state after every substep, whatever the logging: the full-rate checks.
pub fn run_with(scn: &Scenario, logging: Logging, sink: &mut dyn Sink) -> Result<(), RunError> {
    let mut sim = Sim::new(scn)?;
    let n_steps = scn.n_steps();
    let n_links = scn.robot.links.len();
    let mut poses = Vec::with_capacity(if sink.wants_link_poses() { n_links } else { 0 });
    let n_patient_links = scn.patient.as_ref().map_or(0, |p| p.model.arm.links.len());
    let mut patient_poses = Vec::with_capacity(n_patient_links);
    let mut samples = vec![JointSample::default(); scn.joints.len()];
    let mut cuff_samples = Vec::new();
    let mut patient_samples = Vec::new();
    let mut monitor = LimitMonitor::new(scn);
    let check_every_step = monitor.is_active();
    let observes = sink.observes();
    let mut events = Vec::new();
    // `observe`: hand the state to the full-rate checks; `limits`: run the URDF limit
    // monitor (at step ends); `log`: write a frame.
    let mut emit = |sim: &Sim,
                    k: usize,
                    samples: &mut Vec<JointSample>,
                    observe: bool,
                    limits: bool,
                    log: bool| {
        if !(observe || limits || log) {
            return Ok(());
        }
        for (j, s) in samples.iter_mut().enumerate() {
            *s = sim.sample(scn, j);
        }
        let hand = sim.patient_sample_into(scn, &mut cuff_samples, &mut patient_samples);
        let patient = hand.map(|hand| (cuff_samples.as_slice(), patient_samples.as_slice(), hand));
        if observe {
            sink.observe(&Frame {
                step: k,
                t_s: sim.t_s,
                joints: samples,
                link_poses: &[],
                patient_link_poses: &[],
                patient,
            })
            .map_err(RunError::Sink)?;
        }
        if limits {
            events.clear();
            monitor.check(k, sim.t_s, samples, &mut events);
            for e in &events {
                sink.event(e).map_err(RunError::Sink)?;
            }
        }
        if log {
            poses.clear();
            patient_poses.clear();
            if sink.wants_link_poses() {
                poses.extend((0..n_links).map(|l| sim.physics.link_pose(l)));
                if let Some(ps) = &sim.patient {
                    patient_poses
                        .extend((0..n_patient_links).map(|l| sim.physics.arm_link_pose(ps.arm, l)));
                }
            }
            sink.frame(&Frame {
                step: k,
                t_s: sim.t_s,
                joints: samples,
                link_poses: &poses,
                patient_link_poses: &patient_poses,
                patient,
            })
            .map_err(RunError::Sink)?;
        }
        Ok::<(), RunError>(())
    };
    sim.control(scn);
    let log0 = matches!(logging, Logging::Every(_)) || n_steps == 0;
    emit(&sim, 0, &mut samples, observes, true, log0)?;
    for k in 1..=n_steps {
        sim.period(
            scn,
            Period::Step(k),
            PeriodCommand::Scenario,
            &mut |sim, s| {
                if observes && s + 1 < scn.substeps {
                    emit(sim, k, &mut samples, true, false, false)?;
                }
                Ok(())
            },
        )?;
        let log = match logging {
            Logging::Every(n) => k % n as usize == 0,
            Logging::FinalOnly => k == n_steps,
        };
        // Limits are checked at every step, so events carry the time they happened even
        // when the step is not logged; with nothing to check, unlogged steps cost nothing.
        emit(
            &sim,
            k,
            &mut samples,
            observes,
            check_every_step || log,
            log,
        )?;
    }
    sink.accuracy(&sim.stepper.report).map_err(RunError::Sink)
}
