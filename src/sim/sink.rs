//! What a run hands out as it goes: the [`Logging`] that says which samples it logs, the
//! [`Frame`] of one logged sample, the [`Sink`] that receives frames, events and the
//! accuracy report, and [`RunLog`], the sink that keeps everything in memory.

use crate::physics::contact::ContactSample;
use crate::scenario::Scenario;
use crate::sim::monitor::Event;
use crate::sim::sample::{CuffSample, JointSample, PatientSample};
use crate::sim::state::SinkError;
use crate::sim::stepping::AccuracyReport;
use nalgebra::Isometry3;

/// Whether and how densely a run keeps its samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Logging {
    /// Keep only the final sample (sweeps, benchmarks).
    FinalOnly,
    /// Keep every n-th step (and t = 0).
    Every(u32),
}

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
    /// With contact: every pair of the collision world in this state (the scenario's pair
    /// order; inactive pairs included); empty without contact.
    pub contacts: &'a [ContactSample],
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

/// Most samples [`RunLog::for_run`] reserves room for before the run.
const RESERVE_CAP: usize = 1 << 16;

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

    /// An empty log for a run of `scn` logged as `logging`, with room for every sample the
    /// run will keep, so that keeping one costs only its copy.
    pub fn for_run(scn: &Scenario, logging: Logging) -> Self {
        let mut log = RunLog::for_scenario(scn);
        // Capped: the step count comes from the scenario, and reserving what a hostile one
        // asks for would abort before the first step; past the cap the vectors grow.
        let capacity = match logging {
            Logging::Every(n) => (scn.n_steps() / n.max(1) as usize).saturating_add(2),
            Logging::FinalOnly => 1,
        }
        .min(RESERVE_CAP);
        log.times_s.reserve(capacity);
        log.samples.reserve(capacity);
        if scn.patient.is_some() {
            log.cuffs.reserve(capacity);
            log.patient.reserve(capacity);
            log.hand_m.reserve(capacity);
        }
        log
    }

    /// The last sample of joint `j`.
    pub fn last(&self, j: usize) -> Option<JointSample> {
        self.samples.last().map(|s| s[j])
    }
}
