//! Limits and watchdog, as a [`Hardware`] wrapped around any other hardware — the same
//! code guards the simulator, a replayed log and a real drive.
//!
//! **Safe state**: motor terminals shorted (0 V on every joint), so the patient feels only
//! the damper — at most B1 at any frequency (thesis eq. 21). Once tripped the layer stays
//! tripped (latched) for the rest of the run: every later command is replaced by the safe
//! state. It trips, with an event naming the reason, on:
//! - **watchdog**: no fresh measurement for `watchdog_missed_periods` consecutive reads;
//! - **limit**: a measured joint position outside its range, a joint speed, an estimated
//!   damper torque τ̂ = B1·(ω̂1 − ω̂2) or a measured motor current above its limit (the
//!   checks of [`crate::sim::safety`], which the run loop's protective stop shares);
//! - **error**: the wrapped hardware failed to read or write;
//! - **interrupt**: SIGINT (Ctrl-C) or SIGTERM (the loop then stops after commanding the safe state).
//!
//! Command limits are different: a voltage or current command beyond its limit is clamped
//! to it (a controller's saturation is not a fault), and a `clamp` event is logged once each
//! time a joint enters clamping. The check happens in `read`, so the trip takes effect in
//! the `write` of the same control period.

use super::report::{HardwareReport, SafetySummary};
use super::{DriverError, Hardware, JointCommand, Measurement, SafetyEvent};
pub use crate::scenario::limits::JointLimits;
use crate::sim::runner::JointSample;
use crate::sim::safety::LimitChecks;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// Settings of the safety layer.
#[derive(Debug, Clone, PartialEq)]
pub struct SafetyConfig {
    /// Per joint, in driver order.
    pub joints: Vec<JointLimits>,
    /// Consecutive reads without a fresh measurement that trip the watchdog (≥ 1).
    pub watchdog_missed_periods: u32,
    /// Bandwidth of the layer's own speed/torque estimators, Hz.
    pub estimator_bandwidth_hz: f64,
}

/// The limits-and-watchdog wrapper.
pub struct SafetyLayer {
    inner: Box<dyn Hardware>,
    config: SafetyConfig,
    names: Vec<String>,
    checks: LimitChecks,
    interrupt: Option<Arc<AtomicBool>>,
    missed: u32,
    period: u64,
    last_t_s: f64,
    last_fresh_t_s: Option<f64>,
    tripped: bool,
    stop: bool,
    clamping: Vec<bool>,
    events: Vec<SafetyEvent>,
    /// The period in which the safe state was first commanded, and the last period that
    /// had a fresh measurement before it.
    safe_since: Option<(u64, Option<u64>)>,
    last_fresh_period: Option<u64>,
    last_out: Vec<JointCommand>,
}

impl SafetyLayer {
    /// Wraps `inner`. `interrupt`, if given, is a flag that SIGINT or SIGTERM sets.
    pub fn new(
        inner: Box<dyn Hardware>,
        config: SafetyConfig,
        interrupt: Option<Arc<AtomicBool>>,
    ) -> Self {
        let names = inner.joint_names();
        let checks = LimitChecks::new(&config.joints, config.estimator_bandwidth_hz);
        let n = names.len();
        SafetyLayer {
            inner,
            names,
            checks,
            interrupt,
            missed: 0,
            period: 0,
            last_t_s: 0.0,
            last_fresh_t_s: None,
            tripped: false,
            stop: false,
            clamping: vec![false; n],
            events: Vec::new(),
            safe_since: None,
            last_fresh_period: None,
            last_out: vec![JointCommand::SAFE; n],
            config,
        }
    }

    /// Whether the safe state is latched.
    pub fn tripped(&self) -> bool {
        self.tripped
    }

    fn event(&mut self, kind: &'static str, joint: Option<usize>, reason: String, trip: bool) {
        let safe_state = trip && !self.tripped;
        if trip {
            self.tripped = true;
        }
        if safe_state {
            // `period` counts reads; the safe command goes out in this same period.
            self.safe_since = Some((self.period.saturating_sub(1), self.last_fresh_period));
            self.inner.engage_safe_state();
        }
        self.events.push(SafetyEvent {
            period: self.period.saturating_sub(1),
            t_s: self.last_t_s,
            kind: kind.to_string(),
            joint: joint.map(|j| self.names[j].clone()),
            reason,
            safe_state,
        });
    }

    fn check_limits(&mut self, m: &Measurement, dt: f64) {
        if let Some(v) = self.checks.check(m, dt) {
            if !self.tripped {
                self.event("limit", Some(v.joint), v.reason, true);
            }
        }
    }

    /// Summary of the layer for the run report.
    pub fn summary(&self) -> SafetySummary {
        SafetySummary {
            tripped: self.tripped,
            safe_state_period: self.safe_since.map(|s| s.0),
            last_fresh_period_before_safe_state: self.safe_since.and_then(|s| s.1),
            watchdog_missed_periods: self.config.watchdog_missed_periods,
            events: self.events.clone(),
        }
    }
}

impl Hardware for SafetyLayer {
    fn name(&self) -> String {
        self.inner.name()
    }

    fn joint_names(&self) -> Vec<String> {
        self.names.clone()
    }

    fn on_configure(&mut self) -> Result<(), DriverError> {
        self.inner.on_configure()
    }

    fn on_activate(&mut self) -> Result<(), DriverError> {
        self.inner.on_activate()
    }

    fn read(&mut self) -> Result<Measurement, DriverError> {
        self.period += 1;
        let m = match self.inner.read() {
            Ok(m) => m,
            Err(e) => {
                self.event("error", None, format!("read failed: {e}"), true);
                return Err(e);
            }
        };
        self.last_t_s = m.t_s;
        if m.fresh {
            self.missed = 0;
            self.last_fresh_period = Some(self.period - 1);
            let dt = self.last_fresh_t_s.map_or(0.0, |t| m.t_s - t);
            self.last_fresh_t_s = Some(m.t_s);
            self.check_limits(&m, dt);
        } else {
            self.missed += 1;
            if self.missed >= self.config.watchdog_missed_periods && !self.tripped {
                let n = self.missed;
                self.event(
                    "watchdog",
                    None,
                    format!("no fresh measurement for {n} control period(s)"),
                    true,
                );
            }
        }
        if let Some(flag) = &self.interrupt {
            if flag.load(Ordering::SeqCst) && !self.stop {
                self.stop = true;
                self.event(
                    "interrupt",
                    None,
                    "interrupted (SIGINT or SIGTERM)".into(),
                    true,
                );
            }
        }
        Ok(m)
    }

    fn write(&mut self, commands: &[JointCommand]) -> Result<(), DriverError> {
        let out: Vec<JointCommand> = if self.tripped {
            vec![JointCommand::SAFE; commands.len()]
        } else {
            let mut out = Vec::with_capacity(commands.len());
            for (j, c) in commands.iter().enumerate() {
                let lim = self.config.joints.get(j).copied().unwrap_or_default();
                let (limited, limit) = match *c {
                    JointCommand::Voltage(v) => match lim.max_voltage_v {
                        Some(max) => (JointCommand::Voltage(v.clamp(-max, max)), max),
                        None => (*c, f64::INFINITY),
                    },
                    JointCommand::Current(a) => match lim.max_current_a {
                        Some(max) => (JointCommand::Current(a.clamp(-max, max)), max),
                        None => (*c, f64::INFINITY),
                    },
                };
                let clamped = limited != *c;
                if clamped && !self.clamping[j] {
                    self.event(
                        "clamp",
                        Some(j),
                        format!("command {:.4} clamped to ±{limit}", c.value()),
                        false,
                    );
                }
                self.clamping[j] = clamped;
                out.push(if c.value().is_finite() {
                    limited
                } else {
                    JointCommand::SAFE
                });
            }
            if let Some(j) = commands.iter().position(|c| !c.value().is_finite()) {
                self.event(
                    "error",
                    Some(j),
                    "the controller gave a non-finite command".into(),
                    true,
                );
                out = vec![JointCommand::SAFE; commands.len()];
            }
            out
        };
        self.last_out = out.clone();
        match self.inner.write(&out) {
            Ok(()) => Ok(()),
            Err(e) => {
                if !self.tripped {
                    self.event("error", None, format!("write failed: {e}"), true);
                }
                // Try once more to leave the motors shorted.
                let _ = self.inner.write(&vec![JointCommand::SAFE; commands.len()]);
                Err(e)
            }
        }
    }

    fn on_deactivate(&mut self) -> Result<(), DriverError> {
        self.inner.on_deactivate()
    }

    fn periods_available(&self) -> Option<usize> {
        self.inner.periods_available()
    }

    fn truth(&self) -> Option<Vec<JointSample>> {
        self.inner.truth()
    }

    fn report(&self) -> HardwareReport {
        HardwareReport {
            driver: self.inner.report().driver,
            safety: Some(self.summary()),
        }
    }

    fn last_written(&self) -> Option<Vec<JointCommand>> {
        Some(self.last_out.clone())
    }

    fn safety_events(&self) -> Vec<SafetyEvent> {
        self.events.clone()
    }

    fn stop_requested(&self) -> bool {
        self.stop
    }

    fn engage_safe_state(&mut self) {
        self.inner.engage_safe_state();
    }
}

/// A flag that the first SIGINT (Ctrl-C) or SIGTERM sets, for the safety layer to see:
/// the loop then commands the safe state and deactivates. The signals are taken by
/// [`crate::util::interrupt`] (installed by the command line), which sets this flag with its
/// own; a second signal exits at once there, after removing the temporaries. A library
/// user that did not install it gets a flag that only it sets.
pub fn interrupt_flag() -> Arc<AtomicBool> {
    static FLAG: std::sync::OnceLock<Arc<AtomicBool>> = std::sync::OnceLock::new();
    FLAG.get_or_init(|| {
        let flag = Arc::new(AtomicBool::new(false));
        crate::util::interrupt::also_set(flag.clone());
        flag
    })
    .clone()
}
