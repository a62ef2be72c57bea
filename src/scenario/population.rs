//! `[population]`: a sampled population of runs for `svasim population`, resolved and
//! checked when the scenario is (so `svasim check` reports every fault before anything
//! runs). The sampling itself is in [`crate::analysis::population`]; this module holds what
//! it samples from.

use super::bounds;
use super::file::{DistributionKind, PopulationFile, PopulationParameterFile, SweepAxisFile};
use super::validate::{err, finite, positive};
use super::ScenarioError;
use crate::actuator::ActuatorKind;
use std::path::Path;

/// Most patients of a population (`population.size`).
pub const MAX_POPULATION_SIZE: u64 = 100_000;

/// Most runs of a population: its size times its grid cells (actuators × grid points).
/// Each run's row (sampled values, verdict, peak metrics: a few hundred bytes) is held until
/// the table is written; the runs themselves are streamed.
pub const MAX_POPULATION_RUNS: u64 = 1_000_000;

/// Most values of a `choice` distribution or a grid axis.
pub const MAX_CHOICES: usize = 10_000;

/// A resolved distribution of one sampled key.
#[derive(Debug, Clone, PartialEq)]
pub enum Distribution {
    /// Uniform on `[low, high]`.
    Uniform {
        /// Lower bound.
        low: f64,
        /// Upper bound (> low).
        high: f64,
    },
    /// Normal of `mean` and `sd` truncated to `[low, high]` (each bound may be infinite).
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation (> 0).
        sd: f64,
        /// Lower bound.
        low: f64,
        /// Upper bound (> low, holding some probability).
        high: f64,
    },
    /// One of `values`, value `i` when the uniform deviate falls in
    /// `[cumulative[i-1], cumulative[i])` (`cumulative` rises to 1).
    Choice {
        /// The values.
        values: Vec<toml::Value>,
        /// Cumulative normalised weights, the last exactly 1.
        cumulative: Vec<f64>,
    },
    /// Always this value.
    Fixed(toml::Value),
}

impl Distribution {
    /// Whether a sample needs a dimension of the Latin hypercube (all but `fixed`).
    pub fn is_random(&self) -> bool {
        !matches!(self, Distribution::Fixed(_))
    }
}

/// One sampled key.
#[derive(Debug, Clone, PartialEq)]
pub struct Parameter {
    /// The dotted key (as `[[sweep.axis]]`'s).
    pub key: String,
    /// Its distribution.
    pub distribution: Distribution,
}

/// The resolved `[population]`.
#[derive(Debug, Clone)]
pub struct PopulationSpec {
    /// The Latin hypercube's seed.
    pub seed: u64,
    /// Patients sampled.
    pub size: usize,
    /// The sampled keys, in file order.
    pub parameters: Vec<Parameter>,
    /// The actuator kinds each patient runs with; empty: the scenario's own.
    pub actuators: Vec<ActuatorKind>,
    /// Grid axes crossed with the population (first slowest).
    pub grid: Vec<SweepAxisFile>,
}

impl PopulationSpec {
    /// Grid cells: actuators (at least one: the scenario's own) × grid points.
    pub fn cells(&self) -> usize {
        self.actuators.len().max(1) * self.grid.iter().map(|a| a.values.len()).product::<usize>()
    }

    /// Runs: size × cells (bounded by [`MAX_POPULATION_RUNS`] at resolution).
    pub fn runs(&self) -> usize {
        self.size * self.cells()
    }
}

/// Resolves `[population]` (`None` without one).
pub fn resolve_population(
    path: &Path,
    file: Option<&PopulationFile>,
) -> Result<Option<PopulationSpec>, ScenarioError> {
    let Some(f) = file else {
        return Ok(None);
    };
    let seed = u64::try_from(f.seed).map_err(|_| {
        err(
            path,
            "population.seed",
            format!("must be a whole number from 0 to 2^63 - 1, got {}", f.seed),
        )
    })?;
    let size = u64::try_from(f.size)
        .ok()
        .filter(|&n| (1..=MAX_POPULATION_SIZE).contains(&n))
        .ok_or_else(|| {
            err(
                path,
                "population.size",
                format!(
                    "must be a whole number of patients from 1 to {MAX_POPULATION_SIZE}, got {}",
                    f.size
                ),
            )
        })?;
    let mut keys: Vec<(String, String)> = Vec::new();
    let mut claim = |path: &Path, at: String, key: &str| -> Result<(), ScenarioError> {
        bounds::check_name(path, &at, key)?;
        let first = key.split(['.', '[']).next().unwrap_or("");
        if first == "population" || first == "sweep" {
            return Err(err(
                path,
                at,
                format!("'{key}': a population cannot vary its own [{first}] table"),
            ));
        }
        if let Some((_, other)) = keys.iter().find(|(k, _)| k == key) {
            return Err(err(
                path,
                at,
                format!("'{key}' is already varied by {other}: vary each key once"),
            ));
        }
        keys.push((key.to_string(), at));
        Ok(())
    };
    let mut parameters = Vec::with_capacity(f.parameter.len());
    for (i, p) in f.parameter.iter().enumerate() {
        let at = format!("population.parameter[{i}]");
        claim(path, format!("{at}.key"), &p.key)?;
        parameters.push(Parameter {
            key: p.key.clone(),
            distribution: resolve_distribution(path, &at, p)?,
        });
    }
    let mut cells: u64 = 1;
    for (i, a) in f.grid.iter().enumerate() {
        let at = format!("population.grid[{i}]");
        claim(path, format!("{at}.key"), &a.key)?;
        if a.values.is_empty() || a.values.len() > MAX_CHOICES {
            return Err(err(
                path,
                format!("{at}.values"),
                format!("needs 1 to {MAX_CHOICES} values, got {}", a.values.len()),
            ));
        }
        cells = cells.saturating_mul(a.values.len() as u64);
    }
    let mut actuators = Vec::new();
    if let Some(names) = &f.actuators {
        if names.is_empty() {
            return Err(err(
                path,
                "population.actuators",
                "name at least one actuator (or leave the key out for the scenario's own)",
            ));
        }
        for (i, n) in names.iter().enumerate() {
            let k = ActuatorKind::from_name(n).ok_or_else(|| {
                err(
                    path,
                    format!("population.actuators[{i}]"),
                    format!("unknown actuator '{n}' (known: sva, stiff, sea, ideal, none)"),
                )
            })?;
            if actuators.contains(&k) {
                return Err(err(
                    path,
                    format!("population.actuators[{i}]"),
                    format!("'{n}' given twice"),
                ));
            }
            actuators.push(k);
        }
        cells = cells.saturating_mul(actuators.len() as u64);
    }
    let runs = size.saturating_mul(cells);
    if runs > MAX_POPULATION_RUNS {
        return Err(err(
            path,
            "population.size",
            format!(
                "{size} patients × {cells} grid cells is {runs} runs, over the bound of {MAX_POPULATION_RUNS} runs (split the study, e.g. one file per actuator)"
            ),
        ));
    }
    Ok(Some(PopulationSpec {
        seed,
        size: size as usize,
        parameters,
        actuators,
        grid: f.grid.clone(),
    }))
}

/// One parameter's distribution: the keys its kind needs present and finite, the others
/// absent (a stray `sd` on a uniform would otherwise be silently ignored).
fn resolve_distribution(
    path: &Path,
    at: &str,
    p: &PopulationParameterFile,
) -> Result<Distribution, ScenarioError> {
    let kind = match p.distribution {
        DistributionKind::Uniform => "uniform",
        DistributionKind::Normal => "normal",
        DistributionKind::Choice => "choice",
        DistributionKind::Fixed => "fixed",
    };
    let used: &[&str] = match p.distribution {
        DistributionKind::Uniform => &["low", "high"],
        DistributionKind::Normal => &["mean", "sd", "low", "high"],
        DistributionKind::Choice => &["values", "weights"],
        DistributionKind::Fixed => &["value"],
    };
    let present = [
        ("low", p.low.is_some()),
        ("high", p.high.is_some()),
        ("mean", p.mean.is_some()),
        ("sd", p.sd.is_some()),
        ("values", p.values.is_some()),
        ("weights", p.weights.is_some()),
        ("value", p.value.is_some()),
    ];
    if let Some((name, _)) = present.iter().find(|(n, on)| *on && !used.contains(n)) {
        return Err(err(
            path,
            format!("{at}.{name}"),
            format!(
                "not a parameter of distribution '{kind}' (it takes {})",
                used.join(", ")
            ),
        ));
    }
    let need = |name: &str, v: Option<f64>| -> Result<f64, ScenarioError> {
        let key = format!("{at}.{name}");
        let v = v.ok_or_else(|| err(path, &key, format!("required by distribution '{kind}'")))?;
        finite(path, &key, v)
    };
    let ordered = |low: f64, high: f64| -> Result<(), ScenarioError> {
        if low < high {
            Ok(())
        } else {
            Err(err(
                path,
                format!("{at}.high"),
                format!("must be above low ({low}), got {high} (use distribution 'fixed' for one value)"),
            ))
        }
    };
    Ok(match p.distribution {
        DistributionKind::Uniform => {
            let (low, high) = (need("low", p.low)?, need("high", p.high)?);
            ordered(low, high)?;
            Distribution::Uniform { low, high }
        }
        DistributionKind::Normal => {
            let mean = need("mean", p.mean)?;
            let sd = positive(path, &format!("{at}.sd"), need("sd", p.sd)?)?;
            // The bounds of "normal with bounds": both required, so that no sampled mass,
            // height or torque can fall where the scenario refuses it.
            let (low, high) = (need("low", p.low)?, need("high", p.high)?);
            ordered(low, high)?;
            let mass = crate::util::stats::normal_cdf((high - mean) / sd)
                - crate::util::stats::normal_cdf((low - mean) / sd);
            if mass.is_nan() || mass < 1e-9 {
                return Err(err(
                    path,
                    format!("{at}.low"),
                    format!(
                        "[{low}, {high}] holds a probability of {mass:e} under the normal of mean {mean} and sd {sd}: move the bounds or the mean"
                    ),
                ));
            }
            Distribution::Normal {
                mean,
                sd,
                low,
                high,
            }
        }
        DistributionKind::Choice => {
            let values = p.values.clone().ok_or_else(|| {
                err(
                    path,
                    format!("{at}.values"),
                    "required by distribution 'choice'",
                )
            })?;
            if values.is_empty() || values.len() > MAX_CHOICES {
                return Err(err(
                    path,
                    format!("{at}.values"),
                    format!("needs 1 to {MAX_CHOICES} values, got {}", values.len()),
                ));
            }
            let weights = match &p.weights {
                None => vec![1.0; values.len()],
                Some(w) if w.len() != values.len() => {
                    return Err(err(
                        path,
                        format!("{at}.weights"),
                        format!("{} weights for {} values", w.len(), values.len()),
                    ))
                }
                Some(w) => {
                    for (k, &x) in w.iter().enumerate() {
                        super::validate::non_negative(path, &format!("{at}.weights[{k}]"), x)?;
                    }
                    w.clone()
                }
            };
            let total: f64 = weights.iter().sum();
            if !(total.is_finite() && total > 0.0) {
                return Err(err(
                    path,
                    format!("{at}.weights"),
                    format!("must sum to a positive finite number, got {total}"),
                ));
            }
            let mut acc = 0.0;
            let mut cumulative: Vec<f64> = weights
                .iter()
                .map(|w| {
                    acc += w;
                    acc / total
                })
                .collect();
            // Exactly 1 at the end, so that every deviate in [0, 1) finds a value.
            if let Some(last) = cumulative.last_mut() {
                *last = 1.0;
            }
            Distribution::Choice { values, cumulative }
        }
        DistributionKind::Fixed => Distribution::Fixed(p.value.clone().ok_or_else(|| {
            err(
                path,
                format!("{at}.value"),
                "required by distribution 'fixed'",
            )
        })?),
    })
}
