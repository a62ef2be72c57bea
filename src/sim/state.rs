//! The state of one run and its coupled substep: command → actuators → physics → cuffs and
//! patient → actuators finish.
//!
//! [`SimState`] is the mutable state of one run (the multibody, every actuator state, the
//! patient and the cuffs); the [`Scenario`] is the immutable model it is stepped against.
//! The stepping methods ([`crate::sim::stepping`]) build on its substep; the loop
//! ([`crate::sim::runner`]) on both. Nothing here does I/O.

use crate::actuator::{ActuatorOutputs, ActuatorState, JointLoad, Pending};
use crate::control::rehab::{ControlLaw, Controller, JointReading};
use crate::patient::cuff::{CuffState, CuffWrench};
use crate::patient::{behaviour, PatientState};
use crate::physics::contact::{ContactSample, ContactScratch};
use crate::physics::{ArmId, DofLoad, LinkWrench, Physics, PhysicsError};
use crate::scenario::{Backdrive, Scenario};
use crate::sim::faults::CommandFaults;
use crate::sim::sample::{CuffSample, JointSample, PatientSample};
use nalgebra::{Point3, Vector3};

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
    /// The scenario asks its integration method for what the method does not model.
    #[error("{scenario}: integration.method: {reason}")]
    Method {
        /// Scenario file.
        scenario: String,
        /// Why, and what to use instead.
        reason: String,
    },
    /// The sink (a file or viewer writer) failed; its message names the file.
    #[error("{0}")]
    Sink(SinkError),
}

/// What a [`Sink`](crate::sim::sink::Sink) fails with: its own error, boxed so the runner
/// never sees file types.
pub type SinkError = Box<dyn std::error::Error + Send + Sync>;

/// Which state [`SimState::out_of_bounds`] found bad, by index, with its quantity and value.
enum OutOfBounds {
    /// A cuff (index in the patient's cuffs) and its stretch, m.
    Cuff(usize, f64),
    /// A patient DoF.
    Patient(usize, &'static str, f64),
    /// A robot joint.
    Robot(usize, &'static str, f64),
}

/// The mutable state of the patient in a run.
pub struct PatientSim {
    /// Its multibody.
    pub arm: ArmId,
    /// Delay lines.
    pub state: PatientState,
    /// One state per cuff.
    pub cuffs: Vec<CuffState>,
    /// The cuff wrenches of the last substep.
    pub wrenches: Vec<CuffWrench>,
    /// Behaviour torque per joint over the last substep, N·m.
    pub behaviour_nm: Vec<f64>,
    /// Interaction torque per joint over the last substep, N·m.
    pub interaction_nm: Vec<f64>,
    loads: Vec<DofLoad>,
    link_wrenches: Vec<LinkWrench>,
    /// Per patient DoF: its joint's child link (`LinkId` index) and unit axis in that
    /// link's frame, looked up once (the interaction torques need them every substep).
    dof_frames: Vec<(usize, Vector3<f64>)>,
    /// The joint angles and speeds a substep hands the delay line (reused, not allocated
    /// per substep).
    q: Vec<f64>,
    qd: Vec<f64>,
}

/// The mutable state of one run: the multibody, every actuator and the patient, and the
/// coupled substep that advances them. [`crate::sim::period::Sim`] adds the stepping method.
pub struct SimState {
    /// The multibody.
    pub physics: Physics,
    /// One actuator state per joint of the scenario.
    pub actuators: Vec<ActuatorState>,
    /// Simulated time, s.
    pub t_s: f64,
    loads: Vec<DofLoad>,
    pending: Vec<Pending>,
    /// Each joint's limited terminal voltage at the end of the current substep, V.
    vin_end: Vec<f64>,
    /// The time `vin_end` holds, while it may stand for the next substep's start (within
    /// one step the command is one function of t; a new step may hold another):
    /// `None` from each step's start.
    vin_end_t_s: Option<f64>,
    env_tau: Vec<f64>,
    base_friction: Vec<f64>,
    friction: Vec<f64>,
    /// The voltage the controller holds on each joint over the current step, V (only
    /// with a controller).
    pub(crate) vin_held: Vec<f64>,
    /// What the faults and the protective stop do to the command path now.
    pub faults: CommandFaults,
    /// The patient, if the scenario has one.
    pub patient: Option<PatientSim>,
    /// Contact buffers, if the scenario has contact.
    contact: Option<ContactBuffers>,
}

/// What the contact of one substep fills (reused, not allocated per substep).
#[derive(Debug, Default)]
struct ContactBuffers {
    samples: Vec<ContactSample>,
    scratch: ContactScratch,
    /// The cuffs' wrenches and the contacts' together: what the engine applies.
    wrenches: Vec<LinkWrench>,
}

/// Everything a step changes, saved so that a step can be taken again from the same
/// state (the extrapolating and error-estimating steppers). Reused between steps: saving
/// into an existing snapshot allocates nothing once its vectors (the patient's delay line
/// included) have grown to the state's.
#[derive(Debug, Clone, Default)]
pub struct SimSnapshot {
    t_s: f64,
    q: Vec<f64>,
    qd: Vec<f64>,
    actuators: Vec<ActuatorState>,
    env_tau: Vec<f64>,
    friction: Vec<f64>,
    patient: Option<PatientSnapshot>,
}

#[derive(Debug, Clone, Default)]
struct PatientSnapshot {
    state: PatientState,
    cuffs: Vec<CuffState>,
    wrenches: Vec<CuffWrench>,
    behaviour_nm: Vec<f64>,
    interaction_nm: Vec<f64>,
}

/// Bound on any state magnitude: past it a run is called diverged even if still finite
/// (rad/s or rad; a real arm never gets near).
const DIVERGENCE_BOUND: f64 = 1e6;

/// Bound on a cuff's stretch, m: soft tissue under a strap compresses millimetres (150 N
/// on 30 N/mm is 5 mm), so 5 cm means the explicit cuff spring has gone unstable.
const CUFF_STRETCH_BOUND: f64 = 0.05;

impl SimState {
    /// The initial state of `scn`.
    pub fn new(scn: &Scenario) -> Result<Self, RunError> {
        let q0: Vec<f64> = scn.joints.iter().map(|j| j.q0).collect();
        let qd0: Vec<f64> = scn.joints.iter().map(|j| j.qd0).collect();
        let mut physics = Physics::build(scn.engine, &scn.robot, scn.gravity_m_s2, &q0, &qd0)?;
        let friction: Vec<f64> = scn.joints.iter().map(|j| j.friction_nm).collect();
        physics.set_dry_friction(&friction);
        let armature: Vec<f64> = scn
            .joints
            .iter()
            .map(|j| j.actuator.armature_kgm2())
            .collect();
        physics.set_armature(&armature)?;
        let actuators = scn
            .joints
            .iter()
            .map(|j| j.actuator.initial_state(j.omega1_0_rad_s, j.q0))
            .collect();
        let n = scn.joints.len();
        let patient = match &scn.patient {
            None => None,
            Some(p) => {
                let q0: Vec<f64> = p.model.joints.iter().map(|j| j.q0_rad).collect();
                let arm = physics.add_arm(&p.model.arm, &q0, &vec![0.0; q0.len()])?;
                // The contact model names the patient's links as the second arm's.
                debug_assert_eq!(arm, ArmId(1));
                let cuffs = p
                    .cuffs
                    .iter()
                    .map(|c| CuffState::strap(c, &physics, arm))
                    .collect();
                let nj = q0.len();
                Some(PatientSim {
                    arm,
                    state: PatientState::with_step(&p.model, scn.dt_s / f64::from(scn.substeps)),
                    cuffs,
                    wrenches: vec![CuffWrench::default(); p.cuffs.len()],
                    behaviour_nm: vec![0.0; nj],
                    interaction_nm: vec![0.0; nj],
                    loads: vec![DofLoad::default(); nj],
                    link_wrenches: Vec::with_capacity(2 * p.cuffs.len()),
                    dof_frames: p
                        .model
                        .arm
                        .moving_joints()
                        .map(|j| {
                            let mj = &p.model.arm.joints[j.0];
                            (mj.child.0, mj.axis.into_inner())
                        })
                        .collect(),
                    q: Vec::with_capacity(nj),
                    qd: Vec::with_capacity(nj),
                })
            }
        };
        Ok(SimState {
            physics,
            actuators,
            t_s: 0.0,
            loads: vec![DofLoad::default(); n],
            pending: vec![Pending::None; n],
            vin_end: vec![0.0; n],
            vin_end_t_s: None,
            env_tau: vec![0.0; n],
            base_friction: friction.clone(),
            friction,
            vin_held: vec![0.0; n],
            faults: CommandFaults::new(n),
            patient,
            contact: scn.contact.as_ref().map(|c| {
                let n = c.model.pairs.len();
                ContactBuffers {
                    samples: Vec::with_capacity(n),
                    scratch: ContactScratch::for_model(&c.model),
                    // Two link wrenches per pair at most, two per cuff.
                    wrenches: Vec::with_capacity(
                        2 * n + 2 * scn.patient.as_ref().map_or(0, |p| p.cuffs.len()),
                    ),
                }
            }),
        })
    }

    /// The command voltage of joint `j` at `t`: the controller's held voltage, or the
    /// scenario's profile, unless a fault or the protective stop imposes another.
    fn command(&self, scn: &Scenario, j: usize, t: f64) -> f64 {
        let commanded = if scn.controller.is_some() {
            self.vin_held[j]
        } else {
            scn.joints[j].command.value(t)
        };
        self.faults.vin(j, commanded)
    }

    /// Runs the controller once (start of a control period): reads the robot's joint
    /// angles and speeds and each actuator's encoder, and holds the voltages it returns.
    pub fn control(&mut self, scn: &Scenario) {
        let Some(ctrl) = &scn.controller else {
            return;
        };
        for (j, js) in scn.joints.iter().enumerate() {
            self.vin_held[j] = self.control_voltage(ctrl, j, js);
        }
    }

    fn control_voltage(
        &self,
        ctrl: &Controller,
        j: usize,
        js: &crate::scenario::JointSetup,
    ) -> f64 {
        if js.actuator.drive().is_none() || ctrl.law == ControlLaw::Zero {
            return 0.0;
        }
        let fault = self.faults.joints.get(j).copied().unwrap_or_default();
        if let Some((_, theta2)) = fault.encoders_rad {
            // Frozen encoders read a constant: the angle they stopped at and zero speeds,
            // in the law and in the feedforward alike.
            let m = JointReading {
                q_rad: theta2,
                qd_rad_s: 0.0,
                omega1_rad_s: 0.0,
            };
            let tau = fault.gain * ctrl.desired_torque(j, self.t_s, &m);
            let mut seen = self.actuators[j];
            if let ActuatorState::Rotor(r) = &mut seen {
                r.omega1_rad_s = 0.0;
            }
            return js.actuator.voltage_for_torque(&seen, tau, 0.0);
        }
        let omega2 = self.physics.qd(j);
        let o = js
            .actuator
            .outputs(&self.actuators[j], 0.0, omega2, self.physics.q(j));
        let m = JointReading {
            q_rad: self.physics.q(j),
            qd_rad_s: omega2,
            omega1_rad_s: o.omega1_rad_s,
        };
        // Every law's torque is linear in its gains K and D, so a gain fault scales it.
        let tau = fault.gain * ctrl.desired_torque(j, self.t_s, &m);
        js.actuator
            .voltage_for_torque(&self.actuators[j], tau, omega2)
    }

    /// The cuff wrenches and the patient's joint loads for the next substep at `t`.
    fn prepare_patient(&mut self, scn: &Scenario, t: f64) {
        let (Some(ps), Some(setup)) = (self.patient.as_mut(), scn.patient.as_ref()) else {
            return;
        };
        let model = &setup.model;
        ps.link_wrenches.clear();
        for (c, cm) in setup.cuffs.iter().enumerate() {
            let w = ps.cuffs[c].wrench(cm);
            ps.wrenches[c] = w;
            ps.link_wrenches.extend(w.link_wrenches(cm, ps.arm));
        }
        behaviour::torques(model, &ps.state, t, &mut ps.behaviour_nm);
        for (i, pj) in model.joints.iter().enumerate() {
            let (force, damping) = pj.passive.load(self.physics.arm_q(ps.arm, i));
            ps.loads[i] = DofLoad {
                force: force + ps.behaviour_nm[i],
                damping,
            };
            // Jᵀ of the cuff wrenches: joint i (about its axis, at its origin = its child
            // link's frame) carries every cuff on a link distal of it (a serial chain in
            // link order: joint i moves its child link and every later one).
            let (child, axis_local) = ps.dof_frames[i];
            let (rotation, origin) = self.physics.arm_link_frame(ps.arm, child);
            let axis = rotation * axis_local;
            ps.interaction_nm[i] = setup
                .cuffs
                .iter()
                .zip(&ps.wrenches)
                .filter(|(cm, _)| cm.patient_link >= child)
                .map(|(_, w)| {
                    axis.dot(&((w.patient_point_m - origin).cross(&w.force_n) + w.torque_nm))
                })
                .sum();
        }
    }

    /// The first instant in (now, `t_end`) where a patient behaviour's torque is not smooth
    /// in time (a reflex recruited, a reach at its strength limit, a spasm's corner, a
    /// delay's echo of an earlier one; see [`behaviour::next_switch`]) and its breakpoint
    /// level; `None` without a patient or such an instant.
    pub fn behaviour_switch(&self, scn: &Scenario, t_end: f64) -> Option<(f64, u8)> {
        let (Some(ps), Some(setup)) = (self.patient.as_ref(), scn.patient.as_ref()) else {
            return None;
        };
        behaviour::next_switch(&setup.model, &ps.state, self.t_s, t_end)
    }

    /// Notes that the motion is not smooth at the current time (a step ended in pieces
    /// here), for the patient's delays to find later (see [`PatientState::add_break`]).
    pub fn add_behaviour_break(&mut self, level: u8) {
        let t = self.t_s;
        if let Some(ps) = self.patient.as_mut() {
            ps.state.add_break(t, level);
        }
    }

    /// The contact of every pair of the scenario's collision world in the current state, into
    /// `out` (one sample per pair; empty without contact); `scratch` is working memory.
    pub fn contact_samples_into(
        &self,
        scn: &Scenario,
        out: &mut Vec<ContactSample>,
        scratch: &mut ContactScratch,
    ) {
        out.clear();
        if let Some(setup) = scn.contact.as_ref() {
            let h = scn.dt_s / f64::from(scn.substeps);
            setup.model.evaluate(&self.physics, h, out, None, scratch);
        }
    }

    /// The cuff samples, patient samples and hand position now.
    pub fn patient_sample(
        &self,
        scn: &Scenario,
    ) -> Option<(Vec<CuffSample>, Vec<PatientSample>, [f64; 3])> {
        let (mut cuffs, mut joints) = (Vec::new(), Vec::new());
        let hand = self.patient_sample_into(scn, &mut cuffs, &mut joints)?;
        Some((cuffs, joints, hand))
    }

    /// [`SimState::patient_sample`] into reused buffers: fills `cuffs` and `joints` and returns
    /// the hand position, or `None` (buffers cleared) without a patient.
    pub fn patient_sample_into(
        &self,
        scn: &Scenario,
        cuffs: &mut Vec<CuffSample>,
        joints: &mut Vec<PatientSample>,
    ) -> Option<[f64; 3]> {
        cuffs.clear();
        joints.clear();
        let (ps, setup) = (self.patient.as_ref()?, scn.patient.as_ref()?);
        let a = |v: Vector3<f64>| [v.x, v.y, v.z];
        cuffs.extend(ps.wrenches.iter().zip(&ps.cuffs).map(|(w, c)| CuffSample {
            force_n: a(w.force_n),
            torque_nm: a(w.torque_nm),
            power_w: w.force_n.dot(&w.patient_velocity_m_s),
            point_m: a(c.xp_m),
        }));
        joints.extend((0..setup.model.joints.len()).map(|i| PatientSample {
            q_rad: self.physics.arm_q(ps.arm, i),
            qd_rad_s: self.physics.arm_qd(ps.arm, i),
            interaction_nm: ps.interaction_nm[i],
            behaviour_nm: ps.behaviour_nm[i],
        }));
        let hand = self.physics.arm_link_pose(
            ps.arm,
            setup
                .model
                .segment_link(crate::patient::anthropometry::Segment::Hand)
                .0,
        ) * Point3::from(setup.model.hand_tip_m());
        Some([hand.x, hand.y, hand.z])
    }

    /// The logged quantities of joint `j` now, under the scenario's own command.
    pub fn sample(&self, scn: &Scenario, j: usize) -> JointSample {
        self.sample_with(scn, j, self.command(scn, j, self.t_s))
    }

    /// The logged quantities of joint `j` now, with `vin_v` the terminal voltage (before the
    /// supply limit) applied at this instant (drivers command it instead of the profile).
    pub fn sample_with(&self, scn: &Scenario, j: usize, vin_v: f64) -> JointSample {
        let js = &scn.joints[j];
        let omega2 = self.physics.qd(j);
        let theta2 = self.physics.q(j);
        let o: ActuatorOutputs = js
            .actuator
            .outputs(&self.actuators[j], vin_v, omega2, theta2);
        let p = js.actuator.power(&self.actuators[j], &o, omega2);
        let drive = js.actuator.drive();
        JointSample {
            vin_v: o.vin_v,
            vin_cmd_v: vin_v,
            at_supply_limit: drive.is_some_and(|d| d.saturate(vin_v) != vin_v),
            // The limit clamps the current exactly, so "at" allows only round-off.
            at_current_limit: drive
                .and_then(|d| d.current_limit_a)
                .is_some_and(|l| o.current_a.abs() >= l * (1.0 - 1e-9)),
            omega1_rad_s: o.omega1_rad_s,
            omega2_rad_s: omega2,
            tau_nm: o.tau_nm,
            theta1_rad: o.theta1_rad,
            theta2_rad: theta2,
            current_a: o.current_a,
            friction_nm: o.friction_nm,
            env_tau_nm: self.env_tau[j],
            env_speed_ref_rad_s: match &js.backdrive {
                Backdrive::Speed { profile, .. } => profile.value(self.t_s),
                _ => f64::NAN,
            },
            electrical_w: p.electrical_w,
            mechanical_w: p.mechanical_w,
            dissipated_w: p.dissipated_w,
            stored_j: p.stored_j,
        }
    }

    /// Saves what a step changes into `snap`.
    pub fn save(&self, snap: &mut SimSnapshot) {
        snap.t_s = self.t_s;
        snap.q.clear();
        snap.qd.clear();
        for a in 0..self.physics.n_arms() {
            let arm = ArmId(a);
            for i in 0..self.physics.arm_ndofs(arm) {
                snap.q.push(self.physics.arm_q(arm, i));
                snap.qd.push(self.physics.arm_qd(arm, i));
            }
        }
        snap.actuators.clone_from(&self.actuators);
        snap.env_tau.clone_from(&self.env_tau);
        snap.friction.clone_from(&self.friction);
        match &self.patient {
            None => snap.patient = None,
            Some(ps) => {
                let sp = snap.patient.get_or_insert_with(PatientSnapshot::default);
                sp.state.clone_from(&ps.state);
                sp.cuffs.clone_from(&ps.cuffs);
                sp.wrenches.clone_from(&ps.wrenches);
                sp.behaviour_nm.clone_from(&ps.behaviour_nm);
                sp.interaction_nm.clone_from(&ps.interaction_nm);
            }
        }
    }

    /// Forgets the command values of the last substep: the command may change between
    /// steps (a controller's new hold, a fault, a driver's next command), so each step
    /// evaluates it afresh at its start.
    pub fn new_step(&mut self) {
        self.vin_end_t_s = None;
    }

    /// Puts the state saved in `snap` back.
    pub fn restore(&mut self, snap: &SimSnapshot) {
        self.vin_end_t_s = None;
        self.t_s = snap.t_s;
        self.set_arm_states(&snap.q, &snap.qd);
        self.actuators.clone_from(&snap.actuators);
        self.env_tau.clone_from(&snap.env_tau);
        if self.friction != snap.friction {
            self.friction.clone_from(&snap.friction);
            self.physics.set_dry_friction(&self.friction);
        }
        if let (Some(ps), Some(sp)) = (self.patient.as_mut(), snap.patient.as_ref()) {
            ps.state.clone_from(&sp.state);
            ps.cuffs.clone_from(&sp.cuffs);
            ps.wrenches.clone_from(&sp.wrenches);
            ps.behaviour_nm.clone_from(&sp.behaviour_nm);
            ps.interaction_nm.clone_from(&sp.interaction_nm);
        }
    }

    fn set_arm_states(&mut self, q: &[f64], qd: &[f64]) {
        let mut at = 0;
        for a in 0..self.physics.n_arms() {
            let arm = ArmId(a);
            let n = self.physics.arm_ndofs(arm);
            self.physics
                .set_arm_state(arm, &q[at..at + n], &qd[at..at + n]);
            at += n;
        }
    }

    /// Writes every continuous state into `x` — first the joint angles of all arms (the
    /// error norm's part), then their speeds, the actuator states, the joints' external
    /// torques and the patient's cuff and joint quantities — and returns the number of
    /// joint angles.
    pub fn gather(&self, x: &mut Vec<f64>) -> usize {
        x.clear();
        for a in 0..self.physics.n_arms() {
            let arm = ArmId(a);
            x.extend((0..self.physics.arm_ndofs(arm)).map(|i| self.physics.arm_q(arm, i)));
        }
        let nq = x.len();
        for a in 0..self.physics.n_arms() {
            let arm = ArmId(a);
            x.extend((0..self.physics.arm_ndofs(arm)).map(|i| self.physics.arm_qd(arm, i)));
        }
        for a in &self.actuators {
            match a {
                ActuatorState::None => {}
                ActuatorState::Rotor(r) => {
                    x.extend([r.theta1_rad, r.twist_rad, r.omega1_rad_s, r.current_a])
                }
                ActuatorState::Stiff(s) => {
                    x.extend([s.current_a, s.motor_torque_nm, s.accel_rad_s2])
                }
            }
        }
        x.extend_from_slice(&self.env_tau);
        if let Some(ps) = &self.patient {
            for c in &ps.cuffs {
                for v in [c.dx_m, c.phi_rad, c.dv_m_s, c.dphi_rad_s, c.xp_m, c.vp_m_s] {
                    x.extend(v.iter());
                }
            }
            for w in &ps.wrenches {
                for v in [
                    w.force_n,
                    w.torque_nm,
                    w.patient_point_m,
                    w.robot_point_m,
                    w.patient_velocity_m_s,
                ] {
                    x.extend(v.iter());
                }
            }
            x.extend_from_slice(&ps.behaviour_nm);
            x.extend_from_slice(&ps.interaction_nm);
        }
        nq
    }

    /// Sets every continuous state from `x` (laid out as by [`SimState::gather`]); the discrete
    /// ones stay as they are.
    pub fn scatter(&mut self, x: &[f64]) {
        let nq = (0..self.physics.n_arms())
            .map(|a| self.physics.arm_ndofs(ArmId(a)))
            .sum::<usize>();
        self.set_arm_states(&x[..nq], &x[nq..2 * nq]);
        let mut at = 2 * nq;
        let mut take = |n: usize| {
            let s = &x[at..at + n];
            at += n;
            s
        };
        for a in &mut self.actuators {
            match a {
                ActuatorState::None => {}
                ActuatorState::Rotor(r) => {
                    let v = take(4);
                    r.theta1_rad = v[0];
                    r.twist_rad = v[1];
                    r.omega1_rad_s = v[2];
                    r.current_a = v[3];
                }
                ActuatorState::Stiff(s) => {
                    let v = take(3);
                    s.current_a = v[0];
                    s.motor_torque_nm = v[1];
                    s.accel_rad_s2 = v[2];
                }
            }
        }
        let n = self.env_tau.len();
        self.env_tau.copy_from_slice(take(n));
        if let Some(ps) = self.patient.as_mut() {
            let v3 = |s: &[f64]| Vector3::new(s[0], s[1], s[2]);
            for c in &mut ps.cuffs {
                let v = take(18);
                c.dx_m = v3(&v[0..]);
                c.phi_rad = v3(&v[3..]);
                c.dv_m_s = v3(&v[6..]);
                c.dphi_rad_s = v3(&v[9..]);
                c.xp_m = v3(&v[12..]);
                c.vp_m_s = v3(&v[15..]);
            }
            for w in &mut ps.wrenches {
                let v = take(15);
                w.force_n = v3(&v[0..]);
                w.torque_nm = v3(&v[3..]);
                w.patient_point_m = v3(&v[6..]);
                w.robot_point_m = v3(&v[9..]);
                w.patient_velocity_m_s = v3(&v[12..]);
            }
            let n = ps.behaviour_nm.len();
            ps.behaviour_nm.copy_from_slice(take(n));
            let n = ps.interaction_nm.len();
            ps.interaction_nm.copy_from_slice(take(n));
            // The delay line's newest entry is the extrapolated state, not the finest run's.
            let m = ps.behaviour_nm.len();
            let base = self.physics.arm_ndofs(ArmId::ROBOT);
            ps.state
                .replace_last(&x[base..base + m], &x[nq + base..nq + base + m]);
            // And the finest run's intermediate substeps, first order, leave it: what a
            // delay reads is interpolated between step ends.
            ps.state.commit_step();
        }
    }

    /// Advances one substep of length `h` with `vin(j, t)` the terminal voltage of joint `j`
    /// at time `t` (before the supply limit): a driver's command instead of the profile.
    pub fn substep_with(
        &mut self,
        scn: &Scenario,
        h: f64,
        vin: impl Fn(usize, f64) -> f64,
    ) -> Result<(), RunError> {
        let coupling = scn.base_coupling();
        let theta = coupling.theta();
        let t0 = self.t_s;
        let t1 = t0 + h;
        let mut friction_changed = false;
        // The command at this substep's start is the last one's end value when the two
        // instants are the same double (a sine per joint is a tenth of a 7-DoF substep).
        let start_known = self.vin_end_t_s == Some(t0);
        for (j, js) in scn.joints.iter().enumerate() {
            let omega2 = self.physics.qd(j);
            let act = &js.actuator;
            let v0 = if start_known {
                self.vin_end[j]
            } else {
                act.saturate(vin(j, t0))
            };
            let v = (v0, act.saturate(vin(j, t1)));
            self.vin_end[j] = v.1;
            let (load, pending): (JointLoad, Pending) =
                act.prepare(&self.actuators[j], v, omega2, h, coupling);
            // The joint's own viscous damping, weighted like the actuator coupling.
            let b = js.damping_nms_per_rad;
            let mut dof = DofLoad {
                force: load.force - (1.0 - theta) * b * omega2,
                damping: load.damping + theta * b,
            };
            match &js.backdrive {
                Backdrive::None => {}
                // A stiff, implicit speed servo: τ_env = D·(ω_ref(t1) − ω2⁺).
                Backdrive::Speed {
                    profile,
                    servo_nms_per_rad,
                } => {
                    dof.force += servo_nms_per_rad * profile.value(t1);
                    dof.damping += servo_nms_per_rad;
                }
                Backdrive::Torque(profile) => {
                    dof.force += (1.0 - theta) * profile.value(t0) + theta * profile.value(t1);
                }
            }
            self.loads[j] = dof;
            self.pending[j] = pending;
            let f = self.base_friction[j] + act.joint_dry_friction_nm(omega2);
            if f != self.friction[j] {
                self.friction[j] = f;
                friction_changed = true;
            }
        }
        self.vin_end_t_s = Some(t1);
        if friction_changed {
            self.physics.set_dry_friction(&self.friction);
        }
        self.prepare_patient(scn, t0);
        if let (Some(setup), Some(cb)) = (scn.contact.as_ref(), self.contact.as_mut()) {
            cb.wrenches.clear();
            if let Some(ps) = &self.patient {
                cb.wrenches.extend_from_slice(&ps.link_wrenches);
            }
            // The friction cap uses the scenario's substep, not this run's h, so that every
            // run of an extrapolated step integrates the same law.
            let h_nominal = scn.dt_s / f64::from(scn.substeps);
            setup.model.evaluate(
                &self.physics,
                h_nominal,
                &mut cb.samples,
                Some(&mut cb.wrenches),
                &mut cb.scratch,
            );
        }
        let wrenches = match (&self.contact, &self.patient) {
            (Some(cb), _) => &cb.wrenches[..],
            (None, Some(ps)) => &ps.link_wrenches[..],
            (None, None) => &[][..],
        };
        match self.patient.as_ref() {
            Some(ps) => self
                .physics
                .step_arms(h, &[&self.loads, &ps.loads], wrenches),
            None => self.physics.step_arms(h, &[&self.loads], wrenches),
        }
        self.t_s = t1;
        if let (Some(ps), Some(setup)) = (self.patient.as_mut(), scn.patient.as_ref()) {
            for (c, cm) in setup.cuffs.iter().enumerate() {
                ps.cuffs[c].update(cm, &self.physics, ps.arm, h);
            }
            let n = setup.model.joints.len();
            ps.q.clear();
            ps.q.extend((0..n).map(|i| self.physics.arm_q(ps.arm, i)));
            ps.qd.clear();
            ps.qd.extend((0..n).map(|i| self.physics.arm_qd(ps.arm, i)));
            ps.state.record(t1, &ps.q, &ps.qd);
        }
        for (j, js) in scn.joints.iter().enumerate() {
            let omega2 = self.physics.qd(j);
            // The limited voltage at t1, as the prepare loop computed it.
            let v1 = self.vin_end[j];
            let theta2 = self.physics.q(j);
            js.actuator.finish(
                &mut self.actuators[j],
                &self.pending[j],
                omega2,
                theta2,
                v1,
                h,
            );
            self.env_tau[j] = match &js.backdrive {
                Backdrive::None => 0.0,
                Backdrive::Speed {
                    profile,
                    servo_nms_per_rad,
                } => servo_nms_per_rad * (profile.value(t1) - omega2),
                Backdrive::Torque(profile) => profile.value(t1),
            };
        }
        self.check_finite(scn)
    }

    /// The first checked state that is not finite or is out of its bound, in the order
    /// cuff stretches, patient joint angles and speeds, robot joint angles, speeds and
    /// rotor speeds; `None` in the common case, found in one pass that names nothing
    /// (`x.abs() <= bound` is false for NaN and infinities).
    fn out_of_bounds(&self) -> Option<OutOfBounds> {
        let ok = |x: f64| x.abs() <= DIVERGENCE_BOUND;
        let strapped = |stretch: f64| stretch <= CUFF_STRETCH_BOUND;
        if let Some(ps) = self.patient.as_ref() {
            for (c, cuff) in ps.cuffs.iter().enumerate() {
                let stretch = cuff.dx_m.norm();
                if !strapped(stretch) {
                    return Some(OutOfBounds::Cuff(c, stretch));
                }
            }
            for i in 0..ps.behaviour_nm.len() {
                let (q, qd) = (
                    self.physics.arm_q(ps.arm, i),
                    self.physics.arm_qd(ps.arm, i),
                );
                if !(ok(q) && ok(qd)) {
                    return Some(if ok(q) {
                        OutOfBounds::Patient(i, "speed qd_rad_s", qd)
                    } else {
                        OutOfBounds::Patient(i, "angle q_rad", q)
                    });
                }
            }
        }
        for (j, a) in self.actuators.iter().enumerate() {
            let (q, qd) = (self.physics.q(j), self.physics.qd(j));
            if !(ok(q) && ok(qd)) {
                return Some(if ok(q) {
                    OutOfBounds::Robot(j, "speed omega2_rad_s", qd)
                } else {
                    OutOfBounds::Robot(j, "angle theta2_rad", q)
                });
            }
            if let ActuatorState::Rotor(r) = a {
                if !ok(r.omega1_rad_s) {
                    return Some(OutOfBounds::Robot(
                        j,
                        "gearbox speed omega1_rad_s",
                        r.omega1_rad_s,
                    ));
                }
            }
        }
        None
    }

    /// A [`RunError::Diverged`] naming the first state that is not finite or is out of its
    /// bound (see [`Self::out_of_bounds`]).
    pub(crate) fn check_finite(&self, scn: &Scenario) -> Result<(), RunError> {
        let Some(bad) = self.out_of_bounds() else {
            return Ok(());
        };
        let setup = scn.patient.as_ref();
        let (joint, quantity, value) = match bad {
            // A cuff stretched past CUFF_STRETCH_BOUND is no strap any more: the explicit
            // spring–damper has gone unstable (too long a step for its stiffness).
            OutOfBounds::Cuff(c, stretch) => (
                format!("cuff {}", setup.map_or("?", |p| p.cuffs[c].name.as_str())),
                "stretch |x_r - x_p| in m",
                stretch,
            ),
            OutOfBounds::Patient(i, quantity, value) => (
                format!(
                    "patient.{}",
                    setup.map_or("?", |p| p.model.joints[i].name.as_str())
                ),
                quantity,
                value,
            ),
            OutOfBounds::Robot(j, quantity, value) => (scn.joints[j].name.clone(), quantity, value),
        };
        Err(RunError::Diverged {
            scenario: scn.source.display().to_string(),
            t_s: self.t_s,
            joint,
            quantity,
            value,
        })
    }
}
