//! Parameter grids: a scenario's `[sweep]` expanded into runs, their steady states
//! tabulated, and (for the thesis damper grid) compared with Wiltsie's Tables 4–6.

use crate::actuator::thesis;
use crate::analysis::outcome::RunOutcome;
use crate::analysis::summary::{self, SteadyComparison};
use crate::scenario::{self, Scenario, ScenarioError};
use crate::sim::runner::{Logging, RunError};
use std::path::Path;

/// A sweep that could not be built or run.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// The scenario or one grid point is invalid.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// A point's run could not be judged (not a divergence: that is an outcome).
    #[error("sweep point {point}: {cause}")]
    Run {
        /// The point, as `key=value` pairs.
        point: String,
        /// Why (in the message, so not a `source`: the chain prints each cause once).
        cause: RunError,
    },
}

/// One grid point and its result.
#[derive(Debug, Clone)]
pub struct SweepPoint {
    /// `(key, value)` of each axis.
    pub settings: Vec<(String, String)>,
    /// The steady state of every SVA joint, for a bench scenario
    /// ([`Scenario::is_bench`]) that completed; empty otherwise.
    pub steady: Vec<SteadyComparison>,
    /// Whether eq. 17's ratio applies: a bench with nothing back-driving the joint.
    pub bench_ratio: bool,
    /// How the run ended: complete or diverged, verdict, safety (with a patient) and task,
    /// all checked at every substep.
    pub outcome: RunOutcome,
    /// Cuff names, for the safety columns.
    pub cuff_names: Vec<String>,
}

/// A whole sweep.
#[derive(Debug, Clone)]
pub struct SweepResult {
    /// The base scenario's name.
    pub name: String,
    /// The axis keys.
    pub keys: Vec<String>,
    /// The points, first axis slowest.
    pub points: Vec<SweepPoint>,
    /// The reference named in `[sweep]`, if any.
    pub reference: Option<String>,
}

fn value_text(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// One grid point before it runs: its `(key, value)` settings and its scenario.
pub type GridPoint = (Vec<(String, String)>, Scenario);

/// Expands the grid of the scenario at `path` into resolved scenarios (all validated before
/// any run starts).
pub fn expand(path: &Path) -> Result<(Scenario, Vec<GridPoint>), SweepError> {
    let mut points = Vec::new();
    let base = expand_with(path, |p| {
        points.push(p);
        Ok(())
    })?;
    Ok((base, points))
}

/// Resolves the grid of the scenario at `path` one point at a time, handing each to `each`
/// (which may drop it: `svasim check` holds one point at a time, not the grid); returns the
/// base scenario.
pub fn expand_with(
    path: &Path,
    mut each: impl FnMut(GridPoint) -> Result<(), SweepError>,
) -> Result<Scenario, SweepError> {
    let table = scenario::read_table(path)?;
    let base = scenario::resolve_table(path, table.clone())?;
    let Some(sweep) = base.sweep.clone() else {
        return Err(ScenarioError {
            file: path.display().to_string(),
            key: "sweep".into(),
            reason:
                "this scenario declares no [sweep] grid (add [[sweep.axis]] with key and values)"
                    .into(),
        }
        .into());
    };
    if sweep.axis.is_empty() || sweep.axis.iter().any(|a| a.values.is_empty()) {
        return Err(ScenarioError {
            file: path.display().to_string(),
            key: "sweep.axis".into(),
            reason: "needs at least one axis, each with at least one value".into(),
        }
        .into());
    }
    if let Some(r) = &sweep.reference {
        if r != "thesis_table4" && r != "thesis_within_1_percent" {
            return Err(ScenarioError {
                file: path.display().to_string(),
                key: "sweep.reference".into(),
                reason: format!(
                    "unknown reference '{r}' (known: thesis_table4, thesis_within_1_percent)"
                ),
            }
            .into());
        }
    }
    let mut base_table = table;
    base_table.remove("sweep");
    let sizes: Vec<usize> = sweep.axis.iter().map(|a| a.values.len()).collect();
    // Bounded by validation (scenario::bounds::check_sweep); never wrapped.
    let total = sizes
        .iter()
        .try_fold(1usize, |p, &n| p.checked_mul(n))
        .unwrap_or_else(|| unreachable!("the grid size is bounded when the scenario is resolved"));
    for flat in 0..total {
        let mut rem = flat;
        let mut idx = vec![0; sizes.len()];
        for (a, &n) in sizes.iter().enumerate().rev() {
            idx[a] = rem % n;
            rem /= n;
        }
        let mut t = base_table.clone();
        let mut settings = Vec::new();
        for (a, axis) in sweep.axis.iter().enumerate() {
            let v = axis.values[idx[a]].clone();
            settings.push((axis.key.clone(), value_text(&v)));
            scenario::set_key(path, &mut t, &axis.key, v)?;
        }
        let scn = scenario::resolve_table(path, t).map_err(|mut e| {
            e.key = format!(
                "{} (sweep point {})",
                e.key,
                settings
                    .iter()
                    .map(|(k, v)| format!("{k}={v}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            );
            e
        })?;
        each((settings, scn))?;
    }
    Ok(base)
}

/// Runs every point of the grid in parallel (results in grid order).
pub fn run(path: &Path) -> Result<SweepResult, SweepError> {
    run_with_progress(path, &crate::util::jobs::silent)
}

/// [`run`], reporting `(points done, total)` to `on_done` as points finish.
pub fn run_with_progress(
    path: &Path,
    on_done: crate::util::jobs::OnDone,
) -> Result<SweepResult, SweepError> {
    run_shard(path, crate::analysis::population::Shard::WHOLE, on_done)
}

/// [`run_with_progress`] on the points of one shard alone: points `i` with
/// `i % count == index - 1`, in grid order.
pub fn run_shard(
    path: &Path,
    shard: crate::analysis::population::Shard,
    on_done: crate::util::jobs::OnDone,
) -> Result<SweepResult, SweepError> {
    use rayon::prelude::*;
    let (base, mut points) = expand(path)?;
    let mut i = 0;
    points.retain(|_| {
        i += 1;
        shard.holds(i - 1)
    });
    let sweep = base
        .sweep
        .clone()
        .unwrap_or_else(|| unreachable!("expand checked"));
    // Work stealing: points of unequal length keep every core busy. The indexed collect
    // keeps grid order, and the first error in grid order is the one reported.
    let done = std::sync::atomic::AtomicUsize::new(0);
    let results: Vec<_> = points
        .par_iter()
        .map(|(settings, scn)| {
            let r = run_point(settings, scn);
            on_done(
                done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1,
                points.len(),
            );
            r
        })
        .collect();
    let points = results.into_iter().collect::<Result<Vec<_>, _>>()?;
    Ok(SweepResult {
        name: base.name,
        keys: sweep.axis.iter().map(|a| a.key.clone()).collect(),
        points,
        reference: sweep.reference,
    })
}

fn run_point(settings: &[(String, String)], scn: &Scenario) -> Result<SweepPoint, SweepError> {
    // Twenty samples are enough for the settling check; the steady state is the last one.
    // The safety and task checks see every substep whatever is logged.
    // (Saturated, never wrapped: a cast of a huge step count to u32 could make it 0.)
    let every = u32::try_from((scn.n_steps() / 20).max(1)).unwrap_or(u32::MAX);
    let point = || {
        settings
            .iter()
            .map(|(k, v)| format!("{k}={v}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let reference =
        crate::analysis::outcome::reference_hand_path(scn).map_err(|cause| SweepError::Run {
            point: point(),
            cause,
        })?;
    let (log, outcome) = crate::analysis::outcome::simulate_in_memory(
        scn,
        Logging::Every(every),
        reference.as_deref(),
    )
    .map_err(|cause| SweepError::Run {
        point: point(),
        cause,
    })?;
    let bench = scn.is_bench() && outcome.complete();
    Ok(SweepPoint {
        settings: settings.to_vec(),
        steady: if bench {
            summary::steady_comparisons(scn, &log)
        } else {
            Vec::new()
        },
        bench_ratio: bench && scn.joints[0].backdrive == crate::scenario::Backdrive::None,
        outcome,
        cuff_names: scn
            .patient
            .as_ref()
            .map(|p| p.cuffs.iter().map(|c| c.name.clone()).collect())
            .unwrap_or_default(),
    })
}

/// The outcome columns of a point: complete, verdict, first violation, task achieved, then
/// per cuff its peak force and per actuated joint its tracking error and saturation.
fn outcome_cells(p: &SweepPoint) -> Vec<(String, crate::format::record::Cell)> {
    use crate::format::record::Cell;
    let o = &p.outcome;
    let first = o.first_violation();
    let mut cells = vec![
        ("complete".to_string(), o.complete().into()),
        ("verdict".into(), o.verdict().as_str().into()),
        (
            "first_violation".into(),
            first.map_or(Cell::Empty, |v| format!("{} at {} s", v.what, v.t_s).into()),
        ),
        ("task_achieved".into(), o.task.achieved.into()),
    ];
    if let Some(r) = &o.safety {
        for (c, name) in p.cuff_names.iter().enumerate() {
            cells.push((
                format!("cuff.{name}.peak_force_n"),
                r.cuffs[c].peak_force_n.into(),
            ));
        }
    }
    for ((name, jt), sat) in o.task.joints.iter().zip(&o.task.saturated_fraction) {
        cells.push((
            format!("{name}.tracking_error_max_rad"),
            jt.tracking_error_max_rad.into(),
        ));
        cells.push((format!("{name}.saturated_fraction"), (*sat).into()));
    }
    cells
}

impl SweepResult {
    /// The CSV table (written by [`crate::format::record::write_table`]): one row per
    /// point; the axis values as written in the scenario, then per SVA joint its steady
    /// state, eq. 17's ratio and the relative error, then the outcome columns.
    pub fn csv(&self) -> crate::format::record::CsvTable {
        use crate::format::record::{Cell, CsvTable};
        let mut header: Vec<String> = self.keys.clone();
        if let Some(p) = self.points.iter().find(|p| !p.steady.is_empty()) {
            for c in &p.steady {
                for q in [
                    "omega1_rad_s",
                    "omega2_rad_s",
                    "tau_nm",
                    "ratio_simulated",
                    "ratio_eq17",
                    "ratio_rel_error",
                    "settled",
                ] {
                    header.push(format!("{}.{q}", c.joint));
                }
            }
        }
        if let Some(p) = self.points.first() {
            header.extend(outcome_cells(p).into_iter().map(|(k, _)| k));
        }
        let mut table = CsvTable::new(header);
        for p in &self.points {
            let mut row: Vec<Cell> = p.settings.iter().map(|(_, v)| v.as_str().into()).collect();
            if self.has_steady() && p.steady.is_empty() {
                // A bench point that diverged: no steady state.
                row.extend(std::iter::repeat_n(Cell::Empty, 7 * self.steady_joints()));
            }
            for c in &p.steady {
                let eq17 = c.b1_nms_per_rad / (c.b1_nms_per_rad + c.b2_nms_per_rad);
                row.push(c.simulated.omega1_rad_s.into());
                row.push(c.simulated.omega2_rad_s.into());
                row.push(c.simulated.tau_nm.into());
                row.push(c.simulated.ratio().into());
                if p.bench_ratio {
                    row.push(eq17.into());
                    row.push(summary::rel_error(c.simulated.ratio(), eq17).into());
                } else {
                    row.extend([Cell::Empty, Cell::Empty]);
                }
                row.push(c.settled.into());
            }
            row.extend(outcome_cells(p).into_iter().map(|(_, v)| v));
            table.push(row);
        }
        table
    }

    /// The simulated ω2/ω1 arranged like the thesis's Tables 4–6 (rows B1H, B1M, B1L;
    /// columns B2H, B2M, B2L), when the reference is `thesis_table4` and the grid has one
    /// SVA joint whose B1 and B2 take those presets.
    pub fn thesis_tables(&self) -> Option<ThesisTables> {
        if self.reference.as_deref() != Some("thesis_table4") {
            return None;
        }
        let rows = ["B1H", "B1M", "B1L"];
        let cols = ["B2H", "B2M", "B2L"];
        let mut sim = [[f64::NAN; 3]; 3];
        let mut found = 0;
        for p in &self.points {
            let c = p.steady.first()?;
            let r = rows
                .iter()
                .position(|n| thesis::damper_preset(n) == Some(c.b1_nms_per_rad))?;
            let k = cols
                .iter()
                .position(|n| thesis::damper_preset(n) == Some(c.b2_nms_per_rad))?;
            sim[r][k] = c.simulated.ratio();
            found += 1;
        }
        (found == 9).then_some(ThesisTables { simulated: sim })
    }

    fn has_steady(&self) -> bool {
        self.points.iter().any(|p| !p.steady.is_empty())
    }

    fn steady_joints(&self) -> usize {
        self.points
            .iter()
            .map(|p| p.steady.len())
            .max()
            .unwrap_or(0)
    }

    /// The printed outcome of every point: verdict, task, peak cuff forces and first
    /// violation.
    fn outcome_table(&self) -> String {
        let mut s = String::new();
        let Some(first) = self.points.first() else {
            return s;
        };
        for k in &self.keys {
            let short = k.rsplit('.').next().unwrap_or(k);
            s.push_str(&format!("{short:<15} "));
        }
        s.push_str(&format!("{:<15} {:<13}", "verdict", "task"));
        for name in &first.cuff_names {
            s.push_str(&format!(" {:>14}", format!("{name} F [N]")));
        }
        s.push_str("  first violation / task shortfall\n");
        for p in &self.points {
            for (_, v) in &p.settings {
                s.push_str(&format!("{v:<15} "));
            }
            let o = &p.outcome;
            let verdict = if o.complete() {
                o.verdict().as_str()
            } else {
                "FAIL(DIVERGED)"
            };
            let task = if o.task.achieved {
                "achieved"
            } else {
                "NOT ACHIEVED"
            };
            s.push_str(&format!("{verdict:<15} {task:<13}"));
            if let Some(r) = &o.safety {
                for m in &r.cuffs {
                    s.push_str(&format!(" {:>14.3}", m.peak_force_n));
                }
            }
            let why = o
                .first_violation()
                .map(|v| format!("{} at t = {:.4} s", v.what, v.t_s))
                .or_else(|| o.task.shortfalls.first().cloned())
                .unwrap_or_default();
            s.push_str(&format!("  {why}\n"));
        }
        s
    }

    /// The printed result: with a bench scenario one line per point and SVA joint (the
    /// steady state beside eq. 17), then each point's verdict and task, then the thesis
    /// tables if declared.
    pub fn table(&self) -> String {
        if !self.has_steady() {
            return self.outcome_table();
        }
        let mut s = String::new();
        let mut header = String::new();
        for k in &self.keys {
            let short = k.rsplit('.').next().unwrap_or(k);
            // A column of at least 16, and a space after a longer key.
            header.push_str(&format!("{short:<15} "));
        }
        header.push_str(&format!(
            "{:<14} {:>13} {:>13} {:>13} {:>10} {:>10} {:>10}",
            "joint", "omega1 rad/s", "omega2 rad/s", "tau N.m", "w2/w1 sim", "eq. 17", "rel. err"
        ));
        s.push_str(&header);
        s.push('\n');
        for p in &self.points {
            for c in &p.steady {
                for (_, v) in &p.settings {
                    s.push_str(&format!("{v:<15} "));
                }
                let eq17 = c.b1_nms_per_rad / (c.b1_nms_per_rad + c.b2_nms_per_rad);
                let (e17, err) = if p.bench_ratio {
                    (
                        format!("{eq17:>10.5}"),
                        format!("{:>+10.1e}", summary::rel_error(c.simulated.ratio(), eq17)),
                    )
                } else {
                    (format!("{:>10}", "n/a"), format!("{:>10}", "n/a"))
                };
                s.push_str(&format!(
                    "{:<14} {:>13.6e} {:>13.6e} {:>13.6e} {:>10.5} {} {}{}\n",
                    c.joint,
                    c.simulated.omega1_rad_s,
                    c.simulated.omega2_rad_s,
                    c.simulated.tau_nm,
                    c.simulated.ratio(),
                    e17,
                    err,
                    if c.settled { "" } else { "  (not settled)" }
                ));
            }
        }
        if self.points.iter().any(|p| !p.outcome.complete()) {
            s.push('\n');
            s.push_str(&self.outcome_table());
        }
        if let Some(t) = self.thesis_tables() {
            s.push('\n');
            s.push_str(&t.render());
        }
        if self.reference.as_deref() == Some("thesis_within_1_percent") {
            s.push('\n');
            s.push_str(&self.within_1_percent_table());
        }
        s
    }

    /// The thesis's claim that the shorted SVA's steady impedance is within 1 % of B1,
    /// checked point by point: simulated Z = −τ/ω under the speed backdrive, eq. 21's Z(0)
    /// and their shortfall from B1.
    pub fn within_1_percent(&self) -> Vec<WithinOnePercent> {
        self.points
            .iter()
            .flat_map(|p| {
                p.steady.iter().filter_map(move |c| {
                    c.backdrive_impedance_nms_per_rad.map(|z| WithinOnePercent {
                        settings: p.settings.clone(),
                        b1_nms_per_rad: c.b1_nms_per_rad,
                        z_simulated_nms_per_rad: z,
                        z_eq21_nms_per_rad: c.z_eq21_dc_nms_per_rad,
                    })
                })
            })
            .collect()
    }

    fn within_1_percent_table(&self) -> String {
        let mut s = String::from(
            "Thesis, section 5: the shorted SVA's steady impedance is \"within 1 %\" of B1.\n",
        );
        s.push_str(&format!(
            "{:<34} {:>12} {:>14} {:>14} {:>10} {:>10}\n",
            "point", "B1", "Z simulated", "Z eq. 21", "Z/B1 - 1", "within 1%"
        ));
        for w in self.within_1_percent() {
            let point = w
                .settings
                .iter()
                .map(|(k, v)| format!("{}={v}", k.rsplit('.').next().unwrap_or(k)))
                .collect::<Vec<_>>()
                .join(" ");
            let short = w.z_simulated_nms_per_rad / w.b1_nms_per_rad - 1.0;
            s.push_str(&format!(
                "{point:<34} {:>12.4e} {:>14.6e} {:>14.6e} {:>9.2}% {:>10}\n",
                w.b1_nms_per_rad,
                w.z_simulated_nms_per_rad,
                w.z_eq21_nms_per_rad,
                100.0 * short,
                if short.abs() <= 0.01 { "yes" } else { "no" }
            ));
        }
        s
    }
}

/// One row of the "within 1 %" check.
#[derive(Debug, Clone, PartialEq)]
pub struct WithinOnePercent {
    /// The sweep point.
    pub settings: Vec<(String, String)>,
    /// B1, N·m·s/rad.
    pub b1_nms_per_rad: f64,
    /// Simulated −τ/ω, N·m·s/rad.
    pub z_simulated_nms_per_rad: f64,
    /// Eq. 21 at s = 0, N·m·s/rad.
    pub z_eq21_nms_per_rad: f64,
}

/// The simulated 3 × 3 grid of ω2/ω1 beside Wiltsie's Tables 4–6.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThesisTables {
    /// Simulated steady ω2/ω1, rows B1H/M/L, columns B2H/M/L.
    pub simulated: [[f64; 3]; 3],
}

impl ThesisTables {
    /// Table 4 (measured) over the simulated ratio, like the thesis's Table 6.
    pub fn measured_over_simulated(&self) -> [[f64; 3]; 3] {
        let mut r = [[0.0; 3]; 3];
        for (i, row) in r.iter_mut().enumerate() {
            for (k, v) in row.iter_mut().enumerate() {
                *v = thesis::TABLE4_MEASURED_RATIO[i][k] / self.simulated[i][k];
            }
        }
        r
    }

    /// The printed comparison.
    pub fn render(&self) -> String {
        let block = |title: &str, m: &[[f64; 3]; 3]| {
            let mut s = format!("{title}\n{:<6}{:>8}{:>8}{:>8}\n", "", "B2H", "B2M", "B2L");
            for (i, name) in ["B1H", "B1M", "B1L"].iter().enumerate() {
                s.push_str(&format!(
                    "{name:<6}{:>8.3}{:>8.3}{:>8.3}\n",
                    m[i][0], m[i][1], m[i][2]
                ));
            }
            s
        };
        let mut diff = self.simulated;
        for (row, printed) in diff.iter_mut().zip(thesis::TABLE5_EXPECTED_RATIO) {
            for (v, p) in row.iter_mut().zip(printed) {
                *v -= p;
            }
        }
        let mut s = String::new();
        s.push_str(&block(
            "Simulated steady omega2/omega1 (cf. thesis Table 5)",
            &self.simulated,
        ));
        s.push_str(&block(
            "Thesis Table 5 (expected from Table 3 and eq. 17)",
            &thesis::TABLE5_EXPECTED_RATIO,
        ));
        s.push_str(&block("Simulated - Table 5", &diff));
        s.push_str(&block(
            "Thesis Table 4 (measured on the bench)",
            &thesis::TABLE4_MEASURED_RATIO,
        ));
        s.push_str(&block(
            "Measured / simulated (cf. thesis Table 6, measured / expected)",
            &self.measured_over_simulated(),
        ));
        s.push_str("The B1L row falls far short in the thesis: it blames unmodelled gearbox dry friction (section 5).\n");
        s
    }
}
