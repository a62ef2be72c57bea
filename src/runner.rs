//! The fixed-step loop: command → actuators → physics → actuators finish → record.
//!
//! [`Sim`] is the mutable state of one run (the multibody and every actuator state); the
//! [`Scenario`] is the immutable model it is stepped against. Nothing here does I/O: each
//! logged sample goes to a [`Sink`] as a [`Frame`], and what a sink does with it (keep it in
//! a [`RunLog`], stream it to files or a viewer) is decided at the edge.

use crate::actuator::{ActuatorModel, ActuatorOutputs, ActuatorState, JointLoad, Pending};
use crate::monitor::{Event, LimitMonitor};
use crate::physics::{DofLoad, Physics, PhysicsError};
use crate::scenario::Scenario;
use nalgebra::Isometry3;

/// A run that could not go on.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// Building the multibody failed.
    #[error(transparent)]
    Physics(#[from] PhysicsError),
    /// A state became NaN or infinite, or absurdly large.
    #[error("{scenario}: simulation diverged at t = {t_s:.6} s: joint '{joint}' {quantity} = {value} (check the parameters and the initial state, or try a smaller integration.dt_s)")]
    Diverged {
        /// Scenario file.
        scenario: String,
        /// Simulated time, s.
        t_s: f64,
        /// Joint name.
        joint: String,
        /// Which state.
        quantity: &'static str,
        /// Its value.
        value: f64,
    },
    /// The sink (a file or viewer writer) failed; its message names the file.
    #[error("{0}")]
    Sink(SinkError),
}

/// What a [`Sink`] fails with: its own error, boxed so the runner never sees file types.
pub type SinkError = Box<dyn std::error::Error + Send + Sync>;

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
}

/// Receives what a run logs: frames at the logging rate and events when they happen.
pub trait Sink {
    /// Whether frames should carry link poses (costs a copy per link per frame).
    fn wants_link_poses(&self) -> bool {
        false
    }
    /// A logged sample.
    fn frame(&mut self, frame: &Frame) -> Result<(), SinkError>;
    /// An event (a limit crossed, …) at the step it happened, logged or not.
    fn event(&mut self, _event: &Event) -> Result<(), SinkError> {
        Ok(())
    }
}

/// The per-joint quantities logged at each sample.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct JointSample {
    /// Motor terminal voltage after the supply limit, V.
    pub vin_v: f64,
    /// Gearbox output speed ω1, rad/s.
    pub omega1_rad_s: f64,
    /// Joint speed ω2, rad/s.
    pub omega2_rad_s: f64,
    /// Actuator torque on the joint, N·m.
    pub tau_nm: f64,
    /// Gearbox output angle θ1, rad.
    pub theta1_rad: f64,
    /// Joint angle θ2, rad.
    pub theta2_rad: f64,
    /// Motor current, A.
    pub current_a: f64,
}

/// Everything a run logged: sample times and, per sample, one [`JointSample`] per joint.
#[derive(Debug, Clone, Default)]
pub struct RunLog {
    /// Joint names, in the order of the samples.
    pub joint_names: Vec<String>,
    /// Sample times, s.
    pub times_s: Vec<f64>,
    /// `samples[k][j]`: sample k of joint j.
    pub samples: Vec<Vec<JointSample>>,
}

impl Sink for RunLog {
    fn frame(&mut self, frame: &Frame) -> Result<(), SinkError> {
        self.times_s.push(frame.t_s);
        self.samples.push(frame.joints.to_vec());
        Ok(())
    }
}

impl RunLog {
    /// An empty log for the joints of `scn`.
    pub fn for_scenario(scn: &Scenario) -> Self {
        RunLog {
            joint_names: scn.joints.iter().map(|j| j.name.clone()).collect(),
            ..Default::default()
        }
    }

    /// The last sample of joint `j`.
    pub fn last(&self, j: usize) -> Option<JointSample> {
        self.samples.last().map(|s| s[j])
    }
}

/// The mutable state of one run.
pub struct Sim {
    /// The multibody.
    pub physics: Physics,
    /// One actuator state per joint of the scenario.
    pub actuators: Vec<ActuatorState>,
    /// Simulated time, s.
    pub t_s: f64,
    loads: Vec<DofLoad>,
    pending: Vec<Pending>,
}

/// Bound on any state magnitude: past it a run is called diverged even if still finite
/// (rad/s or rad; a real arm never gets near).
const DIVERGENCE_BOUND: f64 = 1e6;

impl Sim {
    /// The initial state of `scn`.
    pub fn new(scn: &Scenario) -> Result<Self, RunError> {
        let q0: Vec<f64> = scn.joints.iter().map(|j| j.q0).collect();
        let qd0: Vec<f64> = scn.joints.iter().map(|j| j.qd0).collect();
        let mut physics = Physics::build(&scn.robot, scn.gravity_m_s2, &q0, &qd0)?;
        let friction: Vec<f64> = scn.joints.iter().map(|j| j.friction_nm).collect();
        physics.set_dry_friction(&friction);
        let actuators = scn
            .joints
            .iter()
            .map(|j| j.actuator.initial_state(j.omega1_0_rad_s, j.q0))
            .collect();
        let n = scn.joints.len();
        Ok(Sim {
            physics,
            actuators,
            t_s: 0.0,
            loads: vec![DofLoad::default(); n],
            pending: vec![Pending::None; n],
        })
    }

    /// The logged quantities of joint `j` now.
    pub fn sample(&self, scn: &Scenario, j: usize) -> JointSample {
        let js = &scn.joints[j];
        let omega2 = self.physics.qd(j);
        let vin = js.command.value(self.t_s);
        let o: ActuatorOutputs = js.actuator.outputs(&self.actuators[j], vin, omega2);
        JointSample {
            vin_v: o.vin_v,
            omega1_rad_s: o.omega1_rad_s,
            omega2_rad_s: omega2,
            tau_nm: o.tau_nm,
            theta1_rad: o.theta1_rad,
            theta2_rad: self.physics.q(j),
            current_a: o.current_a,
        }
    }

    /// Advances one substep of length `h`.
    pub fn substep(&mut self, scn: &Scenario, h: f64) -> Result<(), RunError> {
        let theta = scn.coupling.theta();
        let t0 = self.t_s;
        let t1 = t0 + h;
        for (j, js) in scn.joints.iter().enumerate() {
            let omega2 = self.physics.qd(j);
            let (v0, v1) = saturated_pair(&js.actuator, js.command.value(t0), js.command.value(t1));
            let v_theta = (1.0 - theta) * v0 + theta * v1;
            let (load, pending): (JointLoad, Pending) =
                js.actuator
                    .prepare(&self.actuators[j], v_theta, omega2, h, scn.coupling);
            // The joint's own viscous damping, weighted like the actuator coupling.
            let b = js.damping_nms_per_rad;
            self.loads[j] = DofLoad {
                force: load.force - (1.0 - theta) * b * omega2,
                damping: load.damping + theta * b,
            };
            self.pending[j] = pending;
        }
        self.physics.step(h, &self.loads);
        self.t_s = t1;
        for (j, js) in scn.joints.iter().enumerate() {
            let omega2 = self.physics.qd(j);
            let v1 = saturated_pair(&js.actuator, 0.0, js.command.value(t1)).1;
            js.actuator.finish(
                &mut self.actuators[j],
                &self.pending[j],
                omega2,
                v1,
                h,
                scn.coupling,
            );
        }
        self.check_finite(scn)
    }

    fn check_finite(&self, scn: &Scenario) -> Result<(), RunError> {
        for (j, js) in scn.joints.iter().enumerate() {
            let checks: [(&'static str, f64); 3] = [
                ("angle theta2_rad", self.physics.q(j)),
                ("speed omega2_rad_s", self.physics.qd(j)),
                (
                    "gearbox speed omega1_rad_s",
                    match &self.actuators[j] {
                        ActuatorState::Sva(s) => s.omega1_rad_s,
                        ActuatorState::None => 0.0,
                    },
                ),
            ];
            for (quantity, value) in checks {
                if !value.is_finite() || value.abs() > DIVERGENCE_BOUND {
                    return Err(RunError::Diverged {
                        scenario: scn.source.display().to_string(),
                        t_s: self.t_s,
                        joint: js.name.clone(),
                        quantity,
                        value,
                    });
                }
            }
        }
        Ok(())
    }
}

fn saturated_pair(act: &ActuatorModel, v0: f64, v1: f64) -> (f64, f64) {
    match act {
        ActuatorModel::Sva(p) => (p.drive.saturate(v0), p.drive.saturate(v1)),
        ActuatorModel::None => (0.0, 0.0),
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
/// [`Logging::FinalOnly`] the final state alone.
pub fn run_with(scn: &Scenario, logging: Logging, sink: &mut dyn Sink) -> Result<(), RunError> {
    let mut sim = Sim::new(scn)?;
    let n_steps = scn.n_steps();
    let h = scn.dt_s / scn.substeps as f64;
    let n_links = scn.robot.links.len();
    let mut poses = Vec::with_capacity(if sink.wants_link_poses() { n_links } else { 0 });
    let mut samples = vec![JointSample::default(); scn.joints.len()];
    let mut monitor = LimitMonitor::new(scn);
    let check_every_step = monitor.is_active();
    let mut events = Vec::new();
    let mut emit = |sim: &Sim, k: usize, samples: &mut Vec<JointSample>, log: bool| {
        for (j, s) in samples.iter_mut().enumerate() {
            *s = sim.sample(scn, j);
        }
        events.clear();
        monitor.check(k, sim.t_s, samples, &mut events);
        for e in &events {
            sink.event(e).map_err(RunError::Sink)?;
        }
        if log {
            poses.clear();
            if sink.wants_link_poses() {
                poses.extend((0..n_links).map(|l| sim.physics.link_pose(l)));
            }
            sink.frame(&Frame {
                step: k,
                t_s: sim.t_s,
                joints: samples,
                link_poses: &poses,
            })
            .map_err(RunError::Sink)?;
        }
        Ok::<(), RunError>(())
    };
    emit(&sim, 0, &mut samples, matches!(logging, Logging::Every(_)))?;
    for k in 1..=n_steps {
        for s in 0..scn.substeps {
            // Times are recomputed from the step count so they do not drift by round-off.
            let t_end = (k - 1) as f64 * scn.dt_s + (s + 1) as f64 * h;
            let hh = t_end - sim.t_s;
            sim.substep(scn, hh)?;
            sim.t_s = t_end;
        }
        let log = match logging {
            Logging::Every(n) => k % n as usize == 0,
            Logging::FinalOnly => k == n_steps,
        };
        // Limits are checked at every step, so events carry the time they happened even
        // when the step is not logged; with no limits to check, unlogged steps cost nothing.
        if log || check_every_step {
            emit(&sim, k, &mut samples, log)?;
        }
    }
    if n_steps == 0 && logging == Logging::FinalOnly {
        emit(&sim, 0, &mut samples, true)?;
    }
    Ok(())
}
