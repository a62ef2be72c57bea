//! Task achievement beside safety: did the robot do what its controller asked?
//!
//! A drive at its supply or current limit, or a joint far from its reference, is a robot
//! that is not doing its task; its low interaction forces then say nothing about the
//! actuator (a drive that gives up pushes less on the patient). Per actuated joint this
//! module measures, at every substep of the run (never from the thinned log):
//! - the tracking error e = q_ref(t) − q against the controller's reference (max |e| and
//!   RMS), for the laws that have one (impedance, passive range of motion, assist as
//!   needed; zero torque and zero voltage have no reference);
//! - the fraction of time the drive spends at its supply-voltage limit and at its current
//!   limit.
//!
//! Both are judged over the task window `[task] window_s` (default the whole run: a
//! scenario whose disturbance, e.g. a spasm, is meant to move the arm off its reference
//! says so by ending the window at its onset) against `[task] tracking_error_limit_rad`
//! (default 5° = 0.0873 rad) and `[task] saturation_limit_fraction` (default 0.05).

use crate::control::rehab::ControlLaw;
pub use crate::scenario::limits::TaskLimits;
use crate::scenario::Scenario;
use crate::sim::sample::JointSample;
use serde::Serialize;

/// What one actuated joint did over the task window.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct JointTask {
    /// max |q_ref − q| in the window, rad (`None` without a reference).
    pub tracking_error_max_rad: Option<f64>,
    /// RMS of q_ref − q over the window, rad (`None` without a reference).
    pub tracking_error_rms_rad: Option<f64>,
    /// Fraction of the window with the drive at its supply-voltage limit.
    pub supply_limit_fraction: f64,
    /// Fraction of the window with the motor current at its limit.
    pub current_limit_fraction: f64,
}

/// The task outcome of a run.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TaskReport {
    /// The window judged, s.
    pub window_s: [f64; 2],
    /// The tracking-error limit applied, rad.
    pub tracking_error_limit_rad: f64,
    /// The saturation-fraction limit applied.
    pub saturation_limit_fraction: f64,
    /// Per scenario joint, by name, in scenario order (passive joints left out).
    pub joints: Vec<(String, JointTask)>,
    /// Per joint (as `joints`), the fraction of the window at either limit.
    pub saturated_fraction: Vec<f64>,
    /// Whether every joint tracked within the limit and stayed off its limits.
    pub achieved: bool,
    /// Why not, one line per failed check (empty when achieved).
    pub shortfalls: Vec<String>,
}

impl TaskReport {
    /// One console line per joint and the outcome.
    pub fn table(&self) -> String {
        let mut s = format!(
            "{:<20} {:>18} {:>18} {:>14} {:>14}\n",
            "task (window)",
            "max track err [rad]",
            "rms track err [rad]",
            "at supply [%]",
            "at current [%]"
        );
        let opt = |x: Option<f64>| x.map_or("-".to_string(), |v| format!("{v:.4}"));
        for (name, jt) in &self.joints {
            s.push_str(&format!(
                "{:<20} {:>18} {:>18} {:>14.1} {:>14.1}\n",
                name,
                opt(jt.tracking_error_max_rad),
                opt(jt.tracking_error_rms_rad),
                100.0 * jt.supply_limit_fraction,
                100.0 * jt.current_limit_fraction
            ));
        }
        if self.achieved {
            s.push_str(&format!(
                "task: ACHIEVED over {:.3}-{:.3} s\n",
                self.window_s[0], self.window_s[1]
            ));
        } else {
            s.push_str(&format!(
                "task: NOT ACHIEVED over {:.3}-{:.3} s: {}\n",
                self.window_s[0],
                self.window_s[1],
                self.shortfalls.join("; ")
            ));
        }
        s
    }
}

/// [`TaskReport`] sample by sample as the run goes (fed every substep).
#[derive(Debug, Clone)]
pub struct TaskMonitor<'a> {
    scn: &'a Scenario,
    window: [f64; 2],
    prev_t: Option<f64>,
    span: f64,
    err_max: Vec<f64>,
    err_sq: Vec<f64>,
    supply: Vec<f64>,
    current: Vec<f64>,
    either: Vec<f64>,
}

impl<'a> TaskMonitor<'a> {
    /// A monitor for `scn`.
    pub fn new(scn: &'a Scenario) -> Self {
        let n = scn.joints.len();
        let window = scn.task.window_s.unwrap_or([0.0, scn.duration_s]);
        TaskMonitor {
            scn,
            window,
            prev_t: None,
            span: 0.0,
            err_max: vec![0.0; n],
            err_sq: vec![0.0; n],
            supply: vec![0.0; n],
            current: vec![0.0; n],
            either: vec![0.0; n],
        }
    }

    /// The controller's reference of joint `j` at `t`, if its law has one.
    fn reference(&self, j: usize, t: f64) -> Option<f64> {
        let c = self.scn.controller.as_ref()?;
        if matches!(c.law, ControlLaw::Zero | ControlLaw::ZeroTorque) {
            return None;
        }
        c.joints.get(j)?.as_ref().map(|g| g.reference_rad.value(t))
    }

    /// The state at `t` (in time order). Each interval since the previous state counts
    /// with the state at its end, so the fractions are those of the substeps.
    pub fn push(&mut self, t: f64, joints: &[JointSample]) {
        let dt = self.prev_t.map_or(0.0, |p| t - p);
        self.prev_t = Some(t);
        let [t0, t1] = self.window;
        if t < t0 || t > t1 + 1e-12 {
            return;
        }
        // The interval's part inside the window.
        let w = dt.min(t - t0).max(0.0);
        self.span += w;
        for (j, s) in joints.iter().enumerate() {
            if let Some(r) = self.reference(j, t) {
                let e = r - s.theta2_rad;
                self.err_max[j] = self.err_max[j].max(e.abs());
                self.err_sq[j] += e * e * w;
            }
            if s.at_supply_limit {
                self.supply[j] += w;
            }
            if s.at_current_limit {
                self.current[j] += w;
            }
            if s.at_supply_limit || s.at_current_limit {
                self.either[j] += w;
            }
        }
    }

    /// The report over every state pushed.
    pub fn finish(self) -> TaskReport {
        let lim = &self.scn.task;
        let frac = |x: f64| if self.span > 0.0 { x / self.span } else { 0.0 };
        let mut r = TaskReport {
            window_s: self.window,
            tracking_error_limit_rad: lim.tracking_error_limit_rad,
            saturation_limit_fraction: lim.saturation_limit_fraction,
            achieved: true,
            ..Default::default()
        };
        for (j, js) in self.scn.joints.iter().enumerate() {
            if js.actuator.drive().is_none() {
                continue;
            }
            let tracked = self.reference(j, self.window[0]).is_some();
            let jt = JointTask {
                tracking_error_max_rad: tracked.then_some(self.err_max[j]),
                tracking_error_rms_rad: tracked.then(|| frac(self.err_sq[j]).sqrt()),
                supply_limit_fraction: frac(self.supply[j]),
                current_limit_fraction: frac(self.current[j]),
            };
            let sat = frac(self.either[j]);
            if let Some(e) = jt.tracking_error_max_rad {
                if e > lim.tracking_error_limit_rad {
                    r.shortfalls.push(format!(
                        "joint {}: tracking error {:.4} rad > task.tracking_error_limit_rad {:.4} rad",
                        js.name, e, lim.tracking_error_limit_rad
                    ));
                }
            }
            if sat > lim.saturation_limit_fraction {
                r.shortfalls.push(format!(
                    "joint {}: at the supply or current limit {:.1} % of the window > task.saturation_limit_fraction {:.1} %",
                    js.name,
                    100.0 * sat,
                    100.0 * lim.saturation_limit_fraction
                ));
            }
            r.joints.push((js.name.clone(), jt));
            r.saturated_fraction.push(sat);
        }
        r.achieved = r.shortfalls.is_empty();
        r
    }
}
