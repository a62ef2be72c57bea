//! What a run ends with: complete or diverged, the full-rate safety and task reports, the
//! state at the end of the simulation, and the verdict — for every run, the worst ones
//! included.
//!
//! [`simulate`] runs a scenario through any [`Sink`] (files, a viewer, memory) and checks
//! the safety limits and the task at every substep, whatever the sink logs, so the verdict
//! cannot depend on the logging rate. A run whose state goes non-finite or past its bound
//! is not an error: it stops there, its outputs are kept up to that point, and its
//! outcome says where and why it diverged; its verdict is FAIL.

use crate::analysis::metrics::{PathDeviation, SafetyMonitor, SafetyReport, Violation};
use crate::scenario::Scenario;
use crate::sim::protection::ProtectionReport;
use crate::sim::runner::{self, Frame, JointSample, Logging, RunError, RunLog, Sink, SinkError};
use crate::sim::stepping::AccuracyReport;
use crate::sim::task::{TaskMonitor, TaskReport};

/// Where and why a run diverged.
#[derive(Debug, Clone, PartialEq)]
pub struct Divergence {
    /// Simulated time of the first bad state, s.
    pub t_s: f64,
    /// The state: `joint '<name>' <quantity>` (the quantity with its unit).
    pub what: String,
    /// Its value there.
    pub value: f64,
}

impl Divergence {
    /// As a safety violation (limit: the bound the state crossed, NaN for non-finite).
    pub fn violation(&self) -> Violation {
        Violation {
            t_s: self.t_s,
            what: format!("simulation diverged: {}", self.what),
            value: self.value,
            limit: f64::NAN,
        }
    }
}

/// The verdict of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// Complete, and no checked limit was exceeded.
    Pass,
    /// A limit was exceeded, or the run diverged.
    Fail,
    /// Complete, but nothing to judge: no patient, so no safety limits (the run's own
    /// integrity was checked, and held).
    NotApplicable,
}

impl Verdict {
    /// `PASS`, `FAIL`, `NOT_APPLICABLE`.
    pub fn as_str(self) -> &'static str {
        match self {
            Verdict::Pass => "PASS",
            Verdict::Fail => "FAIL",
            Verdict::NotApplicable => "NOT_APPLICABLE",
        }
    }
}

/// Everything a run ends with besides what its sink kept.
#[derive(Debug, Clone)]
pub struct RunOutcome {
    /// `None` for a complete run.
    pub divergence: Option<Divergence>,
    /// Time of the last state checked (the end of the run, or the last good state before
    /// the divergence), s.
    pub t_end_s: f64,
    /// The state at `t_end_s`: the end of the simulation, not the last logged row.
    pub final_joints: Vec<JointSample>,
    /// With a patient, the safety report over every substep (the divergence included).
    pub safety: Option<SafetyReport>,
    /// The task report over every substep.
    pub task: TaskReport,
    /// With a reaching patient and a reference path, the hand path deviation from the
    /// unassisted reach, (max, RMS), m, over every substep.
    pub transparency: Option<(f64, f64)>,
    /// The stepping method's accuracy report (complete runs).
    pub accuracy: Option<AccuracyReport>,
    /// With contact but nothing to judge (no patient, no body region): every pair's metrics
    /// (judged runs carry theirs in `safety`).
    pub unjudged_contacts: Vec<crate::analysis::metrics::ContactMetrics>,
    /// With faults: when they fired, and the protective stop (kept when the run diverged).
    pub protection: Option<ProtectionReport>,
    /// States checked (one per substep, plus the initial state).
    pub states_checked: usize,
    /// What was checked at every one of them, for the summary.
    pub checked: &'static str,
}

impl RunOutcome {
    /// Whether the run reached `duration_s`.
    pub fn complete(&self) -> bool {
        self.divergence.is_none()
    }

    /// The verdict.
    pub fn verdict(&self) -> Verdict {
        match (&self.safety, &self.divergence) {
            (_, Some(_)) => Verdict::Fail,
            (Some(r), None) if !r.pass() => Verdict::Fail,
            (Some(_), None) => Verdict::Pass,
            (None, None) => Verdict::NotApplicable,
        }
    }

    /// The first violation: the divergence if the run diverged, else the earliest limit
    /// crossed.
    pub fn first_violation(&self) -> Option<Violation> {
        self.divergence
            .as_ref()
            .map(Divergence::violation)
            .or_else(|| self.safety.as_ref().and_then(|r| r.first().cloned()))
    }

    /// One console line: the verdict and its first violation.
    pub fn verdict_line(&self) -> String {
        match (&self.safety, &self.divergence) {
            (Some(r), _) => crate::analysis::metrics::verdict_line(r),
            (None, Some(d)) => format!(
                "verdict: FAIL: the simulation diverged at t = {:.6} s: {} = {:.4e}\n",
                d.t_s, d.what, d.value
            ),
            (None, None) => {
                "verdict: NOT_APPLICABLE (no patient: no safety limits to check)\n".into()
            }
        }
    }
}

/// The full-rate checks wrapped around a sink: every substep's state goes to the safety
/// and task monitors (and the hand path comparison), frames and events to the inner sink.
struct Observer<'a, 's> {
    inner: &'s mut dyn Sink,
    safety: Option<SafetyMonitor<'a>>,
    task: TaskMonitor<'a>,
    deviation: Option<PathDeviation<'a>>,
    last: Vec<JointSample>,
    last_t_s: f64,
    states: usize,
    accuracy: Option<AccuracyReport>,
}

impl Sink for Observer<'_, '_> {
    fn wants_link_poses(&self) -> bool {
        self.inner.wants_link_poses()
    }
    fn observes(&self) -> bool {
        true
    }
    fn observe(&mut self, frame: &Frame) -> Result<(), SinkError> {
        self.states += 1;
        self.last_t_s = frame.t_s;
        self.last.clear();
        self.last.extend_from_slice(frame.joints);
        self.task.push(frame.t_s, frame.joints);
        if let Some(s) = &mut self.safety {
            s.push_contacts(
                frame.t_s,
                frame.contacts,
                frame.patient.map_or(&[], |p| p.0),
            );
        }
        if let Some((cuffs, joints, hand)) = frame.patient {
            if let Some(s) = &mut self.safety {
                s.push(frame.t_s, cuffs, joints);
            }
            if let Some(d) = &mut self.deviation {
                d.push(hand);
            }
        }
        if self.inner.observes() {
            self.inner.observe(frame)?;
        }
        Ok(())
    }
    fn frame(&mut self, frame: &Frame) -> Result<(), SinkError> {
        self.inner.frame(frame)
    }
    fn event(&mut self, event: &crate::sim::monitor::Event) -> Result<(), SinkError> {
        self.inner.event(event)
    }
    fn accuracy(&mut self, report: &AccuracyReport) -> Result<(), SinkError> {
        self.accuracy = Some(*report);
        self.inner.accuracy(report)
    }
}

/// Runs `scn` through `sink` (logging as `logging` says) with the safety and task checks
/// at every substep; given the unassisted run's hand path at every substep
/// ([`reference_hand_path`]), the hand path deviation from it too.
///
/// A diverged run is an outcome, not an error: the sink has had every frame up to the
/// divergence. Errors are what stops a run from being judged at all: the multibody could
/// not be built, or the sink failed.
pub fn simulate(
    scn: &Scenario,
    logging: Logging,
    sink: &mut dyn Sink,
    reference_hand_m: Option<&[[f64; 3]]>,
) -> Result<RunOutcome, RunError> {
    let mut obs = Observer {
        inner: sink,
        // With contact the monitor also runs where nothing is judged, for the metrics.
        safety: (scn.judges_safety() || scn.contact.is_some()).then(|| SafetyMonitor::new(scn)),
        task: TaskMonitor::new(scn),
        deviation: reference_hand_m.map(PathDeviation::new),
        last: Vec::with_capacity(scn.joints.len()),
        last_t_s: 0.0,
        states: 0,
        accuracy: None,
    };
    // The loop of `runner::run_with`, open so that what the faults and the protective stop
    // did is kept when the run diverges too.
    let mut protection = None;
    let result = (|| {
        let mut run = runner::Run::new(scn, logging, &mut obs)?;
        let stepped = loop {
            match run.step() {
                Ok(true) => {}
                Ok(false) => break Ok(()),
                Err(e) => break Err(e),
            }
        };
        protection = Some(run.protection());
        stepped?;
        run.finish()
    })();
    let divergence = match result {
        Ok(()) => None,
        Err(RunError::Diverged {
            t_s,
            joint,
            quantity,
            value,
            ..
        }) => Some(Divergence {
            t_s,
            what: format!("joint '{joint}' {quantity}"),
            value,
        }),
        Err(e) => return Err(e),
    };
    let mut safety = obs.safety.map(SafetyMonitor::finish);
    // A run with nothing to judge keeps its contact metrics, not a verdict.
    let unjudged_contacts = match safety.take_if(|_| !scn.judges_safety()) {
        Some(r) => r.contacts,
        None => Vec::new(),
    };
    if let (Some(r), Some(d)) = (safety.as_mut(), &divergence) {
        r.divergence = Some(d.violation());
    }
    Ok(RunOutcome {
        unjudged_contacts,
        divergence,
        t_end_s: obs.last_t_s,
        final_joints: obs.last,
        safety,
        task: obs.task.finish(),
        transparency: obs.deviation.map(|d| d.finish()),
        accuracy: obs.accuracy,
        protection: protection.filter(|_| !scn.faults.is_empty()),
        states_checked: obs.states,
        checked: match (&scn.patient, scn.safety.interaction_torque_limit_nm) {
            (None, _) => "every substep: divergence (no patient, so no safety limits)",
            (Some(_), None) => "every substep: cuff force, pressure and contact energy; patient range of motion and speed; divergence",
            (Some(_), Some(_)) => "every substep: cuff force, pressure and contact energy; patient range of motion, speed and interaction torque; divergence",
        },
    })
}

/// [`simulate`] into memory: the log at `logging` and the outcome.
pub fn simulate_in_memory(
    scn: &Scenario,
    logging: Logging,
    reference_hand_m: Option<&[[f64; 3]]>,
) -> Result<(RunLog, RunOutcome), RunError> {
    let mut log = RunLog::for_scenario(scn);
    let outcome = simulate(scn, logging, &mut log, reference_hand_m)?;
    Ok((log, outcome))
}

/// The hand path of the unassisted reference run (the patient unstrapped) at every
/// substep, when the patient reaches (`None` otherwise): the transparency reference of
/// [`simulate`]. Only the hand positions are kept (24 bytes a substep).
pub fn reference_hand_path(scn: &Scenario) -> Result<Option<Vec<[f64; 3]>>, RunError> {
    struct Hand(Vec<[f64; 3]>);
    impl Sink for Hand {
        fn observes(&self) -> bool {
            true
        }
        fn observe(&mut self, frame: &Frame) -> Result<(), SinkError> {
            if let Some((_, _, hand)) = frame.patient {
                self.0.push(hand);
            }
            Ok(())
        }
        fn frame(&mut self, _frame: &Frame) -> Result<(), SinkError> {
            Ok(())
        }
    }
    if !crate::analysis::metrics::has_reach(scn) {
        return Ok(None);
    }
    let mut hand = Hand(Vec::new());
    runner::run_with(&scn.without_cuffs(), Logging::FinalOnly, &mut hand)?;
    Ok(Some(hand.0))
}
