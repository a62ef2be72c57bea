//! Events of a run, and the limit monitor that raises the first kind of them.
//!
//! An [`Event`] is something that happened at one instant (a joint crossed its URDF effort
//! or velocity limit, reached an end stop, came back within limits). The runner hands
//! events to its sink as they happen; the recorder logs them as text entries on the
//! timeline. Later safety checks (cuff forces, patient joint limits) raise events the same
//! way.

use crate::scenario::Scenario;
use crate::sim::sample::JointSample;
use std::fmt::Write;

/// How serious an event is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum EventLevel {
    /// Information (a limit is respected again).
    Info,
    /// A limit was crossed.
    Warning,
    /// A safety limit was violated (reserved for the safety verdicts).
    Error,
}

impl EventLevel {
    /// The level's name as rerun's text log shows it.
    pub fn as_str(self) -> &'static str {
        match self {
            EventLevel::Info => "INFO",
            EventLevel::Warning => "WARN",
            EventLevel::Error => "ERROR",
        }
    }
}

/// Something that happened at one instant of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct Event {
    /// Step index (0 is the initial state).
    pub step: usize,
    /// Simulated time, s.
    pub t_s: f64,
    /// Severity.
    pub level: EventLevel,
    /// What the event is about, as an entity-path-safe word: `limits` for joint limits.
    pub source: &'static str,
    /// One line for a human, naming the joint, the quantity, its value and the limit.
    pub text: String,
}

/// Margin inside a position limit that still counts as "at the end stop", rad or m:
/// a stop's constraint may leave the joint resting a hair beyond the bound (rapier's is
/// soft; the articulated engine's projects it back within round-off).
const END_STOP_MARGIN: f64 = 1e-3;

/// One quantity of one joint compared with a bound.
#[derive(Debug, Clone)]
struct Check {
    joint: usize,
    what: Quantity,
    /// Whether the quantity is beyond its bound now.
    beyond: bool,
}

#[derive(Debug, Clone, Copy)]
enum Quantity {
    Effort(f64),
    Velocity(f64),
    Lower(f64),
    Upper(f64),
}

/// Edge-triggered checks of each joint against its URDF effort limit (|τ| of the actuator),
/// velocity limit (|ω2|) and position limits (the end stops): one warning when a bound is
/// crossed, one info event when the joint is back within it.
#[derive(Debug, Clone)]
pub struct LimitMonitor {
    names: Vec<String>,
    checks: Vec<Check>,
    /// One event per check, its text written in place: a crossing mid-run allocates
    /// nothing (unless its line is longer than any before it).
    events: Vec<Event>,
}

/// Room for an event's line beyond the joint's name: the longest fixed text is 64 bytes,
/// and a value and a bound rarely print in more than 20 each.
const EVENT_TEXT_CAPACITY: usize = 128;

impl LimitMonitor {
    /// The checks the URDF of `scn` calls for.
    pub fn new(scn: &Scenario) -> Self {
        let mut checks = Vec::new();
        for (j, js) in scn.joints.iter().enumerate() {
            let joint = scn.robot.joint(js.joint);
            let mut add = |what| {
                checks.push(Check {
                    joint: j,
                    what,
                    beyond: false,
                })
            };
            if let Some(e) = joint.effort_limit {
                add(Quantity::Effort(e));
            }
            if let Some(v) = joint.velocity_limit {
                add(Quantity::Velocity(v));
            }
            if let Some([lower, upper]) = joint.end_stops() {
                add(Quantity::Lower(lower));
                add(Quantity::Upper(upper));
            }
        }
        let names: Vec<String> = scn.joints.iter().map(|j| j.name.clone()).collect();
        let events = checks
            .iter()
            .map(|c| Event {
                step: 0,
                t_s: 0.0,
                level: EventLevel::Info,
                source: "limits",
                text: String::with_capacity(EVENT_TEXT_CAPACITY + names[c.joint].len()),
            })
            .collect();
        LimitMonitor {
            names,
            checks,
            events,
        }
    }

    /// Whether there is anything to check.
    pub fn is_active(&self) -> bool {
        !self.checks.is_empty()
    }

    /// Compares the samples of step `step` at `t_s` with every bound and returns the
    /// crossings, in check order (valid until the next call).
    pub fn check(&mut self, step: usize, t_s: f64, samples: &[JointSample]) -> &[Event] {
        let mut n = 0;
        for c in &mut self.checks {
            let s = &samples[c.joint];
            let (beyond, quantity, value, bound) = match c.what {
                Quantity::Effort(e) => (s.tau_nm.abs() > e, "|tau_nm|", s.tau_nm.abs(), e),
                Quantity::Velocity(v) => (
                    s.omega2_rad_s.abs() > v,
                    "|omega2_rad_s|",
                    s.omega2_rad_s.abs(),
                    v,
                ),
                Quantity::Lower(l) => (
                    s.theta2_rad <= l + END_STOP_MARGIN,
                    "theta2 (lower end stop)",
                    s.theta2_rad,
                    l,
                ),
                Quantity::Upper(u) => (
                    s.theta2_rad >= u - END_STOP_MARGIN,
                    "theta2 (upper end stop)",
                    s.theta2_rad,
                    u,
                ),
            };
            if beyond == c.beyond {
                continue;
            }
            c.beyond = beyond;
            let name = &self.names[c.joint];
            let e = &mut self.events[n];
            n += 1;
            e.step = step;
            e.t_s = t_s;
            e.text.clear();
            // Writing into a String cannot fail.
            let _ = if beyond {
                e.level = EventLevel::Warning;
                write!(
                    e.text,
                    "joint '{name}': {quantity} = {value:.6} reached the URDF limit {bound}"
                )
            } else {
                e.level = EventLevel::Info;
                write!(
                    e.text,
                    "joint '{name}': {quantity} = {value:.6} back within the URDF limit {bound}"
                )
            };
        }
        &self.events[..n]
    }
}
