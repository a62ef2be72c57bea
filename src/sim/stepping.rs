//! How one step is integrated, and what the run learns about its own accuracy.
//!
//! The base method is svasim's coupled substep ([`SimState::substep_with`]): the engine's
//! symplectic Euler on the multibodies (v += h·M̃⁻¹f, then q += h·v⁺; the same on the
//! articulated and the rapier engine, see [`crate::physics`]), the actuators' θ-method
//! folded into the engine's implicit joint damping, the explicit cuffs and the patient's
//! behaviours. It is first order in h for the arm, however accurate the actuator
//! part is on its own.
//!
//! Three methods are offered (`[integration] method` in a scenario):
//!
//! - [`Method::Euler`]: the base method once per substep. Order 1. Stable wherever the base
//!   is: the damper and the joint damping are implicit (unconditionally stable), the
//!   cuffs are explicit (stable to about 2 ms at soft-tissue stiffness).
//! - [`Method::Extrapolated`] (the default, order 5; see [`DEFAULT_ORDER`]): polynomial (Aitken–Neville)
//!   extrapolation of the base method over the harmonic sequence n = 1, 2, …, K substeps of
//!   the same interval H (Deuflhard 1985, *SIAM Review* 27; Hairer, Nørsett & Wanner,
//!   *Solving ODEs I*, §II.9). The base method's global error has an expansion
//!   e₁h + e₂h² + …, so level k of the tableau removes the h^k term: T_{j,k} =
//!   T_{j,k−1} + (T_{j,k−1} − T_{j−1,k−1}) / (n_j/n_{j−k} − 1), and T_{K,K} is of order K.
//!   Every continuous state (joint angles and speeds of the robot and the patient, θ1, ω1,
//!   the twist and the current of each actuator, the cuffs' stretch and wrench) goes
//!   through the same K runs and is extrapolated with the same weights, so an SVA's stiff
//!   damper is integrated at the same order as the arm. The base coupling is backward
//!   Euler (L-stable: a stiff damper mode is damped in every run, so the tableau does not
//!   amplify it — the linearly implicit Euler base of SEULEX). Cost: K(K+1)/2 base
//!   substeps per step (10 for K = 4). The error estimate |T_{K,K} − T_{K,K−1}| comes
//!   free with every step.
//! - [`Method::Adaptive`]: the same tableau, grown one row at a time until the estimate is
//!   below `tolerance_rad` (order and cost chosen per step, up to `max_order`); a step whose
//!   estimate is still too large at the top order is split in two halves (down to 1/1024
//!   of the step), each controlled again.
//!
//! Discrete states (stick or slip of a drive with static friction) are taken from the
//! finest run; at a stick–slip transition the expansion breaks down and the order drops
//! locally, which the error estimate shows. The patient's delay line keeps the step ends
//! only (the extrapolated states) and what a delay reads between them is interpolated
//! (see [`crate::patient::behaviour::PatientState`]), so a delayed feedback is a smooth
//! input that every run of a step sees alike.
//!
//! **Patient behaviour switches (event location).** The spasticity's reflex switches on
//! where the delayed angle crosses its threshold (and its damping term jumps there), a
//! reach saturates at its strength, a spasm's profile and a reach's have corners: no step
//! containing such an instant has an error expansion either, and an extrapolated step
//! whose runs see the switch in different substeps amplifies the difference with the order.
//! Those instants are known before the step from the delay line and the behaviours' clocks
//! ([`crate::patient::behaviour::next_switch`]), so a step containing one is taken in
//! pieces that end there, like a stop contact; and a delay reads the instant again d later
//! (a corner in the delayed feedback, then smoother at 2d …), so each piece end is kept as
//! a breakpoint whose echoes are located too, to four levels.
//!
//! **End stops (event location).** A joint that reaches its URDF limit stops dead: both
//! engines' stops are rigid, inelastic constraints. The impact is a jump in the joint speed,
//! so no step that contains it has an error expansion — and a stop that acts from the
//! substep after the crossing (rapier's limit on its own) resolves it late
//! (the constraint acts only once a substep starts past the limit: an overshoot of up to
//! v·h, driven back within one substep), so an explicit cuff on the stopped link sees a
//! stretch and a stretch rate that depend on the step. Each method therefore locates the
//! contact (Shampine & Thompson 2000, "Event location for ordinary differential
//! equations", *Comput. Math. Appl.* 39): a step in which a robot joint clear of its stops
//! ends past one (or started a substep past one) is discarded and taken again in pieces,
//! each a whole step of the method over a smooth stretch of the motion, the contact time
//! predicted from the joint's speed and its acceleration over the last piece; a piece
//! that overshoots is discarded and halved. The piece ending at the contact ends within
//! [`STOP_CONTACT_BAND`] of the stop, where the physics turns the limit on from the next
//! substep, so the impact falls on the first substep of the next piece, and the motion
//! from there (in contact, or leaving it) is smooth again. Each step's error estimate is
//! the sum of its pieces'; the discarded attempts' work is counted in `base_substeps`.
//! Under [`Method::Dopri5`], which has no stops in its ODE, the steps and pieces taken
//! while a robot joint with limits is not clear of its stops' bands are extrapolated at
//! [`DEFAULT_ORDER`] (`stop_steps` in the report), so the impact and the contact after it
//! are the default method's; a dopri5 step whose stages cross into a band counts as
//! reaching the stop. So are the steps where the motion has become too stiff for the
//! explicit step (`stiff_steps`): a dopri5 step whose stiffness screen reads high and
//! whose dominant eigenvalue the check then puts above [`MAX_STIFFNESS`] is taken again
//! from its start, and the next 32 (`STIFF_HOLD_STEPS`) are the default method's before
//! dopri5 is tried again (see [`crate::sim::dopri5`]).
//!
//! **Error estimate.** Extrapolated and adaptive runs estimate the local error of every
//! step from the tableau; Euler runs estimate it by step doubling on a sample of steps
//! (every `estimate_every_n_steps`-th: the step is also taken as two half steps from the
//! same state, and the local error of the full step is 2·|x_h − x_{h/2}|; the run goes on
//! from x_h, so its trajectory does not depend on the sampling). The norm is the largest
//! joint-angle difference (rad; m for a prismatic joint) over the robot and the patient.
//! The run's accumulated estimate is the sum of the local estimates (scaled up by the
//! sampling ratio for Euler runs): the global error if nothing amplified it — a
//! chaotic arm amplifies it, so treat it as a lower bound there. The summary warns when it
//! exceeds `warn_error_rad`.

use crate::physics::STOP_CONTACT_BAND;
pub use crate::scenario::integration::{
    Method, Stepping, DEFAULT_ORDER, MAX_ORDER, MIN_TOLERANCE_RAD,
};
use crate::scenario::Scenario;
use crate::sim::dopri5::{Dopri5, KRYLOV_DIM, MAX_STIFFNESS};
use crate::sim::state::{RunError, SimSnapshot, SimState};

/// Smallest fraction of a step the adaptive method splits down to.
const MIN_SPLIT: f64 = 1.0 / 1024.0;

/// What a run learned about its own accuracy.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct AccuracyReport {
    /// Steps (of `dt_s / substeps`) taken.
    pub steps: u64,
    /// Steps whose local error was estimated.
    pub estimated_steps: u64,
    /// Largest local error estimate of a step, rad.
    pub local_max_rad: f64,
    /// Sum of the local error estimates, rad.
    pub local_sum_rad: f64,
    /// Base substeps taken, including the estimates' and the tableau's.
    pub base_substeps: u64,
    /// Adaptive: steps split because the top order did not reach the tolerance.
    pub splits: u64,
    /// Adaptive: steps that hit the smallest split and were accepted above tolerance.
    pub unresolved: u64,
    /// Adaptive: accepted steps per order (index = order).
    pub order_counts: [u64; MAX_ORDER as usize + 1],
    /// End-stop contacts located: a joint stopped at the instant it reached its limit.
    pub stop_contacts: u64,
    /// `dopri5`: steps (and pieces of steps) taken by the extrapolated method at
    /// [`DEFAULT_ORDER`] because a robot joint was at one of its end stops, which the
    /// explicit method does not model.
    pub stop_steps: u64,
    /// The base substeps of those steps (counted in `base_substeps` too).
    pub stop_step_substeps: u64,
    /// `dopri5`: steps (and pieces) taken by the extrapolated method at [`DEFAULT_ORDER`]
    /// because the motion was too stiff for the explicit step: a step whose stiffness
    /// estimate exceeded [`MAX_STIFFNESS`], taken again, and those of the hold after it.
    pub stiff_steps: u64,
    /// The base substeps of those steps, the rejected explicit attempts' included
    /// (counted in `base_substeps` too).
    pub stiff_step_substeps: u64,
    /// `dopri5`: when the first step too stiff for the explicit method began, s.
    pub stiff_from_s: Option<f64>,
    /// `dopri5`: the checks of the dominant eigenvalue made during the run (each 13
    /// evaluations, counted in `base_substeps` and, when it found the step too stiff, in
    /// `stiff_step_substeps`).
    pub stiffness_checks: u64,
    /// Pieces of steps that ended where a patient behaviour switched (a reflex recruited,
    /// a reach saturated, a profile's corner, or a delay's echo of one): see
    /// [`crate::patient::behaviour::next_switch`].
    pub behaviour_switches: u64,
}

impl AccuracyReport {
    /// The run's accumulated error estimate, rad: the sum of local estimates, scaled to all
    /// steps when only a sample was estimated. `None` when nothing was estimated.
    pub fn accumulated_rad(&self) -> Option<f64> {
        (self.estimated_steps > 0)
            .then(|| self.local_sum_rad * self.steps as f64 / self.estimated_steps as f64)
    }

    /// Whether the accumulated estimate exceeds `warn_rad`, or an adaptive step could not
    /// be resolved.
    pub fn warns(&self, warn_rad: f64) -> bool {
        self.accumulated_rad().is_some_and(|e| e > warn_rad) || self.unresolved > 0
    }

    fn local(&mut self, err: f64) {
        self.estimated_steps += 1;
        self.local_max_rad = self.local_max_rad.max(err);
        self.local_sum_rad += err;
    }
}

/// The stepper's working memory: sized up front by [`Stepper::new`] (or, from
/// [`Default`], on first use), reused after.
#[derive(Default)]
pub struct Stepper {
    /// One start-of-step snapshot per split level of the adaptive method.
    starts: Vec<SimSnapshot>,
    prev: Vec<Vec<f64>>,
    cur: Vec<Vec<f64>>,
    x: Vec<f64>,
    /// The start of the piece being tried while an end-stop contact is located.
    piece_start: SimSnapshot,
    /// Robot joint speeds at the start of that piece, rad/s or m/s.
    speeds: Vec<f64>,
    /// Robot joint accelerations over the last accepted piece, rad/s² or m/s².
    accel: Vec<f64>,
    /// The explicit method's model and memory, under `method = "dopri5"`.
    dopri5: Option<Dopri5>,
    /// The robot DoFs with end stops (bit i: DoF i), under `method = "dopri5"`: while one
    /// of them is not clear of its stops' contact bands, steps are extrapolated.
    limited: u64,
    /// Set while the rest of a step whose contact could not be located in
    /// [`MAX_EVENT_TRIALS`] pieces is taken: under dopri5, by the default method.
    unlocated: bool,
    /// Under dopri5, the steps still to be taken by the default method after one too stiff
    /// for the explicit step.
    stiff_hold: u32,
    /// Under dopri5, the steps before the screen may call for another check of the
    /// dominant eigenvalue after one that passed.
    check_wait: u32,
    /// The report so far.
    pub report: AccuracyReport,
}

/// Most pieces (tried or taken) spent on one step's end-stop contacts before the rest of
/// the step is taken without location.
const MAX_EVENT_TRIALS: u32 = 64;

/// Under dopri5, how many steps after one too stiff for it are taken by the default method
/// before the explicit method is tried again: a pose that stiffens the motion lasts many
/// steps, and each try costs a rejected step and a check (19 evaluations, 4 % of the
/// hold's work).
const STIFF_HOLD_STEPS: u32 = 32;

/// Under dopri5, the steps after a check that passed before the screen may call for
/// another: where the screen reads high with nothing stiff, a check every step would
/// cost two steps' work each; one in 16 costs 14 % more at most, and a mode that
/// began to grow unseen in them grows by at most |R(z)|¹⁶ (a few hundred just past the
/// stability bound) from round-off before it is caught.
const CHECK_WAIT_STEPS: u32 = 16;

/// The robot DoFs with limits that are clear of both stops' contact bands (bit i: DoF i;
/// DoFs past 63 are not watched).
fn free_dofs(sim: &SimState) -> u64 {
    let mut free = 0;
    for i in 0..sim.physics.ndofs().min(64) {
        if let Some([lo, hi]) = sim.physics.limits(i) {
            let q = sim.physics.q(i);
            if q > lo + STOP_CONTACT_BAND && q < hi - STOP_CONTACT_BAND {
                free |= 1 << i;
            }
        }
    }
    free
}

/// Whether a DoF of `free` is now past a stop's contact band.
fn beyond(sim: &SimState, free: u64) -> bool {
    (0..sim.physics.ndofs().min(64)).any(|i| {
        free & (1 << i) != 0
            && sim.physics.limits(i).is_some_and(|[lo, hi]| {
                let q = sim.physics.q(i);
                q > hi + STOP_CONTACT_BAND || q < lo - STOP_CONTACT_BAND
            })
    })
}

/// The first τ > 0 with v·τ + a·τ²/2 = d (d > 0), infinite if there is none.
fn first_reach(d: f64, v: f64, a: f64) -> f64 {
    let disc = v * v + 2.0 * a * d;
    if disc < 0.0 {
        return f64::INFINITY;
    }
    // 2d / (v + √disc): the small root without cancellation.
    let den = v + disc.sqrt();
    if den > 0.0 {
        2.0 * d / den
    } else {
        f64::INFINITY
    }
}

/// Largest |a_i − b_i| over the first `n` entries (the joint angles).
fn angle_diff(a: &[f64], b: &[f64], n: usize) -> f64 {
    a[..n]
        .iter()
        .zip(&b[..n])
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

impl Stepper {
    /// A stepper for `sim` under `scn`'s method with its working memory sized up front:
    /// every start-of-step snapshot the method can use, the piece start of end-stop
    /// location, the tableau's rows, and the speeds and accelerations of the robot, so that
    /// no step allocates — neither the first nor one that locates a contact mid-run (the
    /// patient's delay line is sized for its window when the run is set up).
    ///
    /// Fails when the method cannot run the scenario (`dopri5`: an unsupported feature, or
    /// a motion too stiff for the step).
    pub fn new(sim: &SimState, scn: &Scenario) -> Result<Self, RunError> {
        let mut stepper = Stepper::default();
        let (levels, rows) = match scn.stepping.method {
            Method::Dopri5 => {
                stepper.dopri5 = Some(Dopri5::new(sim, scn)?);
                stepper.limited = (0..sim.physics.ndofs().min(64))
                    .filter(|&i| sim.physics.limits(i).is_some())
                    .fold(0, |m, i| m | 1 << i);
                // The extrapolated steps (at a stop, or where the motion is too stiff for
                // the explicit step) need the tableau's rows.
                (1, DEFAULT_ORDER as usize)
            }
            Method::Euler => (1, 1),
            Method::Extrapolated { order } => (1, order as usize),
            // A split level per halving down to MIN_SPLIT, and the unsplit step.
            Method::Adaptive { max_order, .. } => (
                (1.0 / MIN_SPLIT).log2().round() as usize + 1,
                max_order as usize,
            ),
        };
        stepper.snapshot_slot(levels - 1);
        for start in &mut stepper.starts {
            sim.save(start);
        }
        sim.save(&mut stepper.piece_start);
        sim.gather(&mut stepper.x);
        let len = stepper.x.len();
        stepper.prev = (0..rows).map(|_| Vec::with_capacity(len)).collect();
        stepper.cur = (0..rows).map(|_| Vec::with_capacity(len)).collect();
        let n = sim.physics.ndofs();
        stepper.speeds.reserve(n);
        stepper.accel.reserve(n);
        Ok(stepper)
    }

    /// Advances `sim` by `h` with `vin(j, t)` the terminal voltages, by `scn`'s method,
    /// stopping exactly at every end-stop contact of the robot within the step (see the
    /// module documentation).
    pub fn advance(
        &mut self,
        sim: &mut SimState,
        scn: &Scenario,
        h: f64,
        vin: &impl Fn(usize, f64) -> f64,
    ) -> Result<(), RunError> {
        let t_end = sim.t_s + h;
        sim.new_step();
        self.report.steps += 1;
        let free = free_dofs(sim);
        if sim.behaviour_switch(scn, t_end).is_some() {
            // A patient behaviour's torque has a corner or a jump inside the step: the
            // step is taken in pieces that end there (and at any stop contact).
            self.locate(sim, scn, t_end, vin)?;
        } else if free == 0 {
            let err = self.method_step(sim, scn, h, true, false, vin)?;
            self.record(err);
        } else {
            self.take_penetrations(sim);
            let before = self.report;
            let err = self.method_step(sim, scn, h, true, true, vin)?;
            if self.take_penetrations(sim) & free == 0 && !beyond(sim, free) {
                self.record(err);
            } else {
                // A free joint reached its stop inside the step: the step is taken again,
                // in pieces that end where the contact begins. The discarded attempt's
                // work is counted, its error estimate and tallies are not.
                self.discard(before);
                std::mem::swap(&mut self.piece_start, &mut self.starts[0]);
                sim.restore(&self.piece_start);
                self.locate(sim, scn, t_end, vin)?;
            }
        }
        sim.t_s = t_end;
        Ok(())
    }

    fn record(&mut self, err: Option<f64>) {
        if let Some(e) = err {
            self.report.local(e);
        }
    }

    /// Forgets what an attempt added to the report since `before`, except its cost.
    fn discard(&mut self, before: AccuracyReport) {
        let spent = self.report.base_substeps - before.base_substeps;
        let at_stops = self.report.stop_step_substeps - before.stop_step_substeps;
        let stiff = self.report.stiff_step_substeps - before.stiff_step_substeps;
        let (stiff_from_s, checks) = (self.report.stiff_from_s, self.report.stiffness_checks);
        self.report = before;
        self.report.base_substeps += spent;
        self.report.stop_step_substeps += at_stops;
        self.report.stiff_step_substeps += stiff;
        self.report.stiff_from_s = self.report.stiff_from_s.or(stiff_from_s);
        // A check's evaluations stay in `base_substeps`, so the check stays counted.
        self.report.stiffness_checks = checks;
    }

    /// One step of `h` by the method; with `keep_start`, `starts[0]` holds the state it
    /// started from afterwards. `sampled`: an Euler run estimates on its sampled steps.
    /// Returns the local error estimate, if the step was estimated.
    #[allow(clippy::too_many_arguments)]
    fn method_step(
        &mut self,
        sim: &mut SimState,
        scn: &Scenario,
        h: f64,
        sampled: bool,
        keep_start: bool,
        vin: &impl Fn(usize, f64) -> f64,
    ) -> Result<Option<f64>, RunError> {
        Ok(match scn.stepping.method {
            Method::Euler => {
                let every = scn.stepping.estimate_every_n_steps as u64;
                if sampled && every > 0 && self.report.steps % every == 1 % every {
                    Some(self.euler_with_estimate(sim, scn, h, vin)?)
                } else {
                    if keep_start {
                        self.snapshot_slot(0);
                        sim.save(&mut self.starts[0]);
                    }
                    sim.substep_with(scn, h, vin)?;
                    self.report.base_substeps += 1;
                    None
                }
            }
            Method::Extrapolated { order } => {
                Some(self.extrapolate(sim, scn, h, order, None, 0, vin)?.1)
            }
            Method::Adaptive {
                tolerance_rad,
                max_order,
            } => Some(self.adaptive(sim, scn, h, tolerance_rad, max_order, 0, vin)?),
            Method::Dopri5
                if self.unlocated || (self.limited != 0 && self.limited & !free_dofs(sim) != 0) =>
            {
                // A joint at its stop: a rigid, inelastic constraint the explicit method
                // does not model, and the default method does exactly (the engine's
                // impulses in every base substep), so that method takes the step.
                let (err, substeps) = self.default_step(sim, scn, h, vin)?;
                self.report.stop_steps += 1;
                self.report.stop_step_substeps += substeps;
                Some(err)
            }
            Method::Dopri5 if self.stiff_hold > 0 => {
                self.stiff_hold -= 1;
                Some(self.stiff_step(sim, scn, h, 0, vin)?)
            }
            Method::Dopri5 => {
                if keep_start {
                    sim.save(&mut self.starts[0]);
                }
                let t0 = sim.t_s;
                let dp = self
                    .dopri5
                    .as_mut()
                    .expect("Stepper::new builds the model for this method");
                let (err, mut evaluations) = dp.step(sim, scn, h, vin)?;
                let mut too_stiff = false;
                self.check_wait = self.check_wait.saturating_sub(1);
                // The screen reads high: the dominant eigenvalue at the step's end decides.
                if dp.stiffness() > MAX_STIFFNESS && self.check_wait == 0 {
                    let rate = dp.dominant_rate(sim);
                    evaluations += KRYLOV_DIM as u64 + 1;
                    self.report.stiffness_checks += 1;
                    too_stiff = rate.is_nan() || rate * h > MAX_STIFFNESS;
                    // After a hold, the next try is checked whatever the wait.
                    self.check_wait = if too_stiff { 0 } else { CHECK_WAIT_STEPS };
                }
                if !too_stiff {
                    self.report.base_substeps += evaluations;
                    Some(err)
                } else {
                    // Taken again from its start (the stages' stop marks are the rejected
                    // attempt's, and forgotten).
                    dp.restore_start(sim, scn, t0, vin);
                    self.report.stiff_from_s.get_or_insert(t0);
                    self.stiff_hold = STIFF_HOLD_STEPS;
                    Some(self.stiff_step(sim, scn, h, evaluations, vin)?)
                }
            }
        })
    }

    /// Under dopri5, a step taken by the default method instead; returns its error
    /// estimate and the base substeps it took (counted in `base_substeps` too).
    fn default_step(
        &mut self,
        sim: &mut SimState,
        scn: &Scenario,
        h: f64,
        vin: &impl Fn(usize, f64) -> f64,
    ) -> Result<(f64, u64), RunError> {
        let before = self.report.base_substeps;
        let (_, err) = self.extrapolate(sim, scn, h, DEFAULT_ORDER, None, 0, vin)?;
        Ok((err, self.report.base_substeps - before))
    }

    /// A dopri5 step the motion is too stiff for, taken by the default method (L-stable);
    /// `rejected`: the evaluations of the explicit attempt it replaces.
    fn stiff_step(
        &mut self,
        sim: &mut SimState,
        scn: &Scenario,
        h: f64,
        rejected: u64,
        vin: &impl Fn(usize, f64) -> f64,
    ) -> Result<f64, RunError> {
        let (err, substeps) = self.default_step(sim, scn, h, vin)?;
        self.report.base_substeps += rejected;
        self.report.stiff_steps += 1;
        self.report.stiff_step_substeps += substeps + rejected;
        Ok(err)
    }

    /// The robot DoFs that were past a stop's contact band at the start of a substep (the
    /// engine's count) or, under `dopri5`, at one of the step's stages, since the last
    /// call (bit i: DoF i).
    fn take_penetrations(&mut self, sim: &mut SimState) -> u64 {
        let stages = self.dopri5.as_mut().map_or(0, Dopri5::take_penetrations);
        sim.physics.take_stop_penetrations() | stages
    }

    /// Takes `sim` from the start of a step in which a joint reaches its end stop, or a
    /// patient behaviour switches, to `t_end`, in pieces: each piece is a whole step of
    /// the method that ends before any free joint's stop and at the next switch (every
    /// piece end is noted as a breakpoint for the patient's delays), and a piece whose
    /// predicted end is the contact ends inside
    /// [`STOP_CONTACT_BAND`] of the stop, so the impact happens at the start of the next
    /// piece (rapier's limit is on from its first substep). The contact time comes from a
    /// quadratic in the joint's speed and its acceleration over the last accepted piece;
    /// a piece that overshoots is discarded and halved.
    fn locate(
        &mut self,
        sim: &mut SimState,
        scn: &Scenario,
        t_end: f64,
        vin: &impl Fn(usize, f64) -> f64,
    ) -> Result<(), RunError> {
        let nominal = t_end - sim.t_s;
        let n = sim.physics.ndofs();
        self.accel.clear();
        self.accel.resize(n, 0.0);
        let mut cap = f64::INFINITY;
        let mut trials = 0;
        let mut err_sum: Option<f64> = None;
        loop {
            let t0 = sim.t_s;
            let rem = t_end - t0;
            if rem <= nominal * 1e-12 {
                break;
            }
            let mut free = free_dofs(sim);
            // Where the piece ends at a patient behaviour's switch, and its level.
            let mut switch = None;
            if trials >= MAX_EVENT_TRIALS {
                // Give up locating: the rest of the step is taken as it comes (rapier
                // resolves the impact a substep late, as without event location), and by
                // the default method under dopri5, which would not stop the joint at all;
                // a patient law that chatters would otherwise cut the step without end.
                free = 0;
                self.unlocated = true;
            } else {
                switch = sim.behaviour_switch(scn, t_end);
            }
            let mut tau = rem;
            if free != 0 {
                tau = tau.min(cap).min(self.contact_time(sim, free));
            }
            let (mut level, mut switched) = (0, false);
            if let Some((ts, l)) = switch {
                if ts - t0 < tau {
                    (tau, level, switched) = (ts - t0, l, true);
                }
            }
            let last = tau >= rem;
            sim.save(&mut self.piece_start);
            self.speeds.clear();
            self.speeds.extend((0..n).map(|i| sim.physics.qd(i)));
            self.take_penetrations(sim);
            let before = self.report;
            let err =
                self.method_step(sim, scn, if last { rem } else { tau }, false, false, vin)?;
            sim.t_s = if last { t_end } else { t0 + tau };
            trials += 1;
            if free != 0 && (self.take_penetrations(sim) & free != 0 || beyond(sim, free)) {
                self.discard(before);
                sim.restore(&self.piece_start);
                cap = 0.5 * tau;
                continue;
            }
            if let Some(e) = err {
                err_sum = Some(err_sum.unwrap_or(0.0) + e);
            }
            for i in 0..n {
                self.accel[i] = (sim.physics.qd(i) - self.speeds[i]) / tau;
            }
            let now = free_dofs(sim);
            self.report.stop_contacts += (free & !now).count_ones() as u64;
            cap = f64::INFINITY;
            if last {
                break;
            }
            // The motion is not smooth where a piece ends (a switch, a contact): a
            // patient's delay reads that instant later, and a later step ends there too.
            sim.add_behaviour_break(level);
            self.report.behaviour_switches += u64::from(switched);
        }
        self.unlocated = false;
        self.record(err_sum);
        Ok(())
    }

    /// The earliest time, from now, at which a free joint (bit i of `free`) is predicted
    /// to reach the middle of its stop's contact band, s (infinite if none approaches).
    fn contact_time(&self, sim: &SimState, free: u64) -> f64 {
        let mut t = f64::INFINITY;
        for i in 0..sim.physics.ndofs().min(64) {
            let Some([lo, hi]) = sim.physics.limits(i).filter(|_| free & (1 << i) != 0) else {
                continue;
            };
            let (q, v, a) = (sim.physics.q(i), sim.physics.qd(i), self.accel[i]);
            let target = 0.5 * STOP_CONTACT_BAND;
            t = t
                .min(first_reach(hi - target - q, v, a))
                .min(first_reach(q - lo - target, -v, -a));
        }
        t
    }

    fn snapshot_slot(&mut self, level: usize) {
        while self.starts.len() <= level {
            self.starts.push(SimSnapshot::default());
        }
    }

    /// `n` base substeps of `h / n` from the current state, at times recomputed from the
    /// start so they do not drift by round-off.
    fn run_base(
        &mut self,
        sim: &mut SimState,
        scn: &Scenario,
        h: f64,
        n: u32,
        vin: &impl Fn(usize, f64) -> f64,
    ) -> Result<(), RunError> {
        let t0 = sim.t_s;
        for s in 0..n {
            let t_end = t0 + h * (s + 1) as f64 / n as f64;
            sim.substep_with(scn, t_end - sim.t_s, vin)?;
            sim.t_s = t_end;
        }
        self.report.base_substeps += n as u64;
        Ok(())
    }

    fn euler_with_estimate(
        &mut self,
        sim: &mut SimState,
        scn: &Scenario,
        h: f64,
        vin: &impl Fn(usize, f64) -> f64,
    ) -> Result<f64, RunError> {
        self.snapshot_slot(0);
        sim.save(&mut self.starts[0]);
        self.run_base(sim, scn, h, 2, vin)?;
        let nq = sim.gather(&mut self.x);
        sim.restore(&self.starts[0]);
        self.run_base(sim, scn, h, 1, vin)?;
        if self.cur.is_empty() {
            self.cur.push(Vec::new());
        }
        sim.gather(&mut self.cur[0]);
        // A first-order step: e(h) ≈ C·h², e(h/2 twice) ≈ C·h²/2, so x_h − x_{h/2} ≈ e(h)/2.
        Ok(2.0 * angle_diff(&self.cur[0], &self.x, nq))
    }

    /// One extrapolated step of `h` with up to `order` rows; with `tolerance`, stops at the
    /// first row whose estimate meets it. Returns (order reached, error estimate).
    #[allow(clippy::too_many_arguments)]
    fn extrapolate(
        &mut self,
        sim: &mut SimState,
        scn: &Scenario,
        h: f64,
        order: u32,
        tolerance: Option<f64>,
        level: usize,
        vin: &impl Fn(usize, f64) -> f64,
    ) -> Result<(u32, f64), RunError> {
        self.snapshot_slot(level);
        sim.save(&mut self.starts[level]);
        let rows = order as usize;
        self.prev.resize_with(rows, Vec::new);
        self.cur.resize_with(rows, Vec::new);
        let mut err = f64::INFINITY;
        let mut reached = 0;
        for j in 0..rows {
            if j > 0 {
                sim.restore(&self.starts[level]);
                // The finished row becomes the previous one; the newest is always `cur`.
                std::mem::swap(&mut self.prev, &mut self.cur);
            }
            let n = j as u32 + 1;
            self.run_base(sim, scn, h, n, vin)?;
            let nq = sim.gather(&mut self.cur[0]);
            for k in 1..=j {
                // Aitken–Neville for an expansion in h, h², …: n_j / n_{j−k} − 1.
                let r = n as f64 / (n as usize - k) as f64 - 1.0;
                let (lower, upper) = self.cur.split_at_mut(k);
                let (c, pk) = (&lower[k - 1], &self.prev[k - 1]);
                let out = &mut upper[0];
                out.clear();
                out.extend(c.iter().zip(pk).map(|(a, b)| a + (a - b) / r));
            }
            reached = j;
            if j > 0 {
                err = angle_diff(&self.cur[j], &self.cur[j - 1], nq);
                if tolerance.is_some_and(|tol| err <= tol) {
                    break;
                }
            }
        }
        sim.scatter(&self.cur[reached]);
        Ok((reached as u32 + 1, err))
    }

    #[allow(clippy::too_many_arguments)]
    fn adaptive(
        &mut self,
        sim: &mut SimState,
        scn: &Scenario,
        h: f64,
        tolerance: f64,
        max_order: u32,
        level: usize,
        vin: &impl Fn(usize, f64) -> f64,
    ) -> Result<f64, RunError> {
        let t0 = sim.t_s;
        let (order, err) = self.extrapolate(sim, scn, h, max_order, Some(tolerance), level, vin)?;
        if err <= tolerance {
            self.report.order_counts[order as usize] += 1;
            return Ok(err);
        }
        if h <= scn.dt_s / scn.substeps as f64 * MIN_SPLIT * 1.000_001 {
            self.report.unresolved += 1;
            self.report.order_counts[order as usize] += 1;
            return Ok(err);
        }
        self.report.splits += 1;
        sim.restore(&self.starts[level]);
        let e1 = self.adaptive(sim, scn, h / 2.0, tolerance, max_order, level + 1, vin)?;
        sim.t_s = t0 + h / 2.0;
        let e2 = self.adaptive(sim, scn, h / 2.0, tolerance, max_order, level + 1, vin)?;
        sim.t_s = t0 + h;
        Ok(e1 + e2)
    }
}
