//! Inverse dynamics by the recursive Newton–Euler algorithm (Featherstone, *Rigid Body
//! Dynamics Algorithms*, 2008, ch. 5, Table 5.1).

use super::{ArticulatedData, ArticulatedModel, ExternalWrench};

impl ArticulatedModel {
    /// The generalised forces `tau_out` (N·m or N) that give accelerations `qdd` at
    /// (q, q̇) under external `wrenches`:
    /// `τ = (M(q) + diag(armature))·q̈ + C(q, q̇) + b·q̇ − Σ Jᵀ·w`, the exact inverse of
    /// [`Self::forward`]. O(n).
    ///
    /// # Panics
    /// If a slice does not have one entry per DoF, or a wrench names a link the model does
    /// not have.
    pub fn inverse(
        &self,
        data: &mut ArticulatedData,
        q: &[f64],
        qd: &[f64],
        qdd: &[f64],
        wrenches: &[ExternalWrench],
        tau_out: &mut [f64],
    ) {
        let n = self.bodies.len();
        assert!(qdd.len() == n && tau_out.len() == n, "one q̈ and τ per DoF");
        self.positions(data, q);
        self.velocities(data, qd);
        self.external(data, wrenches);
        // Forward: accelerations (gravity as the root's −g) and each body's net force.
        for (i, b) in self.bodies.iter().enumerate() {
            let a = self.parent_acceleration(data, i) + data.c[i] + b.s * qdd[i];
            data.a[i] = a;
            let v = data.v[i];
            data.pa[i] =
                b.inertia.mul_motion(&a) + v.cross_force(&b.inertia.mul_motion(&v)) - data.fext[i];
        }
        // Backward: each joint carries its subtree's force; its projection is the torque.
        for (i, b) in self.bodies.iter().enumerate().rev() {
            let f = data.pa[i];
            tau_out[i] = b.s.dot(&f) + self.armature[i] * qdd[i] + self.damping[i] * qd[i];
            if let Some(p) = b.parent {
                data.pa[p] += data.x[i].inv_apply_force(&f);
            }
        }
    }
}
