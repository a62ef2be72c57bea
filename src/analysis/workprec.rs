//! `svasim workprec`: work–precision of the stepping methods on a free arm, or one driven by
//! open-loop SVAs with a linear drive — for each method and step, the largest joint-angle
//! error over the run against an independent reference (recursive Newton–Euler + RK4 at a
//! small step, [`crate::physics::reference`], sharing nothing with either engine; the SVAs'
//! rotor equations written out from eqs. 7 and 9 and integrated in the same RK4 stages),
//! beside the wall time of the run. A benchmark: the figures depend
//! on the machine and are printed and written, never asserted.

use crate::actuator::ActuatorModel;
use crate::control::ControllerSpec;
use crate::format::plot::{Curve, Figure, Panel, Style};
use crate::format::spool::Spool;
use crate::physics::reference::Dynamics;
use crate::scenario::Scenario;
use crate::sim::runner::{self, Logging};
use crate::sim::stepping::Method;
use anyhow::{bail, Context, Result};
use serde_json::{json, Value};
use std::path::Path;
use std::time::Instant;

/// One method at one step.
#[derive(Debug, Clone)]
pub struct Row {
    /// The method's label (`euler`, `extrapolated-4`, `adaptive-1e-7`).
    pub method: String,
    /// The step, s.
    pub dt_s: f64,
    /// Largest |q − q_ref| over every joint and sample, rad.
    pub max_error_rad: f64,
    /// Median wall time of the run (recording off), s.
    pub wall_s: f64,
    /// Steps per second of wall time.
    pub steps_per_s: f64,
    /// Base substeps per step (the method's cost in rapier steps).
    pub substeps_per_step: f64,
    /// The run's own accumulated error estimate, rad.
    pub estimate_rad: Option<f64>,
    /// Why the run stopped, if it diverged (the row then has no error or time).
    pub diverged: Option<String>,
}

/// The whole measurement.
#[derive(Debug, Clone)]
pub struct Report {
    /// Scenario name.
    pub scenario: String,
    /// Moving joints.
    pub joints: usize,
    /// Simulated time, s.
    pub duration_s: f64,
    /// The reference's step, s.
    pub reference_step_s: f64,
    /// The reference against itself at twice its step: a bound on its own error, rad.
    pub reference_self_error_rad: f64,
    /// The rows, by method then step.
    pub rows: Vec<Row>,
}

/// Parses `euler`, `extrapolated-K` and `adaptive-TOL`.
pub fn parse_method(s: &str) -> Result<Method> {
    if s == "euler" {
        return Ok(Method::Euler);
    }
    if s == "dopri5" {
        return Ok(Method::Dopri5);
    }
    if let Some(k) = s.strip_prefix("extrapolated-") {
        let order: u32 = k.parse().with_context(|| format!("method '{s}': order"))?;
        if !(2..=crate::sim::stepping::MAX_ORDER).contains(&order) {
            bail!(
                "method '{s}': order must be 2..={}",
                crate::sim::stepping::MAX_ORDER
            );
        }
        return Ok(Method::Extrapolated { order });
    }
    if let Some(t) = s.strip_prefix("adaptive-") {
        let tolerance_rad: f64 = t
            .parse()
            .with_context(|| format!("method '{s}': tolerance"))?;
        if !(tolerance_rad > 0.0 && tolerance_rad.is_finite()) {
            bail!("method '{s}': the tolerance must be positive");
        }
        return Ok(Method::Adaptive {
            tolerance_rad,
            max_order: 6,
        });
    }
    bail!("unknown method '{s}' (known: euler, extrapolated-K, adaptive-TOL, dopri5)")
}

/// The name [`parse_method`] reads back: `euler`, `extrapolated-K`, `adaptive-TOL`, `dopri5`.
pub fn label(m: &Method) -> String {
    match m {
        Method::Euler => "euler".into(),
        Method::Extrapolated { order } => format!("extrapolated-{order}"),
        Method::Adaptive { tolerance_rad, .. } => format!("adaptive-{tolerance_rad:e}"),
        Method::Dopri5 => "dopri5".into(),
    }
}

/// Refuses what the reference does not model: the rigid arm with its viscous joint damping,
/// and on any joint an SVA whose drive is linear (see [`SvaReference`]).
fn check_free_arm(scn: &Scenario) -> Result<()> {
    if scn.patient.is_some() {
        bail!("{}: workprec needs a free arm; this scenario has a patient (the reference models the rigid arm only)", scn.source.display());
    }
    if scn.controller.is_some() {
        bail!(
            "{}: workprec needs open-loop commands; this scenario has a robot [controller]",
            scn.source.display()
        );
    }
    for j in &scn.joints {
        let sva_ok = match &j.actuator {
            ActuatorModel::None => true,
            ActuatorModel::Sva(p) => SvaReference::new(p, j).is_some(),
            _ => false,
        };
        if !sva_ok
            || j.friction_nm != 0.0
            || !matches!(j.backdrive, crate::scenario::Backdrive::None)
            || !matches!(
                j.controller,
                ControllerSpec::Passive | ControllerSpec::OpenLoop { .. }
            )
        {
            bail!(
                "{}: joint '{}': workprec's reference models the rigid arm, its viscous joint damping and open-loop SVAs with a linear drive (no inductance, current limit, gearbox loss or dry drive friction); this joint has another actuator, dry friction, a back-drive or a controller",
                scn.source.display(),
                j.name
            );
        }
    }
    Ok(())
}

/// An SVA the reference integrates itself: the drive of eq. 7 with no inductance (the
/// current algebraic), no current limit, no gearbox loss and no dry drive friction, so that
/// the rotor obeys one linear ODE,
/// `Jd·ω̇1 = (g·KT/R)·sat(Vin(t)) − (Beff + bv)·ω1 − B1·(ω1 − ω2)`, and the joint gets
/// `τ = B1·(ω1 − ω2)` (eq. 9). Written from the thesis's equations, not from the actuator code
/// the run loop uses.
#[derive(Debug, Clone)]
struct SvaReference {
    jd_kgm2: f64,
    gain_nm_per_v: f64,
    damping_nms_per_rad: f64,
    b1_nms_per_rad: f64,
    drive: crate::actuator::motor::MotorGearbox,
    command: crate::signal::profile::Profile,
    omega1_0_rad_s: f64,
}

impl SvaReference {
    fn new(p: &crate::actuator::sva::SvaParams, j: &crate::scenario::JointSetup) -> Option<Self> {
        let d = &p.drive;
        p.nonlinearity().is_none().then(|| SvaReference {
            jd_kgm2: d.jd_kgm2(),
            gain_nm_per_v: d.torque_per_volt_nm_per_v(),
            damping_nms_per_rad: d.beff_nms_per_rad() + p.friction.viscous_nms_per_rad,
            b1_nms_per_rad: p.b1_nms_per_rad,
            drive: *d,
            command: j.command.clone(),
            omega1_0_rad_s: j.omega1_0_rad_s,
        })
    }

    /// (τ on the joint, ω̇1) at time `t_s`.
    fn rates(&self, t_s: f64, omega1: f64, omega2: f64) -> (f64, f64) {
        let v = self.drive.saturate(self.command.value(t_s));
        let tau = self.b1_nms_per_rad * (omega1 - omega2);
        let w1dot =
            (self.gain_nm_per_v * v - self.damping_nms_per_rad * omega1 - tau) / self.jd_kgm2;
        (tau, w1dot)
    }
}

/// The reference joint angles of `scn`'s free arm at every multiple of `grid_s` up to its
/// duration, by RK4 at `grid_s / per` where `per` is the whole number of steps per grid
/// interval nearest `grid_s / h` from above (so the reference lands on the grid exactly).
/// Held in memory: for a short run; [`measure`] streams it.
pub fn reference(scn: &Scenario, grid_s: f64, h: f64) -> Vec<Vec<f64>> {
    let per = (grid_s / h - 1e-9).ceil().max(1.0) as usize;
    let mut r = Reference::new(scn, grid_s, per);
    let mut out = vec![r.q.clone()];
    while r.advance() {
        out.push(r.q.clone());
    }
    out
}

/// The reference integration of a free arm, advanced one grid interval at a time, so that
/// nothing of its trajectory need be kept.
struct Reference {
    d: Dynamics,
    svas: Vec<Option<SvaReference>>,
    q: Vec<f64>,
    v: Vec<f64>,
    /// The SVAs' rotor speeds ω1, rad/s (0 on joints without one).
    w: Vec<f64>,
    h: f64,
    per: usize,
    /// Grid intervals done, of `n`.
    k: usize,
    n: usize,
}

impl Reference {
    fn new(scn: &Scenario, grid_s: f64, per: usize) -> Self {
        let damping: Vec<f64> = scn.joints.iter().map(|j| j.damping_nms_per_rad).collect();
        let svas: Vec<Option<SvaReference>> = scn
            .joints
            .iter()
            .map(|j| match &j.actuator {
                ActuatorModel::Sva(p) => SvaReference::new(p, j),
                _ => None,
            })
            .collect();
        let w = svas
            .iter()
            .map(|s| s.as_ref().map_or(0.0, |s| s.omega1_0_rad_s))
            .collect();
        Reference {
            d: Dynamics::new(&scn.robot, scn.gravity_m_s2, &damping),
            svas,
            q: scn.joints.iter().map(|j| j.q0).collect(),
            v: scn.joints.iter().map(|j| j.qd0).collect(),
            w,
            h: grid_s / per as f64,
            per,
            k: 0,
            n: (scn.duration_s / grid_s).round() as usize,
        }
    }

    /// The state's rates at `t`: q̈ and ω̇1.
    fn rates(&self, t: f64, q: &[f64], v: &[f64], w: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let mut tau = vec![0.0; q.len()];
        let mut wdot = vec![0.0; q.len()];
        for (i, s) in self.svas.iter().enumerate() {
            if let Some(s) = s {
                (tau[i], wdot[i]) = s.rates(t, w[i], v[i]);
            }
        }
        (self.d.forward(q, v, &tau).iter().copied().collect(), wdot)
    }

    /// Advances one grid interval; `false` (and nothing done) once at the duration.
    fn advance(&mut self) -> bool {
        if self.k == self.n {
            return false;
        }
        let (h, per, k) = (self.h, self.per, self.k);
        if self.svas.iter().all(Option::is_none) {
            let tau = vec![0.0; self.q.len()];
            for _ in 0..per {
                self.d.rk4_step(&mut self.q, &mut self.v, &tau, h);
            }
            self.k += 1;
            return true;
        }
        // With SVAs: classical RK4 on (q, q̇, ω1), the command sampled at each stage's time.
        let axpy = |x: &[f64], y: &[f64], a: f64| -> Vec<f64> {
            x.iter().zip(y).map(|(x, y)| x + a * y).collect()
        };
        for s in 0..per {
            // Times from the step count, not by accumulation.
            let t = (k * per + s) as f64 * h;
            let (q, v, w) = (&self.q, &self.v, &self.w);
            let (a1, b1) = self.rates(t, q, v, w);
            let (q2, v2, w2) = (
                axpy(q, v, h / 2.0),
                axpy(v, &a1, h / 2.0),
                axpy(w, &b1, h / 2.0),
            );
            let (a2, b2) = self.rates(t + h / 2.0, &q2, &v2, &w2);
            let (q3, v3, w3) = (
                axpy(q, &v2, h / 2.0),
                axpy(v, &a2, h / 2.0),
                axpy(w, &b2, h / 2.0),
            );
            let (a3, b3) = self.rates(t + h / 2.0, &q3, &v3, &w3);
            let (q4, v4, w4) = (axpy(q, &v3, h), axpy(v, &a3, h), axpy(w, &b3, h));
            let (a4, b4) = self.rates(t + h, &q4, &v4, &w4);
            for i in 0..self.q.len() {
                self.q[i] += h / 6.0 * (self.v[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]);
                self.v[i] += h / 6.0 * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i]);
                self.w[i] += h / 6.0 * (b1[i] + 2.0 * b2[i] + 2.0 * b3[i] + b4[i]);
            }
        }
        self.k += 1;
        true
    }
}

/// A run's largest joint-angle error against the spooled reference, taken frame by frame
/// as the run logs them (the reference row of frame k is row k·`every` of the grid), and
/// its accuracy report.
struct ErrorAgainst<'a> {
    reference: &'a mut Spool,
    every: usize,
    /// Reference rows read.
    read: usize,
    q_ref: Vec<f64>,
    /// The reference ran out (a run longer than its grid): later frames are not compared.
    ended: bool,
    err: f64,
    accuracy: Option<crate::sim::stepping::AccuracyReport>,
}

impl runner::Sink for ErrorAgainst<'_> {
    fn frame(&mut self, frame: &runner::Frame) -> Result<(), runner::SinkError> {
        let g = frame.step * self.every;
        while !self.ended && self.read <= g {
            if self.reference.next(&mut self.q_ref)?.is_none() {
                self.ended = true;
            }
            self.read += 1;
        }
        if !self.ended {
            for (js, q) in frame.joints.iter().zip(&self.q_ref) {
                self.err = self.err.max((js.theta2_rad - q).abs());
            }
        }
        Ok(())
    }
    fn accuracy(
        &mut self,
        report: &crate::sim::stepping::AccuracyReport,
    ) -> Result<(), runner::SinkError> {
        self.accuracy = Some(*report);
        Ok(())
    }
}

/// Runs every method at every step; `repeat` timed runs each (the median is kept).
pub fn measure(
    scn: &Scenario,
    methods: &[Method],
    dts: &[f64],
    reference_step_s: f64,
    repeat: usize,
) -> Result<Report> {
    measure_with_progress(
        scn,
        methods,
        dts,
        reference_step_s,
        repeat,
        None,
        &crate::util::jobs::silent,
    )
}

/// [`measure`], reporting `(runs done, total)` to `on_done`: the two reference solutions,
/// then one per method × step (its error run and timed repetitions). With `spool_dir`, the
/// reference trajectory is kept in a file there (unlinked at once) rather than in memory,
/// so that memory stays flat in the run's length.
pub fn measure_with_progress(
    scn: &Scenario,
    methods: &[Method],
    dts: &[f64],
    reference_step_s: f64,
    repeat: usize,
    spool_dir: Option<&Path>,
    on_done: crate::util::jobs::OnDone,
) -> Result<Report> {
    let total = 2 + methods.len() * dts.len();
    check_free_arm(scn)?;
    let grid = dts.iter().cloned().fold(f64::INFINITY, f64::min);
    for &dt in dts {
        let r = dt / grid;
        if (r - r.round()).abs() > 1e-9 {
            bail!("every step must be a multiple of the smallest ({grid} s); {dt} s is not");
        }
    }
    // The reference against itself at (about) twice its step: RK4's error falls 16× per
    // halving, so the difference bounds the reference's own error. Both run in lockstep and
    // the finer one is spooled, so that memory does not grow with the run's length.
    let per = (grid / reference_step_s - 1e-9).ceil().max(2.0) as usize;
    let width = scn.joints.len();
    let mut spool = match spool_dir {
        Some(dir) => Spool::create(dir, &format!("{}.reference", scn.name), width)?,
        None => Spool::in_memory(width),
    };
    let (mut r1, mut r2) = (
        Reference::new(scn, grid, per),
        Reference::new(scn, grid, per / 2),
    );
    let mut reference_self_error_rad: f64 = 0.0;
    loop {
        crate::util::interrupt::check()?;
        for (a, b) in r1.q.iter().zip(&r2.q) {
            reference_self_error_rad = reference_self_error_rad.max((a - b).abs());
        }
        spool.row(r1.k as f64 * grid, &r1.q)?;
        if !(r1.advance() && r2.advance()) {
            break;
        }
    }
    on_done(2, total);
    let mut rows = Vec::new();
    for m in methods {
        for &dt in dts {
            // Every earlier (method, step) left exactly one row.
            on_done(2 + rows.len(), total);
            let mut s = scn.clone();
            s.dt_s = dt;
            s.substeps = 1;
            s.stepping.method = *m;
            spool.rewind()?;
            let mut sink = ErrorAgainst {
                reference: &mut spool,
                every: (dt / grid).round() as usize,
                read: 0,
                q_ref: vec![0.0; width],
                ended: false,
                err: 0.0,
                accuracy: None,
            };
            match runner::run_with(&s, Logging::Every(1), &mut sink) {
                Ok(()) => {}
                // A step too long for the method is a result of the sweep, not its end.
                Err(e @ runner::RunError::Diverged { .. }) => {
                    rows.push(Row {
                        method: label(m),
                        dt_s: dt,
                        max_error_rad: f64::INFINITY,
                        wall_s: f64::NAN,
                        steps_per_s: f64::NAN,
                        substeps_per_step: f64::NAN,
                        estimate_rad: None,
                        diverged: Some(e.to_string()),
                    });
                    continue;
                }
                Err(e) => return Err(e.into()),
            };
            let (err, accuracy) = (sink.err, sink.accuracy);
            // The timed runs measure the method alone: the Euler step's sampled estimate
            // (two extra half steps on every tenth step by default) is turned off.
            s.stepping.estimate_every_n_steps = 0;
            let mut times = Vec::with_capacity(repeat);
            for _ in 0..repeat.max(1) {
                let t0 = Instant::now();
                runner::run(&s, Logging::FinalOnly)?;
                times.push(t0.elapsed().as_secs_f64());
            }
            times.sort_by(f64::total_cmp);
            let wall_s = times[times.len() / 2];
            let acc = accuracy.unwrap_or_default();
            rows.push(Row {
                method: label(m),
                dt_s: dt,
                max_error_rad: err,
                wall_s,
                steps_per_s: s.n_steps() as f64 / wall_s,
                substeps_per_step: acc.base_substeps as f64 / acc.steps.max(1) as f64,
                estimate_rad: acc.accumulated_rad(),
                diverged: None,
            });
        }
    }
    on_done(total, total);
    Ok(Report {
        scenario: scn.name.clone(),
        joints: scn.joints.len(),
        duration_s: scn.duration_s,
        reference_step_s,
        reference_self_error_rad,
        rows,
    })
}

/// Wall time at which a method's error-vs-time curve crosses `target` rad, by log-log
/// interpolation between the two rows that bracket it, with `true` when it is only an
/// upper bound (the cheapest row is already below the target); `None` when no row reaches
/// it. Rows need not be sorted.
pub fn time_to_reach(rows: &[&Row], target: f64) -> Option<(f64, bool)> {
    let mut pts: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| r.max_error_rad > 0.0 && r.max_error_rad.is_finite() && r.wall_s > 0.0)
        .map(|r| (r.wall_s, r.max_error_rad))
        .collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    // The cheapest run that already meets the target, if any run is below it.
    if let Some(i) = pts.iter().position(|p| p.1 <= target) {
        let t = pts[i].0;
        // Interpolate with the previous (cheaper, less accurate) point when there is one.
        if i == 0 {
            return Some((t, true));
        }
        let (t0, e0) = pts[i - 1];
        let (t1, e1) = pts[i];
        if e0 <= e1 {
            return Some((t, false));
        }
        let f = (target.ln() - e0.ln()) / (e1.ln() - e0.ln());
        return Some(((t0.ln() + f * (t1.ln() - t0.ln())).exp(), false));
    }
    None
}

impl Report {
    fn methods(&self) -> Vec<&str> {
        let mut m: Vec<&str> = Vec::new();
        for r in &self.rows {
            if !m.contains(&r.method.as_str()) {
                m.push(&r.method);
            }
        }
        m
    }

    fn of(&self, method: &str) -> Vec<&Row> {
        self.rows.iter().filter(|r| r.method == method).collect()
    }

    /// The table, as markdown.
    pub fn table(&self) -> String {
        let mut s = format!(
            "work–precision: {} ({} joints), {} s; reference RNEA + RK4 at {} s (self-check {:.1e} rad)\n\n",
            self.scenario, self.joints, self.duration_s, self.reference_step_s, self.reference_self_error_rad
        );
        s += "| method | dt (s) | max error (rad) | own estimate (rad) | wall (s) | steps/s | substeps/step |\n|---|---|---|---|---|---|---|\n";
        for r in &self.rows {
            if r.diverged.is_some() {
                s += &format!("| {} | {} | diverged | – | – | – | – |\n", r.method, r.dt_s);
                continue;
            }
            s += &format!(
                "| {} | {} | {:.3e} | {} | {:.4} | {:.0} | {:.1} |\n",
                r.method,
                r.dt_s,
                r.max_error_rad,
                r.estimate_rad.map_or("–".into(), |e| format!("{e:.2e}")),
                r.wall_s,
                r.steps_per_s,
                r.substeps_per_step
            );
        }
        s += "\n| method | wall time to reach 1e-3 rad (s) |\n|---|---|\n";
        for m in self.methods() {
            s += &format!(
                "| {m} | {} |\n",
                match time_to_reach(&self.of(m), 1e-3) {
                    None => "not reached".into(),
                    Some((t, true)) => format!("≤ {t:.4} (every row below)"),
                    Some((t, false)) => format!("{t:.4}"),
                }
            );
        }
        s
    }

    /// The report as JSON (`rows` with `method`, `dt_s`, `max_error_rad`, `wall_s`,
    /// `steps_per_s`, …, and `time_to_1e-3_rad_s` per method).
    pub fn json(&self) -> Value {
        let rows: Vec<Value> = self
            .rows
            .iter()
            .map(|r| {
                json!({
                    "engine": "svasim",
                    "method": r.method,
                    "dt_s": r.dt_s,
                    "max_error_rad": r.max_error_rad,
                    "wall_s": r.wall_s,
                    "steps_per_s": r.steps_per_s,
                    "substeps_per_step": r.substeps_per_step,
                    "estimate_rad": r.estimate_rad,
                    "diverged": r.diverged,
                })
            })
            .collect();
        let reach: serde_json::Map<String, Value> = self
            .methods()
            .into_iter()
            .map(|m| {
                let v = time_to_reach(&self.of(m), 1e-3)
                    .map(|(t, bound)| json!({"wall_s": t, "upper_bound": bound}));
                (m.to_string(), json!(v))
            })
            .collect();
        json!({
            "scenario": self.scenario,
            "joints": self.joints,
            "duration_s": self.duration_s,
            "reference": format!("recursive Newton–Euler + RK4 at {} s", self.reference_step_s),
            "reference_self_error_rad": self.reference_self_error_rad,
            "rows": rows,
            "time_to_1e-3_rad_s": reach,
        })
    }

    /// Error against wall time, log–log, one curve per method (the points are the steps).
    pub fn figure(&self) -> Figure {
        let series = self
            .methods()
            .into_iter()
            .enumerate()
            .map(|(i, m)| {
                let mut pts: Vec<(f64, f64)> = self
                    .of(m)
                    .iter()
                    .filter(|r| r.diverged.is_none())
                    .map(|r| (r.wall_s, r.max_error_rad.max(1e-16)))
                    .collect();
                pts.sort_by(|a, b| a.0.total_cmp(&b.0));
                Curve {
                    name: m.to_string(),
                    points: pts,
                    style: Style::Line,
                    color: i,
                }
            })
            .collect();
        Figure {
            width_px: 900,
            panel_height_px: 600,
            panels: vec![Panel {
                title: format!(
                    "work–precision, {} ({} joints, {} s): max joint-angle error vs wall time",
                    self.scenario, self.joints, self.duration_s
                ),
                x_label: "wall time (s)".into(),
                y_label: "max |q − q_ref| (rad)".into(),
                log_x: true,
                log_y: true,
                series,
            }],
        }
    }

    /// Writes `DIR/<name>.workprec.{json,csv,png}` and returns their paths.
    pub fn write(&self, dir: &Path) -> Result<Vec<std::path::PathBuf>> {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("{}: cannot create", dir.display()))?;
        let [json_p, csv_p, png_p] = Self::paths(dir, &self.scenario);
        crate::format::record::write_json(&json_p, &self.json())?;
        crate::format::record::write_table(&csv_p, &self.csv())?;
        self.figure().write_png(&png_p)?;
        Ok(vec![json_p, csv_p, png_p])
    }

    /// The report's files for scenario `name` in `dir`: `<name>.workprec.{json,csv,png}`.
    pub fn paths(dir: &Path, name: &str) -> [std::path::PathBuf; 3] {
        ["json", "csv", "png"].map(|ext| dir.join(format!("{name}.workprec.{ext}")))
    }

    /// The table of `<name>.workprec.csv`: one row per method and step, `estimate_rad`
    /// empty where the method has no error estimate.
    pub fn csv(&self) -> crate::format::record::CsvTable {
        let mut t = crate::format::record::CsvTable::new([
            "method",
            "dt_s",
            "max_error_rad",
            "estimate_rad",
            "wall_s",
            "steps_per_s",
            "substeps_per_step",
        ]);
        for r in &self.rows {
            t.push(vec![
                r.method.as_str().into(),
                r.dt_s.into(),
                r.max_error_rad.into(),
                r.estimate_rad.into(),
                r.wall_s.into(),
                r.steps_per_s.into(),
                r.substeps_per_step.into(),
            ]);
        }
        t
    }
}

/// Writes the reference trajectory of `scn` (RK4 at about `h`, [`reference()`]) to a CSV at
/// `path`, `t_s,<joint>…`, one row per `grid_s`, as it is integrated: a long run needs no
/// more memory than a short one, and an interrupted export leaves no file.
pub fn write_reference_csv(scn: &Scenario, grid_s: f64, h: f64, path: &Path) -> Result<()> {
    let names: Vec<&str> = scn.joints.iter().map(|j| j.name.as_str()).collect();
    let mut csv = crate::format::record::CsvStream::create(path, &names)?;
    let per = (grid_s / h - 1e-9).ceil().max(1.0) as usize;
    let mut r = Reference::new(scn, grid_s, per);
    loop {
        crate::util::interrupt::check()?;
        csv.row(r.k as f64 * grid_s, &r.q)?;
        if !r.advance() {
            break;
        }
    }
    csv.finish()?;
    Ok(())
}
