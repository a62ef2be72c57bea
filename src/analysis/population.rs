//! Population studies: a scenario's `[population]` sampled by Latin hypercube, crossed with
//! its actuators and grid, every run judged, tabulated, and summarised as pass rates with
//! Wilson intervals, the checks that failed and the worst cases.
//!
//! # Determinism
//! Run `r` is patient `r / cells` in grid cell `r % cells` (patient-major, so that every
//! cell sees the same patients: the actuators are compared on common random numbers). The
//! sample of a patient depends only on the seed, the population size, the parameter's
//! position among the random parameters and the patient's index, never on the order in which
//! threads or machines run it:
//!
//! - for the `d`-th random parameter, the strata of the `size` patients are a permutation of
//!   `0..size`, a Fisher–Yates shuffle driven by SplitMix64 seeded with
//!   `mix(mix(seed ^ PERMUTATION) ^ d)`;
//! - patient `p` draws its point inside its stratum from SplitMix64 seeded with
//!   `mix(mix(mix(seed ^ JITTER) ^ d) ^ p)`: `u = (stratum + jitter) / size` (McKay, Beckman
//!   & Conover 1979, Technometrics 21(2), 239–245);
//! - `u` is mapped through the inverse CDF of the distribution (the truncated normal by
//!   inversion between Φ(low) and Φ(high): `util::stats`, whose erfc and logarithm are
//!   libm's portable software, not the platform's).
//!
//! Every step is integer arithmetic or IEEE-754 basic operations and libm's pure-Rust
//! functions, so the samples are the same on every machine. The simulations are those of
//! `svasim run` and are the same whatever the worker count (each run is sequential on one
//! thread); across machines they are as reproducible as the platform's `sin`/`cos`.

use crate::actuator::ActuatorKind;
use crate::analysis::outcome::RunOutcome;
use crate::format::record::{Cell, ColumnType, CsvFloat, CsvTable};
use crate::scenario::population::{Distribution, PopulationSpec};
use crate::scenario::{self, Scenario, ScenarioError};
use crate::sim::runner::{Logging, RunError};
use crate::util::prng::SplitMix64;
use crate::util::stats;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Why a population could not be built or run.
#[derive(Debug, thiserror::Error)]
pub enum PopulationError {
    /// The scenario or one run of it is invalid.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// A run could not be judged (not a divergence: that is an outcome).
    #[error("{file}: population run {run}: {cause}")]
    Run {
        /// The scenario.
        file: String,
        /// The run index.
        run: usize,
        /// Why (in the message: the chain prints each cause once).
        cause: RunError,
    },
    /// The actuator swap of a cell could not be built.
    #[error("{0}")]
    Variant(String),
}

const PERMUTATION: u64 = 0x7065_726d_7574_6521; // "permute!"
const JITTER: u64 = 0x6a69_7474_6572_2121; // "jitter!!"

/// SplitMix64's output function applied once: a bijective, well-mixed hash of 64 bits.
fn mix(x: u64) -> u64 {
    SplitMix64::new(x).next_u64()
}

/// A shard of the runs: runs `r` with `r % count == index - 1` (`index` from 1).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// This shard, 1 to `count`.
    pub index: usize,
    /// Shards in all.
    pub count: usize,
}

impl Shard {
    /// The whole study in one shard.
    pub const WHOLE: Shard = Shard { index: 1, count: 1 };

    /// Parses `K/N` (1 ≤ K ≤ N ≤ 10 000).
    pub fn parse(s: &str) -> Result<Shard, String> {
        let bad = || format!("'{s}' is not a shard K/N with 1 <= K <= N <= 10000");
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let (k, n) = (
            k.trim().parse::<usize>().map_err(|_| bad())?,
            n.trim().parse::<usize>().map_err(|_| bad())?,
        );
        if k == 0 || k > n || n > 10_000 {
            return Err(bad());
        }
        Ok(Shard { index: k, count: n })
    }

    /// Whether run `r` is in this shard.
    pub fn holds(&self, r: usize) -> bool {
        r % self.count == self.index - 1
    }

    /// The runs of this shard among `total`, in order.
    pub fn runs(&self, total: usize) -> impl Iterator<Item = usize> {
        (self.index - 1..total).step_by(self.count)
    }
}

/// One grid cell: an actuator swap (or the scenario's own) and grid values.
#[derive(Debug, Clone, PartialEq)]
pub struct CellSpec {
    /// Every actuated joint swapped to this kind, or the scenario's own.
    pub actuator: Option<ActuatorKind>,
    /// `(key, value)` of each grid axis.
    pub grid: Vec<(String, toml::Value)>,
}

/// A population ready to run: the base table, the resolved spec, the cells and the
/// Latin hypercube's strata.
#[derive(Debug, Clone)]
pub struct Plan {
    /// The scenario file.
    pub path: PathBuf,
    /// The base scenario (its own actuators, no override).
    pub base: Scenario,
    /// The table every run overrides (without `[population]` and `[sweep]`).
    table: toml::Table,
    /// `[population]`.
    pub spec: PopulationSpec,
    /// The cells, actuators slowest, then the grid axes (first slowest).
    pub cells: Vec<CellSpec>,
    /// The label of the scenario's own actuators (when `actuators` is not given).
    own_actuator: String,
    /// Per random parameter, the stratum of each patient.
    strata: Vec<Vec<u32>>,
}

/// One value as a table cell: numbers as numbers (written exactly), others as text.
fn value_cell(v: &toml::Value) -> Cell {
    match v {
        toml::Value::Float(f) => Cell::Num(*f),
        toml::Value::String(s) => Cell::Text(s.clone()),
        other => Cell::Text(other.to_string()),
    }
}

fn value_text(v: &toml::Value) -> String {
    match value_cell(v) {
        Cell::Num(f) => CsvFloat(f).to_string(),
        Cell::Text(s) => s,
        Cell::Empty => String::new(),
    }
}

/// A Fisher–Yates shuffle of `0..n` from `rng` (Knuth, TAOCP vol. 2, Algorithm P), with an
/// unbiased bounded draw (Lemire's multiply-and-reject).
fn permutation(n: usize, rng: &mut SplitMix64) -> Vec<u32> {
    let mut v: Vec<u32> = (0..n as u32).collect();
    for i in (1..n).rev() {
        let bound = (i + 1) as u64;
        let j = loop {
            let m = u128::from(rng.next_u64()) * u128::from(bound);
            if (m as u64) >= bound.wrapping_neg() % bound {
                break (m >> 64) as usize;
            }
        };
        v.swap(i, j);
    }
    v
}

/// The value of `dist` at the uniform deviate `u` in [0, 1).
pub fn quantile(dist: &Distribution, u: f64) -> toml::Value {
    match dist {
        Distribution::Uniform { low, high } => {
            toml::Value::Float((low + u * (high - low)).clamp(*low, *high))
        }
        Distribution::Normal {
            mean,
            sd,
            low,
            high,
        } => {
            let (pa, pb) = (
                stats::normal_cdf((low - mean) / sd),
                stats::normal_cdf((high - mean) / sd),
            );
            let x = mean + sd * stats::normal_quantile(pa + u * (pb - pa));
            // Rounding at a bound (or Φ⁻¹ of 0) stays on the bound.
            toml::Value::Float(if x.is_nan() {
                *low
            } else {
                x.clamp(*low, *high)
            })
        }
        Distribution::Choice { values, cumulative } => {
            let i = cumulative
                .iter()
                .position(|&c| u < c)
                .unwrap_or(values.len() - 1);
            values[i].clone()
        }
        Distribution::Fixed(v) => v.clone(),
    }
}

impl Plan {
    /// Reads the scenario at `path` and lays out its population (errors without one).
    pub fn new(path: &Path) -> Result<Plan, PopulationError> {
        Plan::from_table(path, scenario::read_table(path)?)
    }

    /// Lays out the population of a scenario table read from `path` (or built elsewhere
    /// and named by it, as the Python package does): the same study as [`Plan::new`] of a
    /// file holding that table.
    pub fn from_table(path: &Path, mut table: toml::Table) -> Result<Plan, PopulationError> {
        let base = scenario::resolve_table(path, table.clone())?;
        let Some(spec) = base.population.clone() else {
            return Err(ScenarioError {
                file: path.display().to_string(),
                key: "population".into(),
                reason: "this scenario declares no [population] (add seed, size and [[population.parameter]] tables)".into(),
            }
            .into());
        };
        table.remove("population");
        table.remove("sweep");
        let actuators: Vec<Option<ActuatorKind>> = if spec.actuators.is_empty() {
            vec![None]
        } else {
            spec.actuators.iter().copied().map(Some).collect()
        };
        let mut grid_points: Vec<Vec<(String, toml::Value)>> = vec![Vec::new()];
        for axis in &spec.grid {
            grid_points = grid_points
                .into_iter()
                .flat_map(|g| {
                    axis.values.iter().map(move |v| {
                        let mut g = g.clone();
                        g.push((axis.key.clone(), v.clone()));
                        g
                    })
                })
                .collect();
        }
        let cells = actuators
            .iter()
            .flat_map(|a| {
                grid_points.iter().map(|g| CellSpec {
                    actuator: *a,
                    grid: g.clone(),
                })
            })
            .collect();
        let mut kinds: Vec<&str> = base
            .joints
            .iter()
            .map(|j| j.actuator.kind_name())
            .filter(|k| *k != "none")
            .collect();
        kinds.dedup();
        let own_actuator = if kinds.is_empty() {
            "none".to_string()
        } else {
            kinds.join("+")
        };
        let strata = spec
            .parameters
            .iter()
            .filter(|p| p.distribution.is_random())
            .enumerate()
            .map(|(d, _)| {
                let mut rng = SplitMix64::new(mix(mix(spec.seed ^ PERMUTATION) ^ d as u64));
                permutation(spec.size, &mut rng)
            })
            .collect();
        Ok(Plan {
            path: path.to_path_buf(),
            base,
            table,
            spec,
            cells,
            own_actuator,
            strata,
        })
    }

    /// Runs in all.
    pub fn runs(&self) -> usize {
        self.spec.size * self.cells.len()
    }

    /// The sampled value of every parameter for patient `p`, in file order.
    pub fn sample(&self, p: usize) -> Vec<toml::Value> {
        let n = self.spec.size as f64;
        let mut d = 0;
        self.spec
            .parameters
            .iter()
            .map(|param| {
                if !param.distribution.is_random() {
                    return quantile(&param.distribution, 0.0);
                }
                let mut rng =
                    SplitMix64::new(mix(mix(mix(self.spec.seed ^ JITTER) ^ d as u64) ^ p as u64));
                let u = (f64::from(self.strata[d][p]) + rng.uniform()) / n;
                d += 1;
                // (stratum + jitter)/n < 1 in exact arithmetic; rounding may reach 1.
                quantile(&param.distribution, u.min(1.0 - f64::EPSILON / 2.0))
            })
            .collect()
    }

    /// The cell label: the actuator, then `key=value` of each grid axis.
    pub fn cell_label(&self, c: usize) -> String {
        let cell = &self.cells[c];
        let mut parts = vec![cell
            .actuator
            .map_or(self.own_actuator.clone(), |k| k.name().to_string())];
        parts.extend(
            cell.grid
                .iter()
                .map(|(k, v)| format!("{k}={}", value_text(v))),
        );
        parts.join(" ")
    }

    /// The resolved scenario of run `r` (validated as any scenario is; the error names the
    /// run and its sampled values).
    pub fn scenario(&self, r: usize) -> Result<Scenario, PopulationError> {
        let (p, c) = (r / self.cells.len(), r % self.cells.len());
        let sample = self.sample(p);
        let mut t = self.table.clone();
        let context = || {
            let mut s: Vec<String> = self
                .spec
                .parameters
                .iter()
                .zip(&sample)
                .map(|(k, v)| format!("{}={}", k.key, value_text(v)))
                .collect();
            s.push(self.cell_label(c));
            format!("population run {r}: {}", s.join(", "))
        };
        let with_context = |mut e: ScenarioError| {
            e.key = format!("{} ({})", e.key, context());
            e
        };
        for (i, (param, v)) in self.spec.parameters.iter().zip(&sample).enumerate() {
            scenario::set_key_at(
                &self.path,
                &mut t,
                &param.key,
                v.clone(),
                &format!("population.parameter[{i}].key"),
            )?;
        }
        for (i, (k, v)) in self.cells[c].grid.iter().enumerate() {
            scenario::set_key_at(
                &self.path,
                &mut t,
                k,
                v.clone(),
                &format!("population.grid[{i}].key"),
            )?;
        }
        let scn = scenario::resolve_table(&self.path, t).map_err(with_context)?;
        match self.cells[c].actuator {
            None => Ok(scn),
            Some(k) => crate::analysis::compare::variant(&scn, k)
                .map_err(|e| PopulationError::Variant(format!("{e} ({})", context()))),
        }
    }

    /// Resolves every run of `shard` (without running it), in parallel; the first bad one
    /// in run order is the error.
    pub fn validate(&self, shard: Shard) -> Result<(), PopulationError> {
        let runs: Vec<usize> = shard.runs(self.runs()).collect();
        self.validate_runs(&runs)
    }

    /// [`Plan::validate`] of the given runs (each below [`Plan::runs`]).
    pub fn validate_runs(&self, runs: &[usize]) -> Result<(), PopulationError> {
        use rayon::prelude::*;
        self.check_indices(runs)?;
        let results: Vec<Result<(), PopulationError>> = runs
            .par_iter()
            .map(|&r| self.scenario(r).map(drop))
            .collect();
        results.into_iter().collect()
    }

    /// Runs every run of `shard` in parallel on the current rayon pool, reporting `(runs
    /// done, total)` to `on_done`; the rows in run order.
    pub fn run(
        &self,
        shard: Shard,
        on_done: crate::util::jobs::OnDone,
    ) -> Result<Vec<RunRow>, PopulationError> {
        let runs: Vec<usize> = shard.runs(self.runs()).collect();
        self.run_runs(&runs, on_done)
    }

    /// A run index at or past [`Plan::runs`] is an error naming it.
    fn check_indices(&self, runs: &[usize]) -> Result<(), PopulationError> {
        match runs.iter().find(|&&r| r >= self.runs()) {
            Some(r) => Err(ScenarioError {
                file: self.path.display().to_string(),
                key: "population".into(),
                reason: format!("run {r} is past the study's {} runs", self.runs()),
            }
            .into()),
            None => Ok(()),
        }
    }

    /// [`Plan::run`] of the given runs (a chunk of the study, as one task of a cluster
    /// runs it): the rows in the order given, each the same whatever runs it and where.
    pub fn run_runs(
        &self,
        runs: &[usize],
        on_done: crate::util::jobs::OnDone,
    ) -> Result<Vec<RunRow>, PopulationError> {
        use rayon::prelude::*;
        self.check_indices(runs)?;
        let done = std::sync::atomic::AtomicUsize::new(0);
        let results: Vec<Result<RunRow, PopulationError>> = runs
            .par_iter()
            .map(|&r| {
                let row = self.run_one(r);
                on_done(
                    done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1,
                    runs.len(),
                );
                row
            })
            .collect();
        results.into_iter().collect()
    }

    /// Runs run `r`: the full-rate safety and task checks, nothing logged but the final
    /// state (memory flat in the run's length, as `sweep`).
    pub fn run_one(&self, r: usize) -> Result<RunRow, PopulationError> {
        let scn = self.scenario(r)?;
        let fail = |cause| PopulationError::Run {
            file: self.path.display().to_string(),
            run: r,
            cause,
        };
        let reference = crate::analysis::outcome::reference_hand_path(&scn).map_err(fail)?;
        let (_, outcome) = crate::analysis::outcome::simulate_in_memory(
            &scn,
            Logging::FinalOnly,
            reference.as_deref(),
        )
        .map_err(fail)?;
        Ok(RunRow {
            run: r,
            cells: self.row_cells(r, &scn, &outcome),
            header: self.header(&scn),
        })
    }

    /// The columns of a run of `scn`: run, patient, the sampled keys, actuator, the grid
    /// keys, then the outcome.
    fn header(&self, scn: &Scenario) -> Vec<String> {
        let mut h = vec!["run".to_string(), "patient".to_string()];
        h.extend(self.spec.parameters.iter().map(|p| p.key.clone()));
        h.push("actuator".into());
        h.extend(self.spec.grid.iter().map(|a| a.key.clone()));
        h.extend(
            [
                "complete",
                "verdict",
                "first_violation",
                "first_violation_t_s",
                "task_achieved",
                "cuff_force_over_transient_limit",
            ]
            .map(String::from),
        );
        if let Some(p) = &scn.patient {
            for c in &p.cuffs {
                h.push(format!("cuff.{}.peak_force_n", c.name));
                h.push(format!("cuff.{}.peak_pressure_n_per_cm2", c.name));
            }
        }
        for j in &scn.joints {
            h.push(format!("{}.tracking_error_max_rad", j.name));
            h.push(format!("{}.saturated_fraction", j.name));
        }
        h
    }

    fn row_cells(&self, r: usize, scn: &Scenario, o: &RunOutcome) -> Vec<Cell> {
        let (p, c) = (r / self.cells.len(), r % self.cells.len());
        let mut row: Vec<Cell> = vec![r.into(), p.into()];
        row.extend(self.sample(p).iter().map(value_cell));
        let label = self.cells[c]
            .actuator
            .map_or(self.own_actuator.clone(), |k| k.name().to_string());
        row.push(label.into());
        row.extend(self.cells[c].grid.iter().map(|(_, v)| value_cell(v)));
        let first = o.first_violation();
        row.push(o.complete().into());
        row.push(o.verdict().as_str().into());
        row.push(
            first
                .as_ref()
                .map_or(Cell::Empty, |v| v.what.clone().into()),
        );
        row.push(first.as_ref().map_or(Cell::Empty, |v| v.t_s.into()));
        row.push(o.task.achieved.into());
        // The worst cuff's peak force over its transient limit (ISO/TS 15066: twice the
        // quasi-static one): above 1, the transient check failed.
        let ratio = o.safety.as_ref().and_then(|s| {
            s.cuffs
                .iter()
                .zip(&scn.safety.cuffs)
                .map(|(m, l)| m.peak_force_n / (2.0 * l.force_limit_n))
                .reduce(f64::max)
        });
        row.push(ratio.into());
        if let Some(pat) = &scn.patient {
            for k in 0..pat.cuffs.len() {
                let m = o.safety.as_ref().and_then(|s| s.cuffs.get(k));
                row.push(m.map(|m| m.peak_force_n).into());
                row.push(m.map(|m| m.peak_pressure_n_per_cm2).into());
            }
        }
        for k in 0..scn.joints.len() {
            let jt = o
                .task
                .joints
                .get(k)
                .and_then(|(_, j)| j.tracking_error_max_rad);
            let sat = o.task.saturated_fraction.get(k).copied();
            row.push(jt.into());
            row.push(sat.into());
        }
        row
    }
}

/// One run's row of the table.
#[derive(Debug, Clone)]
pub struct RunRow {
    /// The run index.
    pub run: usize,
    /// Its columns.
    pub header: Vec<String>,
    /// Its cells.
    pub cells: Vec<Cell>,
}

/// The table of `rows` (in run order): the header of the first row; a row whose columns
/// differ (a grid value that changes the cuffs or joints) is an error naming it.
pub fn table(path: &Path, rows: &[RunRow]) -> Result<CsvTable, PopulationError> {
    let header = rows.first().map(|r| r.header.clone()).unwrap_or_default();
    let mut t = CsvTable::new(header.clone());
    for r in rows {
        if r.header != header {
            return Err(ScenarioError {
                file: path.display().to_string(),
                key: "population.grid".into(),
                reason: format!(
                    "run {} has other columns than run {} (a grid value changes the cuffs or joints): one table needs the same columns in every run",
                    r.run, rows[0].run
                ),
            }
            .into());
        }
        t.push(r.cells.clone());
    }
    Ok(t)
}

/// The table as text rows (what a reader of the CSV gets back exactly): the input of
/// [`summarise`], so that a merged table is summarised as the single run's was.
pub fn text_rows(t: &CsvTable) -> Vec<Vec<String>> {
    t.rows
        .iter()
        .map(|r| {
            r.iter()
                .map(|c| match c {
                    Cell::Num(f) => CsvFloat(*f).to_string(),
                    Cell::Text(s) => s.clone(),
                    Cell::Empty => String::new(),
                })
                .collect()
        })
        .collect()
}

/// The Parquet type of each column of a population table (`header`, `rows` as text): run
/// and patient INT64, complete and task_achieved BOOLEAN, actuator, verdict and
/// first_violation text, the sampled and grid keys the narrowest type their values fit
/// (text when every cell is empty), every other column (times, forces, ratios) DOUBLE. The
/// types come from the columns and the text, so a merged table gets the single run's.
pub fn column_types(
    header: &[String],
    rows: &[Vec<String>],
    parameters: &[String],
    grid: &[String],
) -> Vec<ColumnType> {
    header
        .iter()
        .enumerate()
        .map(|(c, h)| match h.as_str() {
            "run" | "patient" => ColumnType::Int64,
            "complete" | "task_achieved" => ColumnType::Boolean,
            "actuator" | "verdict" | "first_violation" => ColumnType::Text,
            k if parameters.iter().chain(grid).any(|p| p == k) => {
                ColumnType::infer(rows.iter().map(|r| r[c].as_str())).unwrap_or(ColumnType::Text)
            }
            _ => ColumnType::Float64,
        })
        .collect()
}

/// The pass rate of one grid cell.
#[derive(Debug, Clone, PartialEq)]
pub struct CellSummary {
    /// The cell: the actuator, then `key=value` of each grid axis.
    pub label: String,
    /// Runs.
    pub runs: usize,
    /// PASS verdicts.
    pub passes: usize,
    /// Runs that diverged.
    pub diverged: usize,
    /// Runs that did their task (a drive that gives up is not a safer one).
    pub task_achieved: usize,
    /// The 95 % Wilson interval of the pass rate.
    pub wilson_95: (f64, f64),
    /// The first violation's check of each FAIL, counted.
    pub failed_checks: BTreeMap<String, usize>,
}

/// One of the worst runs.
#[derive(Debug, Clone, PartialEq)]
pub struct WorstCase {
    /// The run index.
    pub run: usize,
    /// Its cell label.
    pub cell: String,
    /// `key=value` of each sampled parameter.
    pub sample: Vec<(String, String)>,
    /// The verdict.
    pub verdict: String,
    /// The first violation's check (empty: none).
    pub first_violation: String,
    /// Its time, s (empty: none).
    pub first_violation_t_s: String,
    /// The worst cuff's peak force over its transient limit (empty: no cuffs).
    pub cuff_force_over_transient_limit: String,
}

/// What a population shows.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// Per grid cell, in the order cells first appear in run order.
    pub cells: Vec<CellSummary>,
    /// The worst runs, worst first.
    pub worst: Vec<WorstCase>,
    /// Whether every run completed.
    pub complete: bool,
}

/// Runs listed as the worst cases.
pub const WORST_CASES: usize = 5;

/// The summary of a population table (`header`, `rows` as text): per cell the pass rate
/// and its Wilson interval and the checks that failed first; the worst runs — diverged,
/// then FAIL, then by the worst cuff's force over its limit, then by run index. A table
/// that lacks a column it needs is an error naming the column.
pub fn summarise(
    header: &[String],
    rows: &[Vec<String>],
    parameters: &[String],
    grid: &[String],
) -> Result<Summary, String> {
    let col = |name: &str| {
        header
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| format!("no column '{name}'"))
    };
    let task_c = col("task_achieved")?;
    let (run_c, act_c, complete_c, verdict_c, first_c, first_t_c, ratio_c) = (
        col("run")?,
        col("actuator")?,
        col("complete")?,
        col("verdict")?,
        col("first_violation")?,
        col("first_violation_t_s")?,
        col("cuff_force_over_transient_limit")?,
    );
    let param_c = parameters
        .iter()
        .map(|k| col(k))
        .collect::<Result<Vec<_>, _>>()?;
    let grid_c = grid.iter().map(|k| col(k)).collect::<Result<Vec<_>, _>>()?;
    let label = |row: &[String]| {
        let mut parts = vec![row[act_c].clone()];
        parts.extend(
            grid.iter()
                .zip(&grid_c)
                .map(|(k, &c)| format!("{k}={}", row[c])),
        );
        parts.join(" ")
    };
    let mut cells: Vec<CellSummary> = Vec::new();
    for row in rows {
        let l = label(row);
        let i = match cells.iter().position(|c| c.label == l) {
            Some(i) => i,
            None => {
                cells.push(CellSummary {
                    label: l,
                    runs: 0,
                    passes: 0,
                    diverged: 0,
                    task_achieved: 0,
                    wilson_95: (0.0, 1.0),
                    failed_checks: BTreeMap::new(),
                });
                cells.len() - 1
            }
        };
        let c = &mut cells[i];
        c.runs += 1;
        if row[verdict_c] == "PASS" {
            c.passes += 1;
        }
        if row[complete_c] != "true" {
            c.diverged += 1;
        }
        if row[task_c] == "true" {
            c.task_achieved += 1;
        }
        if row[verdict_c] == "FAIL" {
            *c.failed_checks.entry(row[first_c].clone()).or_default() += 1;
        }
    }
    for c in &mut cells {
        c.wilson_95 = stats::wilson_interval(c.passes, c.runs, stats::Z_95);
    }
    let severity = |row: &[String]| {
        let rank = match (row[complete_c].as_str(), row[verdict_c].as_str()) {
            ("true", "FAIL") => 1,
            ("true", _) => 2,
            _ => 0,
        };
        let ratio = row[ratio_c].parse::<f64>().unwrap_or(f64::NEG_INFINITY);
        (rank, ratio)
    };
    let run_of = |row: &[String]| row[run_c].parse::<usize>().unwrap_or(usize::MAX);
    let mut order: Vec<usize> = (0..rows.len()).collect();
    order.sort_by(|&a, &b| {
        let (ra, xa) = severity(&rows[a]);
        let (rb, xb) = severity(&rows[b]);
        ra.cmp(&rb)
            .then(xb.total_cmp(&xa))
            .then(run_of(&rows[a]).cmp(&run_of(&rows[b])))
    });
    let worst = order
        .into_iter()
        .take(WORST_CASES)
        .map(|i| {
            let row = &rows[i];
            WorstCase {
                run: run_of(row),
                cell: label(row),
                sample: parameters
                    .iter()
                    .zip(&param_c)
                    .map(|(k, &c)| (k.clone(), row[c].clone()))
                    .collect(),
                verdict: row[verdict_c].clone(),
                first_violation: row[first_c].clone(),
                first_violation_t_s: row[first_t_c].clone(),
                cuff_force_over_transient_limit: row[ratio_c].clone(),
            }
        })
        .collect();
    Ok(Summary {
        complete: rows.iter().all(|r| r[complete_c] == "true"),
        cells,
        worst,
    })
}

impl Summary {
    /// The printed summary: per cell the pass rate with its interval and the failed
    /// checks, then the worst cases.
    pub fn render(&self) -> String {
        let mut s = format!(
            "{:<28} {:>6} {:>6} {:>8}  {:<17}  {:>6}  failed first on\n",
            "cell", "runs", "PASS", "rate", "95 % Wilson", "task"
        );
        for c in &self.cells {
            let checks = c
                .failed_checks
                .iter()
                .map(|(k, n)| format!("{k} ×{n}"))
                .collect::<Vec<_>>()
                .join("; ");
            s.push_str(&format!(
                "{:<28} {:>6} {:>6} {:>7.1}%  [{:>5.1}%, {:>5.1}%]  {:>6}  {}{}\n",
                c.label,
                c.runs,
                c.passes,
                100.0 * c.passes as f64 / c.runs.max(1) as f64,
                100.0 * c.wilson_95.0,
                100.0 * c.wilson_95.1,
                c.task_achieved,
                checks,
                if c.diverged > 0 {
                    format!(" ({} diverged)", c.diverged)
                } else {
                    String::new()
                }
            ));
        }
        s.push_str("worst cases:\n");
        for w in &self.worst {
            let sample = w
                .sample
                .iter()
                .map(|(k, v)| format!("{}={v}", k.rsplit('.').next().unwrap_or(k)))
                .collect::<Vec<_>>()
                .join(" ");
            let why = if w.first_violation.is_empty() {
                String::new()
            } else {
                format!(": {} at t = {} s", w.first_violation, w.first_violation_t_s)
            };
            s.push_str(&format!(
                "  run {:<6} {:<12} {} F/F_limit {}  {sample}{why}\n",
                w.run, w.cell, w.verdict, w.cuff_force_over_transient_limit
            ));
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn permutation_is_a_permutation_and_fixed_by_its_seed() {
        let a = permutation(1000, &mut SplitMix64::new(5));
        let mut sorted = a.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, (0..1000).collect::<Vec<u32>>());
        assert_eq!(a, permutation(1000, &mut SplitMix64::new(5)));
        assert_ne!(a, permutation(1000, &mut SplitMix64::new(6)));
    }

    #[test]
    fn shards_partition_the_runs() {
        let n = 203;
        let mut seen = vec![0; n];
        for k in 1..=4 {
            let s = Shard::parse(&format!("{k}/4")).unwrap();
            for r in s.runs(n) {
                assert!(s.holds(r));
                seen[r] += 1;
            }
        }
        assert!(seen.iter().all(|&c| c == 1));
        for bad in ["0/4", "5/4", "1", "a/b", "1/0", "1/10001"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn truncated_normal_quantiles_are_the_closed_form() {
        // Standard normal truncated to [-1, 2]: the median is Φ⁻¹((Φ(-1) + Φ(2))/2);
        // Φ(-1) = 0.158655253931457, Φ(2) = 0.977249868051821 (A&S Table 26.1), so the
        // median is Φ⁻¹(0.567952560991639) = 0.1711639180178248 (Python's
        // statistics.NormalDist, an independent implementation).
        let d = Distribution::Normal {
            mean: 0.0,
            sd: 1.0,
            low: -1.0,
            high: 2.0,
        };
        let toml::Value::Float(m) = quantile(&d, 0.5) else {
            panic!()
        };
        assert!((m - 0.171_163_918_017_824_8).abs() < 1e-13, "{m}");
        let toml::Value::Float(lo) = quantile(&d, 0.0) else {
            panic!()
        };
        assert!((lo + 1.0).abs() < 1e-12, "{lo}");
        let c = Distribution::Choice {
            values: vec!["a".into(), "b".into()],
            cumulative: vec![0.25, 1.0],
        };
        assert_eq!(quantile(&c, 0.2499), toml::Value::from("a"));
        assert_eq!(quantile(&c, 0.25), toml::Value::from("b"));
    }

    #[test]
    fn summary_counts_passes_checks_and_orders_the_worst() {
        let header: Vec<String> = [
            "run",
            "patient",
            "patient.mass_kg",
            "actuator",
            "complete",
            "verdict",
            "first_violation",
            "first_violation_t_s",
            "task_achieved",
            "cuff_force_over_transient_limit",
        ]
        .map(String::from)
        .to_vec();
        let row = |r: usize, act: &str, complete: bool, verdict: &str, why: &str, ratio: f64| {
            vec![
                r.to_string(),
                (r / 2).to_string(),
                "70.0".into(),
                act.into(),
                complete.to_string(),
                verdict.into(),
                why.into(),
                if why.is_empty() { "" } else { "0.4" }.into(),
                "true".into(),
                CsvFloat(ratio).to_string(),
            ]
        };
        let rows = vec![
            row(0, "sva", true, "PASS", "", 0.5),
            row(
                1,
                "stiff",
                true,
                "FAIL",
                "cuff forearm: force (transient)",
                1.4,
            ),
            row(2, "sva", true, "PASS", "", 0.7),
            row(3, "stiff", false, "FAIL", "simulation diverged: x", 0.2),
            row(
                4,
                "sva",
                true,
                "FAIL",
                "cuff forearm: force (transient)",
                1.1,
            ),
            row(5, "stiff", true, "PASS", "", 0.9),
        ];
        let s = summarise(&header, &rows, &["patient.mass_kg".into()], &[]).unwrap();
        assert_eq!(s.cells.len(), 2);
        assert_eq!(
            (
                s.cells[0].label.as_str(),
                s.cells[0].runs,
                s.cells[0].passes
            ),
            ("sva", 3, 2)
        );
        assert_eq!(s.cells[1].diverged, 1);
        assert_eq!(s.cells[1].failed_checks.len(), 2);
        assert_eq!(
            s.cells[0].wilson_95,
            stats::wilson_interval(2, 3, stats::Z_95)
        );
        let order: Vec<usize> = s.worst.iter().map(|w| w.run).collect();
        assert_eq!(order, [3, 1, 4, 5, 2]);
        assert!(!s.complete);
    }
}
