//! `svasim compare`: one scenario run once per actuator kind — every actuated joint's
//! actuator swapped, everything else (drive, friction, command, environment) identical —
//! and the results side by side.

use crate::actuator::ActuatorKind;
use crate::actuator::ActuatorModel;
use crate::analysis::metrics::SafetyReport;
use crate::analysis::outcome::RunOutcome;
use crate::scenario::Scenario;
use crate::sim::runner::{Frame, JointSample, Logging, RunError, RunLog, Sink, SinkError};

/// Why a comparison cannot run.
#[derive(Debug, thiserror::Error)]
pub enum CompareError {
    /// A bad request, said before anything runs.
    #[error("{0}")]
    Invalid(String),
    /// A variant's run could not be judged (not a divergence: that is an outcome).
    #[error("actuator '{kind}': {cause}")]
    Run {
        /// The variant.
        kind: &'static str,
        /// Why (in the message, so not a `source`: the chain prints each cause once).
        cause: RunError,
    },
}

/// The scenario with every actuated joint's actuator replaced by `kind`.
pub fn variant(scn: &Scenario, kind: ActuatorKind) -> Result<Scenario, CompareError> {
    let mut v = scn.clone();
    for js in v.joints.iter_mut() {
        if js.spec.kind == ActuatorKind::None {
            continue;
        }
        js.actuator = js.spec.model(kind).map_err(|e| {
            CompareError::Invalid(format!(
                "{}: joints.{}.actuator: cannot build '{}': {e}",
                scn.source.display(),
                js.name,
                kind.name()
            ))
        })?;
        // The safety layer estimates the damper torque from B1: only an SVA has one.
        js.limits.b1_nms_per_rad = match js.actuator {
            ActuatorModel::Sva(p) => Some(p.b1_nms_per_rad),
            _ => None,
        };
    }
    Ok(v)
}

/// The metrics of one joint in one variant (SI; see docs/commands/compare.md for definitions).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JointMetrics {
    /// max |τ| of the actuator on the joint, N·m.
    pub peak_actuator_torque_nm: f64,
    /// RMS of that torque, N·m.
    pub rms_actuator_torque_nm: f64,
    /// max |τ_env|, the torque between the joint and its environment (a backdrive), N·m
    /// (`None` without a backdrive: there is no environment torque to speak of).
    pub peak_env_torque_nm: Option<f64>,
    /// RMS of τ_env, N·m (`None` without a backdrive).
    pub rms_env_torque_nm: Option<f64>,
    /// max of the power flowing into the environment, −τ_env·ω2, W (`None` without a
    /// backdrive).
    pub peak_power_into_env_w: Option<f64>,
    /// ∫ −τ_env·ω2 dt: net energy delivered into the environment (negative when the
    /// environment drives the robot), J (`None` without a backdrive).
    pub energy_into_env_j: Option<f64>,
    /// ∫ electrical power in, J.
    pub electrical_energy_j: f64,
    /// ∫ power dissipated in the actuator (winding, damper, friction, gearbox), J.
    pub dissipated_energy_j: f64,
    /// max |ω1 − ω2| (the series element's slip or wind-up rate), rad/s.
    pub peak_slip_rad_s: f64,
    /// RMS of (ω_ref − ω2) under a speed backdrive, rad/s.
    pub speed_tracking_rms_rad_s: Option<f64>,
}

/// The metrics of one joint accumulated sample by sample (trapezoids between consecutive
/// samples), so that a comparison keeps no samples: its memory does not grow with the run.
#[derive(Debug, Clone)]
pub struct MetricsAccumulator {
    backdriven: bool,
    first_t_s: Option<f64>,
    last: Option<(f64, [f64; INTEGRANDS])>,
    // The sums start at −0.0, the neutral element `Iterator::sum` uses, so a metric is the
    // same number whether accumulated here or summed over a kept log.
    integrals: [f64; INTEGRANDS],
    peak_tau_nm: f64,
    peak_env_tau_nm: f64,
    peak_power_into_env_w: f64,
    peak_slip_rad_s: f64,
    has_speed_ref: bool,
}

/// The integrands: τ², τ_env², −τ_env·ω2, electrical power, dissipated power,
/// (ω_ref − ω2)².
const INTEGRANDS: usize = 6;

fn integrands(s: &JointSample) -> [f64; INTEGRANDS] {
    [
        s.tau_nm.powi(2),
        s.env_tau_nm.powi(2),
        -s.env_tau_nm * s.omega2_rad_s,
        s.electrical_w,
        s.dissipated_w,
        (s.env_speed_ref_rad_s - s.omega2_rad_s).powi(2),
    ]
}

impl MetricsAccumulator {
    /// Nothing seen yet; `backdriven`: whether the joint has an environment (a backdrive)
    /// whose torque and power mean something.
    pub fn new(backdriven: bool) -> Self {
        MetricsAccumulator {
            backdriven,
            first_t_s: None,
            last: None,
            integrals: [-0.0; INTEGRANDS],
            peak_tau_nm: 0.0,
            peak_env_tau_nm: 0.0,
            peak_power_into_env_w: 0.0,
            peak_slip_rad_s: 0.0,
            has_speed_ref: false,
        }
    }

    /// Adds the joint's sample at time `t_s` (after every earlier one).
    pub fn push(&mut self, t_s: f64, s: &JointSample) {
        let f = integrands(s);
        if let Some((t0, f0)) = self.last {
            for ((acc, a), b) in self.integrals.iter_mut().zip(f0).zip(f) {
                *acc += 0.5 * (b + a) * (t_s - t0);
            }
        }
        self.first_t_s.get_or_insert(t_s);
        self.last = Some((t_s, f));
        self.peak_tau_nm = self.peak_tau_nm.max(s.tau_nm.abs());
        self.peak_env_tau_nm = self.peak_env_tau_nm.max(s.env_tau_nm.abs());
        self.peak_power_into_env_w = self
            .peak_power_into_env_w
            .max(-s.env_tau_nm * s.omega2_rad_s);
        self.peak_slip_rad_s = self
            .peak_slip_rad_s
            .max((s.omega1_rad_s - s.omega2_rad_s).abs());
        self.has_speed_ref |= s.env_speed_ref_rad_s.is_finite();
    }

    /// The metrics of the samples pushed so far.
    pub fn metrics(&self) -> JointMetrics {
        let span = match (self.first_t_s, self.last) {
            (Some(t0), Some((t1, _))) => t1 - t0,
            _ => 0.0,
        };
        let rms = |i: usize| {
            if span <= 0.0 {
                0.0
            } else {
                (self.integrals[i] / span).sqrt()
            }
        };
        let b = self.backdriven;
        JointMetrics {
            peak_actuator_torque_nm: self.peak_tau_nm,
            rms_actuator_torque_nm: rms(0),
            peak_env_torque_nm: b.then_some(self.peak_env_tau_nm),
            rms_env_torque_nm: b.then(|| rms(1)),
            peak_power_into_env_w: b.then_some(self.peak_power_into_env_w),
            energy_into_env_j: b.then_some(self.integrals[2]),
            electrical_energy_j: self.integrals[3],
            dissipated_energy_j: self.integrals[4],
            peak_slip_rad_s: self.peak_slip_rad_s,
            speed_tracking_rms_rad_s: self.has_speed_ref.then(|| rms(5)),
        }
    }
}

/// Metrics of joint `j` over a kept log; `backdriven`: whether the joint has an environment
/// (a backdrive) whose torque and power mean something.
pub fn joint_metrics(log: &RunLog, j: usize, backdriven: bool) -> JointMetrics {
    let mut acc = MetricsAccumulator::new(backdriven);
    for (t, s) in log.times_s.iter().zip(&log.samples) {
        acc.push(*t, &s[j]);
    }
    acc.metrics()
}

impl JointMetrics {
    /// The rows of the printed table and the keys of the JSON, in order.
    pub fn fields(&self) -> Vec<(&'static str, Option<f64>)> {
        vec![
            (
                "peak_actuator_torque_nm",
                Some(self.peak_actuator_torque_nm),
            ),
            ("rms_actuator_torque_nm", Some(self.rms_actuator_torque_nm)),
            ("peak_env_torque_nm", self.peak_env_torque_nm),
            ("rms_env_torque_nm", self.rms_env_torque_nm),
            ("peak_power_into_env_w", self.peak_power_into_env_w),
            ("energy_into_env_j", self.energy_into_env_j),
            ("electrical_energy_j", Some(self.electrical_energy_j)),
            ("dissipated_energy_j", Some(self.dissipated_energy_j)),
            ("peak_slip_rad_s", Some(self.peak_slip_rad_s)),
            ("speed_tracking_rms_rad_s", self.speed_tracking_rms_rad_s),
        ]
    }
}

/// A variant's sink for what it logs, and its joints' metrics accumulated at every substep
/// (so that a peak does not depend on the logging rate, as the verdict does not).
struct FullRate<S> {
    logged: S,
    every: Vec<MetricsAccumulator>,
}

impl<S: Sink> Sink for FullRate<S> {
    fn wants_link_poses(&self) -> bool {
        self.logged.wants_link_poses()
    }
    fn observes(&self) -> bool {
        true
    }
    fn observe(&mut self, frame: &Frame) -> Result<(), SinkError> {
        for (acc, s) in self.every.iter_mut().zip(frame.joints) {
            acc.push(frame.t_s, s);
        }
        self.logged.observe(frame)
    }
    fn frame(&mut self, frame: &Frame) -> Result<(), SinkError> {
        self.logged.frame(frame)
    }
    fn event(&mut self, event: &crate::sim::monitor::Event) -> Result<(), SinkError> {
        self.logged.event(event)
    }
    fn accuracy(&mut self, report: &crate::sim::stepping::AccuracyReport) -> Result<(), SinkError> {
        self.logged.accuracy(report)
    }
}

/// One variant's run.
#[derive(Debug, Clone)]
pub struct Variant<L = RunLog> {
    /// The actuator kind.
    pub kind: ActuatorKind,
    /// What received its logged frames: by [`run`], the log kept in memory (up to the
    /// divergence, if it diverged); by [`run_into`], the caller's sink.
    pub log: L,
    /// Metrics per joint (in scenario joint order), over every substep.
    pub metrics: Vec<JointMetrics>,
    /// How it ended: complete or diverged, its full-rate safety report, task report and
    /// verdict.
    pub outcome: RunOutcome,
}

impl<L> Variant<L> {
    /// The patient's safety report (empty without a patient).
    pub fn safety(&self) -> SafetyReport {
        self.outcome.safety.clone().unwrap_or_default()
    }

    /// Whether its numbers may be read as a result: it completed and did its task.
    pub fn counts(&self) -> bool {
        self.outcome.complete() && self.outcome.task.achieved
    }
}

/// Runs every variant, each log kept in memory. A variant that diverges keeps its result
/// (a FAIL with its divergence), and the others still run.
pub fn run(scn: &Scenario, kinds: &[ActuatorKind]) -> Result<Vec<Variant>, CompareError> {
    run_into(
        scn,
        kinds,
        &|_, v| Ok(RunLog::for_scenario(v)),
        &crate::util::jobs::silent,
    )
}

/// Runs every variant in parallel (results in `kinds` order), its logged frames into the
/// sink `sink(kind, variant scenario)` makes (a file writer keeps memory flat in run length),
/// reporting `(variants done, total)` to `on_done` as they finish.
pub fn run_into<S: Sink + Send>(
    scn: &Scenario,
    kinds: &[ActuatorKind],
    sink: &(dyn Fn(ActuatorKind, &Scenario) -> Result<S, CompareError> + Sync),
    on_done: crate::util::jobs::OnDone,
) -> Result<Vec<Variant<S>>, CompareError> {
    use rayon::prelude::*;
    // Build every variant first, so a missing parameter costs no run.
    let scenarios = kinds
        .iter()
        .map(|&k| variant(scn, k).map(|v| (k, v)))
        .collect::<Result<Vec<_>, _>>()?;
    let reference =
        crate::analysis::outcome::reference_hand_path(scn).map_err(|source| CompareError::Run {
            kind: "reference (patient without cuffs)",
            cause: source,
        })?;
    let done = std::sync::atomic::AtomicUsize::new(0);
    let total = scenarios.len();
    let results: Vec<_> = scenarios
        .into_par_iter()
        .map(|(kind, v)| {
            let mut sink = FullRate {
                logged: sink(kind, &v)?,
                every: v
                    .joints
                    .iter()
                    .map(|js| {
                        MetricsAccumulator::new(js.backdrive != crate::scenario::Backdrive::None)
                    })
                    .collect(),
            };
            let outcome = crate::analysis::outcome::simulate(
                &v,
                Logging::Every(v.output.log_every_n_steps),
                &mut sink,
                reference.as_deref(),
            )
            .map_err(|source| CompareError::Run {
                kind: kind.name(),
                cause: source,
            })?;
            on_done(
                done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1,
                total,
            );
            Ok(Variant {
                kind,
                metrics: sink.every.iter().map(MetricsAccumulator::metrics).collect(),
                log: sink.logged,
                outcome,
            })
        })
        .collect();
    // The first error in `kinds` order, as a sequential run would report it.
    results.into_iter().collect()
}

/// Per contact pair that touched in any variant: each variant's peak force, with the limit
/// of its class and region, side by side (empty without contact).
fn contact_table<L>(scn: &Scenario, variants: &[Variant<L>]) -> String {
    let Some(setup) = &scn.contact else {
        return String::new();
    };
    let mut s = String::new();
    for (i, info) in setup.pairs.iter().enumerate() {
        let metrics: Vec<_> = variants
            .iter()
            .map(|v| {
                v.outcome
                    .safety
                    .as_ref()
                    .and_then(|r| r.contacts.get(i))
                    .copied()
            })
            .collect();
        if metrics
            .iter()
            .all(|m| m.is_none_or(|m| m.first_t_s.is_none()))
        {
            continue;
        }
        s.push_str(&format!(
            "contact {} ({})\n{:<26}",
            info.name,
            info.region.map_or("no body region", |r| r.name()),
            "metric"
        ));
        for v in variants {
            s.push_str(&format!("{:>14}", v.kind.name()));
        }
        s.push('\n');
        type Get = fn(&crate::analysis::metrics::ContactMetrics) -> Option<f64>;
        let rows: [(&str, Get); 6] = [
            ("peak_force_n", |m| Some(m.peak_force_n)),
            ("force_limit_n", |m| m.force_limit_n),
            ("peak_pressure_n_per_cm2", |m| {
                Some(m.peak_pressure_n_per_cm2)
            }),
            ("peak_energy_j", |m| Some(m.peak_energy_j)),
            ("energy_limit_j", |m| m.energy_limit_j),
            ("duration_s", |m| Some(m.duration_s)),
        ];
        for (label, get) in rows {
            s.push_str(&format!("{label:<26}"));
            for m in &metrics {
                match m.filter(|m| m.first_t_s.is_some()).and_then(|m| get(&m)) {
                    Some(x) => s.push_str(&format!("{x:>14.4e}")),
                    None => s.push_str(&format!("{:>14}", "-")),
                }
            }
            s.push('\n');
        }
        s.push_str(&format!("{:<26}", "class"));
        for m in &metrics {
            let word = match m.filter(|m| m.first_t_s.is_some()) {
                None => "no contact",
                Some(m) if m.quasi_static => "quasi-static",
                Some(_) => "transient",
            };
            s.push_str(&format!("{word:>14}"));
        }
        s.push('\n');
    }
    s
}

/// The side-by-side table: per joint the actuator metrics, then per variant its task
/// outcome and (with a patient) its safety table; a variant that diverged or did not do
/// its task is flagged, so that its lower forces are not read as a win.
pub fn table<L>(scn: &Scenario, variants: &[Variant<L>]) -> String {
    let mut s = String::new();
    for (j, js) in scn.joints.iter().enumerate() {
        if js.spec.kind == ActuatorKind::None {
            continue;
        }
        s.push_str(&format!("joint {}\n{:<26}", js.name, "metric"));
        for v in variants {
            s.push_str(&format!("{:>14}", v.kind.name()));
        }
        s.push('\n');
        let rows = variants[0].metrics[j].fields();
        for (r, (name, _)) in rows.iter().enumerate() {
            if variants
                .iter()
                .all(|v| v.metrics[j].fields()[r].1.is_none())
            {
                continue;
            }
            s.push_str(&format!("{name:<26}"));
            for v in variants {
                match v.metrics[j].fields()[r].1 {
                    Some(x) => s.push_str(&format!("{x:>14.4e}")),
                    None => s.push_str(&format!("{:>14}", "n/a")),
                }
            }
            s.push('\n');
        }
        for (label, get) in [
            (
                "max_tracking_error_rad",
                (|t: &crate::sim::task::JointTask| t.tracking_error_max_rad) as fn(&_) -> _,
            ),
            ("rms_tracking_error_rad", |t| t.tracking_error_rms_rad),
            ("at_supply_limit_fraction", |t| {
                Some(t.supply_limit_fraction)
            }),
            ("at_current_limit_fraction", |t| {
                Some(t.current_limit_fraction)
            }),
        ] {
            s.push_str(&format!("{label:<26}"));
            for v in variants {
                let x = v
                    .outcome
                    .task
                    .joints
                    .iter()
                    .find(|(n, _)| n == &js.name)
                    .and_then(|(_, t)| get(t));
                match x {
                    Some(x) => s.push_str(&format!("{x:>14.4e}")),
                    None => s.push_str(&format!("{:>14}", "n/a")),
                }
            }
            s.push('\n');
        }
    }
    s.push_str(&contact_table(scn, variants));
    s.push_str(&format!("{:<26}", "outcome"));
    for v in variants {
        let word = match (v.outcome.complete(), v.outcome.task.achieved) {
            (false, _) => "DIVERGED",
            (true, false) => "TASK FAILED",
            (true, true) => v.outcome.verdict().as_str(),
        };
        s.push_str(&format!("{word:>14}"));
    }
    s.push('\n');
    if !scn.faults.is_empty() {
        // The protective stop side by side: when it shorted the motors, after how long,
        // and on which check ("never": it did not trip).
        let trip = |v: &Variant<L>| v.outcome.protection.as_ref().and_then(|p| p.trip.clone());
        type Cell = fn(&crate::sim::protection::Trip) -> String;
        let rows: [(&str, Cell); 3] = [
            ("protective_stop_t_s", |t| format!("{:.4}", t.t_s)),
            ("protective_stop_delay_s", |t| {
                t.delay_s.map_or("n/a".into(), |d| format!("{d:.4}"))
            }),
            ("protective_stop_check", |t| t.violation.check.to_string()),
        ];
        for (label, cell) in rows {
            s.push_str(&format!("{label:<26}"));
            for v in variants {
                let text = trip(v).map_or("never".into(), |t| cell(&t));
                s.push_str(&format!("{text:>14}"));
            }
            s.push('\n');
        }
    }
    for v in variants {
        s.push_str(&format!("actuator {}:\n", v.kind.name()));
        if let Some(r) = &v.outcome.safety {
            s.push_str(&crate::analysis::metrics::table(scn, r));
        } else {
            s.push_str(&v.outcome.verdict_line());
        }
        s.push_str(&v.outcome.task.table());
        if let Some((max, rms)) = v.outcome.transparency {
            s.push_str(&format!(
                "hand path deviation from the unassisted reach: max {max:.4e} m, rms {rms:.4e} m\n"
            ));
        }
        if !v.counts() {
            s.push_str(&format!(
                "NOTE: actuator {} {}: its interaction forces are not comparable with the others'\n",
                v.kind.name(),
                if v.outcome.complete() {
                    "did not do its task"
                } else {
                    "diverged"
                }
            ));
        }
    }
    s
}
