//! The forward passes every algorithm shares: body poses, velocities, and the external
//! wrenches brought into body coordinates; plus the link poses and the energy.

use super::spatial::{Force, Motion, Transform};
use super::{ArticulatedData, ArticulatedModel, DofKind, ExternalWrench};
use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};

impl ArticulatedModel {
    /// Poses at `q`: each body in its parent (`local`, and as the Plücker transform `x`)
    /// and in the world. The joint motion is URDF's, `tree · Rot(axis, q)` or
    /// `tree · Trans(axis·q)`, the same expression as [`crate::model::ArmModel::link_poses`].
    pub(super) fn positions(&self, data: &mut ArticulatedData, q: &[f64]) {
        assert_eq!(q.len(), self.bodies.len(), "one q per DoF");
        for (i, b) in self.bodies.iter().enumerate() {
            let motion = match b.kind {
                DofKind::Revolute => Isometry3::from_parts(
                    Translation3::identity(),
                    UnitQuaternion::from_axis_angle(&Unit::new_unchecked(b.axis), q[i]),
                ),
                DofKind::Prismatic => Isometry3::from_parts(
                    Translation3::from(b.axis * q[i]),
                    UnitQuaternion::identity(),
                ),
            };
            let local = b.tree * motion;
            data.local[i] = local;
            data.x[i] = Transform::from_pose(&local);
            data.world[i] = match b.parent {
                Some(p) => data.world[p] * local,
                None => local,
            };
        }
    }

    /// Body velocities `vᵢ = ⁱX_λ·v_λ + Sᵢ·q̇ᵢ` and velocity-product accelerations
    /// `cᵢ = vᵢ × Sᵢ·q̇ᵢ` (Featherstone eq. 7.37 with a constant S in body coordinates).
    /// Needs [`Self::positions`] first.
    pub(super) fn velocities(&self, data: &mut ArticulatedData, qd: &[f64]) {
        assert_eq!(qd.len(), self.bodies.len(), "one q̇ per DoF");
        for (i, b) in self.bodies.iter().enumerate() {
            let vj = b.s * qd[i];
            let vp = match b.parent {
                Some(p) => data.x[i].apply_motion(&data.v[p]),
                None => Motion::zero(),
            };
            data.v[i] = vp + vj;
            data.c[i] = data.v[i].cross_motion(&vj);
        }
    }

    /// The parent's acceleration in body i's coordinates; the root accelerates at −g, which
    /// puts gravity on every body without a separate force (Featherstone §5.3).
    pub(super) fn parent_acceleration(&self, data: &ArticulatedData, i: usize) -> Motion {
        match self.bodies[i].parent {
            Some(p) => data.x[i].apply_motion(&data.a[p]),
            None => data.x[i].apply_motion(&Motion::new(Vector3::zeros(), -self.gravity)),
        }
    }

    /// Sums the external wrenches per body, in body coordinates. Needs
    /// [`Self::positions`] first.
    ///
    /// # Panics
    /// If a wrench names a link the model does not have.
    pub(super) fn external(&self, data: &mut ArticulatedData, wrenches: &[ExternalWrench]) {
        data.fext.fill(Force::zero());
        for w in wrenches {
            let Some(b) = self.links[w.link].body else {
                continue;
            };
            let pose = &data.world[b];
            let f = Vector3::from(w.force_n);
            // Moment about the body origin, taken in the world before rotating: the lever
            // p − t is short where a moment about the world origin would be long.
            let n = Vector3::from(w.torque_nm)
                + (Vector3::from(w.point_m) - pose.translation.vector).cross(&f);
            data.fext[b] += Force::new(
                pose.rotation.inverse_transform_vector(&n),
                pose.rotation.inverse_transform_vector(&f),
            );
        }
    }

    /// The world pose of every URDF link at `q` (by `LinkId` index), fixed links
    /// included; also kept in [`ArticulatedData::link_poses`].
    pub fn link_poses<'d>(&self, data: &'d mut ArticulatedData, q: &[f64]) -> &'d [Isometry3<f64>] {
        self.positions(data, q);
        for (pose, p) in data.link_poses.iter_mut().zip(&self.links) {
            *pose = match p.body {
                Some(b) => data.world[b] * p.offset,
                None => p.offset,
            };
        }
        &data.link_poses
    }

    /// Kinetic energy at (q, q̇), J: `½·Σ vᵢᵀ·Iᵢ·vᵢ` over the bodies plus `½·Σ aᵢ·q̇ᵢ²` of
    /// the armature.
    pub fn kinetic_energy(&self, data: &mut ArticulatedData, q: &[f64], qd: &[f64]) -> f64 {
        self.positions(data, q);
        self.velocities(data, qd);
        let bodies: f64 = self
            .bodies
            .iter()
            .zip(&data.v)
            .map(|(b, v)| 0.5 * v.dot(&b.inertia.mul_motion(v)))
            .sum();
        let rotors: f64 = self
            .armature
            .iter()
            .zip(qd)
            .map(|(a, v)| 0.5 * a * v * v)
            .sum();
        bodies + rotors
    }

    /// Gravitational potential energy at q, J: `−Σ mᵢ·g·cᵢ` over the moving bodies (links
    /// welded to the root add a constant and are left out).
    pub fn potential_energy(&self, data: &mut ArticulatedData, q: &[f64]) -> f64 {
        self.positions(data, q);
        -self
            .bodies
            .iter()
            .zip(&data.world)
            .map(|(b, w)| {
                b.mass.mass_kg
                    * self
                        .gravity
                        .dot(&w.transform_point(&b.mass.com_m.into()).coords)
            })
            .sum::<f64>()
    }

    /// Kinetic plus potential energy at (q, q̇), J: conserved by the true motion of an
    /// undamped arm under no load.
    pub fn energy(&self, data: &mut ArticulatedData, q: &[f64], qd: &[f64]) -> f64 {
        self.kinetic_energy(data, q, qd) + self.potential_energy(data, q)
    }
}
