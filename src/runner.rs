//! The fixed-step loop: command → actuators → physics → actuators finish → record.
//!
//! [`Sim`] is the mutable state of one run (the multibody and every actuator state); the
//! [`Scenario`] is the immutable model it is stepped against. Nothing here does I/O: the
//! caller gets a [`RunLog`] and decides what to write.

use crate::actuator::{ActuatorModel, ActuatorOutputs, ActuatorState, JointLoad, Pending};
use crate::physics::{DofLoad, Physics, PhysicsError};
use crate::scenario::Scenario;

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

impl RunLog {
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

    /// The logged quantities of joint `j` now, under the scenario's own command.
    pub fn sample(&self, scn: &Scenario, j: usize) -> JointSample {
        self.sample_with(scn, j, scn.joints[j].command.value(self.t_s))
    }

    /// The logged quantities of joint `j` now, with `vin_v` the terminal voltage (before the
    /// supply limit) applied at this instant (drivers command it instead of the profile).
    pub fn sample_with(&self, scn: &Scenario, j: usize, vin_v: f64) -> JointSample {
        let js = &scn.joints[j];
        let omega2 = self.physics.qd(j);
        let o: ActuatorOutputs = js.actuator.outputs(&self.actuators[j], vin_v, omega2);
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

    /// Advances one substep of length `h` under the scenario's command profiles.
    pub fn substep(&mut self, scn: &Scenario, h: f64) -> Result<(), RunError> {
        self.substep_with(scn, h, |j, t| scn.joints[j].command.value(t))
    }

    /// Advances one substep of length `h` with `vin(j, t)` the terminal voltage of joint `j`
    /// at time `t` (before the supply limit): a driver's command instead of the profile.
    pub fn substep_with(
        &mut self,
        scn: &Scenario,
        h: f64,
        vin: impl Fn(usize, f64) -> f64,
    ) -> Result<(), RunError> {
        let theta = scn.coupling.theta();
        let t0 = self.t_s;
        let t1 = t0 + h;
        for (j, js) in scn.joints.iter().enumerate() {
            let omega2 = self.physics.qd(j);
            let (v0, v1) = saturated_pair(&js.actuator, vin(j, t0), vin(j, t1));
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
            let v1 = saturated_pair(&js.actuator, 0.0, vin(j, t1)).1;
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

/// Runs `scn` from its initial state to `duration_s`.
pub fn run(scn: &Scenario, logging: Logging) -> Result<RunLog, RunError> {
    let mut sim = Sim::new(scn)?;
    let n_steps = scn.n_steps();
    let h = scn.dt_s / scn.substeps as f64;
    let mut log = RunLog {
        joint_names: scn.joints.iter().map(|j| j.name.clone()).collect(),
        ..Default::default()
    };
    let capacity = match logging {
        Logging::FinalOnly => 1,
        Logging::Every(n) => n_steps / n as usize + 2,
    };
    log.times_s.reserve(capacity);
    log.samples.reserve(capacity);
    let record = |sim: &Sim, log: &mut RunLog| {
        log.times_s.push(sim.t_s);
        log.samples
            .push((0..scn.joints.len()).map(|j| sim.sample(scn, j)).collect());
    };
    if let Logging::Every(_) = logging {
        record(&sim, &mut log);
    }
    for k in 1..=n_steps {
        for s in 0..scn.substeps {
            // Times are recomputed from the step count so they do not drift by round-off.
            let t_end = (k - 1) as f64 * scn.dt_s + (s + 1) as f64 * h;
            let hh = t_end - sim.t_s;
            sim.substep(scn, hh)?;
            sim.t_s = t_end;
        }
        if let Logging::Every(n) = logging {
            if k % n as usize == 0 {
                record(&sim, &mut log);
            }
        }
    }
    if logging == Logging::FinalOnly {
        record(&sim, &mut log);
    }
    Ok(log)
}
