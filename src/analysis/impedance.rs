//! Output impedance measured in simulation: the joint is back-driven by a speed source and
//! the torque the actuator puts on it is recorded.
//!
//! * Frequency mode: ω2(t) = A·sin(2πft). After a settling time the actuator torque τ and
//!   ω2 are each fitted by least squares with `a·cos(2πft) + b·sin(2πft) + c` over about a
//!   whole number of periods (exact for a sinusoidal steady state whatever the window, unlike
//!   a single-bin DFT), giving phasors T and W; `Z(j2πf) = −T/W` is the torque the
//!   environment must supply per unit speed. The minus sign is because the actuator's
//!   torque on the joint opposes the motion that the environment imposes.
//! * Speed mode: constant ω2 = w; `Z = −τ̄/w` with τ̄ the steady mean (the thesis's figures
//!   8–9, where friction shows as τc/w).
//!
//! The motor is shorted (Vin = 0) unless the scenario's own command (its profile or its
//! `[controller]`) is asked for.

use crate::actuator::ActuatorKind;
use crate::scenario::{Backdrive, Scenario};
use crate::signal::profile::{Profile, ProfileFile};
use crate::sim::runner::{Period, PeriodCommand, RunError, Sim};
use nalgebra::Complex;
use std::f64::consts::TAU;

/// What to measure.
#[derive(Debug, Clone, PartialEq)]
pub struct ImpedanceSetup {
    /// Index of the joint in `scenario.joints`.
    pub joint: usize,
    /// The actuator kinds to measure.
    pub actuators: Vec<ActuatorKind>,
    /// Back-driving speed amplitude (frequency mode) or the speeds (speed mode), rad/s.
    pub amplitude_rad_s: f64,
    /// Short the motor (Vin = 0) instead of running the scenario's command.
    pub shorted: bool,
}

/// Why a measurement cannot be made.
#[derive(Debug, thiserror::Error)]
pub enum ImpedanceError {
    /// A bad request, said before anything runs.
    #[error("{0}")]
    Invalid(String),
    /// A run failed.
    #[error(transparent)]
    Run(#[from] RunError),
}

/// Fewest integration steps per period of the back-driving sine.
pub const MIN_STEPS_PER_PERIOD: f64 = 20.0;

/// `n` frequencies spaced logarithmically from `fmin` to `fmax` (Hz), checked against the
/// step: each period must span at least [`MIN_STEPS_PER_PERIOD`] steps.
pub fn frequencies(fmin: f64, fmax: f64, n: usize, dt_s: f64) -> Result<Vec<f64>, ImpedanceError> {
    if !(fmin.is_finite() && fmin > 0.0) {
        return Err(ImpedanceError::Invalid(format!(
            "--fmin: {fmin} Hz must be a positive frequency"
        )));
    }
    if !(fmax.is_finite() && fmax > fmin) {
        return Err(ImpedanceError::Invalid(format!(
            "--fmax: {fmax} Hz must be above --fmin = {fmin} Hz"
        )));
    }
    if n < 2 {
        return Err(ImpedanceError::Invalid("--points: at least 2".into()));
    }
    if fmax * dt_s * MIN_STEPS_PER_PERIOD > 1.0 {
        return Err(ImpedanceError::Invalid(format!(
            "--fmax: {fmax} Hz cannot be resolved at integration.dt_s = {dt_s} s (it needs at least {MIN_STEPS_PER_PERIOD} steps per period: fmax ≤ {:.4} Hz, or a smaller dt_s)",
            1.0 / (dt_s * MIN_STEPS_PER_PERIOD)
        )));
    }
    // The lowest frequency makes the longest run: refused before any point runs, not
    // after the others (which may take minutes) have.
    let longest_s = window_s(fmin).1 + dt_s;
    let max_steps = crate::scenario::bounds::max_steps();
    if longest_s.is_nan() || longest_s / dt_s > max_steps as f64 {
        return Err(ImpedanceError::Invalid(format!(
            "--fmin: {fmin:e} Hz needs a measurement of {longest_s:.4e} s, over the bound of {max_steps:e} steps of integration.dt_s = {dt_s} s (raise --fmin)"
        )));
    }
    let (l0, l1) = (fmin.ln(), fmax.ln());
    Ok((0..n)
        .map(|k| (l0 + (l1 - l0) * k as f64 / (n - 1) as f64).exp())
        .collect())
}

/// The scenario with `kind` on the measured joint, the motor shorted if asked, and the
/// joint back-driven by `speed`.
fn variant(
    scn: &Scenario,
    setup: &ImpedanceSetup,
    kind: ActuatorKind,
    speed: ProfileFile,
    duration_s: f64,
) -> Result<Scenario, ImpedanceError> {
    // The run's length follows from the lowest frequency or speed asked for, not from the
    // scenario: bounded here as a scenario's own is when it is resolved.
    crate::scenario::bounds::check_run_size(&scn.source, duration_s, scn.dt_s, scn.substeps)
        .map_err(|e| {
            ImpedanceError::Invalid(format!(
                "--fmin: a measurement of {duration_s:.4e} s: {}",
                e.reason
            ))
        })?;
    let mut v = scn.clone();
    v.duration_s = duration_s;
    let js = &mut v.joints[setup.joint];
    js.actuator = js.spec.model(kind).map_err(|e| {
        ImpedanceError::Invalid(format!(
            "--actuators {}: joint '{}': {e}",
            kind.name(),
            js.name
        ))
    })?;
    if setup.shorted {
        js.command = Profile::zero();
    }
    js.backdrive = Backdrive::Speed {
        profile: Profile::new(speed)
            .map_err(|(k, why)| ImpedanceError::Invalid(format!("{k}: {why}")))?,
        servo_nms_per_rad: match js.backdrive {
            Backdrive::Speed {
                servo_nms_per_rad, ..
            } => servo_nms_per_rad,
            _ => 1e4,
        },
    };
    if setup.shorted {
        // Shorted means 0 V, whatever a `[controller]` would command.
        v.controller = None;
    }
    Ok(v)
}

/// Runs `scn` and calls `f(t, τ_actuator, ω2)` for the measured joint after every step.
fn run_with(
    scn: &Scenario,
    joint: usize,
    mut f: impl FnMut(f64, f64, f64),
) -> Result<(), RunError> {
    let mut sim = Sim::new(scn)?;
    for k in 1..=scn.n_steps() {
        crate::util::interrupt::check().map_err(|e| RunError::Sink(Box::new(e)))?;
        // A `[controller]` (under the scenario's own command) runs once per step, as in
        // `svasim run`: the same control period.
        sim.period(
            scn,
            Period::Step(k),
            PeriodCommand::Scenario,
            &mut |_, _| Ok(()),
        )?;
        let smp = sim.sample(scn, joint);
        f(sim.t_s, smp.tau_nm, smp.omega2_rad_s);
    }
    Ok(())
}

/// When the fit of a measurement at `f_hz` starts and ends, s: after settling past the
/// actuator's slowest time constant (0.14 s for an SEA with k = 0.5 on the thesis drive:
/// 2 s leaves e^-14 of the transient), about half a second, never less than a whole period.
fn window_s(f_hz: f64) -> (f64, f64) {
    let period = 1.0 / f_hz;
    let settle_periods = (2.0 / period).ceil().max(1.0);
    let measure_periods = (0.5 / period).ceil().max(1.0);
    let t0 = settle_periods * period;
    (t0, t0 + measure_periods * period)
}

/// Z(j2πf) of `kind` on the joint, measured by back-driving with a sine.
pub fn measure_frequency(
    scn: &Scenario,
    setup: &ImpedanceSetup,
    kind: ActuatorKind,
    f_hz: f64,
) -> Result<Complex<f64>, ImpedanceError> {
    let (t0, t1) = window_s(f_hz);
    let speed = ProfileFile::Sine {
        amplitude: setup.amplitude_rad_s,
        frequency_hz: f_hz,
        offset: 0.0,
        phase_deg: 0.0,
    };
    let v = variant(scn, setup, kind, speed, t1 + scn.dt_s)?;
    let w = TAU * f_hz;
    let mut fit = SineFit::default();
    run_with(&v, setup.joint, |t, tau, omega2| {
        if t > t0 - 0.5 * v.dt_s && t < t1 - 0.5 * v.dt_s {
            fit.add(w * t, tau, omega2);
        }
    })?;
    let (tq, sp) = fit.phasors();
    Ok(-tq / sp)
}

/// Least-squares fit of two signals by `a·cos φ + b·sin φ + c`, accumulated sample by sample.
#[derive(Debug, Default)]
struct SineFit {
    /// Normal matrix of the basis (cos, sin, 1), upper triangle.
    m: [[f64; 3]; 3],
    /// Basis times each signal.
    rhs: [[f64; 3]; 2],
}

impl SineFit {
    fn add(&mut self, phase: f64, x: f64, y: f64) {
        let basis = [phase.cos(), phase.sin(), 1.0];
        for r in 0..3 {
            for c in 0..3 {
                self.m[r][c] += basis[r] * basis[c];
            }
            self.rhs[0][r] += basis[r] * x;
            self.rhs[1][r] += basis[r] * y;
        }
    }

    /// The phasors X with x(t) ≈ Re(X·e^{jφ}) of both signals.
    fn phasors(&self) -> (Complex<f64>, Complex<f64>) {
        let m = nalgebra::Matrix3::from_fn(|r, c| self.m[r][c]);
        let lu = m.lu();
        let ph = |rhs: [f64; 3]| {
            let sol = lu
                .solve(&nalgebra::Vector3::from(rhs))
                .unwrap_or_else(nalgebra::Vector3::zeros);
            // a·cos φ + b·sin φ = Re((a − j·b)·e^{jφ}).
            Complex::new(sol[0], -sol[1])
        };
        (ph(self.rhs[0]), ph(self.rhs[1]))
    }
}

/// Z at constant back-driving speed `w` (rad/s): −(mean actuator torque)/(mean ω2), with
/// the speed the joint really had (the servo follows w to within its torque over its
/// damping).
pub fn measure_speed(
    scn: &Scenario,
    setup: &ImpedanceSetup,
    kind: ActuatorKind,
    w: f64,
) -> Result<f64, ImpedanceError> {
    let (settle, window) = (1.0, 0.5);
    let v = variant(
        scn,
        setup,
        kind,
        ProfileFile::Constant { value: w },
        settle + window,
    )?;
    let (mut tau_sum, mut w_sum) = (0.0, 0.0);
    run_with(&v, setup.joint, |t, tau, omega2| {
        if t > settle {
            tau_sum += tau;
            w_sum += omega2;
        }
    })?;
    Ok(-tau_sum / w_sum)
}
