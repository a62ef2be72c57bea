//! The joint-space mass matrix by the composite-rigid-body algorithm (Featherstone, *Rigid
//! Body Dynamics Algorithms*, 2008, ch. 6, Table 6.2).

use super::{ArticulatedData, ArticulatedModel};
use nalgebra::DMatrix;

impl ArticulatedModel {
    /// Writes `M(q) + diag(armature)` (kg·m², kg·m or kg), the matrix [`Self::forward`]
    /// inverts, into `out` (n × n, allocated once by the caller). O(n·d) for a tree of
    /// depth d: each column walks up its body's ancestors only.
    ///
    /// # Panics
    /// If `q` does not have one entry per DoF or `out` is not n × n.
    pub fn mass_matrix(&self, data: &mut ArticulatedData, q: &[f64], out: &mut DMatrix<f64>) {
        let n = self.bodies.len();
        assert_eq!(out.shape(), (n, n), "an n × n output");
        self.positions(data, q);
        // Composite inertias, leaves to root: each body plus everything below it.
        for (i, b) in self.bodies.iter().enumerate() {
            data.ia[i] = b.inertia;
        }
        for i in (0..n).rev() {
            if let Some(p) = self.bodies[i].parent {
                let ic = data.x[i].inertia_to_parent(&data.ia[i]);
                data.ia[p] += ic;
            }
        }
        out.fill(0.0);
        for (i, b) in self.bodies.iter().enumerate() {
            // F = Iᶜᵢ·Sᵢ is the force that joint i's unit acceleration needs; carried up to
            // each ancestor j, its projection on Sⱼ is the coupling Hᵢⱼ.
            let mut f = data.ia[i].mul_motion(&b.s);
            out[(i, i)] = b.s.dot(&f) + self.armature[i];
            let mut j = i;
            while let Some(p) = self.bodies[j].parent {
                f = data.x[j].inv_apply_force(&f);
                j = p;
                let h = self.bodies[j].s.dot(&f);
                out[(i, j)] = h;
                out[(j, i)] = h;
            }
        }
    }
}
