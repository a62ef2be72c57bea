//! `method = "dopri5"`: the robot and its SVA rotors as one ODE, integrated by the explicit
//! Dormand–Prince 5(4) pair (Dormand & Prince 1980, "A family of embedded Runge–Kutta
//! formulae", *J. Comput. Appl. Math.* 6; Hairer, Nørsett & Wanner, *Solving ODEs I*,
//! §II.5, Table 5.2).
//!
//! Why a second method beside the extrapolated default. Extrapolation of the coupled
//! first-order substep needs 1 + 2 + … + K substeps for order K (15 at order 5), and that
//! count, not the cost of one evaluation, is what a step costs. Dormand–Prince reaches
//! order 5 with six evaluations of the right-hand side a step (seven stages, the last one
//! the next step's first), each one ABA and the rotors' two-line equations. What it gives
//! up is stiffness: it is explicit, stable only while every eigenvalue λ of the linearised
//! motion has λ·h inside its stability region, and accurate on a fast transient only well
//! inside it. The run checks at its start that every mode is resolved (|λ|·h ≤
//! [`MAX_STIFFNESS`] over the eigenvalues of the Jacobian at the initial state) and refuses
//! otherwise, naming the step that would pass, so it is never silently unstable: the
//! thesis's stiff bench case (Jl = 1e-6 kg·m², B1 = 0.05 N·m·s/rad, |λ|·h ≈ 111 at 2 ms)
//! needs the default method, whose backward-Euler base is L-stable. chain7_sva and
//! thesis_step have |λ|·h of about 0.1 at 1 ms; arm4_sva, 2.9.
//!
//! The mass matrix, and with it λ, change with the pose, so the run watches the stiffness
//! at every step too: a screen free from the step's stages ([`Dopri5::stiffness`], Hairer
//! & Wanner's) calls, where it reads above [`MAX_STIFFNESS`], for an estimate of the
//! dominant eigenvalue by Arnoldi's method in [`KRYLOV_DIM`] dimensions
//! ([`Dopri5::dominant_rate`], 13 evaluations, no allocation); a step that estimate finds
//! too stiff is taken again from its start by the default method, as are the next steps
//! for a while (see [`crate::sim::stepping`]).
//!
//! The state is y = (q, q̇, then θ1 and ω1 of each SVA); the equations are the engine's
//! `M(q)·q̈ = τ − C(q, q̇)` with τ = B1·(ω1 − ω2) − b·ω2 per SVA joint (eq. 9 and the
//! joint's viscous damping), (g·KT/R)·Vin − b·ω2 on an ideal source, −b·ω2 on a passive
//! joint, and eq. 7 on each rotor, `Jd·ω1' = (g·KT/R)·Vin − (Beff + bv)·ω1 − B1·(ω1 − ω2)`
//! (the current quasi-static, as without inductance). The voltages are the command at each
//! stage's time, after the supply limit.
//!
//! End stops are not in the ODE: the method steps while every robot joint with limits is
//! clear of its stops, notes a stage that crosses into a stop's contact band (so that the
//! stepper locates the contact), and while a joint is at a stop the stepper takes the
//! steps by the default method instead (see [`crate::sim::stepping`]).
//!
//! What it does not model, and so refuses with a one-line error naming the reason: a
//! patient or contact, faults, a backdrive, dry friction, an inductance, a current limit,
//! a gearbox efficiency below 1, stiff and SEA actuators, the rapier engine, and stops on
//! a joint past the 64th (the stepper watches 64). Each of those is a discontinuity or a
//! stiff term that the default method treats exactly.
//!
//! The error estimate of every step is the embedded fourth-order solution's difference,
//! `h·|Σ eᵢ·kᵢ|` over the joint angles (rad): the local error of the fourth-order
//! companion, an upper bound in practice for the fifth-order solution that is propagated.

use crate::actuator::ideal::IdealParams;
use crate::actuator::motor::{MotorGearbox, Terminals};
use crate::actuator::{ActuatorModel, ActuatorState};
use crate::physics::{EngineKind, STOP_CONTACT_BAND};
use crate::scenario::{Backdrive, Scenario};
use crate::sim::state::{RunError, SimState};
use nalgebra::DMatrix;

/// Largest |λ|·h accepted at the run's start over the eigenvalues λ of the linearised
/// motion. Not the stability bound (the region ends near −3.3 on the negative real axis),
/// where a fast transient is damped but wrong — at |λ|·h = 2.5 a step multiplies the mode
/// by 0.24 for the true 0.08, and the bench's τ is 13 % off over its first steps — but a
/// resolution bound: a step multiplies every mode within 6e-6 of e^{λh} at |λ|·h = 0.5
/// (the difference grows as |λh|⁶, the pair's sixth stability coefficient being 1/600
/// against the exponential's 1/720: 8e-8 at 0.25), so even the fastest transient is
/// followed (`the_step_check_follows_the_stability_function`).
pub const MAX_STIFFNESS: f64 = 0.5;

/// How much more than the exact factor e^{λh} (or than 1, for a decaying mode) a step may
/// amplify a mode: Dormand–Prince is not stable on the imaginary axis — |R(i·y)| − 1 grows
/// as y⁶ (1.4e-6 at y = 1) — so an undamped mode must be resolved finely (|λ|·h below
/// about 0.3) for its spurious growth to stay below this per step.
const MAX_GROWTH: f64 = 1e-9;

/// The Krylov space's dimension in [`Dopri5::dominant_rate`]: as many evaluations, and one
/// more (13 in all, about two steps' work).
pub const KRYLOV_DIM: usize = 12;

/// Bound on the Schur iterations of the stiffness check: a few per eigenvalue converge a
/// well-posed matrix; without a bound nalgebra iterates for ever on one it cannot reduce.
const SCHUR_ITERATIONS: usize = 10_000;

/// The stability function R(z) = 1 + z·bᵀ·(I − z·A)⁻¹·1 of the pair, by its stages on
/// y' = λ·y with z = λ·h: the factor by which a step multiplies that mode.
pub fn stability(z: nalgebra::Complex<f64>) -> nalgebra::Complex<f64> {
    let mut y = [nalgebra::Complex::new(0.0, 0.0); 7];
    for s in 0..7 {
        y[s] = nalgebra::Complex::new(1.0, 0.0);
        for j in 0..s {
            y[s] += z * A[s][j] * y[j];
        }
    }
    // The seventh stage is taken at the solution.
    y[6]
}

/// Whether a step multiplies the mode of eigenvalue λ (z = λ·h) as the method may:
/// resolved (|z| ≤ [`MAX_STIFFNESS`]) and not grown more than the exact solution does.
pub fn admits(z: nalgebra::Complex<f64>) -> bool {
    z.norm() <= MAX_STIFFNESS && stability(z).norm() <= z.exp().norm().max(1.0) * (1.0 + MAX_GROWTH)
}

/// Nodes c of the Dormand–Prince pair.
const C: [f64; 7] = [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0];

/// Coefficients a of the Dormand–Prince pair, row i the weights of stages 0..i; the last
/// row is the fifth-order solution's weights b (the pair is "first same as last").
const A: [[f64; 6]; 7] = [
    [0.0; 6],
    [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [
        19372.0 / 6561.0,
        -25360.0 / 2187.0,
        64448.0 / 6561.0,
        -212.0 / 729.0,
        0.0,
        0.0,
    ],
    [
        9017.0 / 3168.0,
        -355.0 / 33.0,
        46732.0 / 5247.0,
        49.0 / 176.0,
        -5103.0 / 18656.0,
        0.0,
    ],
    [
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
    ],
];

/// b − b̂: the fifth-order weights less the embedded fourth-order ones.
const E: [f64; 7] = [
    71.0 / 57600.0,
    0.0,
    -71.0 / 16695.0,
    71.0 / 1920.0,
    -17253.0 / 339200.0,
    22.0 / 525.0,
    -1.0 / 40.0,
];

/// `ys = y0 + h·Σⱼ A[s][j]·kⱼ` over the `S` = s stages done (`done`, each `ys.len()` long):
/// a fixed count of terms per component, which the compiler unrolls.
fn stage_sum<const S: usize>(ys: &mut [f64], y0: &[f64], done: &[f64], h: f64, s: usize) {
    let len = ys.len();
    let row: [f64; S] = std::array::from_fn(|j| A[s][j]);
    let ks: [&[f64]; S] = std::array::from_fn(|j| &done[j * len..(j + 1) * len]);
    for (i, (y, start)) in ys.iter_mut().zip(&y0[..len]).enumerate() {
        let mut sum = 0.0;
        for j in 0..S {
            sum += row[j] * ks[j][i];
        }
        *y = start + h * sum;
    }
}

/// The weights of y₇ − y₆ = h·Σⱼ wⱼ·kⱼ, the two last stage states' difference (b_j − a₆ⱼ):
/// the stiffness screen's denominator and the Arnoldi check's start vector.
const Y7_MINUS_Y6: [f64; 6] = {
    let mut w = [0.0; 6];
    let mut j = 0;
    while j < 6 {
        w[j] = A[6][j] - A[5][j];
        j += 1;
    }
    w
};

/// `h·‖k₇ − k₆‖₂ / ‖y₇ − y₆‖₂` over the whole state (see [`Dopri5::stiffness`]), from the
/// stage derivatives `k` (seven of `len`): y₇ − y₆ = h·Σⱼ (b_j − a₆ⱼ)·kⱼ. Zero when the two
/// states agree (a motion at rest).
// Seven stage slices read at one index: an iterator chain over them would only hide it.
#[allow(clippy::needless_range_loop)]
fn stiffness_estimate(k: &[f64], len: usize) -> f64 {
    let ks: [&[f64]; 7] = std::array::from_fn(|j| &k[j * len..(j + 1) * len]);
    let w = Y7_MINUS_Y6;
    let (mut num, mut den) = (0.0, 0.0);
    for i in 0..len {
        let dk = ks[6][i] - ks[5][i];
        let dy = w[0] * ks[0][i]
            + w[1] * ks[1][i]
            + w[2] * ks[2][i]
            + w[3] * ks[3][i]
            + w[4] * ks[4][i]
            + w[5] * ks[5][i];
        num += dk * dk;
        den += dy * dy;
    }
    // h·‖Δk‖ / (h·‖Σⱼ…‖): the step cancels; Δk ≈ J·Δy = h·J·Σⱼ… makes it |λ|·h.
    if den > 0.0 {
        (num / den).sqrt()
    } else {
        0.0
    }
}

/// What drives one joint in the ODE.
#[derive(Debug, Clone, Copy)]
enum Drive {
    Passive,
    Ideal(IdealParams),
    Sva {
        /// Index in y of θ1 (ω1 follows).
        at: usize,
        jd_kgm2: f64,
        /// Beff + bv, N·m·s/rad.
        rotor_damping_nms_per_rad: f64,
        /// g·KT/R, N·m/V.
        kv_nm_per_v: f64,
        b1_nms_per_rad: f64,
        /// The drive, for the quasi-static current.
        drive: MotorGearbox,
    },
}

/// The method's model and working memory: sized when the run starts, reused every step.
#[derive(Debug)]
pub struct Dopri5 {
    drives: Vec<Drive>,
    damping: Vec<f64>,
    n: usize,
    /// The seven stage derivatives, each `len` long, one after the other: one buffer, so
    /// that a stage's sum over the earlier ones runs over contiguous memory.
    k: Vec<f64>,
    y0: Vec<f64>,
    ys: Vec<f64>,
    tau: Vec<f64>,
    volts: Vec<f64>,
    /// The last step's end: its time, state and voltages, whose derivative is in `k[6]`.
    fsal: Option<f64>,
    fsal_y: Vec<f64>,
    fsal_volts: Vec<f64>,
    /// Per robot DoF, its stops widened by the contact band (`None`: no limits).
    bands: Vec<Option<[f64; 2]>>,
    /// Whether any entry of `bands` is `Some`.
    any_stops: bool,
    /// The DoFs a stage of a step since the last [`Dopri5::take_penetrations`] put past
    /// their band (bit i: DoF i).
    penetrated: u64,
    /// The last step's stiffness estimate, |λ|·h (see [`Dopri5::stiffness`]).
    stiffness: f64,
    /// Arnoldi's basis (`KRYLOV_DIM + 1` vectors one after the other), the new vector,
    /// the perturbed state, f at the state and the state (see [`Dopri5::dominant_rate`]).
    krylov: [Vec<f64>; 5],
}

/// Why `scn` cannot run under this method, if it cannot (before the stiffness check).
fn unsupported(scn: &Scenario, sim: &SimState) -> Option<String> {
    if scn.engine != EngineKind::Articulated {
        return Some("\"dopri5\" runs on the articulated engine only".into());
    }
    if scn.patient.is_some() {
        return Some(
            "\"dopri5\" does not model a patient (cuffs, behaviours): use \"extrapolated\"".into(),
        );
    }
    if scn.contact.is_some() {
        return Some("\"dopri5\" does not model contact: use \"extrapolated\"".into());
    }
    if !scn.faults.is_empty() {
        return Some("\"dopri5\" does not model faults: use \"extrapolated\"".into());
    }
    for (i, js) in scn.joints.iter().enumerate() {
        let name = &js.name;
        if !matches!(js.backdrive, Backdrive::None) {
            return Some(format!(
                "joint '{name}': \"dopri5\" does not model a backdrive"
            ));
        }
        if js.friction_nm != 0.0 {
            return Some(format!(
                "joint '{name}': \"dopri5\" does not model dry friction"
            ));
        }
        if i >= 64 && sim.physics.limits(i).is_some() {
            return Some(format!("joint '{name}': \"dopri5\" watches the end stops of the first 64 joints only: use \"extrapolated\""));
        }
        let why = match &js.actuator {
            ActuatorModel::None => None,
            ActuatorModel::Ideal(p) => p.drive.nonlinearity(),
            ActuatorModel::Sva(p) => p.nonlinearity(),
            ActuatorModel::Stiff(_) => Some("a stiff actuator"),
            ActuatorModel::Sea(_) => Some("an SEA"),
        };
        if let Some(why) = why {
            return Some(format!(
                "joint '{name}': \"dopri5\" does not model {why}: use \"extrapolated\""
            ));
        }
    }
    None
}

impl Dopri5 {
    /// The method for `sim` under `scn`, or why it cannot run it: an unsupported feature,
    /// or a linearised motion too stiff for the step (|λ|·h above [`MAX_STIFFNESS`] at the
    /// initial state; the reason gives λ and the largest step that would pass).
    pub fn new(sim: &SimState, scn: &Scenario) -> Result<Self, RunError> {
        let refuse = |reason: String| RunError::Method {
            scenario: scn.source.display().to_string(),
            reason,
        };
        if let Some(why) = unsupported(scn, sim) {
            return Err(refuse(why));
        }
        let n = sim.physics.ndofs();
        let mut len = 2 * n;
        let drives: Vec<Drive> = scn
            .joints
            .iter()
            .map(|js| match &js.actuator {
                ActuatorModel::Ideal(p) => Drive::Ideal(*p),
                ActuatorModel::Sva(p) => {
                    let at = len;
                    len += 2;
                    let d = &p.drive;
                    Drive::Sva {
                        at,
                        jd_kgm2: d.jd_kgm2(),
                        rotor_damping_nms_per_rad: d.beff_nms_per_rad()
                            + p.friction.viscous_nms_per_rad,
                        kv_nm_per_v: d.torque_per_volt_nm_per_v(),
                        b1_nms_per_rad: p.b1_nms_per_rad,
                        drive: *d,
                    }
                }
                _ => Drive::Passive,
            })
            .collect();
        let v = || vec![0.0; len];
        let mut m = Dopri5 {
            drives,
            damping: scn.joints.iter().map(|j| j.damping_nms_per_rad).collect(),
            n,
            k: vec![0.0; 7 * len],
            y0: v(),
            ys: v(),
            tau: vec![0.0; n],
            volts: vec![0.0; scn.joints.len()],
            fsal: None,
            fsal_y: v(),
            fsal_volts: vec![0.0; scn.joints.len()],
            stiffness: 0.0,
            krylov: [vec![0.0; (KRYLOV_DIM + 1) * len], v(), v(), v(), v()],
            bands: (0..n)
                .map(|i| {
                    sim.physics
                        .limits(i)
                        .map(|[lo, hi]| [lo - STOP_CONTACT_BAND, hi + STOP_CONTACT_BAND])
                })
                .collect(),
            penetrated: 0,
            any_stops: (0..n).any(|i| sim.physics.limits(i).is_some()),
        };
        let h = scn.dt_s / f64::from(scn.substeps);
        let eigenvalues = m.eigenvalues(sim).map_err(refuse)?;
        let passes = |h: f64| eigenvalues.iter().all(|l| admits(l * h));
        if !passes(h) {
            let worst = eigenvalues
                .iter()
                .copied()
                .find(|l| !admits(l * h))
                .unwrap_or_default();
            let mut below = h;
            while !passes(below) && below > h * 1e-9 {
                below *= 0.9;
            }
            let instead = if passes(below) {
                format!("a step of {below:.2e} s would pass, or use \"extrapolated\"")
            } else {
                format!(
                    "no step down to {:.0e} s passes: use \"extrapolated\"",
                    h * 1e-9
                )
            };
            let z = worst.norm() * h;
            let z = if z < 1e4 {
                format!("{z:.3}")
            } else {
                format!("{z:.3e}")
            };
            return Err(refuse(format!(
                "\"dopri5\" is explicit and this motion is too stiff for its step: the linearised motion has an eigenvalue λ = {:.3e}{:+.3e}i 1/s, so |λ|·h = {z} at h = {h:e} s (at most {MAX_STIFFNESS}, and no growth beyond e^(λh)); {instead}, which is L-stable",
                worst.re,
                worst.im,
            )));
        }
        Ok(m)
    }

    /// The eigenvalues of ∂f/∂y at the initial state, 1/s, with ∂f/∂y by central
    /// differences (2·len evaluations, once per run); or why there are none: a Jacobian
    /// that is not finite, or a Schur iteration that does not converge (bounded, so that
    /// no parameter, however extreme, makes the check run forever).
    fn eigenvalues(&mut self, sim: &SimState) -> Result<Vec<nalgebra::Complex<f64>>, String> {
        let len = self.y0.len();
        let mut y = vec![0.0; len];
        self.gather(sim, &mut y);
        // The right-hand side is affine in the voltages: any command gives the same ∂f/∂y.
        self.volts.fill(0.0);
        let mut jac = DMatrix::zeros(len, len);
        let (mut fp, mut fm) = (vec![0.0; len], vec![0.0; len]);
        for c in 0..len {
            let eps = 1e-7 * y[c].abs().max(1.0);
            let y0 = y[c];
            y[c] = y0 + eps;
            self.rhs(sim, &y, &mut fp);
            y[c] = y0 - eps;
            self.rhs(sim, &y, &mut fm);
            y[c] = y0;
            for r in 0..len {
                jac[(r, c)] = (fp[r] - fm[r]) / (2.0 * eps);
            }
        }
        if let Some(((r, c), v)) = jac
            .iter()
            .enumerate()
            .map(|(k, v)| ((k % len, k / len), v))
            .find(|(_, v)| !v.is_finite())
        {
            return Err(format!("\"dopri5\" cannot check the stiffness of this motion: the linearised motion at the initial state is not finite (∂f{r}/∂y{c} = {v}); use \"extrapolated\""));
        }
        match nalgebra::linalg::Schur::try_new(jac, f64::EPSILON, SCHUR_ITERATIONS) {
            Some(schur) => Ok(schur.complex_eigenvalues().iter().copied().collect()),
            None => Err(format!("\"dopri5\" cannot check the stiffness of this motion: the eigenvalues of its linearisation did not converge in {SCHUR_ITERATIONS} iterations; use \"extrapolated\"")),
        }
    }

    /// y from the run's state: the robot's q and q̇, then θ1 and ω1 of each SVA.
    fn gather(&self, sim: &SimState, y: &mut [f64]) {
        let n = self.n;
        for i in 0..n {
            y[i] = sim.physics.q(i);
            y[n + i] = sim.physics.qd(i);
        }
        for (d, a) in self.drives.iter().zip(&sim.actuators) {
            if let (Drive::Sva { at, .. }, ActuatorState::Rotor(r)) = (d, a) {
                y[*at] = r.theta1_rad;
                y[at + 1] = r.omega1_rad_s;
            }
        }
    }

    /// dy/dt at `y` with the voltages in `self.volts`.
    fn rhs(&mut self, sim: &SimState, y: &[f64], dy: &mut [f64]) {
        let n = self.n;
        let (q, qd) = (&y[..n], &y[n..2 * n]);
        for (j, d) in self.drives.iter().enumerate() {
            let w2 = qd[j];
            let drive = match *d {
                Drive::Passive => 0.0,
                Drive::Ideal(p) => p.torque_nm(self.volts[j]),
                Drive::Sva {
                    at,
                    jd_kgm2,
                    rotor_damping_nms_per_rad,
                    kv_nm_per_v,
                    b1_nms_per_rad,
                    ..
                } => {
                    let w1 = y[at + 1];
                    let series = b1_nms_per_rad * (w1 - w2);
                    dy[at] = w1;
                    dy[at + 1] =
                        (kv_nm_per_v * self.volts[j] - rotor_damping_nms_per_rad * w1 - series)
                            / jd_kgm2;
                    series
                }
            };
            self.tau[j] = drive - self.damping[j] * w2;
        }
        dy[..n].copy_from_slice(qd);
        let ok = sim
            .physics
            .robot_accelerations(q, qd, &self.tau, &mut dy[n..2 * n]);
        debug_assert!(ok, "checked at the start: articulated engine");
    }

    /// The saturated command of every joint at `t` into `self.volts`.
    fn command(&mut self, scn: &Scenario, t: f64, vin: &impl Fn(usize, f64) -> f64) {
        for (j, js) in scn.joints.iter().enumerate() {
            self.volts[j] = js.actuator.saturate(vin(j, t));
        }
    }

    /// One step of `h` from the run's state, which it then holds; returns the step's error
    /// estimate (rad) and the number of right-hand-side evaluations it took (6, or 7 when
    /// the last step's end could not be reused: a new command, or a state set between steps).
    pub fn step(
        &mut self,
        sim: &mut SimState,
        scn: &Scenario,
        h: f64,
        vin: &impl Fn(usize, f64) -> f64,
    ) -> Result<(f64, u64), RunError> {
        let t0 = sim.t_s;
        let len = self.y0.len();
        let mut y0 = std::mem::take(&mut self.y0);
        let mut ys = std::mem::take(&mut self.ys);
        let mut k = std::mem::take(&mut self.k);
        self.gather(sim, &mut y0);
        self.command(scn, t0, vin);
        let reuse = self.fsal == Some(t0) && self.fsal_y == y0 && self.fsal_volts == self.volts;
        let mut evaluations = 6;
        if reuse {
            k.copy_within(6 * len.., 0);
        } else {
            self.rhs(sim, &y0, &mut k[..len]);
            evaluations += 1;
        }
        for s in 1..7 {
            let (done, next) = k.split_at_mut(s * len);
            match s {
                1 => stage_sum::<1>(&mut ys, &y0, done, h, s),
                2 => stage_sum::<2>(&mut ys, &y0, done, h, s),
                3 => stage_sum::<3>(&mut ys, &y0, done, h, s),
                4 => stage_sum::<4>(&mut ys, &y0, done, h, s),
                5 => stage_sum::<5>(&mut ys, &y0, done, h, s),
                _ => stage_sum::<6>(&mut ys, &y0, done, h, s),
            }
            // The last two nodes are both the step's end: one command for them.
            if C[s] != C[s - 1] {
                self.command(scn, t0 + C[s] * h, vin);
            }
            if self.any_stops {
                self.watch_stops(&ys);
            }
            self.rhs(sim, &ys, &mut next[..len]);
        }
        // The seventh stage is at the fifth-order solution (its weights are b).
        let n = self.n;
        let ks: [&[f64]; 7] = std::array::from_fn(|j| &k[j * len..j * len + n]);
        let mut err: f64 = 0.0;
        for i in 0..n {
            let mut e = 0.0;
            for (w, kj) in E.iter().zip(&ks) {
                e += w * kj[i];
            }
            err = err.max((h * e).abs());
        }
        self.stiffness = stiffness_estimate(&k, len);
        self.fsal = Some(t0 + h);
        self.fsal_y.copy_from_slice(&ys);
        self.fsal_volts.copy_from_slice(&self.volts);
        self.scatter(sim, &ys);
        sim.t_s = t0 + h;
        self.y0 = y0;
        self.ys = ys;
        self.k = k;
        sim.check_finite(scn)?;
        Ok((err, evaluations))
    }

    /// The last step's screen for stiffness: `h·‖k₇ − k₆‖ / ‖y₇ − y₆‖`, the sixth and
    /// seventh stages being two states at the same time (Hairer & Wanner, *Solving ODEs
    /// II*, §IV.2, the stiffness detection of their DOPRI5 code), free from the step's
    /// stages. It is what the method sees of the motion's stiffness at every step, where
    /// the check of [`Dopri5::new`] sees the initial state only: a pose can make a joint's
    /// effective inertia small (a passive shoulder with the elbow stretched out) and a
    /// mode that was resolved at the start too fast for the step. Once a fast mode
    /// carries the stages' difference it reads that mode's |λ|·h, and a mode the step
    /// cannot follow comes to carry it by growing. It is a Rayleigh quotient of the
    /// Jacobian in a norm that mixes angles and speeds, so it also reads high where
    /// nothing is stiff — up to 0.64 on the passive double pendulum, whose |λ|·h is about
    /// 0.02, where the speeds' error passes through zero — which is why a high reading
    /// only calls for [`Dopri5::dominant_rate`].
    pub fn stiffness(&self) -> f64 {
        self.stiffness
    }

    /// The largest modulus of the eigenvalues of ∂f/∂y at `sim`'s state, 1/s, estimated
    /// by [`KRYLOV_DIM`] steps of Arnoldi's method on directional differences
    /// (`(f(y + ε·v) − f(y))/ε`, one evaluation each, and one for f(y)), started from the
    /// last step's `y₇ − y₆` (the direction the screen found fast): the largest Ritz
    /// value, an eigenvalue of the small Hessenberg matrix (Saad, *Numerical Methods for
    /// Large Eigenvalue Problems*, 2nd ed., §6.2). Exact up to the differences where the
    /// state has no more than [`KRYLOV_DIM`] components; on the 28 of chain7_sva the
    /// extreme eigenvalues are the first the Krylov space captures (tested against the
    /// Schur decomposition of [`Dopri5::largest_rate`]). No heap allocation: the basis is
    /// the method's own buffer and the Hessenberg matrix is on the stack.
    pub fn dominant_rate(&mut self, sim: &SimState) -> f64 {
        let len = self.y0.len();
        let m = KRYLOV_DIM;
        let [mut basis, mut w, mut yp, mut f0, mut y0] = std::mem::take(&mut self.krylov);
        self.gather(sim, &mut y0);
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
        {
            let v = &mut basis[..len];
            for (i, vi) in v.iter_mut().enumerate() {
                *vi = (0..6)
                    .map(|j| Y7_MINUS_Y6[j] * self.k[j * len + i])
                    .sum::<f64>();
            }
            let nv = dot(v, v).sqrt();
            let nv = if nv > 0.0 && nv.is_finite() { nv } else { 0.0 };
            // Plus a fixed vector with every component (a Weyl sequence in [-1, 1]):
            // the Krylov space of `y₇ − y₆` alone misses the modes it has no part in, as
            // a symmetric pose or a run at rest can make it.
            let scale = 1.0 / (len as f64).sqrt();
            for (i, vi) in v.iter_mut().enumerate() {
                let r = 2.0 * ((i as f64 + 1.0) * 0.618_033_988_749_895).fract() - 1.0;
                *vi = if nv > 0.0 { *vi / nv } else { 0.0 } + scale * r;
            }
            let nv = dot(v, v).sqrt();
            v.iter_mut().for_each(|a| *a /= nv);
        }
        let eps = 1e-7 * dot(&y0, &y0).sqrt().max(1.0);
        self.rhs(sim, &y0, &mut f0);
        let mut hess = nalgebra::SMatrix::<f64, KRYLOV_DIM, KRYLOV_DIM>::zeros();
        for j in 0..m.min(len) {
            for ((p, y), d) in yp.iter_mut().zip(&y0).zip(&basis[j * len..(j + 1) * len]) {
                *p = y + eps * d;
            }
            self.rhs(sim, &yp, &mut w);
            for (a, f) in w.iter_mut().zip(&f0) {
                *a = (*a - f) / eps;
            }
            // Modified Gram–Schmidt, twice: the basis stays orthonormal to round-off.
            for _ in 0..2 {
                for i in 0..=j {
                    let vi = &basis[i * len..(i + 1) * len];
                    let c = dot(vi, &w);
                    hess[(i, j)] += c;
                    for (a, b) in w.iter_mut().zip(vi) {
                        *a -= c * b;
                    }
                }
            }
            let nw = dot(&w, &w).sqrt();
            // Done, or the space is invariant (a NaN ends it too).
            if j + 1 == m.min(len) || nw.is_nan() || nw <= 1e-12 * hess[(j, j)].abs().max(1.0) {
                break;
            }
            hess[(j + 1, j)] = nw;
            for (d, a) in basis[(j + 1) * len..(j + 2) * len].iter_mut().zip(&w) {
                *d = a / nw;
            }
        }
        self.krylov = [basis, w, yp, f0, y0];
        // Rows and columns past the space's dimension are zero: their eigenvalues are 0.
        nalgebra::linalg::Schur::try_new(hess, f64::EPSILON, SCHUR_ITERATIONS).map_or(
            f64::INFINITY,
            |schur| {
                schur
                    .complex_eigenvalues()
                    .iter()
                    .map(|l| l.norm())
                    .fold(0.0, f64::max)
            },
        )
    }

    /// The largest modulus of the eigenvalues of ∂f/∂y at `sim`'s state, 1/s: the exact
    /// value (central differences and a Schur decomposition, allocating) that the check of
    /// [`Dopri5::new`] uses and [`Dopri5::dominant_rate`] estimates.
    pub fn largest_rate(&mut self, sim: &SimState) -> Result<f64, String> {
        Ok(self
            .eigenvalues(sim)?
            .iter()
            .map(|l| l.norm())
            .fold(0.0, f64::max))
    }

    /// Puts `sim` back at the start of the last step (time `t0`), whose state the method
    /// keeps: the joints and the rotors from y₀, the rotors' quasi-static currents from
    /// the command at `t0`. That is all a step changes in what the method models (it
    /// refuses dry friction, backdrives, patients and faults, the other states a run
    /// has), so no snapshot of the run's state is needed to take a step again.
    pub fn restore_start(
        &mut self,
        sim: &mut SimState,
        scn: &Scenario,
        t0: f64,
        vin: &impl Fn(usize, f64) -> f64,
    ) {
        self.command(scn, t0, vin);
        let y0 = std::mem::take(&mut self.y0);
        self.scatter(sim, &y0);
        self.y0 = y0;
        sim.t_s = t0;
        self.penetrated = 0;
    }

    /// Notes the DoFs that a stage state `y` puts past a stop's contact band: the step
    /// crossed into a stop, even if it ends clear of it, and is taken again in pieces (see
    /// [`crate::sim::stepping`]).
    fn watch_stops(&mut self, y: &[f64]) {
        for (i, band) in self.bands.iter().enumerate() {
            if let Some([lo, hi]) = band {
                if y[i] < *lo || y[i] > *hi {
                    self.penetrated |= 1 << i;
                }
            }
        }
    }

    /// The DoFs past a stop's contact band at a stage since the last call (bit i: DoF i).
    pub fn take_penetrations(&mut self) -> u64 {
        std::mem::take(&mut self.penetrated)
    }

    /// Puts y into the run's state; the current from the voltage at the step's end
    /// (quasi-static), the rotor's friction torque zero and its efficiency factor 1.
    fn scatter(&self, sim: &mut SimState, y: &[f64]) {
        let n = self.n;
        sim.physics.set_state(&y[..n], &y[n..2 * n]);
        for (j, (d, a)) in self.drives.iter().zip(sim.actuators.iter_mut()).enumerate() {
            if let (Drive::Sva { at, drive, .. }, ActuatorState::Rotor(r)) = (d, a) {
                r.theta1_rad = y[*at];
                r.omega1_rad_s = y[at + 1];
                r.current_a = drive.quasi_static_current_a(self.volts[j], r.omega1_rad_s);
                r.friction_nm = 0.0;
                r.efficiency_factor = 1.0;
                debug_assert_eq!(r.terminals, Terminals::Driven);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pair_meets_the_order_conditions() {
        // Row sums are the nodes; the fifth-order weights b meet the conditions of order
        // ≤ 5 (the bushy trees and three others), the embedded ones b̂ those of order ≤ 4.
        for (row, c) in A.iter().zip(C) {
            assert!((row.iter().sum::<f64>() - c).abs() < 1e-15);
        }
        let b: Vec<f64> = (0..7).map(|i| if i < 6 { A[6][i] } else { 0.0 }).collect();
        let bhat: Vec<f64> = (0..7).map(|i| b[i] - E[i]).collect();
        let dot = |w: &[f64], f: &dyn Fn(usize) -> f64| (0..7).map(|i| w[i] * f(i)).sum::<f64>();
        let a = |i: usize, j: usize| if j < 6 { A[i][j] } else { 0.0 };
        let ac = |i: usize, p: i32| (0..7).map(|j| a(i, j) * C[j].powi(p)).sum::<f64>();
        for p in 0..5 {
            let want = 1.0 / f64::from(p + 1);
            assert!((dot(&b, &|i| C[i].powi(p)) - want).abs() < 1e-14, "b·c^{p}");
            if p < 4 {
                assert!(
                    (dot(&bhat, &|i| C[i].powi(p)) - want).abs() < 1e-14,
                    "b̂·c^{p}"
                );
            }
        }
        let checks: [(&str, f64, f64); 3] = [
            ("b·A·c³", dot(&b, &|i| ac(i, 3)), 1.0 / 20.0),
            ("b·(c∘A·c²)", dot(&b, &|i| C[i] * ac(i, 2)), 1.0 / 15.0),
            (
                "b·A·A·c²",
                dot(&b, &|i| (0..7).map(|j| a(i, j) * ac(j, 2)).sum()),
                1.0 / 60.0,
            ),
        ];
        for (name, got, want) in checks {
            assert!((got - want).abs() < 1e-14, "{name}: {got} against {want}");
        }
        assert!(
            (dot(&bhat, &|i| ac(i, 2)) - 1.0 / 12.0).abs() < 1e-14,
            "b̂·A·c²"
        );
    }

    #[test]
    fn the_step_check_follows_the_stability_function() {
        use nalgebra::Complex;
        // The exact factor to fifth order at small z.
        let z = Complex::new(-0.1, 0.05);
        assert!((stability(z) - z.exp()).norm() < 1e-8);
        // Slow and resolved modes pass; the stiff bench case's damper mode (λ·h ≈ −100),
        // a mode past the resolution bound and an undamped mode at |λ|·h = 1
        // (|R| − 1 = 1.4e-6) do not.
        assert!(!admits(Complex::new(-0.6, 0.0)));
        assert!(admits(Complex::new(-0.07, 0.0)) && admits(Complex::new(0.0, 0.01)));
        assert!(!admits(Complex::new(-100.0, 0.0)));
        assert!(!admits(Complex::new(0.0, 1.0)));
        assert!((stability(Complex::new(0.0, 1.0)).norm() - 1.0 - 1.4e-6).abs() < 1e-7);
        // Every mode the check admits is multiplied within 6e-6 of the exact factor.
        for a in 0..=64 {
            let z = Complex::from_polar(
                MAX_STIFFNESS,
                std::f64::consts::FRAC_PI_2 + std::f64::consts::PI * f64::from(a) / 64.0,
            );
            assert!((stability(z) - z.exp()).norm() <= 6e-6, "{z}");
        }
        // On the negative real axis the region ends between −3.2 and −3.5 (about −3.3).
        assert!(stability(Complex::new(-3.2, 0.0)).norm() <= 1.0);
        assert!(stability(Complex::new(-3.5, 0.0)).norm() > 1.0);
    }
}
