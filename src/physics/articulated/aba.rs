//! Forward dynamics by the articulated-body algorithm (Featherstone, *Rigid Body Dynamics
//! Algorithms*, 2008, ch. 7, Table 7.1), explicit and with implicit joint damping.

use super::{spatial, ArticulatedData, ArticulatedModel, ExternalWrench};
use crate::physics::DofLoad;

impl ArticulatedModel {
    /// Joint accelerations `qdd` (rad/s² or m/s²) at (q, q̇) under applied generalised
    /// forces `tau` (N·m or N) and external `wrenches`: the solution of
    /// `(M(q) + diag(armature))·q̈ = τ − b·q̇ − C(q, q̇) + Σ Jᵀ·w`, in O(n), without forming
    /// M. Joint damping b acts explicitly, at the current q̇.
    ///
    /// # Panics
    /// If a slice does not have one entry per DoF, or a wrench names a link the model does
    /// not have.
    pub fn forward(
        &self,
        data: &mut ArticulatedData,
        q: &[f64],
        qd: &[f64],
        tau: &[f64],
        wrenches: &[ExternalWrench],
        qdd: &mut [f64],
    ) {
        assert_eq!(tau.len(), self.bodies.len(), "one τ per DoF");
        for i in 0..self.bodies.len() {
            data.tau[i] = tau[i] - self.damping[i] * qd[i];
            data.diag[i] = self.armature[i];
        }
        self.aba(data, q, qd, wrenches, qdd);
    }

    /// Joint accelerations for a step of length `h` (s) under the run loop's affine loads
    /// (see [`DofLoad`]): generalised force `loadᵢ.force − dᵢ·q̇ᵢ⁺` with
    /// `dᵢ = loadᵢ.damping + bᵢ` (the model's own damping b treated the same way) and
    /// `q̇⁺ = q̇ + h·q̈` the end-of-step velocity of a backward-Euler velocity update.
    ///
    /// Substituting q̇⁺ gives `(M + diag(armature) + h·diag(d))·q̈ = force − d·q̇ − C + Σ Jᵀ·w`:
    /// the implicit term is diagonal in joint space, which the ABA takes exactly as extra
    /// armature (each joint's pivot `Dᵢ = Sᵢᵀ·Iᴬᵢ·Sᵢ + armatureᵢ + h·dᵢ`), so the implicit
    /// solve costs what an explicit one does. A model built with damping b and loads that
    /// also carry b count it twice: give it in one place only.
    ///
    /// # Panics
    /// As [`Self::forward`].
    #[allow(clippy::too_many_arguments)]
    pub fn forward_implicit(
        &self,
        data: &mut ArticulatedData,
        h: f64,
        q: &[f64],
        qd: &[f64],
        loads: &[DofLoad],
        wrenches: &[ExternalWrench],
        qdd: &mut [f64],
    ) {
        assert_eq!(loads.len(), self.bodies.len(), "one load per DoF");
        for i in 0..self.bodies.len() {
            let d = self.damping[i] + loads[i].damping;
            data.tau[i] = loads[i].force - d * qd[i];
            data.diag[i] = self.armature[i] + h * d;
        }
        self.aba(data, q, qd, wrenches, qdd);
    }

    /// The three passes of Table 7.1 with `data.tau` the generalised force and `data.diag`
    /// the joint-space diagonal added to each pivot.
    ///
    /// Why a diagonal term is exact: joint i's equation is `τᵢ − diagᵢ·q̈ᵢ = Sᵢᵀ·fᵢ` with
    /// `fᵢ = Iᴬᵢ·aᵢ + pᴬᵢ` and `aᵢ = a'ᵢ + Sᵢ·q̈ᵢ`, so
    /// `q̈ᵢ = (τᵢ − Sᵢᵀ·(Iᴬᵢ·a'ᵢ + pᴬᵢ)) / (Sᵢᵀ·Iᴬᵢ·Sᵢ + diagᵢ)`; the rest of the
    /// derivation (eqs. 7.19–7.26) is unchanged with Dᵢ in place of `Sᵢᵀ·Iᴬᵢ·Sᵢ`.
    fn aba(
        &self,
        data: &mut ArticulatedData,
        q: &[f64],
        qd: &[f64],
        wrenches: &[ExternalWrench],
        qdd: &mut [f64],
    ) {
        assert_eq!(qdd.len(), self.bodies.len(), "one q̈ per DoF");
        self.positions(data, q);
        self.velocities(data, qd);
        self.external(data, wrenches);
        // Pass 1 (the velocities above) ends with each body's own inertia and bias force.
        for (i, b) in self.bodies.iter().enumerate() {
            data.ia[i] = b.inertia;
            let v = data.v[i];
            data.pa[i] = v.cross_force(&b.inertia.mul_motion(&v)) - data.fext[i];
        }
        // Pass 2, leaves to root: articulated inertias and bias forces.
        for (i, b) in self.bodies.iter().enumerate().rev() {
            let u = data.ia[i].mul_motion(&b.s);
            let d = b.s.dot(&u) + data.diag[i];
            let uu = data.tau[i] - b.s.dot(&data.pa[i]);
            data.u[i] = u;
            data.d[i] = d;
            data.uu[i] = uu;
            if let Some(p) = b.parent {
                let ia = data.ia[i].minus_rank_one(&u, d);
                let pa = data.pa[i] + ia.mul_motion(&data.c[i]) + u * (uu / d);
                let x = data.x[i];
                data.ia[p] += x.inertia_to_parent(&ia);
                data.pa[p] += x.inv_apply_force(&pa);
            }
        }
        // Pass 3, root to leaves: accelerations.
        for (i, b) in self.bodies.iter().enumerate() {
            let a = self.parent_acceleration(data, i) + data.c[i];
            qdd[i] = (data.uu[i] - a.dot(&data.u[i])) / data.d[i];
            data.a[i] = a + b.s * qdd[i];
        }
    }

    /// Solves `(M(q) + diag)·x = rhs` with the factorisation the last [`Self::forward`] or
    /// [`Self::forward_implicit`] call left in `data` (same q, and for the implicit call the
    /// same h and loads): the response of the joint accelerations to generalised forces
    /// `rhs` alone, in O(n) and without forming M. Used for the impulses of end stops and
    /// dry friction, which must see the same `M + h·D` as the step they correct.
    ///
    /// With no velocity, gravity or wrench, the bias forces of pass 2 come from `rhs` alone
    /// and pass 3 starts from a resting root; the articulated inertias, `U` and the pivots
    /// `D` of the last call are reused as they are.
    ///
    /// # Panics
    /// If a slice does not have one entry per DoF.
    pub fn solve_factored(&self, data: &mut ArticulatedData, rhs: &[f64], x: &mut [f64]) {
        let n = self.bodies.len();
        assert!(rhs.len() == n && x.len() == n, "one entry per DoF");
        data.sb.fill(spatial::Force::zero());
        for (i, b) in self.bodies.iter().enumerate().rev() {
            let uu = rhs[i] - b.s.dot(&data.sb[i]);
            data.su[i] = uu;
            if let Some(p) = b.parent {
                let pa = data.sb[i] + data.u[i] * (uu / data.d[i]);
                let f = data.x[i].inv_apply_force(&pa);
                data.sb[p] += f;
            }
        }
        for (i, b) in self.bodies.iter().enumerate() {
            let a = match b.parent {
                Some(p) => data.x[i].apply_motion(&data.sa[p]),
                None => spatial::Motion::zero(),
            };
            x[i] = (data.su[i] - a.dot(&data.u[i])) / data.d[i];
            data.sa[i] = a + b.s * x[i];
        }
    }
}
