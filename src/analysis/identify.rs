//! Damper identification from a rig log: the thesis's characterisation procedure
//! (section 3.2, Tables 2 and 3) and nonlinear fits of the torque–speed curve (figure 7).
//!
//! Procedure, as the thesis describes it:
//! 1. the damper's angular velocity by numerical differentiation of the encoder angle
//!    (over the same 20 following samples as the torque filter, see [`forward_difference`];
//!    of the slip angle θ1 − θ2 when both ends turn, θ1 when the far end is held);
//! 2. the torque signal cleaned with a median filter over a window of 20 following
//!    samples (applied to the raw gage voltage, before calibration, as in the thesis);
//! 3. gage voltage to torque through the maker's calibration table;
//! 4. per voltage step of the stair (0, 4, 7, 10 V), the least-squares line through the
//!    origin fitted to the step's steady mean point, B = τ̄/ω̄: Table 2 (the line through
//!    the step's individual samples, Σ τω/Σ ω², is reported beside it; speed noise biases
//!    it low);
//! 5. one least-squares line through the origin over the steps' (ω, τ) points: Table 3.
//!    (Table 3's printed values are reproduced by this fit of Table 2 to within 1.5 % for
//!    all six dampers when the step speeds are in the ratio 1.5 : 4.5 : 7.5, i.e. a drive
//!    with about 2.5 V of dead band; with speeds proportional to the voltage it would give
//!    1–7 % more. The speeds of the thesis are not printed.)
//!
//! Beyond the thesis: the line through all steady samples, a Coulomb + viscous fit
//! τ = τc·sgn ω + b·ω (linear least squares) and a power law τ = c·|ω|ⁿ·sgn ω for the
//! shear thinning of figure 7 (nonlinear least squares by variable projection: for each n
//! the best c is closed-form, and n is found by golden-section search), each with R² and
//! RMS residual.

use crate::format::plot::{Curve, Figure, Panel, Style};
use crate::format::riglog::{Calibration, RigJoint, RigLog};
use serde::Serialize;

/// Settings of the procedure.
#[derive(Debug, Clone, PartialEq)]
pub struct IdentifyOptions {
    /// The joint to identify (default: the only joint with a gage).
    pub joint: Option<String>,
    /// Median filter window, samples (the thesis: 20 following samples).
    pub median_window: usize,
    /// Fraction of each voltage step discarded as transient, from its start (default 0.5).
    pub settle_fraction: f64,
}

impl Default for IdentifyOptions {
    fn default() -> Self {
        IdentifyOptions {
            joint: None,
            median_window: 20,
            settle_fraction: 0.5,
        }
    }
}

/// A bad log or setting (one line, naming the file).
#[derive(Debug, thiserror::Error)]
#[error("{file}: {place}: {reason}")]
pub struct IdentifyError {
    /// The log.
    pub file: String,
    /// Joint, column or option at fault.
    pub place: String,
    /// Why.
    pub reason: String,
}

/// One voltage step (a row of Table 2).
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StepFit {
    /// The commanded voltage, V.
    pub vin_v: f64,
    /// Step start and end, s.
    pub t_start_s: f64,
    /// End of the step, s.
    pub t_end_s: f64,
    /// Steady samples used.
    pub samples: usize,
    /// Mean speed over them, rad/s.
    pub omega_mean_rad_s: f64,
    /// Mean torque, N·m.
    pub tau_mean_nm: f64,
    /// B = τ̄/ω̄ (Table 2), N·m·s/rad.
    pub b_nms_per_rad: f64,
    /// B = Σ τω / Σ ω² over the step's samples, N·m·s/rad.
    pub b_samples_nms_per_rad: f64,
}

/// A fitted model with its goodness of fit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModelFit {
    /// Parameters by name (SI units in the names).
    pub params: Vec<(&'static str, f64)>,
    /// Coefficient of determination, 1 − SS_res/SS_tot.
    pub r2: f64,
    /// RMS residual, N·m.
    pub rmse_nm: f64,
}

impl ModelFit {
    /// The parameter named `name`.
    pub fn param(&self, name: &str) -> f64 {
        self.params
            .iter()
            .find(|p| p.0 == name)
            .map_or(f64::NAN, |p| p.1)
    }
}

/// The result of the procedure.
#[derive(Debug, Clone, PartialEq)]
pub struct Identification {
    /// The log.
    pub log: String,
    /// The joint.
    pub joint: String,
    /// Mean sample period, s.
    pub sample_period_s: f64,
    /// Whether the speed is of θ1 − θ2 (true) or of θ1 alone (false).
    pub slip_of_both_encoders: bool,
    /// The voltage steps with motion (Table 2), in time order.
    pub steps: Vec<StepFit>,
    /// The line through the steps' (ω̄, τ̄) points, τ = B·ω (Table 3).
    pub table3: ModelFit,
    /// The line through all steady samples.
    pub linear: ModelFit,
    /// τ = τc·sgn ω + b·ω over all steady samples.
    pub coulomb_viscous: ModelFit,
    /// τ = c·|ω|ⁿ·sgn ω over all steady samples.
    pub power_law: ModelFit,
    /// The steady (ω, τ) samples the fits used.
    pub samples: Vec<(f64, f64)>,
}

/// dx/dt over the `window` following samples, `(x[k+w] − x[k])/(t[k+w] − t[k])` (the window
/// shrinks at the end; the last sample repeats the one before).
///
/// Over the same 20 samples as the torque's median filter, so that speed and torque
/// describe the same interval. A two-sample difference of a quantised angle has a speed
/// quantum q/dt (0.77 rad/s for 8192 counts at 2 kHz, more than the thesis's lowest
/// plateau); the noise inflates Σω² and biases a least-squares B low by var(ω)/ω², which
/// the longer baseline cuts by the window length squared.
pub fn forward_difference(t: &[f64], x: &[f64], window: usize) -> Vec<f64> {
    let n = t.len();
    let w = window.max(1);
    (0..n)
        .map(|k| {
            let (a, b) = if k + 1 < n {
                (k, (k + w).min(n - 1))
            } else {
                (k - 1, k)
            };
            (x[b] - x[a]) / (t[b] - t[a])
        })
        .collect()
}

/// The median of x[k .. k + window] for each k (the window shrinks at the end), the
/// thesis's "median filter with a window of 20 following samples".
pub fn median_following(x: &[f64], window: usize) -> Vec<f64> {
    let w = window.max(1);
    let mut buf = Vec::with_capacity(w);
    (0..x.len())
        .map(|k| {
            buf.clear();
            buf.extend_from_slice(&x[k..(k + w).min(x.len())]);
            buf.sort_by(f64::total_cmp);
            let m = buf.len();
            if m % 2 == 1 {
                buf[m / 2]
            } else {
                0.5 * (buf[m / 2 - 1] + buf[m / 2])
            }
        })
        .collect()
}

/// Least squares through the origin, y = B·x: B = Σxy/Σx².
pub fn line_through_origin(points: &[(f64, f64)]) -> f64 {
    let sxy: f64 = points.iter().map(|(x, y)| x * y).sum();
    let sxx: f64 = points.iter().map(|(x, _)| x * x).sum();
    sxy / sxx
}

fn goodness(points: &[(f64, f64)], model: impl Fn(f64) -> f64) -> (f64, f64) {
    let n = points.len() as f64;
    let mean = points.iter().map(|p| p.1).sum::<f64>() / n;
    let ss_res: f64 = points.iter().map(|&(x, y)| (y - model(x)).powi(2)).sum();
    let ss_tot: f64 = points.iter().map(|&(_, y)| (y - mean).powi(2)).sum();
    (1.0 - ss_res / ss_tot, (ss_res / n).sqrt())
}

fn fit(
    points: &[(f64, f64)],
    params: Vec<(&'static str, f64)>,
    model: impl Fn(f64) -> f64,
) -> ModelFit {
    let (r2, rmse_nm) = goodness(points, model);
    ModelFit {
        params,
        r2,
        rmse_nm,
    }
}

/// τ = B·ω through the origin.
pub fn fit_linear(points: &[(f64, f64)]) -> ModelFit {
    let b = line_through_origin(points);
    fit(points, vec![("b_nms_per_rad", b)], |w| b * w)
}

/// τ = τc·sgn ω + b·ω by linear least squares (2×2 normal equations).
pub fn fit_coulomb_viscous(points: &[(f64, f64)]) -> ModelFit {
    let (mut s11, mut s12, mut s22, mut r1, mut r2) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for &(w, t) in points {
        let s = w.signum();
        s11 += s * s;
        s12 += s * w;
        s22 += w * w;
        r1 += s * t;
        r2 += w * t;
    }
    let det = s11 * s22 - s12 * s12;
    let tc = (r1 * s22 - r2 * s12) / det;
    let b = (s11 * r2 - s12 * r1) / det;
    fit(
        points,
        vec![("coulomb_nm", tc), ("b_nms_per_rad", b)],
        |w| tc * w.signum() + b * w,
    )
}

/// τ = c·|ω|ⁿ·sgn ω by nonlinear least squares (variable projection, golden section on
/// n ∈ [0.05, 3]).
pub fn fit_power_law(points: &[(f64, f64)]) -> ModelFit {
    let pts: Vec<(f64, f64)> = points.iter().copied().filter(|p| p.0 != 0.0).collect();
    let c_of = |n: f64| {
        let (mut num, mut den) = (0.0, 0.0);
        for &(w, t) in &pts {
            let f = w.abs().powf(n) * w.signum();
            num += t * f;
            den += f * f;
        }
        num / den
    };
    let cost = |n: f64| {
        let c = c_of(n);
        pts.iter()
            .map(|&(w, t)| (t - c * w.abs().powf(n) * w.signum()).powi(2))
            .sum::<f64>()
    };
    let (mut a, mut b) = (0.05f64, 3.0f64);
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let (mut x1, mut x2) = (b - g * (b - a), a + g * (b - a));
    let (mut f1, mut f2) = (cost(x1), cost(x2));
    for _ in 0..200 {
        if (b - a) < 1e-12 {
            break;
        }
        if f1 < f2 {
            b = x2;
            x2 = x1;
            f2 = f1;
            x1 = b - g * (b - a);
            f1 = cost(x1);
        } else {
            a = x1;
            x1 = x2;
            f1 = f2;
            x2 = a + g * (b - a);
            f2 = cost(x2);
        }
    }
    let n = 0.5 * (a + b);
    let c = c_of(n);
    fit(points, vec![("c_nm_per_rad_s_pow_n", c), ("n", n)], |w| {
        c * w.abs().powf(n) * w.signum()
    })
}

fn pick_joint<'a>(log: &'a RigLog, name: Option<&str>) -> Result<&'a RigJoint, IdentifyError> {
    let e = |place: &str, reason: String| IdentifyError {
        file: log.path.display().to_string(),
        place: place.to_string(),
        reason,
    };
    match name {
        Some(n) => log.joint(n).ok_or_else(|| {
            e(
                "--joint",
                format!(
                    "no joint '{n}' in the log (it has: {})",
                    log.joints
                        .iter()
                        .map(|j| j.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            )
        }),
        None => {
            let with_gage: Vec<&RigJoint> = log
                .joints
                .iter()
                .filter(|j| j.gage_v.is_some() || j.gage_nm.is_some())
                .collect();
            match with_gage.as_slice() {
                [j] => Ok(j),
                [] => Err(e(
                    "(columns)",
                    "no joint has a torque gage column (<joint>.gage_v or <joint>.gage_nm)".into(),
                )),
                _ => Err(e(
                    "--joint",
                    "several joints have a gage: name one with --joint".into(),
                )),
            }
        }
    }
}

/// Runs the procedure on `log` (gage voltages through `calibration`).
pub fn identify(
    log: &RigLog,
    calibration: Option<&Calibration>,
    opts: &IdentifyOptions,
) -> Result<Identification, IdentifyError> {
    let file = log.path.display().to_string();
    let e = |place: &str, reason: String| IdentifyError {
        file: file.clone(),
        place: place.to_string(),
        reason,
    };
    if !(0.0..1.0).contains(&opts.settle_fraction) {
        return Err(e(
            "--settle-fraction",
            format!("must be in [0, 1), got {}", opts.settle_fraction),
        ));
    }
    if opts.median_window == 0 {
        return Err(e("--median-window", "must be at least 1".into()));
    }
    let joint = pick_joint(log, opts.joint.as_deref())?;
    let t = &log.times_s;
    let n = t.len();
    let angle: Vec<f64> = match &joint.theta2_rad {
        Some(t2) => joint
            .theta1_rad
            .iter()
            .zip(t2)
            .map(|(a, b)| a - b)
            .collect(),
        None => joint.theta1_rad.clone(),
    };
    let omega = forward_difference(t, &angle, opts.median_window);
    let tau = torque_signal(joint, calibration, opts.median_window, &e)?;
    let (steps, samples) = step_fits(t, &joint.vin_v, &omega, &tau, opts);
    if steps.is_empty() {
        return Err(e(
            &format!("joint '{}'", joint.name),
            "no voltage step with motion and at least 10 steady samples".into(),
        ));
    }
    let means: Vec<(f64, f64)> = steps
        .iter()
        .map(|s| (s.omega_mean_rad_s, s.tau_mean_nm))
        .collect();
    Ok(Identification {
        log: file.clone(),
        joint: joint.name.clone(),
        sample_period_s: (t[n - 1] - t[0]) / (n - 1) as f64,
        slip_of_both_encoders: joint.theta2_rad.is_some(),
        table3: fit_linear(&means),
        linear: fit_linear(&samples),
        coulomb_viscous: fit_coulomb_viscous(&samples),
        power_law: fit_power_law(&samples),
        steps,
        samples,
    })
}

/// The joint's torque, N·m: the median filter on the raw gage signal, as in the thesis,
/// then the calibration (a gage already in N·m needs none).
fn torque_signal(
    joint: &RigJoint,
    calibration: Option<&Calibration>,
    median_window: usize,
    e: &dyn Fn(&str, String) -> IdentifyError,
) -> Result<Vec<f64>, IdentifyError> {
    let tau: Vec<f64> = match (&joint.gage_v, &joint.gage_nm, calibration) {
        (_, Some(nm), _) => median_following(nm, median_window),
        (Some(v), None, Some(cal)) => median_following(v, median_window)
            .into_iter()
            .map(|x| cal.torque_nm(x))
            .collect(),
        (Some(_), None, None) => {
            return Err(e(
                &format!("column '{}.gage_v'", joint.name),
                "a gage voltage needs a calibration table: pass --calibration CAL.csv or put LOG.calibration.csv beside the log".into(),
            ))
        }
        (None, None, _) => {
            return Err(e(
                &format!("joint '{}'", joint.name),
                "has no torque gage column (gage_v or gage_nm)".into(),
            ))
        }
    };
    if let Some(k) = tau.iter().position(|x| !x.is_finite()) {
        return Err(e(
            &format!("column '{}.gage', sample {k}", joint.name),
            "the torque signal is not finite there".into(),
        ));
    }
    Ok(tau)
}

/// Table 2: per voltage step (a maximal run of equal commanded voltage `v`, 0 V skipped),
/// the steady samples (after `settle_fraction` of the step, the forward median window kept
/// inside it) of speed `omega` and torque `tau`, with their means and fits; and every steady
/// sample of every step.
fn step_fits(
    t: &[f64],
    v: &[f64],
    omega: &[f64],
    tau: &[f64],
    opts: &IdentifyOptions,
) -> (Vec<StepFit>, Vec<(f64, f64)>) {
    let n = t.len();
    let vmax = v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let tol = 1e-6 * vmax.max(1e-9);
    let mut runs: Vec<(usize, usize)> = Vec::new();
    let mut start = 0;
    for k in 1..=n {
        if k == n || (v[k] - v[start]).abs() > tol {
            runs.push((start, k));
            start = k;
        }
    }
    let mut steps = Vec::new();
    let mut samples: Vec<(f64, f64)> = Vec::new();
    for (a, b) in runs {
        if v[a].abs() <= tol {
            continue; // 0 V: no motion to fit (the thesis's first stair level).
        }
        let t0 = t[a];
        let t_end = if b < n { t[b] } else { t[n - 1] };
        let t_settle = t0 + opts.settle_fraction * (t_end - t0);
        // The forward median window must not reach into the next step.
        let last = b.saturating_sub(if b < n { opts.median_window } else { 0 });
        let pts: Vec<(f64, f64)> = (a..last)
            .filter(|&k| t[k] >= t_settle)
            .map(|k| (omega[k], tau[k]))
            .collect();
        if pts.len() < 10 || pts.iter().all(|p| p.0 == 0.0) {
            continue;
        }
        let m = pts.len() as f64;
        let omega_mean = pts.iter().map(|p| p.0).sum::<f64>() / m;
        let tau_mean = pts.iter().map(|p| p.1).sum::<f64>() / m;
        steps.push(StepFit {
            vin_v: v[a],
            t_start_s: t0,
            t_end_s: t_end,
            samples: pts.len(),
            omega_mean_rad_s: omega_mean,
            tau_mean_nm: tau_mean,
            b_nms_per_rad: tau_mean / omega_mean,
            b_samples_nms_per_rad: line_through_origin(&pts),
        });
        samples.extend(pts);
    }
    (steps, samples)
}

impl Identification {
    /// The result as a table, damping in mN·m·s/rad like the thesis.
    pub fn table(&self) -> String {
        let mut s = format!(
            "{}: joint '{}', {} steady samples, sample period {:.6} s, speed from {}\n",
            self.log,
            self.joint,
            self.samples.len(),
            self.sample_period_s,
            if self.slip_of_both_encoders {
                "θ1 − θ2"
            } else {
                "θ1"
            }
        );
        s.push_str("  per voltage step (cf. thesis Table 2):\n");
        s.push_str("      Vin [V]   ω mean [rad/s]   τ mean [mN·m]   B [mN·m·s/rad]   samples\n");
        for st in &self.steps {
            s.push_str(&format!(
                "    {:>9.3} {:>16.5} {:>15.5} {:>16.4} {:>9}\n",
                st.vin_v,
                st.omega_mean_rad_s,
                1e3 * st.tau_mean_nm,
                1e3 * st.b_nms_per_rad,
                st.samples
            ));
        }
        s.push_str(&format!(
            "  least-squares line through the steps (cf. thesis Table 3): B = {:.4} mN·m·s/rad (R² {:.5})\n",
            1e3 * self.table3.param("b_nms_per_rad"),
            self.table3.r2
        ));
        s.push_str(&format!(
            "  line through all samples:  B = {:.4} mN·m·s/rad            R² {:.5}  RMS {:.3e} N·m\n",
            1e3 * self.linear.param("b_nms_per_rad"),
            self.linear.r2,
            self.linear.rmse_nm
        ));
        s.push_str(&format!(
            "  Coulomb + viscous:         τc = {:.4} mN·m, b = {:.4} mN·m·s/rad   R² {:.5}  RMS {:.3e} N·m\n",
            1e3 * self.coulomb_viscous.param("coulomb_nm"),
            1e3 * self.coulomb_viscous.param("b_nms_per_rad"),
            self.coulomb_viscous.r2,
            self.coulomb_viscous.rmse_nm
        ));
        s.push_str(&format!(
            "  power law τ = c·ω^n:        c = {:.4} mN·m·(s/rad)^n, n = {:.4}   R² {:.5}  RMS {:.3e} N·m\n",
            1e3 * self.power_law.param("c_nm_per_rad_s_pow_n"),
            self.power_law.param("n"),
            self.power_law.r2,
            self.power_law.rmse_nm
        ));
        s
    }

    /// Torque against speed: the steady samples, the step means and the three fits.
    pub fn figure(&self) -> Figure {
        let stride = (self.samples.len() / 2000).max(1);
        let pts: Vec<(f64, f64)> = self.samples.iter().step_by(stride).copied().collect();
        let (lo, hi) = self
            .samples
            .iter()
            .fold((0.0f64, 0.0f64), |(a, b), p| (a.min(p.0), b.max(p.0)));
        let curve = |f: &dyn Fn(f64) -> f64| -> Vec<(f64, f64)> {
            (0..=200)
                .map(|i| lo + (hi - lo) * i as f64 / 200.0)
                .map(|w| (w, f(w)))
                .collect()
        };
        let b = self.linear.param("b_nms_per_rad");
        let (tc, bv) = (
            self.coulomb_viscous.param("coulomb_nm"),
            self.coulomb_viscous.param("b_nms_per_rad"),
        );
        let (c, n) = (
            self.power_law.param("c_nm_per_rad_s_pow_n"),
            self.power_law.param("n"),
        );
        let series = vec![
            Curve {
                name: "steady samples".into(),
                points: pts,
                style: Style::Markers,
                color: 7,
            },
            Curve {
                name: format!("linear B = {:.3} mN·m·s/rad", 1e3 * b),
                points: curve(&|w| b * w),
                style: Style::Line,
                color: 0,
            },
            Curve {
                name: format!("Coulomb + viscous (R² {:.4})", self.coulomb_viscous.r2),
                points: curve(&|w| tc * w.signum() + bv * w),
                style: Style::Dashed,
                color: 1,
            },
            Curve {
                name: format!("power law n = {:.3} (R² {:.4})", n, self.power_law.r2),
                points: curve(&|w| c * w.abs().powf(n) * w.signum()),
                style: Style::Dashed,
                color: 2,
            },
            Curve {
                name: "step means".into(),
                points: self
                    .steps
                    .iter()
                    .map(|s| (s.omega_mean_rad_s, s.tau_mean_nm))
                    .collect(),
                style: Style::Markers,
                color: 4,
            },
        ];
        Figure {
            width_px: 900,
            panel_height_px: 560,
            panels: vec![Panel {
                title: format!("Damper torque against speed — joint '{}'", self.joint),
                x_label: "damper speed ω [rad/s]".into(),
                y_label: "torque τ [N·m]".into(),
                log_x: false,
                log_y: false,
                series,
            }],
        }
    }
}
