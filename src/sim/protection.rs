//! A scenario's faults fired at their times, and the protective stop of the run loop: the
//! drivers' safety layer acting on the simulated arm as it does on hardware.
//!
//! **Faults** ([`crate::scenario::faults`]) fire at the end of the control period that
//! reaches their `t_s` (at t = 0 before the first), so the period after runs under them;
//! each fires once and lasts to the end of the run. Firing is the same in both paths that
//! step a [`crate::sim::period::Sim`]: the scenario's own loop (`run`, `compare`, `sweep`)
//! and the simulated driver of `svasim drive`.
//!
//! **The protective stop**: in the scenario's own loop, when the scenario has faults, the
//! checks of [`crate::sim::safety`] run at the start of every control period on what the
//! drive would measure there (θ1 and θ2 from the encoders, frozen under an encoder loss;
//! the motor current), with each joint's `[joints.NAME.limits]`, exactly where the drivers'
//! layer reads. The first violation latches the safe state: every motor's terminals shorted
//! (0 V) from that period on, overriding every fault's voltage (the stop is a shorting
//! relay downstream of the drive's output stage); open terminals are shorted by it, a
//! mechanical brake stays on. The drivers' layer has its own watchdog; a simulated
//! measurement is never late, so the run loop has none.

use crate::actuator::motor::Terminals;
use crate::control::io::{JointMeasurement, Measurement};
use crate::scenario::faults::{BrakeKind, FaultKind, PowerLossTerminals};
use crate::scenario::Scenario;
use crate::sim::monitor::{Event, EventLevel};
use crate::sim::safety::{LimitChecks, LimitViolation};
use crate::sim::state::SimState;

/// When the protective stop tripped, and on what.
#[derive(Debug, Clone, PartialEq)]
pub struct Trip {
    /// Time of the measurement that tripped it; the motors are shorted from here on, s.
    pub t_s: f64,
    /// The limit crossed.
    pub violation: LimitViolation,
    /// The name of the joint that crossed it.
    pub joint_name: String,
    /// The earliest fault that had fired by then (index into the scenario's faults).
    pub after_fault: Option<usize>,
    /// `t_s` minus that fault's firing time, s.
    pub delay_s: Option<f64>,
    /// The trip's event line.
    pub text: String,
}

/// What the faults and the protective stop did in a run.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ProtectionReport {
    /// Per scenario fault, in file order: when it fired, s (`None`: the run ended first).
    pub fired_t_s: Vec<Option<f64>>,
    /// Whether the run loop's protective stop watched the run (a scenario with faults,
    /// stepped on its own command).
    pub layer_active: bool,
    /// Control periods the protective stop checked.
    pub checks: u64,
    /// The trip, if it tripped.
    pub trip: Option<Trip>,
}

/// The faults' schedule and the run loop's protective stop of one run.
#[derive(Debug, Clone)]
pub struct Protection {
    fired_t_s: Vec<Option<f64>>,
    checks: Option<LimitChecks>,
    checked: u64,
    last_check_t_s: Option<f64>,
    trip: Option<Trip>,
    measurement: Measurement,
    events: Vec<Event>,
}

impl Protection {
    /// Nothing fired yet; the protective stop armed if `scn` has faults.
    pub fn new(scn: &Scenario) -> Self {
        let limits: Vec<_> = scn.joints.iter().map(|j| j.limits).collect();
        Protection {
            fired_t_s: vec![None; scn.faults.len()],
            checks: (!scn.faults.is_empty())
                .then(|| LimitChecks::new(&limits, scn.drive.estimator_bandwidth_hz)),
            checked: 0,
            last_check_t_s: None,
            trip: None,
            measurement: Measurement {
                t_s: 0.0,
                seq: 0,
                fresh: true,
                joints: vec![
                    JointMeasurement {
                        theta1_rad: 0.0,
                        theta2_rad: 0.0,
                        gage_nm: None,
                        current_a: None,
                        applied_vin_v: None,
                    };
                    scn.joints.len()
                ],
            },
            events: Vec::new(),
        }
    }

    /// Whether there is nothing to do in this run (no faults).
    pub fn is_idle(&self) -> bool {
        self.fired_t_s.is_empty()
    }

    /// Fires every fault of `scn` due by `st.t_s` (step `step`).
    pub fn fire(&mut self, scn: &Scenario, st: &mut SimState, step: usize) {
        // A fault declared at a control period's end fires there despite round-off in t.
        let due_by = st.t_s + 1e-6 * scn.dt_s;
        for (i, f) in scn.faults.iter().enumerate() {
            if self.fired_t_s[i].is_some() || f.t_s > due_by {
                continue;
            }
            self.fired_t_s[i] = Some(st.t_s);
            let j = f.joint;
            let js = &scn.joints[j];
            let jf = &mut st.faults.joints[j];
            match f.kind {
                FaultKind::Runaway { direction } => {
                    let supply = js
                        .actuator
                        .drive()
                        .and_then(|d| d.supply_voltage_v)
                        .unwrap_or(0.0);
                    jf.vin_v = Some(direction * supply);
                }
                FaultKind::EncoderLoss => {
                    let s = st.sample_with(scn, j, 0.0);
                    st.faults.joints[j].encoders_rad = Some((s.theta1_rad, s.theta2_rad));
                }
                FaultKind::Gain { factor } => jf.gain *= factor,
                FaultKind::PowerLoss { terminals } => {
                    jf.vin_v = Some(0.0);
                    if terminals == PowerLossTerminals::Open && !st.faults.stopped {
                        st.actuators[j].set_terminals(Terminals::Open);
                    }
                }
                FaultKind::Brake { brake } => {
                    jf.vin_v = Some(0.0);
                    if brake == BrakeKind::Mechanical {
                        st.actuators[j].set_terminals(Terminals::Braked);
                    }
                }
            }
            self.events.push(Event {
                step,
                t_s: st.t_s,
                level: EventLevel::Warning,
                source: "faults",
                text: format!(
                    "fault {i}: {} on joint '{}' (declared t_s = {} s)",
                    f.kind.describe(),
                    f.joint_name,
                    f.t_s
                ),
            });
        }
    }

    /// The protective stop's check at the start of a control period (state at `st.t_s`,
    /// step `step`): trips and latches the safe state on the first limit crossed.
    pub fn check(&mut self, scn: &Scenario, st: &mut SimState, step: usize) {
        let Some(checks) = self.checks.as_mut() else {
            return;
        };
        if self.trip.is_some() {
            return;
        }
        let m = &mut self.measurement;
        m.t_s = st.t_s;
        m.seq = self.checked;
        for (j, jm) in m.joints.iter_mut().enumerate() {
            let s = st.sample(scn, j);
            let has_actuator = scn.joints[j].actuator.drive().is_some();
            let (theta1, theta2) = st.faults.joints[j]
                .encoders_rad
                .unwrap_or((s.theta1_rad, s.theta2_rad));
            *jm = JointMeasurement {
                theta1_rad: theta1,
                theta2_rad: theta2,
                gage_nm: has_actuator.then_some(s.tau_nm),
                current_a: has_actuator.then_some(s.current_a),
                applied_vin_v: has_actuator.then_some(s.vin_v),
            };
        }
        let dt = self.last_check_t_s.map_or(0.0, |t| st.t_s - t);
        self.last_check_t_s = Some(st.t_s);
        self.checked += 1;
        let Some(v) = checks.check(m, dt) else {
            return;
        };
        Self::engage(st);
        // The delay counts from the earliest fault that had fired.
        let first = self
            .fired_t_s
            .iter()
            .enumerate()
            .filter_map(|(i, t)| t.map(|t| (i, t)))
            .min_by(|a, b| a.1.total_cmp(&b.1));
        let delay = first.map(|(_, t)| st.t_s - t);
        let after = match first {
            Some((i, t)) => format!(
                "{:.6} s after fault {i} ({} on '{}' at {t} s)",
                st.t_s - t,
                scn.faults[i].kind.name(),
                scn.faults[i].joint_name
            ),
            None => "before any fault fired".into(),
        };
        let text = format!(
            "protective stop: joint '{}': {}; every motor's terminals shorted {after}",
            scn.joints[v.joint].name, v.reason
        );
        self.events.push(Event {
            step,
            t_s: st.t_s,
            level: EventLevel::Error,
            source: "safety_layer",
            text: text.clone(),
        });
        self.trip = Some(Trip {
            t_s: st.t_s,
            joint_name: scn.joints[v.joint].name.clone(),
            violation: v,
            after_fault: first.map(|f| f.0),
            delay_s: delay,
            text,
        });
    }

    /// Latches the safe state on `st`: every motor's terminals shorted from the next
    /// substep on (open terminals shorted by the relay; a mechanical brake stays on).
    pub fn engage(st: &mut SimState) {
        st.faults.stopped = true;
        for a in &mut st.actuators {
            if a.terminals() == Terminals::Open {
                a.set_terminals(Terminals::Driven);
            }
        }
    }

    /// Moves the events raised since the last call into `out`.
    pub fn drain_events(&mut self, out: &mut Vec<Event>) {
        out.append(&mut self.events);
    }

    /// Whether events are waiting.
    pub fn has_events(&self) -> bool {
        !self.events.is_empty()
    }

    /// What happened so far.
    pub fn report(&self) -> ProtectionReport {
        ProtectionReport {
            fired_t_s: self.fired_t_s.clone(),
            layer_active: self.checks.is_some(),
            checks: self.checked,
            trip: self.trip.clone(),
        }
    }
}
