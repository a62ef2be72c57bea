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
    /// The longest delay it reads, s.
    pub fn delay_s(&self) -> f64 {
        match self {
            Behaviour::Reach(r) => r.delay_s,
            Behaviour::Spasticity(s) => s.delay_s,
            _ => 0.0,
        }
    }
}

/// The mutable patient state beyond the multibody: a delay line of (t, q, q̇) samples,
/// oldest first.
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
}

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
        };
        for (q, j) in state.q.iter_mut().zip(&model.joints) {
            *q = j.q0_rad;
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

    /// (q, q̇) of joint `j` at `t` (the latest sample at or before `t`; the oldest sample
    /// before the start).
    pub fn delayed(&self, j: usize, t: f64) -> (f64, f64) {
        let i = (0..self.len)
            .rev()
            .find(|&i| self.time(i) <= t + 1e-12)
            .unwrap_or(0);
        let k = self.slot(i) * self.n + j;
        (self.q[k], self.qd[k])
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
    }
}

/// Sum of the behaviour torques on each joint at time `t` (`out` is overwritten).
pub fn torques(model: &PatientModel, state: &PatientState, t: f64, out: &mut [f64]) {
    out.fill(0.0);
    for b in &model.behaviours {
        match b {
            Behaviour::Reach(r) => {
                let n = out.len().min(2);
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
                for j in 0..n {
                    let (q, v) = state.delayed(j, t - r.delay_s);
                    let p = &model.joints[j].passive;
                    let passive = p.stiffness_nm_per_rad * (qd[j] - p.rest_rad)
                        + p.damping_nms_per_rad * vd[j];
                    let tau = ff[j]
                        + passive
                        + r.kp_nm_per_rad * (qd[j] - q)
                        + r.kd_nms_per_rad * (vd[j] - v);
                    out[j] += tau.clamp(-r.strength_nm, r.strength_nm);
                }
            }
            Behaviour::Spasticity(s) => {
                let (q, v) = state.delayed(s.joint, t - s.delay_s);
                let stretch = -v;
                let lambda = s.gamma_rad + s.mu_s * stretch;
                if q < lambda {
                    out[s.joint] += s.stiffness_nm_per_rad * (lambda - q)
                        + s.damping_nms_per_rad * stretch.max(0.0);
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
        fn delayed(&self, j: usize, t: f64) -> (f64, f64) {
            let s = self
                .history
                .iter()
                .rev()
                .find(|s| s.0 <= t + 1e-12)
                .unwrap_or(&self.history[0]);
            (s.1[j], s.2[j])
        }
    }

    #[test]
    fn the_ring_reads_as_the_queue_through_growth_wraps_copies_and_restores() {
        let (n, max_delay_s) = (2, 0.03);
        let mut ring = PatientState {
            n,
            t: vec![0.0; INITIAL_SLOTS],
            q: vec![0.0; INITIAL_SLOTS * n],
            qd: vec![0.0; INITIAL_SLOTS * n],
            head: 0,
            len: 1,
            max_delay_s,
        };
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
                    let want = queue.delayed(j, t - d);
                    assert_eq!(ring.delayed(j, t - d), want, "k = {k}, d = {d}, j = {j}");
                    assert_eq!(copy.delayed(j, t - d), want, "the clone, k = {k}");
                }
            }
        }
        assert!(
            ring.slots() > 4 * INITIAL_SLOTS,
            "the ring grew: {}",
            ring.slots()
        );
    }
}
