//! The fixed-step loop: command → actuators → physics → actuators finish → record.
//!
//! [`Sim`] is the mutable state of one run (the multibody and every actuator state); the
//! [`Scenario`] is the immutable model it is stepped against. Nothing here does I/O: each
//! logged sample goes to a [`Sink`] as a [`Frame`], and what a sink does with it (keep it in
//! a [`RunLog`], stream it to files or a viewer) is decided at the edge. [`run_with`] is
//! [`Run`] stepped to the end; [`Run`] itself opens the loop one step at a time.
//!
//! The sinks, frames and logging rates are in [`crate::sim::sink`], the state with its
//! control period in [`crate::sim::period`]; both are re-exported here with the samples
//! and the state, so that a run's user needs this module alone.

use crate::physics::contact::{ContactSample, ContactScratch};
use crate::scenario::Scenario;
use crate::sim::monitor::{Event, EventLevel, LimitMonitor};
pub use crate::sim::period::{Period, PeriodCommand, Sim};
pub use crate::sim::sample::{CuffSample, JointSample, PatientSample};
pub use crate::sim::sink::{Frame, Logging, RunLog, Sink};
pub use crate::sim::state::{PatientSim, RunError, SimSnapshot, SimState, SinkError};
use nalgebra::Isometry3;

/// Runs `scn` from its initial state to `duration_s` and keeps the logged samples in memory.
pub fn run(scn: &Scenario, logging: Logging) -> Result<RunLog, RunError> {
    let mut log = RunLog::for_run(scn, logging);
    run_with(scn, logging, &mut log)?;
    Ok(log)
}

/// Runs `scn` from its initial state to `duration_s`, handing each logged sample to `sink`
/// as it is taken (so a long run needs no more memory than a short one) and every event at
/// the step it happens. With [`Logging::Every`]`(n)` the frames are steps 0, n, 2n, …; with
/// [`Logging::FinalOnly`] the final state alone. A sink that [`Sink::observes`] also sees
/// the state after every substep, whatever the logging: the full-rate checks.
pub fn run_with(scn: &Scenario, logging: Logging, sink: &mut dyn Sink) -> Result<(), RunError> {
    let mut run = Run::new(scn, logging, sink)?;
    while run.step()? {}
    run.finish()
}

/// A run in progress, one step of `dt_s` at a time: the loop of [`run_with`] with its state
/// open between steps (what a test that watches every step, or a caller that interleaves
/// runs, needs). [`Run::new`] takes and emits the initial state, each [`Run::step`] one
/// step, and [`Run::finish`] hands the sink the accuracy report.
pub struct Run<'a> {
    scn: &'a Scenario,
    logging: Logging,
    sim: Sim,
    out: Emitter<'a>,
    /// Steps taken.
    k: usize,
    n_steps: usize,
    check_every_step: bool,
    observes: bool,
    /// The faults' and the protective stop's events, handed on after each step.
    events: Vec<crate::sim::monitor::Event>,
}

impl<'a> Run<'a> {
    /// The initial state of `scn`, with its controller run once and the state at t = 0
    /// handed to `sink` (checked, observed, and logged unless [`Logging::FinalOnly`] with
    /// steps to come).
    pub fn new(
        scn: &'a Scenario,
        logging: Logging,
        sink: &'a mut dyn Sink,
    ) -> Result<Self, RunError> {
        let mut sim = Sim::new(scn)?;
        let n_steps = scn.n_steps();
        let mut out = Emitter::new(scn, sink);
        // Contacts raise events too, so they are checked at every step like the limits.
        let check_every_step = out.monitor.is_active() || scn.contact.is_some();
        let observes = out.sink.observes();
        sim.control(scn);
        let log0 = matches!(logging, Logging::Every(_)) || n_steps == 0;
        out.emit(
            &sim,
            0,
            Emit {
                observe: observes,
                limits: true,
                log: log0,
            },
        )?;
        let mut run = Run {
            scn,
            logging,
            sim,
            out,
            k: 0,
            n_steps,
            check_every_step,
            observes,
            events: Vec::new(),
        };
        run.hand_on_events()?;
        Ok(run)
    }

    /// Hands the events the faults and the protective stop raised to the sink.
    fn hand_on_events(&mut self) -> Result<(), RunError> {
        if !self.sim.protection.has_events() {
            return Ok(());
        }
        self.sim.protection.drain_events(&mut self.events);
        for e in self.events.drain(..) {
            self.out.sink.event(&e).map_err(RunError::Sink)?;
        }
        Ok(())
    }

    /// Takes the next step and hands its state to the sink; `Ok(false)`, doing nothing,
    /// once all `duration_s / dt_s` steps are taken.
    pub fn step(&mut self) -> Result<bool, RunError> {
        if self.k >= self.n_steps {
            return Ok(false);
        }
        // A SIGINT or SIGTERM ends the run here, at the next step: the sink's writers
        // unwind and remove their temporaries (an atomic load a step; see util::interrupt).
        crate::util::interrupt::check().map_err(|e| RunError::Sink(Box::new(e)))?;
        self.k += 1;
        let k = self.k;
        let (scn, observes) = (self.scn, self.observes);
        let out = &mut self.out;
        self.sim.period(
            scn,
            Period::Step(k),
            PeriodCommand::Scenario,
            &mut |sim, s| {
                if observes && s + 1 < scn.substeps {
                    out.emit(
                        sim,
                        k,
                        Emit {
                            observe: true,
                            limits: false,
                            log: false,
                        },
                    )?;
                }
                Ok(())
            },
        )?;
        let log = match self.logging {
            Logging::Every(n) => k.is_multiple_of(n as usize),
            Logging::FinalOnly => k == self.n_steps,
        };
        // Limits are checked at every step, so events carry the time they happened even
        // when the step is not logged; with nothing to check, unlogged steps cost nothing.
        self.out.emit(
            &self.sim,
            k,
            Emit {
                observe: observes,
                limits: self.check_every_step || log,
                log,
            },
        )?;
        self.hand_on_events()?;
        Ok(true)
    }

    /// Steps taken so far.
    pub fn steps_taken(&self) -> usize {
        self.k
    }

    /// Steps the run takes in all (`duration_s / dt_s`).
    pub fn n_steps(&self) -> usize {
        self.n_steps
    }

    /// The state now.
    pub fn sim(&self) -> &Sim {
        &self.sim
    }

    /// What the faults and the protective stop did so far.
    pub fn protection(&self) -> crate::sim::protection::ProtectionReport {
        self.sim.protection.report()
    }

    /// Ends the run: hands the stepping method's accuracy report to the sink (once, after
    /// the last frame; call it after the last [`Run::step`]).
    pub fn finish(self) -> Result<(), RunError> {
        self.out
            .sink
            .accuracy(&self.sim.stepper.report)
            .map_err(RunError::Sink)
    }
}

/// What [`Emitter::emit`] does with the state at one instant.
#[derive(Debug, Clone, Copy)]
struct Emit {
    /// Hand the state to the full-rate checks ([`Sink::observe`]).
    observe: bool,
    /// Run the URDF limit monitor (at step ends).
    limits: bool,
    /// Write a frame ([`Sink::frame`]).
    log: bool,
}

/// The sink of a run with the limit monitor and the buffers every emitted sample reuses,
/// so that a step costs no allocation.
struct Emitter<'a> {
    scn: &'a Scenario,
    sink: &'a mut dyn Sink,
    monitor: LimitMonitor,
    samples: Vec<JointSample>,
    cuff_samples: Vec<CuffSample>,
    patient_samples: Vec<PatientSample>,
    poses: Vec<Isometry3<f64>>,
    patient_poses: Vec<Isometry3<f64>>,
    contacts: Vec<ContactSample>,
    contact_scratch: ContactScratch,
    /// Per contact pair, whether it touched at the last check (for the touch events).
    touching: Vec<bool>,
    /// Under dopri5, the event of its first hand-over to the default method (the motion
    /// too stiff for the explicit step), its text's room taken up front so that raising
    /// it allocates nothing; `None` once raised, or under the other methods.
    stiff_event: Option<Event>,
}

/// Room for the text of dopri5's hand-over event, bytes (about 150 are written).
const STIFF_EVENT_TEXT_CAPACITY: usize = 256;

/// An info event where a contact pair starts or stops touching (the verdict judges the
/// contact; these put it on the timeline). Formats text only at a change.
fn contact_events(
    scn: &Scenario,
    contacts: &[ContactSample],
    touching: &mut [bool],
    sink: &mut dyn Sink,
    k: usize,
    t_s: f64,
) -> Result<(), RunError> {
    let Some(setup) = &scn.contact else {
        return Ok(());
    };
    for (i, c) in contacts.iter().enumerate() {
        let now = c.touching();
        if now == touching[i] {
            continue;
        }
        touching[i] = now;
        let info = &setup.pairs[i];
        let region = info.region.map_or("no body region", |r| r.name());
        let text = if now {
            format!(
                "contact {} ({region}) begins: {:.1} N",
                info.name, c.normal_force_n
            )
        } else {
            format!("contact {} ({region}) ends", info.name)
        };
        let e = Event {
            step: k,
            t_s,
            level: EventLevel::Info,
            source: "contact",
            text,
        };
        sink.event(&e).map_err(RunError::Sink)?;
    }
    Ok(())
}

impl<'a> Emitter<'a> {
    fn new(scn: &'a Scenario, sink: &'a mut dyn Sink) -> Self {
        let n_links = scn.robot.links.len();
        let poses = Vec::with_capacity(if sink.wants_link_poses() { n_links } else { 0 });
        let n_patient_links = scn.patient.as_ref().map_or(0, |p| p.model.arm.links.len());
        Emitter {
            scn,
            sink,
            monitor: LimitMonitor::new(scn),
            samples: vec![JointSample::default(); scn.joints.len()],
            cuff_samples: Vec::new(),
            patient_samples: Vec::new(),
            poses,
            patient_poses: Vec::with_capacity(n_patient_links),
            contacts: Vec::with_capacity(scn.contact.as_ref().map_or(0, |c| c.model.pairs.len())),
            contact_scratch: scn
                .contact
                .as_ref()
                .map(|c| ContactScratch::for_model(&c.model))
                .unwrap_or_default(),
            touching: vec![false; scn.contact.as_ref().map_or(0, |c| c.pairs.len())],
            stiff_event: (scn.stepping.method == crate::sim::stepping::Method::Dopri5).then(|| {
                Event {
                    step: 0,
                    t_s: 0.0,
                    level: EventLevel::Info,
                    source: "stepping",
                    text: String::with_capacity(STIFF_EVENT_TEXT_CAPACITY),
                }
            }),
        }
    }

    /// Samples the state of `sim` at step `k` and does `what` with it.
    fn emit(&mut self, sim: &Sim, k: usize, what: Emit) -> Result<(), RunError> {
        if !(what.observe || what.limits || what.log) {
            return Ok(());
        }
        let scn = self.scn;
        for (j, s) in self.samples.iter_mut().enumerate() {
            *s = sim.sample(scn, j);
        }
        let hand = sim.patient_sample_into(scn, &mut self.cuff_samples, &mut self.patient_samples);
        sim.contact_samples_into(scn, &mut self.contacts, &mut self.contact_scratch);
        let patient = hand.map(|hand| {
            (
                self.cuff_samples.as_slice(),
                self.patient_samples.as_slice(),
                hand,
            )
        });
        if what.observe {
            self.sink
                .observe(&Frame {
                    step: k,
                    t_s: sim.t_s,
                    joints: &self.samples,
                    link_poses: &[],
                    patient_link_poses: &[],
                    patient,
                    contacts: &self.contacts,
                })
                .map_err(RunError::Sink)?;
        }
        if what.limits {
            for e in self.monitor.check(k, sim.t_s, &self.samples) {
                self.sink.event(e).map_err(RunError::Sink)?;
            }
            contact_events(
                self.scn,
                &self.contacts,
                &mut self.touching,
                &mut *self.sink,
                k,
                sim.t_s,
            )?;
            if let Some(from) = sim.stepper.report.stiff_from_s {
                if let Some(mut e) = self.stiff_event.take() {
                    use std::fmt::Write;
                    e.step = k;
                    e.t_s = sim.t_s;
                    let _ = write!(
                        e.text,
                        "dopri5: the motion became too stiff for the explicit step at t = {from:.4} s (|λ|·h above {}); those steps are taken by extrapolated (order {})",
                        crate::sim::dopri5::MAX_STIFFNESS,
                        crate::sim::stepping::DEFAULT_ORDER
                    );
                    self.sink.event(&e).map_err(RunError::Sink)?;
                }
            }
        }
        if what.log {
            self.poses.clear();
            self.patient_poses.clear();
            if self.sink.wants_link_poses() {
                let n_links = scn.robot.links.len();
                self.poses
                    .extend((0..n_links).map(|l| sim.physics.link_pose(l)));
                if let Some(ps) = &sim.patient {
                    let n_patient_links =
                        scn.patient.as_ref().map_or(0, |p| p.model.arm.links.len());
                    self.patient_poses
                        .extend((0..n_patient_links).map(|l| sim.physics.arm_link_pose(ps.arm, l)));
                }
            }
            self.sink
                .frame(&Frame {
                    step: k,
                    t_s: sim.t_s,
                    joints: &self.samples,
                    link_poses: &self.poses,
                    patient_link_poses: &self.patient_poses,
                    patient,
                    contacts: &self.contacts,
                })
                .map_err(RunError::Sink)?;
        }
        Ok(())
    }
}
