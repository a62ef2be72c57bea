//! Forward dynamics by the articulated-body algorithm (Featherstone, *Rigid Body Dynamics
//! Algorithms*, 2008, ch. 7, Table 7.1), explicit and with implicit joint damping.

use super::spatial::{self, Force, Inertia, Motion};
use super::{ArticulatedData, ArticulatedModel, DofKind, ExternalWrench};
use crate::physics::DofLoad;
use nalgebra::Vector3;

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
    /// the joint-space diagonal added to each pivot, in world coordinates.
    ///
    /// Why a diagonal term is exact: joint i's equation is `τᵢ − diagᵢ·q̈ᵢ = Sᵢᵀ·fᵢ` with
    /// `fᵢ = Iᴬᵢ·aᵢ + pᴬᵢ` and `aᵢ = a'ᵢ + Sᵢ·q̈ᵢ`, so
    /// `q̈ᵢ = (τᵢ − Sᵢᵀ·(Iᴬᵢ·a'ᵢ + pᴬᵢ)) / (Sᵢᵀ·Iᴬᵢ·Sᵢ + diagᵢ)`; the rest of the
    /// derivation (eqs. 7.19–7.26) is unchanged with Dᵢ in place of `Sᵢᵀ·Iᴬᵢ·Sᵢ`.
    ///
    /// Why world coordinates (Featherstone §7.3 states the algorithm in any coordinates;
    /// MuJoCo runs its recursions in the world too): every spatial quantity is expressed
    /// about the world origin in world axes, so the backward pass adds a child's
    /// articulated inertia to its parent's as it is, where body coordinates need the
    /// congruence `ᴮX_Aᵀ·I·ᴮX_A` of a full articulated inertia per body (the costliest
    /// call of the body-frame form). What replaces it is cheaper: each body's *rigid*
    /// inertia in the world from its mass, centre of mass and `R·I_c·Rᵀ` (the
    /// translational block stays m·1), and each joint's S in the world (`[a; o × a]` for
    /// a revolute axis a through o, `[0; a]` for a prismatic one). The world frames are
    /// needed every substep anyway (the cuffs' link poses, the wrenches). The other
    /// algorithms (RNEA, CRBA, the energy) keep body coordinates, so the two forms check
    /// each other in the tests.
    fn aba(
        &self,
        data: &mut ArticulatedData,
        q: &[f64],
        qd: &[f64],
        wrenches: &[ExternalWrench],
        qdd: &mut [f64],
    ) {
        assert_eq!(qdd.len(), self.bodies.len(), "one q̈ per DoF");
        assert_eq!(qd.len(), self.bodies.len(), "one q̇ per DoF");
        if self.all_alone && wrenches.is_empty() {
            self.lone_forward(data, q, qdd);
            return;
        }
        self.positions(data, q);
        self.world_frames(data);
        self.external_world(data, wrenches);
        let pinned = data.pin.valid
            && data.pin.q[..] == q[..]
            && data.pin.qd[..] == qd[..]
            && data.pin.wrenches[..] == wrenches[..];
        if pinned {
            data.sw.copy_from_slice(&data.pin.sw);
            data.v.copy_from_slice(&data.pin.v);
            data.c.copy_from_slice(&data.pin.c);
            data.ia.copy_from_slice(&data.pin.ia);
            data.pa.copy_from_slice(&data.pin.pa);
            data.u.copy_from_slice(&data.pin.u);
        } else {
            self.first_pass(data, qd);
            if data.pin_next {
                let pin = &mut data.pin;
                pin.q.copy_from_slice(q);
                pin.qd.copy_from_slice(qd);
                pin.wrenches.clear();
                pin.wrenches.extend_from_slice(wrenches);
                pin.x.copy_from_slice(&data.x);
                pin.world.copy_from_slice(&data.world);
                pin.sw.copy_from_slice(&data.sw);
                pin.v.copy_from_slice(&data.v);
                pin.c.copy_from_slice(&data.c);
                pin.ia.copy_from_slice(&data.ia);
                pin.pa.copy_from_slice(&data.pa);
                pin.u.copy_from_slice(&data.u);
                pin.valid = true;
            }
        }
        data.pin_next = false;
        self.later_passes(data, qdd);
    }

    /// The ABA for bodies that are all [`super::Body::alone`], without wrenches: each
    /// body's closed form (see `LoneDynamics`). The pivots are kept for `solve_factored`
    /// and the pivot check, which for a body without parent or children need nothing else.
    fn lone_forward(&self, data: &mut ArticulatedData, q: &[f64], qdd: &mut [f64]) {
        assert_eq!(q.len(), self.bodies.len(), "one q per DoF");
        for (i, b) in self.bodies.iter().enumerate() {
            let l = &b.lone;
            let gravity = match b.kind {
                DofKind::Revolute => {
                    let (s, c) = q[i].sin_cos();
                    l.gravity_cos * c + l.gravity_sin * s + l.gravity_const
                }
                DofKind::Prismatic => l.gravity_const,
            };
            let d = l.inertia + data.diag[i];
            data.d[i] = d;
            qdd[i] = (data.tau[i] + gravity) / d;
        }
        data.pin_next = false;
    }

    /// Pass 1, root to leaves: S, velocities, velocity products, rigid inertias and bias
    /// forces, all in the world. Needs the world frames and the wrenches first.
    fn first_pass(&self, data: &mut ArticulatedData, qd: &[f64]) {
        for (i, b) in self.bodies.iter().enumerate() {
            let w = &data.world[i];
            // Body to world rotation R = ⁱE₀ᵀ; the body origin in the world is w.r.
            let axis = w.e.tr_mul(&b.axis);
            let s = match b.kind {
                DofKind::Revolute => Motion::new(axis, w.r.cross(&axis)),
                DofKind::Prismatic => Motion::new(Vector3::zeros(), axis),
            };
            let vj = s * qd[i];
            let v = match b.parent {
                Some(p) => data.v[p] + vj,
                None => vj,
            };
            let com = w.r + w.e.tr_mul(&b.mass.com_m);
            let m = b.mass.mass_kg;
            if b.alone {
                // I·S from the rigid form (below) with I_c·ω = R·(I_c·a) for ω = R·a, so
                // no rotated tensor and no 6×6 inertia.
                let ic_s = match b.kind {
                    DofKind::Revolute => w.e.tr_mul(&b.ic_axis),
                    DofKind::Prismatic => Vector3::zeros(),
                };
                let p = (s.lin + s.ang.cross(&com)) * m;
                data.u[i] = Force::new(ic_s + com.cross(&p), p);
                // With v = S·q̇ the velocity product v × S·q̇ is zero, and the bias force
                // v ×* I·v = q̇²·(S ×* U) has no component along S (m·(m ×* f) = 0), which
                // is the only use a body with neither parent nor children makes of pᴬ: so
                // both are left out, exactly.
                data.sw[i] = s;
                data.v[i] = v;
                data.c[i] = Motion::zero();
                data.pa[i] = -data.fext[i];
                continue;
            }
            let momentum = {
                let ic = spatial::rotate_symmetric(&w.e, &b.mass.inertia_com_kgm2);
                data.ia[i] = Inertia::rigid_symmetric(m, &com, &ic);
                // The body's momentum from its centre of mass: m·v_c with v_c = v + ω × c,
                // and about the origin I_c·ω + c × m·v_c (the rigid form of I·v, fewer
                // products).
                let p = (v.lin + v.ang.cross(&com)) * m;
                Force::new(ic * v.ang + com.cross(&p), p)
            };
            data.sw[i] = s;
            data.v[i] = v;
            data.c[i] = v.cross_motion(&vj);
            data.pa[i] = v.cross_force(&momentum) - data.fext[i];
        }
    }

    /// Passes 2 and 3 of the world-frame ABA on the first pass's results, with `data.tau`
    /// and `data.diag`.
    fn later_passes(&self, data: &mut ArticulatedData, qdd: &mut [f64]) {
        // Pass 2, leaves to root: articulated inertias and bias forces.
        for (i, b) in self.bodies.iter().enumerate().rev() {
            let s = data.sw[i];
            let u = if b.alone {
                data.u[i]
            } else {
                data.ia[i].mul_motion(&s)
            };
            let d = s.dot(&u) + data.diag[i];
            let uu = data.tau[i] - s.dot(&data.pa[i]);
            data.u[i] = u;
            data.d[i] = d;
            data.uu[i] = uu;
            if let Some(p) = b.parent {
                let ia = data.ia[i].minus_rank_one(&u, d);
                let pa = data.pa[i] + ia.mul_motion(&data.c[i]) + u * (uu / d);
                data.ia[p] += ia;
                data.pa[p] += pa;
            }
        }
        // Pass 3, root to leaves: accelerations; the root accelerates at −g, which puts
        // gravity on every body without a separate force (Featherstone §5.3).
        let base = Motion::new(Vector3::zeros(), -self.gravity);
        for (i, b) in self.bodies.iter().enumerate() {
            let a = match b.parent {
                Some(p) => data.a[p],
                None => base,
            } + data.c[i];
            qdd[i] = (data.uu[i] - a.dot(&data.u[i])) / data.d[i];
            data.a[i] = a + data.sw[i] * qdd[i];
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
        if self.all_alone {
            // Bodies without parent or children: M + diag is the diagonal of the pivots
            // (the closed form may have left U and S unset).
            for i in 0..n {
                x[i] = rhs[i] / data.d[i];
            }
            return;
        }
        data.sb.fill(spatial::Force::zero());
        // World coordinates, as the last `aba` left U, D and S: no transforms.
        for (i, b) in self.bodies.iter().enumerate().rev() {
            let uu = rhs[i] - data.sw[i].dot(&data.sb[i]);
            data.su[i] = uu;
            if let Some(p) = b.parent {
                let pa = data.sb[i] + data.u[i] * (uu / data.d[i]);
                data.sb[p] += pa;
            }
        }
        for (i, b) in self.bodies.iter().enumerate() {
            let a = match b.parent {
                Some(p) => data.sa[p],
                None => spatial::Motion::zero(),
            };
            x[i] = (data.su[i] - a.dot(&data.u[i])) / data.d[i];
            data.sa[i] = a + data.sw[i] * x[i];
        }
    }
}
