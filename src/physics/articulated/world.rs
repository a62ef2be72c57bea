//! The articulated engine behind [`crate::physics::Engine`]: one [`ArticulatedModel`] and its
//! preallocated [`ArticulatedData`] per arm, and the run loop's base substep on them.
//!
//! The substep is the one both engines take (see [`crate::physics`]): symplectic Euler with
//! the loads' damping implicit, `(M + h·D)·q̈ = f − D·q̇ − C(q, q̇) + Σ Jᵀ·w` by the ABA
//! ([`ArticulatedModel::forward_implicit`]), `q̇* = q̇ + h·q̈`, then the impulses of the end
//! stops and of dry friction, then `q⁺ = q + h·q̇⁺`.
//!
//! **Impulses.** A DoF with dry friction F has a row whose impulse λ (N·m·s) is bounded by
//! `|λ| ≤ F·h` and aims at `q̇⁺ = 0` (a joint that friction can hold stops; one it cannot is
//! slowed by F·h); a DoF within [`STOP_CONTACT_BAND`] of a stop (or past it) has a
//! one-sided row that keeps it from moving further in (`q̇⁺ ≤ 0` at the upper stop, with the
//! velocity that takes it back to the stop within the substep when it is past): a rigid,
//! inelastic stop, as rapier's limit. The rows are coupled through
//! `W = (M + h·D)⁻¹`, whose columns come from the factorisation the step already made
//! ([`ArticulatedModel::solve_factored`], O(n) each); the small box-constrained problem
//! `q̇⁺ = q̇* + W·λ` is solved by projected Gauss–Seidel to round-off (exact after one
//! sweep for one row; rows rarely number more than the joints with friction). A stop
//! reached inside a substep acts from the next one; [`crate::sim::stepping`] locates the
//! contact so that it falls on a substep boundary.

use super::{ArticulatedData, ArticulatedModel, ExternalWrench};
use crate::model::{ArmModel, JointId};
use crate::physics::{ArmId, DofLoad, Engine, LinkWrench, PhysicsError, STOP_CONTACT_BAND};
use nalgebra::{Isometry3, Matrix3, Vector3};
use std::cell::RefCell;

/// Most projected Gauss–Seidel sweeps over the impulse rows of one substep.
const MAX_SWEEPS: usize = 200;

/// An impulse row on one DoF: `lo ≤ λ ≤ hi`, aiming at `q̇⁺ = 0`; `stop` is the position
/// of the end stop it holds, if it is a stop's row.
#[derive(Debug, Clone, Copy)]
struct Row {
    dof: usize,
    lo: f64,
    hi: f64,
    stop: Option<f64>,
    lambda: f64,
}

/// One arm: its model, working memory and state.
#[derive(Debug)]
struct Tree {
    model: ArticulatedModel,
    /// In a `RefCell` because a link pose (`&self`) fills the joint transforms that the
    /// next substep's ABA then reuses.
    data: RefCell<ArticulatedData>,
    q: Vec<f64>,
    qd: Vec<f64>,
    qdd: Vec<f64>,
    limits: Vec<Option<[f64; 2]>>,
    friction: Vec<f64>,
    zero_loads: Vec<DofLoad>,
    wrenches: Vec<ExternalWrench>,
    rows: Vec<Row>,
    /// Columns of `W = (M + h·D)⁻¹`, n per DoF (only the constrained DoFs' are filled).
    w: Vec<f64>,
    unit: Vec<f64>,
}

/// The articulated engine: every arm an O(n) articulated-body model (see the module
/// documentation for the substep).
#[derive(Debug)]
pub struct ArticulatedWorld {
    gravity_m_s2: [f64; 3],
    arms: Vec<Tree>,
    stop_penetrated: u64,
}

impl ArticulatedWorld {
    /// An empty world under `gravity_m_s2` (world frame); arms come from
    /// [`Engine::add_arm`].
    pub fn new(gravity_m_s2: [f64; 3]) -> Self {
        ArticulatedWorld {
            gravity_m_s2,
            arms: Vec::new(),
            stop_penetrated: 0,
        }
    }

    /// See [`crate::physics::Physics::robot_accelerations`].
    pub fn robot_accelerations(&self, q: &[f64], qd: &[f64], tau: &[f64], qdd: &mut [f64]) {
        let t = &self.arms[0];
        let data = &mut t.data.borrow_mut();
        // An explicit method never evaluates twice at one state: keeping the first pass
        // for a repeat (as the extrapolation's runs do) would only cost its copy.
        data.unpin_next_pass();
        t.model.forward(data, q, qd, tau, &[], qdd);
    }
}

impl Tree {
    fn new(model: ArticulatedModel, arm: &ArmModel, q0: &[f64], qd0: &[f64]) -> Self {
        let n = model.ndofs();
        let limits = (0..n)
            .map(|i| arm.joints[model.dof_joint(i).0].end_stops())
            .collect();
        Tree {
            data: RefCell::new(ArticulatedData::new(&model)),
            q: q0.to_vec(),
            qd: qd0.to_vec(),
            qdd: vec![0.0; n],
            limits,
            friction: vec![0.0; n],
            zero_loads: vec![DofLoad::default(); n],
            wrenches: Vec::new(),
            rows: Vec::with_capacity(2 * n),
            w: vec![0.0; n * n],
            unit: vec![0.0; n],
            model,
        }
    }

    /// The impulse rows of this substep, from the state at its start.
    fn collect_rows(&mut self, h: f64) {
        self.rows.clear();
        for i in 0..self.q.len() {
            if self.friction[i] > 0.0 {
                let bound = self.friction[i] * h;
                self.rows.push(Row {
                    dof: i,
                    lo: -bound,
                    hi: bound,
                    stop: None,
                    lambda: 0.0,
                });
            }
            let Some([lo, hi]) = self.limits[i] else {
                continue;
            };
            let q = self.q[i];
            if q >= hi - STOP_CONTACT_BAND {
                self.rows.push(Row {
                    dof: i,
                    lo: f64::NEG_INFINITY,
                    hi: 0.0,
                    stop: Some(hi),
                    lambda: 0.0,
                });
            } else if q <= lo + STOP_CONTACT_BAND {
                self.rows.push(Row {
                    dof: i,
                    lo: 0.0,
                    hi: f64::INFINITY,
                    stop: Some(lo),
                    lambda: 0.0,
                });
            }
        }
    }

    /// Solves the impulse rows on `self.qd` (the velocity before impulses on entry, after
    /// them on return) by projected Gauss–Seidel.
    fn apply_impulses(&mut self) {
        if self.rows.is_empty() {
            return;
        }
        let n = self.q.len();
        // One column of W per constrained DoF (a DoF with two rows shares it).
        for r in 0..self.rows.len() {
            let dof = self.rows[r].dof;
            if self.rows[..r].iter().any(|o| o.dof == dof) {
                continue;
            }
            self.unit.fill(0.0);
            self.unit[dof] = 1.0;
            let col = &mut self.w[dof * n..(dof + 1) * n];
            self.model
                .solve_factored(self.data.get_mut(), &self.unit, col);
        }
        for _ in 0..MAX_SWEEPS {
            let mut change: f64 = 0.0;
            for r in 0..self.rows.len() {
                let row = self.rows[r];
                let col = &self.w[row.dof * n..(row.dof + 1) * n];
                let wii = col[row.dof];
                let lambda = (row.lambda - self.qd[row.dof] / wii).clamp(row.lo, row.hi);
                let d = lambda - row.lambda;
                if d != 0.0 {
                    for (v, c) in self.qd.iter_mut().zip(col) {
                        *v += c * d;
                    }
                    self.rows[r].lambda = lambda;
                    change = change.max((d * wii).abs());
                }
            }
            // Converged when no row moves its own velocity by more than round-off.
            let scale = self.qd.iter().fold(1.0_f64, |m, v| m.max(v.abs()));
            if change <= 4.0 * f64::EPSILON * scale {
                break;
            }
        }
    }

    fn step(&mut self, h: f64, loads: Option<&[DofLoad]>, wrenches: &[LinkWrench], arm: ArmId) {
        let n = self.q.len();
        if n == 0 {
            return;
        }
        self.wrenches.clear();
        self.wrenches.extend(
            wrenches
                .iter()
                .filter(|w| w.arm == arm)
                .map(ExternalWrench::from),
        );
        self.collect_rows(h);
        let loads = match loads {
            Some(l) if !l.is_empty() => l,
            _ => &self.zero_loads,
        };
        self.model.forward_implicit(
            self.data.get_mut(),
            h,
            &self.q,
            &self.qd,
            loads,
            &self.wrenches,
            &mut self.qdd,
        );
        for (v, a) in self.qd.iter_mut().zip(&self.qdd) {
            *v += h * a;
        }
        self.apply_impulses();
        for (q, v) in self.q.iter_mut().zip(&self.qd) {
            *q += h * v;
        }
        // A DoF that started past its stop is put back on it: a position projection, so
        // that the correction does not depend on h (a velocity that closed the gap within
        // the substep would grow as 1/h on the stepper's short pieces).
        for row in &self.rows {
            if let Some(stop) = row.stop {
                let q = &mut self.q[row.dof];
                if (row.hi == 0.0 && *q > stop) || (row.lo == 0.0 && *q < stop) {
                    *q = stop;
                }
            }
        }
    }
}

impl Engine for ArticulatedWorld {
    fn add_arm(
        &mut self,
        model: &ArmModel,
        q0: &[f64],
        qd0: &[f64],
    ) -> Result<ArmId, PhysicsError> {
        let n = model.moving_joints().count();
        let m = ArticulatedModel::new(model, self.gravity_m_s2, &vec![0.0; n])?;
        self.arms.push(Tree::new(m, model, q0, qd0));
        Ok(ArmId(self.arms.len() - 1))
    }

    fn n_arms(&self) -> usize {
        self.arms.len()
    }

    fn arm_ndofs(&self, arm: ArmId) -> usize {
        self.arms[arm.0].q.len()
    }

    fn dof_joint(&self, arm: ArmId, i: usize) -> JointId {
        self.arms[arm.0].model.dof_joint(i)
    }

    fn set_arm_state(&mut self, arm: ArmId, q: &[f64], qd: &[f64]) {
        let t = &mut self.arms[arm.0];
        t.q.copy_from_slice(q);
        t.qd.copy_from_slice(qd);
        // A state set from outside is a step's start that a stepper may run from again.
        t.data.get_mut().pin_next_pass();
    }

    fn arm_q(&self, arm: ArmId, i: usize) -> f64 {
        self.arms[arm.0].q[i]
    }

    fn arm_qd(&self, arm: ArmId, i: usize) -> f64 {
        self.arms[arm.0].qd[i]
    }

    fn limits(&self, i: usize) -> Option<[f64; 2]> {
        self.arms[0].limits[i]
    }

    fn take_stop_penetrations(&mut self) -> u64 {
        std::mem::take(&mut self.stop_penetrated)
    }

    fn arm_link_pose(&self, arm: ArmId, link: usize) -> Isometry3<f64> {
        let t = &self.arms[arm.0];
        t.model.link_pose(&mut t.data.borrow_mut(), &t.q, link)
    }

    fn arm_link_frame(&self, arm: ArmId, link: usize) -> (Matrix3<f64>, Vector3<f64>) {
        let t = &self.arms[arm.0];
        t.model.link_frame(&mut t.data.borrow_mut(), &t.q, link)
    }

    fn set_dry_friction(&mut self, friction: &[f64]) {
        self.arms[0].friction.copy_from_slice(friction);
    }

    fn set_armature(&mut self, armature: &[f64]) -> Result<(), PhysicsError> {
        let t = &mut self.arms[0];
        t.model = t.model.clone().with_armature(armature)?;
        Ok(())
    }

    fn step_arms(&mut self, h: f64, loads: &[&[DofLoad]], wrenches: &[LinkWrench]) {
        // A DoF that starts the substep past a stop was reached late: the stepper hears.
        if let Some(robot) = self.arms.first() {
            for (i, lim) in robot.limits.iter().enumerate() {
                if let Some([lo, hi]) = lim {
                    let q = robot.q[i];
                    if q < lo - STOP_CONTACT_BAND || q > hi + STOP_CONTACT_BAND {
                        self.stop_penetrated |= 1 << i.min(63);
                    }
                }
            }
        }
        for (a, tree) in self.arms.iter_mut().enumerate() {
            tree.step(h, loads.get(a).copied(), wrenches, ArmId(a));
        }
    }
}
