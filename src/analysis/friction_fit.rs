//! Friction that explains the thesis's Table 4: a least-squares fit of friction and damper
//! parameters to measured steady-state speed ratios, each predicted by running the SVA
//! model on the bench rig to its steady state (not by a closed form).
//!
//! # Why the friction sits where it does
//! On the bench (thesis eq. 5) the load is at rest in the steady state, so the damper
//! torque equals the load's: B1·(ω1 − ω2) = B2·ω2 + τ_load. Friction at the gearbox output
//! (before the damper) changes ω1 but not this balance, so on its own it leaves ω2/ω1 =
//! B1/(B1 + B2) (eq. 17) exactly: it cannot explain Table 4. What can is
//! - dry friction on the output shaft (its bearings, the load damper's seals: the URDF
//!   joint's `<dynamics friction>`), which takes a fixed torque out of the little a light B1
//!   transmits: ω2/ω1 = B1/(B1 + B2) − τ_load/((B1 + B2)·ω1), the B1L row's collapse;
//! - a shear-thinning damper law (figure 7, Table 2: B falls with speed,
//!   [`DamperLaw::PowerLaw`]), under which the damper that slips faster is the weaker.
//!
//! Gearbox friction still enters through ω1 (it slows the rotor, which makes the load
//! friction weigh more), and the thesis measured it (section 3.4), so it is a parameter;
//! Table 4's ratios identify it only weakly, and its uncertainty says so.
//!
//! # The fit
//! Residuals are simulated minus measured ω2/ω1 over the cells. Parameters are kept
//! physical by construction: every friction torque is a square (non-negative), a static
//! friction is its Coulomb friction plus a square (static ≥ Coulomb), and the damper
//! exponent is 1/(1 + p²) ∈ (0, 1]. Levenberg–Marquardt on those p from a fixed start,
//! Jacobian by central differences. Uncertainties: covariance s²·(JᵀJ)⁻¹ with J the
//! Jacobian in the physical parameters at the optimum and s² = SSR/(m − k), for parameters
//! not at a bound. Leave-one-out refits with each cell held out and predicts it.

use crate::actuator::motor::{DriveFriction, MotorGearbox};
use crate::actuator::sva::law::DamperLaw;
use crate::actuator::sva::SvaParams;
use crate::actuator::{thesis, ActuatorModel, ActuatorState, CouplingScheme};
use crate::format::plot::{Curve, Figure, Panel, Style};
use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;
use serde::Serialize;

/// The speed at which a damper's catalogued (Table 3) B is its secant under the power law,
/// rad/s: the middle of the characterisation speeds (the free damper at 4–10 V on the
/// thesis drive turns at about 1.2–3 rad/s).
pub const REFERENCE_SPEED_RAD_S: f64 = 2.0;

/// Integration step of the bench stepper, s (backward Euler: its fixed point is the exact
/// steady state whatever the step, and it is L-stable for the stiff coupling).
const STEP_S: f64 = 2e-3;
/// The change of the simulated residuals (ω2/ω1) below which a parameter is taken not to
/// move them: the bench runs settle to 1e-12 relative, this leaves a margin.
const RESIDUAL_RESOLUTION: f64 = 1e-10;
/// The longest a bench run may take to settle, s.
const MAX_TIME_S: f64 = 60.0;

/// One measured steady state of the bench rig.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SteadyCell {
    /// A name for tables ("B1H/B2M").
    pub label: String,
    /// B1 (linear, as catalogued), N·m·s/rad.
    pub b1_nms_per_rad: f64,
    /// B2 (linear, as catalogued), N·m·s/rad.
    pub b2_nms_per_rad: f64,
    /// The step input, V.
    pub vin_v: f64,
    /// Measured ω2/ω1.
    pub ratio: f64,
}

/// Bad measurement data: one line naming the file, the row and column, and why.
#[derive(Debug, thiserror::Error)]
#[error("{file}: {place}: {reason}")]
pub struct DataError {
    /// The file.
    pub file: String,
    /// "row N (line L), column 'name'", or "header".
    pub place: String,
    /// Why.
    pub reason: String,
}

/// Parses measured steady states from CSV text. Lines starting with `#` are comments; the
/// first other line is the header. Columns (any order): `b1_nms_per_rad`,
/// `b2_nms_per_rad`, `vin_v`, and either `ratio` (ω2/ω1) or both `omega1_rad_s` and
/// `omega2_rad_s`; optionally `label`. `file` names the source in errors.
pub fn parse_cells(file: &str, text: &str) -> Result<Vec<SteadyCell>, DataError> {
    let bad = |place: String, reason: String| DataError {
        file: file.to_string(),
        place,
        reason,
    };
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    let Some((hline, header)) = lines.next() else {
        return Err(bad("header".into(), "no header line and no data".into()));
    };
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    let col = |n: &str| names.iter().position(|c| *c == n);
    let need = |n: &str| {
        col(n).ok_or_else(|| {
            bad(
                format!("header (line {hline})"),
                format!("no column '{n}' (columns: {})", names.join(", ")),
            )
        })
    };
    let (ib1, ib2, iv) = (
        need("b1_nms_per_rad")?,
        need("b2_nms_per_rad")?,
        need("vin_v")?,
    );
    let ratio_cols = match (col("ratio"), col("omega1_rad_s"), col("omega2_rad_s")) {
        (Some(r), _, _) => Ok(r),
        (None, Some(a), Some(b)) => Err((a, b)),
        _ => {
            return Err(bad(
                format!("header (line {hline})"),
                "needs a column 'ratio' (ω2/ω1) or both 'omega1_rad_s' and 'omega2_rad_s'".into(),
            ))
        }
    };
    let ilabel = col("label");
    let mut cells = Vec::new();
    for (row, (line, l)) in lines.enumerate() {
        let fields: Vec<&str> = l.split(',').map(str::trim).collect();
        let row = row + 1;
        if fields.len() != names.len() {
            return Err(bad(
                format!("row {row} (line {line})"),
                format!("{} fields, the header has {}", fields.len(), names.len()),
            ));
        }
        let num = |i: usize, positive: bool| -> Result<f64, DataError> {
            let place = format!("row {row} (line {line}), column '{}'", names[i]);
            let v: f64 = fields[i]
                .parse()
                .map_err(|_| bad(place.clone(), format!("'{}' is not a number", fields[i])))?;
            if !v.is_finite() || (positive && v <= 0.0) {
                let want = if positive {
                    "a positive number"
                } else {
                    "finite"
                };
                return Err(bad(place, format!("{v} must be {want}")));
            }
            Ok(v)
        };
        let (b1, b2, vin) = (num(ib1, true)?, num(ib2, true)?, num(iv, true)?);
        let ratio = match ratio_cols {
            Ok(r) => num(r, false)?,
            Err((a, b)) => {
                let w1 = num(a, true)?;
                num(b, false)? / w1
            }
        };
        cells.push(SteadyCell {
            label: ilabel.map_or_else(|| format!("row {row}"), |i| fields[i].to_string()),
            b1_nms_per_rad: b1,
            b2_nms_per_rad: b2,
            vin_v: vin,
            ratio,
        });
    }
    if cells.is_empty() {
        return Err(bad("data".into(), "no data rows".into()));
    }
    Ok(cells)
}

/// The friction-aware bench model's parameters (all SI).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FrictionParams {
    /// Dry (Coulomb) friction on the output shaft, N·m.
    pub load_coulomb_nm: f64,
    /// Its breakaway excess: static = Coulomb + this, N·m.
    pub load_static_excess_nm: f64,
    /// Coulomb friction at the gearbox output, N·m.
    pub drive_coulomb_nm: f64,
    /// Its breakaway excess, N·m.
    pub drive_static_excess_nm: f64,
    /// Viscous friction at the gearbox output, N·m·s/rad.
    pub drive_viscous_nms_per_rad: f64,
    /// The dampers' power-law exponent n (1: linear).
    pub damper_exponent: f64,
}

/// The parameter names, in [`FrictionParams::to_vec`] order, with their units.
pub const PARAM_NAMES: [(&str, &str); 6] = [
    ("load_coulomb_nm", "N·m"),
    ("load_static_excess_nm", "N·m"),
    ("drive_coulomb_nm", "N·m"),
    ("drive_static_excess_nm", "N·m"),
    ("drive_viscous_nms_per_rad", "N·m·s/rad"),
    ("damper_exponent", "1"),
];

/// Index of the damper exponent in the parameter vector.
const EXPONENT: usize = 5;

impl FrictionParams {
    /// The thesis's linear model: no friction, linear dampers.
    pub const LINEAR: FrictionParams = FrictionParams {
        load_coulomb_nm: 0.0,
        load_static_excess_nm: 0.0,
        drive_coulomb_nm: 0.0,
        drive_static_excess_nm: 0.0,
        drive_viscous_nms_per_rad: 0.0,
        damper_exponent: 1.0,
    };

    /// The fixed starting point of the fit: 1 mN·m on the output shaft, 50 mN·m in the
    /// gearbox (`svasim identify` finds Table 3 consistent with a dead band of about 2.5 V,
    /// i.e. 66 mN·m at the gearbox output), a mildly shear-thinning damper.
    pub const START: FrictionParams = FrictionParams {
        load_coulomb_nm: 1e-3,
        load_static_excess_nm: 0.0,
        drive_coulomb_nm: 0.05,
        drive_static_excess_nm: 0.0,
        drive_viscous_nms_per_rad: 0.0,
        damper_exponent: 0.8,
    };

    /// As a vector in [`PARAM_NAMES`] order.
    pub fn to_vec(&self) -> [f64; 6] {
        [
            self.load_coulomb_nm,
            self.load_static_excess_nm,
            self.drive_coulomb_nm,
            self.drive_static_excess_nm,
            self.drive_viscous_nms_per_rad,
            self.damper_exponent,
        ]
    }

    /// From a vector in [`PARAM_NAMES`] order.
    pub fn from_vec(v: [f64; 6]) -> Self {
        FrictionParams {
            load_coulomb_nm: v[0],
            load_static_excess_nm: v[1],
            drive_coulomb_nm: v[2],
            drive_static_excess_nm: v[3],
            drive_viscous_nms_per_rad: v[4],
            damper_exponent: v[5],
        }
    }

    /// Sets the parameter called `name`; `Err` with the known names otherwise, or when the
    /// value is not physical.
    pub fn set(&mut self, name: &str, value: f64) -> Result<(), String> {
        let i = param_index(name)?;
        let ok = if i == EXPONENT {
            value > 0.0 && value <= 1.0
        } else {
            value >= 0.0 && value.is_finite()
        };
        if !ok {
            let want = if i == EXPONENT {
                "in (0, 1]"
            } else {
                "a finite number ≥ 0"
            };
            return Err(format!("{name} = {value} must be {want}"));
        }
        let mut v = self.to_vec();
        v[i] = value;
        *self = FrictionParams::from_vec(v);
        Ok(())
    }

    /// The dampers' law.
    pub fn damper_law(&self) -> DamperLaw {
        if self.damper_exponent == 1.0 {
            DamperLaw::Linear
        } else {
            DamperLaw::PowerLaw {
                exponent: self.damper_exponent,
                reference_speed_rad_s: REFERENCE_SPEED_RAD_S,
            }
        }
    }

    /// The drive friction at the gearbox output.
    pub fn drive_friction(&self) -> DriveFriction {
        DriveFriction {
            coulomb_nm: self.drive_coulomb_nm,
            static_nm: self.drive_coulomb_nm + self.drive_static_excess_nm,
            viscous_nms_per_rad: self.drive_viscous_nms_per_rad,
        }
    }
}

/// The index of the parameter called `name`.
pub fn param_index(name: &str) -> Result<usize, String> {
    PARAM_NAMES
        .iter()
        .position(|(n, _)| *n == name)
        .ok_or_else(|| {
            format!(
                "unknown parameter '{name}' (known: {})",
                PARAM_NAMES.map(|p| p.0).join(", ")
            )
        })
}

/// The bench rig a fit simulates: the motor and gearbox, and the load inertia.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bench {
    /// The drive (the thesis's by default).
    pub drive: MotorGearbox,
    /// Jl, kg·m² (it does not enter the steady state, only how fast it is reached).
    pub jl_kgm2: f64,
}

impl Default for Bench {
    fn default() -> Self {
        Bench {
            drive: thesis::drive(),
            jl_kgm2: thesis::LOAD_INERTIA_KGM2,
        }
    }
}

/// A simulated steady state of the bench.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BenchSteady {
    /// ω1, rad/s.
    pub omega1_rad_s: f64,
    /// ω2, rad/s.
    pub omega2_rad_s: f64,
    /// Torque through B1, N·m.
    pub tau_nm: f64,
    /// Whether the speeds stopped changing (to 1e-12 relative over 0.2 s) before the time
    /// limit.
    pub settled: bool,
}

impl BenchSteady {
    /// ω2/ω1 (0 when the rotor is stuck too).
    pub fn ratio(&self) -> f64 {
        if self.omega1_rad_s == 0.0 {
            0.0
        } else {
            self.omega2_rad_s / self.omega1_rad_s
        }
    }
}

/// Runs the SVA on the bench from rest under a step of `vin_v` until it settles: the
/// project's actuator model ([`ActuatorModel::prepare`]/[`ActuatorModel::finish`], drive
/// friction stuck or sliding at velocity level), B1 and B2 through `params`' damper law as
/// frozen secants, and the load (Jl, B2, the output-shaft dry friction) stepped by backward
/// Euler with the same stick-or-slide rule as the rotor's.
pub fn bench_steady_state(
    bench: &Bench,
    params: &FrictionParams,
    b1_nms_per_rad: f64,
    b2_nms_per_rad: f64,
    vin_v: f64,
) -> BenchSteady {
    let law = params.damper_law();
    let friction = params.drive_friction();
    let (tc2, ts2) = (
        params.load_coulomb_nm,
        params.load_coulomb_nm + params.load_static_excess_nm,
    );
    let sva = |b1: f64| {
        ActuatorModel::Sva(SvaParams {
            drive: bench.drive,
            b1_nms_per_rad: b1,
            friction,
        })
    };
    let mut state = sva(b1_nms_per_rad).initial_state(0.0, 0.0);
    let (h, jl) = (STEP_S, bench.jl_kgm2);
    let (mut w1, mut w2, mut theta2) = (0.0f64, 0.0f64, 0.0f64);
    let check_every = (0.2 / h) as usize;
    let (mut last_w1, mut last_w2) = (f64::NAN, f64::NAN);
    let mut settled = false;
    let n_max = (MAX_TIME_S / h) as usize;
    for k in 1..=n_max {
        let model = sva(law.secant_nms_per_rad(b1_nms_per_rad, w1 - w2));
        let (load, pending) =
            model.prepare(&state, (vin_v, vin_v), w2, h, CouplingScheme::BackwardEuler);
        let b2 = law.secant_nms_per_rad(b2_nms_per_rad, w2);
        // Jl·(ω2⁺ − ω2)/h = force − damping·ω2⁺ − B2·ω2⁺ − τf: stick if the friction that
        // ω2⁺ = 0 needs is within breakaway, else slide against Coulomb.
        let push = jl * w2 / h + load.force;
        w2 = if push.abs() <= ts2.max(tc2) {
            0.0
        } else {
            (push - tc2.copysign(push)) / (jl / h + load.damping + b2)
        };
        theta2 += h * w2;
        model.finish(&mut state, &pending, w2, theta2, vin_v, h);
        if let ActuatorState::Rotor(r) = &state {
            w1 = r.omega1_rad_s;
        }
        if k % check_every == 0 {
            let tol = |a: f64| 1e-12 * a.abs().max(1e-9);
            if (w1 - last_w1).abs() <= tol(w1) && (w2 - last_w2).abs() <= tol(w2) {
                settled = true;
                break;
            }
            (last_w1, last_w2) = (w1, w2);
        }
    }
    BenchSteady {
        omega1_rad_s: w1,
        omega2_rad_s: w2,
        tau_nm: law.torque_nm(b1_nms_per_rad, w1 - w2),
        settled,
    }
}

/// One parameter of a fit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ParamResult {
    /// Its name ([`PARAM_NAMES`]).
    pub name: String,
    /// Its unit.
    pub unit: String,
    /// Its value at the optimum (or as held fixed).
    pub value: f64,
    /// One standard deviation, from s²·(JᵀJ)⁻¹; `None` when held fixed, at a bound, or not
    /// identified (singular JᵀJ).
    pub sigma: Option<f64>,
    /// Whether it was fitted.
    pub fitted: bool,
    /// Fitted, but at its physical bound (0, or n = 1).
    pub at_bound: bool,
}

/// One cell: measured beside the two models.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CellResult {
    /// The measurement.
    #[serde(flatten)]
    pub cell: SteadyCell,
    /// Eq. 17, B1/(B1 + B2) (Table 5).
    pub linear: f64,
    /// The fitted model's simulated ω2/ω1.
    pub fitted: f64,
    /// The simulated steady state under the fitted model.
    pub steady: BenchSteady,
    /// Leave-one-out: the model fitted to the other cells, predicting this one.
    pub held_out: Option<f64>,
}

/// A whole fit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrictionFit {
    /// Where the data came from.
    pub source: String,
    /// The parameters (every one, fitted or held).
    pub params: Vec<ParamResult>,
    /// Static friction on the output shaft, Coulomb + excess, N·m.
    pub load_static_nm: f64,
    /// Static friction at the gearbox output, N·m.
    pub drive_static_nm: f64,
    /// The power law's reference speed, rad/s.
    pub reference_speed_rad_s: f64,
    /// Per cell.
    pub cells: Vec<CellResult>,
    /// RMS of eq. 17 − measured.
    pub rms_linear: f64,
    /// RMS of fitted − measured.
    pub rms_fitted: f64,
    /// Mean |eq. 17 − measured|.
    pub mean_abs_linear: f64,
    /// Mean |fitted − measured|.
    pub mean_abs_fitted: f64,
    /// Leave-one-out mean |held-out prediction − measured| (`None` without enough cells).
    pub loo_mean_abs: Option<f64>,
    /// Leave-one-out RMS.
    pub loo_rms: Option<f64>,
    /// Degrees of freedom m − k.
    pub dof: usize,
    /// Levenberg–Marquardt iterations.
    pub iterations: usize,
    /// Whether it met its convergence test (an accepted step lowered the SSR by less than
    /// 1e-7 of itself, or no step lowers it).
    pub converged: bool,
}

/// What to fit.
#[derive(Debug, Clone, PartialEq)]
pub struct FitSetup {
    /// The bench.
    pub bench: Bench,
    /// Start values of the fitted parameters and values of the held ones.
    pub start: FrictionParams,
    /// Indices (in [`PARAM_NAMES`]) of the fitted parameters.
    pub fitted: Vec<usize>,
    /// Run leave-one-out.
    pub leave_one_out: bool,
}

impl Default for FitSetup {
    fn default() -> Self {
        FitSetup {
            bench: Bench::default(),
            start: FrictionParams::START,
            // Output-shaft friction, gearbox friction, damper law.
            fitted: vec![0, 2, EXPONENT],
            leave_one_out: true,
        }
    }
}

/// θ from the unconstrained p: squares (≥ 0), the exponent 1/(1 + p²) ∈ (0, 1].
fn to_physical(i: usize, p: f64) -> f64 {
    if i == EXPONENT {
        1.0 / (1.0 + p * p)
    } else {
        p * p
    }
}

fn to_free(i: usize, theta: f64) -> f64 {
    if i == EXPONENT {
        (1.0 / theta - 1.0).max(0.0).sqrt()
    } else {
        theta.max(0.0).sqrt()
    }
}

/// The simulated ratio of every cell under `params`.
pub fn predict(bench: &Bench, params: &FrictionParams, cells: &[SteadyCell]) -> Vec<f64> {
    cells
        .iter()
        .map(|c| {
            bench_steady_state(bench, params, c.b1_nms_per_rad, c.b2_nms_per_rad, c.vin_v).ratio()
        })
        .collect()
}

fn with(base: &FrictionParams, idx: &[usize], p: &[f64]) -> FrictionParams {
    let mut v = base.to_vec();
    for (&i, &pi) in idx.iter().zip(p) {
        v[i] = to_physical(i, pi);
    }
    FrictionParams::from_vec(v)
}

fn residuals(setup: &FitSetup, cells: &[SteadyCell], params: &FrictionParams) -> DVector<f64> {
    let pred = predict(&setup.bench, params, cells);
    DVector::from_iterator(
        cells.len(),
        pred.iter().zip(cells).map(|(p, c)| p - c.ratio),
    )
}

/// Levenberg–Marquardt on the free parameters p; returns (params, iterations, converged).
fn levenberg_marquardt(
    setup: &FitSetup,
    cells: &[SteadyCell],
    start: &FrictionParams,
) -> (FrictionParams, usize, bool) {
    let idx = &setup.fitted;
    let sv = start.to_vec();
    // Off the bound p = 0: there the square's slope is zero and a parameter started at
    // 0 (a static excess, the linear n = 1) could never move.
    let mut p: Vec<f64> = idx.iter().map(|&i| to_free(i, sv[i]).max(0.01)).collect();
    let mut r = residuals(setup, cells, &with(start, idx, &p));
    let mut ssr = r.norm_squared();
    let mut lambda = 1e-2;
    let (m, k) = (cells.len(), idx.len());
    for it in 1..=60 {
        // Central differences in p: steps relative to p with a floor (p = 0 is a bound).
        let mut j = DMatrix::zeros(m, k);
        let cols: Vec<DVector<f64>> = (0..k)
            .into_par_iter()
            .map(|c| {
                let d = 1e-4 * p[c].abs().max(0.05);
                let (mut hi, mut lo) = (p.clone(), p.clone());
                hi[c] += d;
                lo[c] -= d;
                (residuals(setup, cells, &with(start, idx, &hi))
                    - residuals(setup, cells, &with(start, idx, &lo)))
                    / (2.0 * d)
            })
            .collect();
        for (c, col) in cols.iter().enumerate() {
            j.set_column(c, col);
        }
        let jtj = j.transpose() * &j;
        let g = j.transpose() * &r;
        let dmax = jtj.diagonal().max().max(1e-300);
        let mut improved = false;
        for _ in 0..20 {
            let mut a = jtj.clone();
            for d in 0..k {
                a[(d, d)] += lambda * jtj[(d, d)].max(1e-9 * dmax);
            }
            let Some(step) = a.lu().solve(&(-&g)) else {
                lambda *= 10.0;
                continue;
            };
            let trial: Vec<f64> = p.iter().zip(step.iter()).map(|(a, b)| a + b).collect();
            let rt = residuals(setup, cells, &with(start, idx, &trial));
            let st = rt.norm_squared();
            if st < ssr {
                let rel = (ssr - st) / ssr.max(1e-300);
                p = trial;
                r = rt;
                ssr = st;
                lambda = (lambda / 3.0).max(1e-9);
                improved = true;
                if rel < 1e-7 {
                    return (with(start, idx, &p), it, true);
                }
                break;
            }
            lambda *= 4.0;
        }
        if !improved {
            // No step lowers the SSR at any damping: a (local) minimum to the resolution
            // of the simulated residuals.
            return (with(start, idx, &p), it, true);
        }
    }
    (with(start, idx, &p), 60, false)
}

/// Parameter σ from s²·(JᵀJ)⁻¹ with J in the physical parameters (central differences,
/// one-sided at a bound), for the fitted parameters not at a bound.
fn uncertainties(
    setup: &FitSetup,
    cells: &[SteadyCell],
    opt: &FrictionParams,
    ssr: f64,
) -> Vec<(usize, Option<f64>, bool)> {
    let v = opt.to_vec();
    // At a bound: the free p within 1e-3 of 0 (a torque under 1e-6 N·m, n above
    // 0.999999), where the square's zero slope stalls the descent before it reaches 0.
    let at_bound = |i: usize| to_free(i, v[i]) < 1e-3;
    let free: Vec<usize> = setup
        .fitted
        .iter()
        .copied()
        .filter(|&i| !at_bound(i))
        .collect();
    let (m, k) = (cells.len(), free.len());
    let mut out: Vec<(usize, Option<f64>, bool)> = setup
        .fitted
        .iter()
        .map(|&i| (i, None, at_bound(i)))
        .collect();
    if k == 0 || m <= k {
        return out;
    }
    let cols: Vec<DVector<f64>> = free
        .par_iter()
        .map(|&i| {
            let d = 1e-4 * v[i].abs();
            let mut hi = v;
            let mut lo = v;
            hi[i] += d;
            lo[i] -= d;
            if i == EXPONENT && hi[i] > 1.0 {
                hi[i] = v[i];
                return (residuals(setup, cells, &FrictionParams::from_vec(hi))
                    - residuals(setup, cells, &FrictionParams::from_vec(lo)))
                    / d;
            }
            (residuals(setup, cells, &FrictionParams::from_vec(hi))
                - residuals(setup, cells, &FrictionParams::from_vec(lo)))
                / (2.0 * d)
        })
        .collect();
    // A parameter whose step of 1e-4 of itself moves the residuals by less than the
    // simulated ratios resolve ([`RESIDUAL_RESOLUTION`]) is not
    // identified: a static excess when nothing sticks, gearbox friction alone (it leaves
    // ω2/ω1 at eq. 17). The others' covariance is taken without it.
    let (free, cols): (Vec<usize>, Vec<DVector<f64>>) = free
        .into_iter()
        .zip(cols)
        .filter(|(i, c)| c.norm() * 1e-4 * v[*i].abs() > RESIDUAL_RESOLUTION)
        .unzip();
    let k = free.len();
    if k == 0 || m <= k {
        return out;
    }
    let mut j = DMatrix::zeros(m, k);
    for (c, col) in cols.iter().enumerate() {
        j.set_column(c, col);
    }
    let s2 = ssr / (m - k) as f64;
    let Some(inv) = (j.transpose() * &j).try_inverse() else {
        return out;
    };
    for (c, &i) in free.iter().enumerate() {
        let var = s2 * inv[(c, c)];
        if let Some(o) = out.iter_mut().find(|o| o.0 == i) {
            o.1 = (var.is_finite() && var >= 0.0).then(|| var.sqrt());
        }
    }
    out
}

fn rms(errs: impl Iterator<Item = f64>) -> f64 {
    let (mut s, mut n) = (0.0, 0usize);
    for e in errs {
        s += e * e;
        n += 1;
    }
    (s / n.max(1) as f64).sqrt()
}

fn mean_abs(errs: impl Iterator<Item = f64>) -> f64 {
    let (mut s, mut n) = (0.0, 0usize);
    for e in errs {
        s += e.abs();
        n += 1;
    }
    s / n.max(1) as f64
}

/// Fits `setup.fitted` to `cells` and, if asked, runs leave-one-out.
pub fn fit(source: &str, cells: &[SteadyCell], setup: &FitSetup) -> FrictionFit {
    let (opt, iterations, converged) = levenberg_marquardt(setup, cells, &setup.start);
    let r = residuals(setup, cells, &opt);
    let ssr = r.norm_squared();
    let sig = uncertainties(setup, cells, &opt, ssr);
    let v = opt.to_vec();
    let params = PARAM_NAMES
        .iter()
        .enumerate()
        .map(|(i, (name, unit))| {
            let s = sig.iter().find(|s| s.0 == i);
            ParamResult {
                name: name.to_string(),
                unit: unit.to_string(),
                value: v[i],
                sigma: s.and_then(|s| s.1),
                fitted: s.is_some(),
                at_bound: s.is_some_and(|s| s.2),
            }
        })
        .collect();
    let held_out: Vec<Option<f64>> = if setup.leave_one_out && cells.len() > setup.fitted.len() + 1
    {
        (0..cells.len())
            .into_par_iter()
            .map(|i| {
                let mut rest = cells.to_vec();
                rest.remove(i);
                // From the full fit's optimum: the same minimum basin, fewer iterations.
                let (o, _, _) = levenberg_marquardt(setup, &rest, &opt);
                Some(predict(&setup.bench, &o, std::slice::from_ref(&cells[i]))[0])
            })
            .collect()
    } else {
        vec![None; cells.len()]
    };
    let out: Vec<CellResult> = cells
        .iter()
        .zip(held_out)
        .map(|(c, h)| CellResult {
            cell: c.clone(),
            linear: c.b1_nms_per_rad / (c.b1_nms_per_rad + c.b2_nms_per_rad),
            fitted: 0.0,
            steady: bench_steady_state(
                &setup.bench,
                &opt,
                c.b1_nms_per_rad,
                c.b2_nms_per_rad,
                c.vin_v,
            ),
            held_out: h,
        })
        .map(|mut c| {
            c.fitted = c.steady.ratio();
            c
        })
        .collect();
    let loo: Vec<f64> = out
        .iter()
        .filter_map(|c| c.held_out.map(|h| h - c.cell.ratio))
        .collect();
    FrictionFit {
        source: source.to_string(),
        params,
        load_static_nm: opt.load_coulomb_nm + opt.load_static_excess_nm,
        drive_static_nm: opt.drive_coulomb_nm + opt.drive_static_excess_nm,
        reference_speed_rad_s: REFERENCE_SPEED_RAD_S,
        rms_linear: rms(out.iter().map(|c| c.linear - c.cell.ratio)),
        rms_fitted: rms(out.iter().map(|c| c.fitted - c.cell.ratio)),
        mean_abs_linear: mean_abs(out.iter().map(|c| c.linear - c.cell.ratio)),
        mean_abs_fitted: mean_abs(out.iter().map(|c| c.fitted - c.cell.ratio)),
        loo_mean_abs: (!loo.is_empty()).then(|| mean_abs(loo.iter().copied())),
        loo_rms: (!loo.is_empty()).then(|| rms(loo.iter().copied())),
        dof: cells.len().saturating_sub(setup.fitted.len()),
        iterations,
        converged,
        cells: out,
    }
}

impl FrictionFit {
    /// The fitted parameters by name.
    pub fn param(&self, name: &str) -> Option<&ParamResult> {
        self.params.iter().find(|p| p.name == name)
    }

    /// The report a user reads: parameters, the per-cell table, the RMS errors.
    pub fn table(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let _ = writeln!(s, "Friction-aware bench model fitted to {}", self.source);
        let _ = writeln!(
            s,
            "(each ratio simulated to steady state; damper law τ = B·ω_ref·(|ω|/ω_ref)^n, ω_ref = {} rad/s)",
            self.reference_speed_rad_s
        );
        let _ = writeln!(
            s,
            "{:<28} {:>14} {:>14}  unit",
            "parameter", "value", "± 1σ"
        );
        for p in &self.params {
            let sigma = match (p.fitted, p.sigma, p.at_bound) {
                (false, _, _) => "held".to_string(),
                (true, _, true) => "at bound".to_string(),
                (true, Some(s), _) => format!("{s:.3e}"),
                (true, None, _) => "not identified".to_string(),
            };
            let _ = writeln!(
                s,
                "{:<28} {:>14.4e} {:>14}  {}",
                p.name, p.value, sigma, p.unit
            );
        }
        let _ = writeln!(
            s,
            "{:<28} {:>14.4e} {:>14}  N·m",
            "load_static_nm", self.load_static_nm, "(derived)"
        );
        let _ = writeln!(
            s,
            "{:<28} {:>14.4e} {:>14}  N·m",
            "drive_static_nm", self.drive_static_nm, "(derived)"
        );
        let _ = writeln!(
            s,
            "\n{:<12} {:>9} {:>9} {:>9} {:>9} {:>9}",
            "cell", "measured", "eq. 17", "fitted", "held-out", "ω1 rad/s"
        );
        for c in &self.cells {
            let h = c
                .held_out
                .map_or_else(|| "-".to_string(), |h| format!("{h:.3}"));
            let _ = writeln!(
                s,
                "{:<12} {:>9.3} {:>9.3} {:>9.3} {:>9} {:>9.3}",
                c.cell.label, c.cell.ratio, c.linear, c.fitted, h, c.steady.omega1_rad_s
            );
        }
        let _ = writeln!(
            s,
            "\nRMS error: linear (eq. 17) {:.4}, fitted {:.4}; mean |error|: linear {:.4}, fitted {:.4}",
            self.rms_linear, self.rms_fitted, self.mean_abs_linear, self.mean_abs_fitted
        );
        if let (Some(m), Some(r)) = (self.loo_mean_abs, self.loo_rms) {
            let _ = writeln!(
                s,
                "leave-one-out: mean |held-out error| {m:.4} (linear {:.4}), RMS {r:.4}",
                self.mean_abs_linear
            );
        }
        let _ = writeln!(
            s,
            "{} iterations{}, {} degrees of freedom",
            self.iterations,
            if self.converged {
                ""
            } else {
                " (not converged)"
            },
            self.dof
        );
        s
    }

    /// Measured, linear and fitted ratio per cell, and fitted against measured.
    pub fn figure(&self) -> Figure {
        let at = |f: &dyn Fn(&CellResult) -> Option<f64>| -> Vec<(f64, f64)> {
            self.cells
                .iter()
                .enumerate()
                .filter_map(|(i, c)| f(c).map(|y| ((i + 1) as f64, y)))
                .collect()
        };
        let labels = self
            .cells
            .iter()
            .enumerate()
            .map(|(i, c)| format!("{} {}", i + 1, c.cell.label))
            .collect::<Vec<_>>()
            .join(", ");
        let cells = Panel {
            title: format!("ω2/ω1 per cell: {}", self.source),
            // The cell names when they fit under the axis, else their row numbers.
            x_label: if labels.chars().count() <= 110 {
                labels
            } else {
                "cell (row of the data)".into()
            },
            y_label: "ω2/ω1".into(),
            log_x: false,
            log_y: false,
            series: vec![
                Curve {
                    name: "measured".into(),
                    points: at(&|c| Some(c.cell.ratio)),
                    style: Style::Markers,
                    color: 0,
                },
                Curve {
                    name: format!("linear, eq. 17 (RMS {:.3})", self.rms_linear),
                    points: at(&|c| Some(c.linear)),
                    style: Style::Dashed,
                    color: 1,
                },
                Curve {
                    name: format!("fitted, simulated (RMS {:.3})", self.rms_fitted),
                    points: at(&|c| Some(c.fitted)),
                    style: Style::Line,
                    color: 2,
                },
                Curve {
                    name: "held out (leave-one-out)".into(),
                    points: at(&|c| c.held_out),
                    style: Style::Markers,
                    color: 3,
                },
            ],
        };
        let scatter = Panel {
            title: "model against measurement".into(),
            x_label: "measured ω2/ω1".into(),
            y_label: "model ω2/ω1".into(),
            log_x: false,
            log_y: false,
            series: vec![
                Curve {
                    name: "ideal".into(),
                    points: vec![(0.0, 0.0), (1.0, 1.0)],
                    style: Style::Dashed,
                    color: 5,
                },
                Curve {
                    name: "linear, eq. 17".into(),
                    points: self
                        .cells
                        .iter()
                        .map(|c| (c.cell.ratio, c.linear))
                        .collect(),
                    style: Style::Markers,
                    color: 1,
                },
                Curve {
                    name: "fitted".into(),
                    points: self
                        .cells
                        .iter()
                        .map(|c| (c.cell.ratio, c.fitted))
                        .collect(),
                    style: Style::Markers,
                    color: 2,
                },
            ],
        };
        Figure {
            width_px: 900,
            panel_height_px: 460,
            panels: vec![cells, scatter],
        }
    }
}
