//! The forward passes every algorithm shares: body poses, velocities, and the external
//! wrenches brought into body coordinates; plus the link poses and the energy.

use super::spatial::{Force, Motion, Transform};
use super::{ArticulatedData, ArticulatedModel, DofKind, ExternalWrench};
use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};

impl ArticulatedModel {
    /// Each body's transform from its parent at `q`, `ⁱX_λ = X_J(q)·ᴶX_λ`: the joint motion
    /// is URDF's, `tree · Rot(axis, q)` or `tree · Trans(axis·q)`, the same motion as
    /// [`crate::model::ArmModel::link_poses`], written as rotation matrices (one sin_cos
    /// per joint, no quaternions) because every algorithm starts here.
    pub(super) fn positions(&self, data: &mut ArticulatedData, q: &[f64]) {
        assert_eq!(q.len(), self.bodies.len(), "one q per DoF");
        if data.x_valid && data.x_q[..] == q[..] {
            return;
        }
        data.x_q.copy_from_slice(q);
        data.x_valid = true;
        if data.pin.valid && data.pin.q[..] == q[..] {
            data.x.copy_from_slice(&data.pin.x);
            data.world.copy_from_slice(&data.pin.world);
            data.world_valid = true;
            data.link_valid.fill(false);
            return;
        }
        data.world_valid = false;
        for (i, b) in self.bodies.iter().enumerate() {
            data.x[i] = match b.kind {
                DofKind::Revolute => {
                    let (s, c) = q[i].sin_cos();
                    Transform {
                        e: b.tree.e * c - b.rot_skew * s + b.rot_axial * (1.0 - c),
                        r: b.tree.r,
                    }
                }
                // The slide is along the axis in the joint frame: b.tree.eᵀ·axis·q in the
                // parent's coordinates.
                DofKind::Prismatic => Transform {
                    e: b.tree.e,
                    r: b.tree.r + b.tree.e.tr_mul(&(b.axis * q[i])),
                },
            };
        }
    }

    /// `ⁱX_0` of every body from the `ⁱX_λ` of [`Self::positions`]: for the wrenches, the
    /// link poses and the potential energy, which need the world.
    pub(super) fn world_frames(&self, data: &mut ArticulatedData) {
        if data.world_valid {
            return;
        }
        data.world_valid = true;
        data.link_valid.fill(false);
        for (i, b) in self.bodies.iter().enumerate() {
            let x = data.x[i];
            data.world[i] = match b.parent {
                Some(p) => {
                    let w = data.world[p];
                    Transform {
                        e: x.e * w.e,
                        r: w.r + w.e.tr_mul(&x.r),
                    }
                }
                None => x,
            };
        }
    }

    /// The world pose of body `b` as an isometry (`p_world = R·p_body + t`).
    fn body_pose(data: &ArticulatedData, b: usize) -> Isometry3<f64> {
        let w = &data.world[b];
        Isometry3::from_parts(
            Translation3::from(w.r),
            UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(
                w.e.transpose(),
            )),
        )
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

    /// Sums the external wrenches per body, in body coordinates (and, if there are any,
    /// fills the world frames). Needs [`Self::positions`] first.
    ///
    /// # Panics
    /// If a wrench names a link the model does not have.
    pub(super) fn external(&self, data: &mut ArticulatedData, wrenches: &[ExternalWrench]) {
        data.fext.fill(Force::zero());
        if wrenches.is_empty() {
            return;
        }
        self.world_frames(data);
        for w in wrenches {
            let Some(b) = self.links[w.link].body else {
                continue;
            };
            let x = &data.world[b];
            let f = Vector3::from(w.force_n);
            // Moment about the body origin, taken in the world before rotating: the lever
            // p − r is short where a moment about the world origin would be long.
            let n = Vector3::from(w.torque_nm) + (Vector3::from(w.point_m) - x.r).cross(&f);
            data.fext[b] += Force::new(x.e * n, x.e * f);
        }
    }

    /// Sums the external wrenches per body in world coordinates about the world origin
    /// (the world-frame ABA's form): the force f at p with couple τ is `[τ + p × f; f]`.
    /// Needs [`Self::world_frames`] first.
    ///
    /// # Panics
    /// If a wrench names a link the model does not have.
    pub(super) fn external_world(&self, data: &mut ArticulatedData, wrenches: &[ExternalWrench]) {
        data.fext.fill(Force::zero());
        for w in wrenches {
            let Some(b) = self.links[w.link].body else {
                continue;
            };
            let f = Vector3::from(w.force_n);
            let n = Vector3::from(w.torque_nm) + Vector3::from(w.point_m).cross(&f);
            data.fext[b] += Force::new(n, f);
        }
    }

    /// The world pose of one URDF link (by `LinkId` index) at `q`: what the cuffs need
    /// after every substep, without the poses of every other link.
    pub fn link_pose(&self, data: &mut ArticulatedData, q: &[f64], link: usize) -> Isometry3<f64> {
        let p = &self.links[link];
        match p.body {
            Some(b) => {
                self.positions(data, q);
                self.world_frames(data);
                if !data.link_valid[link] {
                    data.link_poses[link] = Self::body_pose(data, b) * p.offset;
                    data.link_valid[link] = true;
                }
                data.link_poses[link]
            }
            None => p.offset,
        }
    }

    /// The world frame of one URDF link at `q`: its rotation (link to world coordinates)
    /// and its origin in the world, m — [`Self::link_pose`] without the quaternion, which
    /// the cuffs do not need every substep.
    pub fn link_frame(
        &self,
        data: &mut ArticulatedData,
        q: &[f64],
        link: usize,
    ) -> (Matrix3<f64>, Vector3<f64>) {
        let p = &self.links[link];
        match p.body {
            Some(b) => {
                self.positions(data, q);
                self.world_frames(data);
                // `world.e` maps world to body coordinates, so body to world is its
                // transpose; the offset is the link's fixed pose in the body frame.
                let w = &data.world[b];
                if p.offset_identity {
                    return (w.e.transpose(), w.r);
                }
                (
                    w.e.tr_mul(&p.offset_rot),
                    w.r + w.e.tr_mul(&p.offset.translation.vector),
                )
            }
            None => (p.offset_rot, p.offset.translation.vector),
        }
    }

    /// The world pose of every URDF link at `q` (by `LinkId` index), fixed links
    /// included; also kept in [`ArticulatedData::link_poses`].
    pub fn link_poses<'d>(&self, data: &'d mut ArticulatedData, q: &[f64]) -> &'d [Isometry3<f64>] {
        self.positions(data, q);
        self.world_frames(data);
        for (l, p) in self.links.iter().enumerate() {
            data.link_poses[l] = match p.body {
                Some(b) => Self::body_pose(data, b) * p.offset,
                None => p.offset,
            };
        }
        data.link_valid.fill(true);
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
        self.world_frames(data);
        let com_height =
            |b: &super::Body, w: &Transform| self.gravity.dot(&(w.r + w.e.tr_mul(&b.mass.com_m)));
        -self
            .bodies
            .iter()
            .zip(&data.world)
            .map(|(b, w)| b.mass.mass_kg * com_height(b, w))
            .sum::<f64>()
    }

    /// Kinetic plus potential energy at (q, q̇), J: conserved by the true motion of an
    /// undamped arm under no load.
    pub fn energy(&self, data: &mut ArticulatedData, q: &[f64], qd: &[f64]) -> f64 {
        self.kinetic_energy(data, q, qd) + self.potential_energy(data, q)
    }
}
