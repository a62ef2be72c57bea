//! What the patient does on top of the passive arm. Each behaviour gives a generalised
//! torque on one or more patient joints (N·m, flexion positive); the behaviours of a
//! scenario are summed. Delayed quantities are read from the [`PatientState`] delay line.

use super::PatientModel;

/// A minimum-jerk reach in joint space (Flash & Hogan, *J. Neurosci.* 5(7):1688–1703, 1985):
/// q_d(t) = q_a + (q_b − q_a)·(10τ³ − 15τ⁴ + 6τ⁵), τ = (t − t0)/T clamped to [0, 1],
/// tracked by the patient's own joint torques
/// τ = sat_S( τ_ff + Kp·(q_d(t) − q(t − d)) + Kd·(q̇_d(t) − q̇(t − d)) ),
/// with τ_ff = M(q_d)·q̈_d + C(q_d, q̇_d) + K·(q_d − q_rest) + B·q̇_d the arm's own inverse
/// dynamics including its passive joint impedance (its internal model; planar layout), d the feedback delay (default 60 ms, the lumped delay of
/// Crevecoeur 2013, §5.3) and S the strength limit per joint.
#[derive(Debug, Clone, PartialEq)]
pub struct Reach {
    /// Start time t0, s.
    pub start_s: f64,
    /// Duration T, s.
    pub duration_s: f64,
    /// q_a per patient joint, rad (the initial angles).
    pub from_rad: Vec<f64>,
    /// q_b per patient joint, rad.
    pub to_rad: Vec<f64>,
    /// Kp, N·m/rad.
    pub kp_nm_per_rad: f64,
    /// Kd, N·m·s/rad.
    pub kd_nms_per_rad: f64,
    /// d, s.
    pub delay_s: f64,
    /// S, N·m (|τ| ≤ S).
    pub strength_nm: f64,
}

impl Reach {
    /// q_d, q̇_d, q̈_d of joint `j` at `t`.
    pub fn desired(&self, j: usize, t: f64) -> (f64, f64, f64) {
        let tau = ((t - self.start_s) / self.duration_s).clamp(0.0, 1.0);
        let d = self.to_rad[j] - self.from_rad[j];
        let s = tau.powi(3) * (10.0 - 15.0 * tau + 6.0 * tau * tau);
        let (sd, sdd) = if tau > 0.0 && tau < 1.0 {
            (
                30.0 * tau * tau * (1.0 - tau).powi(2) / self.duration_s,
                60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / self.duration_s.powi(2),
            )
        } else {
            (0.0, 0.0)
        };
        (self.from_rad[j] + d * s, d * sd, d * sdd)
    }
}

/// The stretch-reflex threshold (λ) model of spasticity (Feldman; Levin & Feldman 2003) on
/// one joint's flexors. With θ the flexion angle (0 = straight), the flexors
/// lengthen as θ falls, and the reflex is recruited when θ(t − d) drops below the dynamic
/// threshold λ = γ + μ·v, v = −θ̇(t − d) the stretch speed:
/// τ = k·(λ − θ(t − d))⁺ + b·v⁺ while recruited, 0 otherwise (flexion positive).
/// Defaults: γ = 73.37° − 5.70°·MAS (read as a flexion angle: check the sign convention
/// against Levin & Feldman before relying on it), μ = 0.25 s, k and b the McCrea 2003
/// values at that MAS, d = 30 ms (the short-latency stretch reflex, 20–30 ms).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spasticity {
    /// Patient joint index.
    pub joint: usize,
    /// γ, rad.
    pub gamma_rad: f64,
    /// μ, s.
    pub mu_s: f64,
    /// k, N·m/rad.
    pub stiffness_nm_per_rad: f64,
    /// b, N·m·s/rad.
    pub damping_nms_per_rad: f64,
    /// d, s.
    pub delay_s: f64,
}

/// A spasm: an involuntary torque pulse on one joint, a raised-cosine rise over `rise_s`
/// from `onset_s`, held at `peak_nm`, and a raised-cosine fall over `rise_s` ending at
/// `onset_s + duration_s`:
/// τ(t) = P·½(1 − cos(π·(t − t0)/t_r)) rising, P held, P·½(1 + cos(π·(t − t1 + t_r)/t_r))
/// falling (t1 = t0 + duration).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spasm {
    /// Patient joint index.
    pub joint: usize,
    /// t0, s.
    pub onset_s: f64,
    /// t_r, s.
    pub rise_s: f64,
    /// P, N·m (flexion positive).
    pub peak_nm: f64,
    /// Total duration (≥ 2·t_r), s.
    pub duration_s: f64,
}

impl Spasm {
    /// τ(t), N·m.
    pub fn torque(&self, t: f64) -> f64 {
        let dt = t - self.onset_s;
        let t1 = self.duration_s;
        if dt <= 0.0 || dt >= t1 {
            return 0.0;
        }
        let r = self.rise_s;
        let shape = if dt < r {
            0.5 * (1.0 - (std::f64::consts::PI * dt / r).cos())
        } else if dt > t1 - r {
            0.5 * (1.0 + (std::f64::consts::PI * (dt - t1 + r) / r).cos())
        } else {
            1.0
        };
        self.peak_nm * shape
    }
}

/// Tremor: τ = A·sin(2π·f·(t − t0)) on one joint from t0 on (pathological tremor 4–8 Hz).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tremor {
    /// Patient joint index.
    pub joint: usize,
    /// A, N·m.
    pub amplitude_nm: f64,
    /// f, Hz.
    pub frequency_hz: f64,
    /// t0, s.
    pub start_s: f64,
}

/// One behaviour of a scenario.
#[derive(Debug, Clone, PartialEq)]
pub enum Behaviour {
    /// Voluntary minimum-jerk reach.
    Reach(Reach),
    /// Velocity-dependent stretch reflex.
    Spasticity(Spasticity),
    /// Torque pulse.
    Spasm(Spasm),
    /// Sinusoidal torque.
    Tremor(Tremor),
}

impl Behaviour {
    /// The delay of its feedback, s, for the behaviours that read the delay line (a reach,
    /// a reflex); `None` for those that follow their own clock (a spasm, a tremor).
    pub fn feedback_delay_s(&self) -> Option<f64> {
        match self {
            Behaviour::Reach(r) => Some(r.delay_s),
            Behaviour::Spasticity(s) => Some(s.delay_s),
            Behaviour::Spasm(_) | Behaviour::Tremor(_) => None,
        }
    }

    /// The longest delay it reads, s (0 for a behaviour without feedback).
    pub fn delay_s(&self) -> f64 {
        self.feedback_delay_s().unwrap_or(0.0)
    }
}

/// The mutable patient state beyond the multibody: a delay line of (t, q, q̇) samples,
/// oldest first.
///
/// What a delay reads between two samples is their cubic Hermite interpolant (the angles
/// and speeds at both ends fix it; its derivative gives the speed): O(Δ⁴) in the angle
/// and O(Δ³) in the speed for samples Δ apart, and continuous in t, so that a delayed
/// feedback is a smooth input to the stepping method. The latest sample at or before t
/// (what the line read before) is a staircase on the substep grid: first order in h, and
/// different in each run of an extrapolated step (1, 2, … K substeps), which the tableau
/// then amplified — on `transparency` the 1 ms run at order 5 was 3.9e-3 rad from a
/// converged run, at order 3 8.8e-4, while its estimate said 1.3e-5. The stepper also
/// keeps only the step ends in the line ([`PatientState::commit_step`]): a run's
/// intermediate substeps are the base method's, first order, and the step's end is the
/// extrapolated state.
///
/// The samples live in one ring buffer (flat slices of times, angles and speeds) that
/// doubles when a sample does not fit and never shrinks: once it holds the longest delay's
/// window, recording and copying it (`clone_from`, the stepper's snapshots) allocate
/// nothing, where a queue of per-sample vectors allocated two of them per substep and per
/// copied sample.
#[derive(Debug, Default)]
pub struct PatientState {
    /// Joints per sample.
    n: usize,
    /// Sample time of each slot, s (its length is the capacity in samples).
    t: Vec<f64>,
    /// `n` joint angles per slot, rad.
    q: Vec<f64>,
    /// `n` joint speeds per slot, rad/s.
    qd: Vec<f64>,
    /// The slot of the oldest sample.
    head: usize,
    /// Samples held.
    len: usize,
    max_delay_s: f64,
    /// Time of the newest sample that ends a step of the method, s.
    committed_t: f64,
    /// Breakpoints: where the motion was not smooth (a step ended there in pieces), s,
    /// with their level (0 where a law switched or a stop was hit, k + 1 where a delay
    /// carried a level-k breakpoint forward); the oldest first, `n_breaks` of them.
    breaks: [(f64, u8); MAX_BREAKS],
    n_breaks: usize,
}

/// Samples a step may add to the line beyond its window before it is committed: the
/// pieces of a located step (the stepper gives up locating after 64) and the finest run's
/// substeps (at most 8, the top order). An adaptive step split finer still grows the line,
/// once, as before.
const PIECES_AND_SUBSTEPS: usize = 64 + 8;

/// Breakpoints kept: enough for a few switches within the longest delay; past that the
/// oldest is forgotten (its later echoes are then not located).
const MAX_BREAKS: usize = 32;

/// How far a breakpoint is carried forward: a jump in a torque at t* makes the joint speed
/// kink there, a delay d reads that kink at t* + d (a corner in the delayed feedback's
/// torque), at t* + 2d one derivative higher, and so on; four levels take the jump to a
/// discontinuity in the fourth derivative, below what the default order sees at 1 ms.
pub const MAX_BREAK_LEVEL: u8 = 4;

/// Slots of a new delay line; it doubles from there as the delays and substeps need.
const INITIAL_SLOTS: usize = 16;

impl PatientState {
    /// The initial state: the delay line holds the initial angles (the arm at rest before
    /// t = 0).
    pub fn new(model: &PatientModel) -> Self {
        let n = model.joints.len();
        let mut state = PatientState {
            n,
            t: vec![0.0; INITIAL_SLOTS],
            q: vec![0.0; INITIAL_SLOTS * n],
            qd: vec![0.0; INITIAL_SLOTS * n],
            head: 0,
            len: 1,
            max_delay_s: model
                .behaviours
                .iter()
                .map(Behaviour::delay_s)
                .fold(0.0, f64::max),
            committed_t: 0.0,
            breaks: [(0.0, 0); MAX_BREAKS],
            n_breaks: 0,
        };
        for (q, j) in state.q.iter_mut().zip(&model.joints) {
            *q = j.q0_rad;
        }
        state
    }

    /// [`PatientState::new`] with its line sized up front for steps of `step_s`, so that a
    /// run does not grow it: the step ends within the longest delay, a sample per
    /// breakpoint and per piece a step may be taken in (end-stop contacts, switches), and
    /// the substeps of the step under way (the extrapolated runs' finest).
    pub fn with_step(model: &PatientModel, step_s: f64) -> Self {
        let mut state = Self::new(model);
        if state.max_delay_s > 0.0 && step_s > 0.0 {
            let window = (state.max_delay_s / step_s).ceil().min(1e6) as usize + 1;
            let need = (window + MAX_BREAKS + PIECES_AND_SUBSTEPS).next_power_of_two();
            if need > state.slots() {
                state.grow(need);
            }
        }
        state
    }

    /// Capacity, in samples.
    fn slots(&self) -> usize {
        self.t.len()
    }

    /// The slot of the `i`-th sample from the oldest (`i` < capacity).
    fn slot(&self, i: usize) -> usize {
        let s = self.head + i;
        if s >= self.slots() {
            s - self.slots()
        } else {
            s
        }
    }

    /// The time of the `i`-th sample from the oldest, s.
    fn time(&self, i: usize) -> f64 {
        self.t[self.slot(i)]
    }

    /// Moves the samples, oldest first, into a new ring of `slots` slots.
    fn grow(&mut self, slots: usize) {
        let n = self.n;
        let mut t = vec![0.0; slots];
        let mut q = vec![0.0; slots * n];
        let mut qd = vec![0.0; slots * n];
        for i in 0..self.len {
            let s = self.slot(i);
            t[i] = self.t[s];
            q[i * n..(i + 1) * n].copy_from_slice(&self.q[s * n..(s + 1) * n]);
            qd[i * n..(i + 1) * n].copy_from_slice(&self.qd[s * n..(s + 1) * n]);
        }
        (self.t, self.q, self.qd, self.head) = (t, q, qd, 0);
    }

    /// Appends the joint state at time `t` (one angle and one speed per joint), dropping
    /// what no delay needs any more.
    pub fn record(&mut self, t: f64, q: &[f64], qd: &[f64]) {
        if self.len == self.slots() {
            self.grow((2 * self.slots()).max(INITIAL_SLOTS));
        }
        let (s, n) = (self.slot(self.len), self.n);
        self.t[s] = t;
        self.q[s * n..(s + 1) * n].copy_from_slice(q);
        self.qd[s * n..(s + 1) * n].copy_from_slice(qd);
        self.len += 1;
        while self.len > 2 && self.time(1) <= t - self.max_delay_s {
            self.head = self.slot(1);
            self.len -= 1;
        }
    }

    /// Overwrites the newest entry's angles and speeds (its time stays): the extrapolating
    /// stepper's result replaces the finest run's.
    pub fn replace_last(&mut self, q: &[f64], qd: &[f64]) {
        if self.len > 0 {
            let (s, n) = (self.slot(self.len - 1), self.n);
            self.q[s * n..(s + 1) * n].copy_from_slice(q);
            self.qd[s * n..(s + 1) * n].copy_from_slice(qd);
        }
    }

    /// Keeps, of the samples recorded since the last step's end, only the newest: called
    /// by the stepper when a step (or a piece of one) ends on the extrapolated state, so
    /// that the line holds step ends only (see the type's documentation). Without a
    /// delayed behaviour nothing reads the line, and it is left as it is.
    pub fn commit_step(&mut self) {
        if self.len == 0 {
            return;
        }
        let newest = self.len - 1;
        let newest_t = self.time(newest);
        if self.max_delay_s > 0.0 {
            // The last step end still held; samples after it and before the newest go.
            let c = self.at_or_before(self.committed_t);
            if self.time(c) <= self.committed_t + 1e-12 && c + 1 < newest {
                let n = self.n;
                let (from, to) = (self.slot(newest), self.slot(c + 1));
                self.t[to] = self.t[from];
                self.q.copy_within(from * n..(from + 1) * n, to * n);
                self.qd.copy_within(from * n..(from + 1) * n, to * n);
                self.len = c + 2;
            }
        }
        self.committed_t = newest_t;
    }

    /// Notes a breakpoint at `t` of `level` (see [`MAX_BREAK_LEVEL`]); breakpoints no delay
    /// reaches any more (older than the longest delay) are dropped. Without a delayed
    /// behaviour nothing is kept.
    pub fn add_break(&mut self, t: f64, level: u8) {
        if self.max_delay_s <= 0.0 || level >= MAX_BREAK_LEVEL {
            return;
        }
        let keep_from = t - self.max_delay_s;
        let old = self.breaks[..self.n_breaks]
            .iter()
            .take_while(|b| b.0 < keep_from)
            .count();
        if old > 0 || self.n_breaks == MAX_BREAKS {
            let drop = old.max(1).min(self.n_breaks);
            self.breaks.copy_within(drop..self.n_breaks, 0);
            self.n_breaks -= drop;
        }
        self.breaks[self.n_breaks] = (t, level);
        self.n_breaks += 1;
    }

    /// The breakpoints held, oldest first.
    pub fn breaks(&self) -> &[(f64, u8)] {
        &self.breaks[..self.n_breaks]
    }

    /// The index of the latest sample at or before `t` (the oldest before the start), by
    /// bisection: the samples are in time order, and a 60 ms delay at 1 ms steps reads
    /// across some 60 of them every substep.
    fn at_or_before(&self, t: f64) -> usize {
        let (mut lo, mut hi) = (0, self.len);
        // Invariant: samples below `lo` are at or before t, those from `hi` on after it.
        while lo < hi {
            let mid = lo + (hi - lo) / 2;
            if self.time(mid) <= t + 1e-12 {
                lo = mid + 1;
            } else {
                hi = mid;
            }
        }
        lo.saturating_sub(1)
    }

    /// (q, q̇) of joint `j` at `t`: the cubic Hermite interpolant of the two samples
    /// around `t` and its derivative; the oldest sample before the start (the arm at
    /// rest) and the newest after the last.
    pub fn delayed(&self, j: usize, t: f64) -> (f64, f64) {
        let i = self.at_or_before(t);
        let k = self.slot(i) * self.n + j;
        let (q0, v0, t0) = (self.q[k], self.qd[k], self.time(i));
        if i + 1 >= self.len || t <= t0 {
            return (q0, v0);
        }
        let k1 = self.slot(i + 1) * self.n + j;
        let (q1, v1) = (self.q[k1], self.qd[k1]);
        let dt = self.time(i + 1) - t0;
        let s = ((t - t0) / dt).clamp(0.0, 1.0);
        let (s2, s3) = (s * s, s * s * s);
        let q = (2.0 * s3 - 3.0 * s2 + 1.0) * q0
            + (s3 - 2.0 * s2 + s) * dt * v0
            + (3.0 * s2 - 2.0 * s3) * q1
            + (s3 - s2) * dt * v1;
        let v = (6.0 * (s2 - s) * (q0 - q1)) / dt
            + (3.0 * s2 - 4.0 * s + 1.0) * v0
            + (3.0 * s2 - 2.0 * s) * v1;
        (q, v)
    }
}

impl Clone for PatientState {
    fn clone(&self) -> Self {
        PatientState {
            t: self.t.clone(),
            q: self.q.clone(),
            qd: self.qd.clone(),
            ..*self
        }
    }

    /// Copies `source`'s samples into this ring, allocating only when it has fewer slots
    /// than `source` has samples (then it takes `source`'s capacity).
    fn clone_from(&mut self, source: &Self) {
        if self.n == source.n && self.slots() != source.slots() && self.slots() >= source.len {
            // Another capacity (a snapshot taken before the state's ring last grew, or
            // put back into the grown one): the samples move, oldest first, to slot 0.
            let n = self.n;
            for i in 0..source.len {
                let s = source.slot(i);
                self.t[i] = source.t[s];
                self.q[i * n..(i + 1) * n].copy_from_slice(&source.q[s * n..(s + 1) * n]);
                self.qd[i * n..(i + 1) * n].copy_from_slice(&source.qd[s * n..(s + 1) * n]);
            }
            self.head = 0;
        } else {
            // The same capacity (the usual case) copies the ring as it is, without
            // reallocating; too few slots take `source`'s.
            self.t.clone_from(&source.t);
            self.q.clone_from(&source.q);
            self.qd.clone_from(&source.qd);
            self.head = source.head;
        }
        self.n = source.n;
        self.len = source.len;
        self.max_delay_s = source.max_delay_s;
        self.committed_t = source.committed_t;
        self.breaks = source.breaks;
        self.n_breaks = source.n_breaks;
    }
}

/// The reach's torque on joint `j` at `t` before the strength limit, and its feedforward
/// inputs (one evaluation serves both joints: `ff` is the arm's inverse dynamics at the
/// desired state).
fn reach_unclamped(
    r: &Reach,
    model: &PatientModel,
    state: &PatientState,
    t: f64,
    n: usize,
) -> [f64; 2] {
    let mut qd = [0.0; 2];
    let mut vd = [0.0; 2];
    let mut ad = [0.0; 2];
    for j in 0..n {
        (qd[j], vd[j], ad[j]) = r.desired(j, t);
    }
    let ff = if model.layout == super::ArmLayout::Planar {
        model.planar_dynamics(&qd, &vd, &ad)
    } else {
        [0.0; 2]
    };
    let mut out = [0.0; 2];
    for j in 0..n {
        let (q, v) = state.delayed(j, t - r.delay_s);
        let p = &model.joints[j].passive;
        let passive = p.stiffness_nm_per_rad * (qd[j] - p.rest_rad) + p.damping_nms_per_rad * vd[j];
        out[j] = ff[j] + passive + r.kp_nm_per_rad * (qd[j] - q) + r.kd_nms_per_rad * (vd[j] - v);
    }
    out
}

/// The spasticity's threshold λ less the delayed angle, and the delayed stretch speed, at
/// `t`: the reflex is recruited where the first is positive.
fn spasticity_terms(s: &Spasticity, state: &PatientState, t: f64) -> (f64, f64) {
    let (q, v) = state.delayed(s.joint, t - s.delay_s);
    let stretch = -v;
    (s.gamma_rad + s.mu_s * stretch - q, stretch)
}

/// Sum of the behaviour torques on each joint at time `t` (`out` is overwritten).
pub fn torques(model: &PatientModel, state: &PatientState, t: f64, out: &mut [f64]) {
    out.fill(0.0);
    for b in &model.behaviours {
        match b {
            Behaviour::Reach(r) => {
                let n = out.len().min(2);
                let tau = reach_unclamped(r, model, state, t, n);
                for j in 0..n {
                    out[j] += tau[j].clamp(-r.strength_nm, r.strength_nm);
                }
            }
            Behaviour::Spasticity(s) => {
                let (depth, stretch) = spasticity_terms(s, state, t);
                if depth > 0.0 {
                    out[s.joint] +=
                        s.stiffness_nm_per_rad * depth + s.damping_nms_per_rad * stretch.max(0.0);
                }
            }
            Behaviour::Spasm(s) => out[s.joint] += s.torque(t),
            Behaviour::Tremor(tr) => {
                if t >= tr.start_s {
                    out[tr.joint] += tr.amplitude_nm
                        * (2.0 * std::f64::consts::PI * tr.frequency_hz * (t - tr.start_s)).sin();
                }
            }
        }
    }
}

/// Which branch of its piecewise law each behaviour is on at `t`, as bits (the torque is
/// smooth in t while they stay the same): the spasticity recruited and, recruited, its
/// stretch positive; the reach clamped at +S or at −S, per joint.
fn branches(model: &PatientModel, state: &PatientState, t: f64) -> u64 {
    let mut bits = 0u64;
    let mut at = 0;
    let mut push = |on: bool| {
        if on && at < 64 {
            bits |= 1 << at;
        }
        at += 1;
    };
    for b in &model.behaviours {
        match b {
            Behaviour::Reach(r) => {
                let n = model.joints.len().min(2);
                let tau = reach_unclamped(r, model, state, t, n);
                for v in &tau[..n] {
                    push(*v > r.strength_nm);
                    push(*v < -r.strength_nm);
                }
            }
            Behaviour::Spasticity(s) => {
                let (depth, stretch) = spasticity_terms(s, state, t);
                push(depth > 0.0);
                push(depth > 0.0 && stretch > 0.0);
            }
            Behaviour::Spasm(_) | Behaviour::Tremor(_) => {}
        }
    }
    bits
}

/// The instants where a behaviour's torque is not smooth in time by its own clock: a
/// reach's start and end (the minimum-jerk profile's jerk jumps), a spasm's onset, the
/// ends of its rise and fall and its end, a tremor's start.
fn clock_switches(model: &PatientModel, mut f: impl FnMut(f64)) {
    for b in &model.behaviours {
        match b {
            Behaviour::Reach(r) => {
                f(r.start_s);
                f(r.start_s + r.duration_s);
            }
            Behaviour::Spasm(s) => {
                f(s.onset_s);
                f(s.onset_s + s.rise_s);
                f(s.onset_s + s.duration_s - s.rise_s);
                f(s.onset_s + s.duration_s);
            }
            Behaviour::Tremor(tr) => f(tr.start_s),
            Behaviour::Spasticity(_) => {}
        }
    }
}

/// Samples of the branches over a step: a change between two of them is located by
/// bisection; two changes between neighbouring samples (a branch left and re-entered
/// within a quarter of the step) are not seen.
const SWITCH_SAMPLES: usize = 4;

/// The first instant in (t0, t1) where a behaviour's torque stops being smooth, if any:
/// where a piecewise law changes branch (`branches`: the spasticity's recruitment, at
/// which its damping term jumps, the sign of its stretch, a reach reaching its strength
/// limit) or where a behaviour's own clock has a corner (`clock_switches`). A stepping
/// method whose error expansion assumes a smooth right-hand side takes the step in pieces
/// that end there, as at an end stop.
///
/// The branches read the delay line, so the search needs it to be known over the whole
/// step: where a delay is shorter than the step (then it reads the step's own substeps),
/// nothing is located. A branch change is returned just past the change (within 1e-15 s
/// of it at a 1 ms step), so that every substep start of the piece after it is on the new
/// branch; instants within 1e-9 of the step's length from either end are left to the
/// step they end or start.
pub fn next_switch(
    model: &PatientModel,
    state: &PatientState,
    t0: f64,
    t1: f64,
) -> Option<(f64, u8)> {
    let h = t1 - t0;
    if h.is_nan() || h <= 0.0 {
        return None;
    }
    let margin = 1e-9 * h;
    let mut first = (f64::INFINITY, 0u8);
    let mut offer = |t: f64, level: u8| {
        if t > t0 + margin && t < t1 - margin && t < first.0 {
            first = (t, level);
        }
    };
    clock_switches(model, |t| offer(t, 0));
    let delays = || {
        model
            .behaviours
            .iter()
            .filter_map(Behaviour::feedback_delay_s)
    };
    // A breakpoint's echoes: each delayed behaviour reads it d later.
    for &(b, level) in state.breaks() {
        for d in delays() {
            offer(b + d, level + 1);
        }
    }
    let first_t = first.0;
    // Branches to watch (a behaviour with feedback), and the delay line known over the
    // whole step (no delay shorter than it).
    let shortest = delays().fold(f64::INFINITY, f64::min);
    if shortest.is_finite() && shortest >= h {
        let start = branches(model, state, t0 + margin);
        let end = first_t.min(t1);
        let mut a = t0 + margin;
        for k in 1..=SWITCH_SAMPLES {
            let b = (t0 + h * k as f64 / SWITCH_SAMPLES as f64).min(end);
            if b <= a {
                break;
            }
            if branches(model, state, b) != start {
                // Bisect to round-off: the change lies in (lo, hi].
                let (mut lo, mut hi) = (a, b);
                for _ in 0..60 {
                    let mid = 0.5 * (lo + hi);
                    if mid <= lo || mid >= hi {
                        break;
                    }
                    if branches(model, state, mid) != start {
                        hi = mid;
                    } else {
                        lo = mid;
                    }
                }
                if hi < t1 - margin && hi < first_t {
                    first = (hi, 0);
                }
                break;
            }
            a = b;
        }
    }
    first.0.is_finite().then_some(first)
}

#[cfg(test)]
mod tests {
    use super::{PatientState, INITIAL_SLOTS};
    use std::collections::VecDeque;

    /// The delay line as it was before the ring: a queue of per-sample vectors.
    #[derive(Clone)]
    struct Queue {
        history: VecDeque<(f64, Vec<f64>, Vec<f64>)>,
        max_delay_s: f64,
    }

    impl Queue {
        fn record(&mut self, t: f64, q: &[f64], qd: &[f64]) {
            self.history.push_back((t, q.to_vec(), qd.to_vec()));
            while self.history.len() > 2 && self.history[1].0 <= t - self.max_delay_s {
                self.history.pop_front();
            }
        }
        fn replace_last(&mut self, q: &[f64], qd: &[f64]) {
            let last = self.history.back_mut().unwrap();
            last.1.copy_from_slice(q);
            last.2.copy_from_slice(qd);
        }
        /// The latest sample at or before `t` (the oldest before the start).
        fn at_or_before(&self, j: usize, t: f64) -> (f64, f64, f64) {
            let s = self
                .history
                .iter()
                .rev()
                .find(|s| s.0 <= t + 1e-12)
                .unwrap_or(&self.history[0]);
            (s.0, s.1[j], s.2[j])
        }
    }

    /// The ring's sample at or before `t`, as the queue gives it.
    fn ring_at_or_before(ring: &PatientState, j: usize, t: f64) -> (f64, f64, f64) {
        let i = ring.at_or_before(t);
        let k = ring.slot(i) * ring.n + j;
        (ring.time(i), ring.q[k], ring.qd[k])
    }

    #[test]
    fn the_ring_reads_as_the_queue_through_growth_wraps_copies_and_restores() {
        let (n, max_delay_s) = (2, 0.03);
        let mut ring = line(n, max_delay_s);
        let mut queue = Queue {
            history: VecDeque::from([(0.0, vec![0.0; n], vec![0.0; n])]),
            max_delay_s,
        };
        let mut saved = (PatientState::default(), queue.clone(), 0.0);
        let mut t = 0.0;
        for k in 1..3000_usize {
            // Substeps of 0.1 to 0.7 ms, and a stretch of 20 µs ones (a located contact's
            // short pieces) that makes the ring grow long after it started.
            t += if (1500..1900).contains(&k) {
                2e-5
            } else {
                1e-4 * (1 + k % 7) as f64
            };
            let (q, qd) = ([t.sin(), k as f64], [t.cos(), -(k as f64)]);
            ring.record(t, &q, &qd);
            queue.record(t, &q, &qd);
            if k % 3 == 0 {
                ring.replace_last(&qd, &q);
                queue.replace_last(&qd, &q);
            }
            if k % 5 == 0 {
                saved.0.clone_from(&ring);
                (saved.1, saved.2) = (queue.clone(), t);
            }
            if k % 11 == 0 {
                ring.clone_from(&saved.0);
                (queue, t) = (saved.1.clone(), saved.2);
            }
            let copy = ring.clone();
            for d in [-1e-3, 0.0, 1e-4, 0.01, 0.0299, 0.03, 0.05] {
                for j in 0..n {
                    let want = queue.at_or_before(j, t - d);
                    assert_eq!(
                        ring_at_or_before(&ring, j, t - d),
                        want,
                        "k = {k}, d = {d}, j = {j}"
                    );
                    assert_eq!(
                        ring_at_or_before(&copy, j, t - d),
                        want,
                        "the clone, k = {k}"
                    );
                }
            }
        }
        assert!(
            ring.slots() > 4 * INITIAL_SLOTS,
            "the ring grew: {}",
            ring.slots()
        );
    }

    /// A line of `n` joints with delays up to `max_delay_s`, starting at rest at q = 0.
    fn line(n: usize, max_delay_s: f64) -> PatientState {
        PatientState {
            n,
            t: vec![0.0; INITIAL_SLOTS],
            q: vec![0.0; INITIAL_SLOTS * n],
            qd: vec![0.0; INITIAL_SLOTS * n],
            head: 0,
            len: 1,
            max_delay_s,
            committed_t: 0.0,
            breaks: [(0.0, 0); super::MAX_BREAKS],
            n_breaks: 0,
        }
    }

    #[test]
    fn a_delay_reads_a_cubic_motion_exactly_between_uneven_samples() {
        // Cubic Hermite interpolation reproduces a cubic and its derivative: the samples
        // are q(t) = 0.3·t³ − 2t² + t (with q̇ from its derivative) at uneven times.
        let q = |t: f64| 0.3 * t * t * t - 2.0 * t * t + t;
        let v = |t: f64| 0.9 * t * t - 4.0 * t + 1.0;
        let mut l = line(1, 1.0);
        l.q[0] = q(0.0);
        l.qd[0] = v(0.0);
        let mut t = 0.0;
        for k in 1..40 {
            t += 1e-3 * (1 + k % 3) as f64;
            l.record(t, &[q(t)], &[v(t)]);
        }
        let mut worst: (f64, f64) = (0.0, 0.0);
        for i in 0..=400 {
            let s = t * i as f64 / 400.0;
            let (a, b) = l.delayed(0, s);
            worst = (worst.0.max((a - q(s)).abs()), worst.1.max((b - v(s)).abs()));
        }
        assert!(worst.0 < 1e-15 && worst.1 < 1e-13, "{worst:?}");
        // Before the first sample: the arm at rest where it started; after the last: the
        // newest sample.
        assert_eq!(l.delayed(0, -0.01), (q(0.0), v(0.0)));
        assert_eq!(l.delayed(0, t + 0.01), (q(t), v(t)));
    }

    #[test]
    fn committing_a_step_keeps_its_end_and_drops_its_substeps() {
        let mut l = line(1, 0.05);
        // A step of 1 ms in five substeps, the last replaced by the extrapolated state.
        for k in 1..=5 {
            let t = 2e-4 * k as f64;
            l.record(t, &[t], &[1.0]);
        }
        l.replace_last(&[0.0011], &[1.1]);
        l.commit_step();
        assert_eq!(l.len, 2, "the initial sample and the step end");
        assert_eq!(
            (l.time(1), l.q[l.slot(1)], l.qd[l.slot(1)]),
            (1e-3, 0.0011, 1.1)
        );
        // The next step's substeps come after it, and its end replaces them in turn.
        for k in 1..=3 {
            l.record(1e-3 + k as f64 * 1e-3 / 3.0, &[0.5], &[0.5]);
        }
        l.commit_step();
        assert_eq!(l.len, 3);
        assert!((l.time(2) - 2e-3).abs() < 1e-15);
        // Without a delayed behaviour the line is left alone.
        let mut free = line(1, 0.0);
        free.record(1e-3, &[1.0], &[1.0]);
        free.record(2e-3, &[2.0], &[2.0]);
        let before = free.len;
        free.commit_step();
        assert_eq!(free.len, before);
    }
}
