//! An independent reference for the arm's rigid-body dynamics: the recursive Newton–Euler
//! algorithm on the immutable [`ArmModel`] (Luh, Walker & Paul 1980; Featherstone,
//! *Rigid Body Dynamics Algorithms*, 2008, ch. 5), integrated by classical RK4.
//!
//! It shares nothing with rapier (no reduced-coordinate solver, no constraint impulses), so
//! it can check rapier's trajectories: at a small step it is accurate to ~1e-12 rad over
//! seconds. It is meant for checks and benchmarks, not for speed (O(n²) RNEA calls per
//! evaluation).
//!
//! Conventions are the URDF's and svasim's: each moving joint's coordinate is a rotation
//! about (or translation along) its axis in the joint frame, the root link is fixed to the
//! world, and gravity is a world vector. Joint damping acts as −b·q̇.

use crate::model::{ArmModel, JointKind};
use nalgebra::{DMatrix, DVector, Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};

/// The dynamics of an arm, ready to evaluate (immutable).
#[derive(Debug, Clone)]
pub struct Dynamics {
    joints: Vec<RefJoint>,
    /// DoF index → joint index.
    dof_joint: Vec<usize>,
    gravity: Vector3<f64>,
    /// Viscous damping per DoF, N·m·s/rad.
    damping: Vec<f64>,
}

#[derive(Debug, Clone)]
struct RefJoint {
    /// Index into `joints` of the joint whose child is this joint's parent (None: root).
    parent: Option<usize>,
    origin: Isometry3<f64>,
    axis: Vector3<f64>,
    kind: JointKind,
    dof: Option<usize>,
    mass: f64,
    com: Vector3<f64>,
    inertia: Matrix3<f64>,
}

struct Frame {
    pose: Isometry3<f64>,
    omega: Vector3<f64>,
    alpha: Vector3<f64>,
    /// Acceleration of the frame origin.
    acc: Vector3<f64>,
}

impl Dynamics {
    /// The dynamics of `model` under `gravity_m_s2`, with viscous joint damping `damping`
    /// (one per moving joint, in [`ArmModel::moving_joints`] order).
    pub fn new(model: &ArmModel, gravity_m_s2: [f64; 3], damping: &[f64]) -> Self {
        let mut joints = Vec::with_capacity(model.joints.len());
        let mut dof_joint = Vec::new();
        for (ji, j) in model.joints.iter().enumerate() {
            let parent = model.joints[..ji].iter().position(|p| p.child == j.parent);
            let dof = (j.kind.ndofs() == 1).then(|| {
                dof_joint.push(ji);
                dof_joint.len() - 1
            });
            let (mass, com, inertia) = model
                .link(j.child)
                .inertial
                .as_ref()
                .map_or((0.0, Vector3::zeros(), Matrix3::zeros()), |i| {
                    (i.mass_kg, i.com_m, i.inertia_kgm2)
                });
            joints.push(RefJoint {
                parent,
                origin: j.origin,
                axis: j.axis.into_inner(),
                kind: j.kind,
                dof,
                mass,
                com,
                inertia,
            });
        }
        Dynamics {
            joints,
            dof_joint,
            gravity: Vector3::from(gravity_m_s2),
            damping: damping.to_vec(),
        }
    }

    /// Number of degrees of freedom.
    pub fn ndofs(&self) -> usize {
        self.dof_joint.len()
    }

    /// Inverse dynamics: the generalised forces that give accelerations `qdd` at (q, qd),
    /// with gravity scaled by `g_scale` (0 for mass-matrix columns).
    fn rnea(&self, q: &[f64], qd: &[f64], qdd: &[f64], g_scale: f64) -> DVector<f64> {
        let n = self.joints.len();
        let mut frames: Vec<Frame> = Vec::with_capacity(n);
        for j in &self.joints {
            let (pp, pw, pa, pacc) = match j.parent {
                Some(p) => (
                    frames[p].pose,
                    frames[p].omega,
                    frames[p].alpha,
                    frames[p].acc,
                ),
                None => (
                    Isometry3::identity(),
                    Vector3::zeros(),
                    Vector3::zeros(),
                    Vector3::zeros(),
                ),
            };
            let joint_pose = pp * j.origin;
            let r = joint_pose.translation.vector - pp.translation.vector;
            let mut acc = pacc + pa.cross(&r) + pw.cross(&pw.cross(&r));
            let (mut omega, mut alpha) = (pw, pa);
            let mut pose = joint_pose;
            if let Some(d) = j.dof {
                let a_w = joint_pose.rotation * j.axis;
                match j.kind {
                    JointKind::Prismatic => {
                        pose = Translation3::from(a_w * q[d]) * joint_pose;
                        // The slider's own offset also carries the parent's rotation.
                        let off = a_w * q[d];
                        acc += pa.cross(&off) + pw.cross(&pw.cross(&off));
                        acc += 2.0 * pw.cross(&(a_w * qd[d])) + a_w * qdd[d];
                    }
                    _ => {
                        pose = joint_pose * UnitQuaternion::from_scaled_axis(j.axis * q[d]);
                        omega = pw + a_w * qd[d];
                        alpha = pa + pw.cross(&(a_w * qd[d])) + a_w * qdd[d];
                    }
                }
            }
            frames.push(Frame {
                pose,
                omega,
                alpha,
                acc,
            });
        }
        // Backward pass: force and moment (about the joint origin) each link's joint carries.
        let mut f = vec![Vector3::zeros(); n];
        let mut m = vec![Vector3::zeros(); n];
        for i in (0..n).rev() {
            let j = &self.joints[i];
            let fr = &frames[i];
            let rot = fr.pose.rotation.to_rotation_matrix();
            let c = rot * j.com;
            let a_c = fr.acc + fr.alpha.cross(&c) + fr.omega.cross(&fr.omega.cross(&c));
            let inertia_w = rot.matrix() * j.inertia * rot.matrix().transpose();
            let force = j.mass * (a_c - self.gravity * g_scale);
            let moment = inertia_w * fr.alpha + fr.omega.cross(&(inertia_w * fr.omega));
            f[i] += force;
            m[i] += moment + c.cross(&force);
            if let Some(p) = j.parent {
                let r = fr.pose.translation.vector - frames[p].pose.translation.vector;
                let (fi, mi) = (f[i], m[i]);
                f[p] += fi;
                m[p] += mi + r.cross(&fi);
            }
        }
        let mut tau = DVector::zeros(self.ndofs());
        for (d, &ji) in self.dof_joint.iter().enumerate() {
            let j = &self.joints[ji];
            let parent_rot = j
                .parent
                .map_or(UnitQuaternion::identity(), |p| frames[p].pose.rotation);
            let a_w = parent_rot * j.origin.rotation * j.axis;
            tau[d] = match j.kind {
                JointKind::Prismatic => a_w.dot(&f[ji]),
                _ => a_w.dot(&m[ji]),
            };
        }
        tau
    }

    /// Joint accelerations under applied generalised forces `tau` (N·m or N).
    pub fn forward(&self, q: &[f64], qd: &[f64], tau: &[f64]) -> DVector<f64> {
        let n = self.ndofs();
        let zero = vec![0.0; n];
        let bias = self.rnea(q, qd, &zero, 1.0);
        let mut mm = DMatrix::zeros(n, n);
        let mut e = vec![0.0; n];
        for k in 0..n {
            e[k] = 1.0;
            let col = self.rnea(q, &zero, &e, 0.0);
            mm.set_column(k, &col);
            e[k] = 0.0;
        }
        let rhs = DVector::from_fn(n, |i, _| tau[i] - self.damping[i] * qd[i] - bias[i]);
        // M is symmetric positive definite for a valid model; LU is only a fallback.
        match mm.clone().cholesky() {
            Some(c) => c.solve(&rhs),
            None => mm.lu().solve(&rhs).unwrap_or(rhs),
        }
    }

    /// Kinetic + gravitational potential energy, J.
    pub fn energy(&self, q: &[f64], qd: &[f64]) -> f64 {
        let n = self.ndofs();
        let zero = vec![0.0; n];
        // ½·q̇ᵀ·M·q̇ from one inverse-dynamics call with q̈ = q̇ and no velocity terms.
        let mqd = self.rnea(q, &zero, qd, 0.0);
        let kinetic = 0.5 * mqd.iter().zip(qd).map(|(a, b)| a * b).sum::<f64>();
        kinetic + self.potential(q)
    }

    fn potential(&self, q: &[f64]) -> f64 {
        // The potential is −Σ m·g·c over the link centres of mass.
        let mut poses: Vec<Isometry3<f64>> = Vec::with_capacity(self.joints.len());
        let mut v = 0.0;
        for j in &self.joints {
            let pp = j.parent.map_or(Isometry3::identity(), |p| poses[p]);
            let mut pose = pp * j.origin;
            if let Some(d) = j.dof {
                pose = match j.kind {
                    JointKind::Prismatic => {
                        Translation3::from(pose.rotation * j.axis * q[d]) * pose
                    }
                    _ => pose * UnitQuaternion::from_scaled_axis(j.axis * q[d]),
                };
            }
            let c = pose * nalgebra::Point3::from(j.com);
            v -= j.mass * self.gravity.dot(&c.coords);
            poses.push(pose);
        }
        v
    }

    /// One classical RK4 step of length `h` with constant applied forces `tau`.
    pub fn rk4_step(&self, q: &mut [f64], qd: &mut [f64], tau: &[f64], h: f64) {
        let n = q.len();
        let add = |a: &[f64], b: &DVector<f64>, s: f64| -> Vec<f64> {
            a.iter().zip(b.iter()).map(|(x, y)| x + s * y).collect()
        };
        let v0 = DVector::from_column_slice(qd);
        let a1 = self.forward(q, qd, tau);
        let (q2, v2) = (add(q, &v0, h / 2.0), add(qd, &a1, h / 2.0));
        let v2v = DVector::from_column_slice(&v2);
        let a2 = self.forward(&q2, &v2, tau);
        let (q3, v3) = (add(q, &v2v, h / 2.0), add(qd, &a2, h / 2.0));
        let v3v = DVector::from_column_slice(&v3);
        let a3 = self.forward(&q3, &v3, tau);
        let (q4, v4) = (add(q, &v3v, h), add(qd, &a3, h));
        let v4v = DVector::from_column_slice(&v4);
        let a4 = self.forward(&q4, &v4, tau);
        for i in 0..n {
            q[i] += h / 6.0 * (v0[i] + 2.0 * v2v[i] + 2.0 * v3v[i] + v4v[i]);
            qd[i] += h / 6.0 * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::parse_urdf_str;

    /// The planar two-link arm written out by hand (the same equations as
    /// tests/it/multibody.rs): rods of mass m, length l, inertia i about the com, joints
    /// about +y, gravity −z.
    fn hand_accel(q: [f64; 2], v: [f64; 2]) -> [f64; 2] {
        let (m, l, lc, i, g) = (1.0, 0.3, 0.15, 7.6e-3, 9.81);
        let c = q[1].cos();
        let m11 = m * lc * lc + i + m * (l * l + lc * lc + 2.0 * l * lc * c) + i;
        let m12 = m * (lc * lc + l * lc * c) + i;
        let m22 = m * lc * lc + i;
        let h = m * l * lc * q[1].sin();
        let c1 = -h * (2.0 * v[0] * v[1] + v[1] * v[1]);
        let c2 = h * v[0] * v[0];
        let g1 = -g * ((m * lc + m * l) * q[0].cos() + m * lc * (q[0] + q[1]).cos());
        let g2 = -g * m * lc * (q[0] + q[1]).cos();
        let r = [-c1 - g1, -c2 - g2];
        let det = m11 * m22 - m12 * m12;
        [
            (m22 * r[0] - m12 * r[1]) / det,
            (m11 * r[1] - m12 * r[0]) / det,
        ]
    }

    fn two_link() -> ArmModel {
        let text = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/robots/two_link_arm.urdf"
        ))
        .unwrap();
        parse_urdf_str(&text, std::path::Path::new("two_link_arm.urdf")).unwrap()
    }

    #[test]
    fn rnea_agrees_with_the_hand_written_two_link_equations() {
        let d = Dynamics::new(&two_link(), [0.0, 0.0, -9.81], &[0.0, 0.0]);
        for (q, v) in [
            ([0.3, -0.4], [1.0, 2.0]),
            ([2.0, 1.0], [-3.0, 0.5]),
            ([0.0, 0.0], [0.0, 0.0]),
        ] {
            let a = d.forward(&q, &v, &[0.0, 0.0]);
            let h = hand_accel(q, v);
            assert!(
                (a[0] - h[0]).abs() < 1e-10 && (a[1] - h[1]).abs() < 1e-10,
                "{a} vs {h:?}"
            );
        }
    }

    #[test]
    fn rk4_conserves_the_energy_of_a_7_joint_chain() {
        let text =
            std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/robots/chain7.urdf"))
                .unwrap();
        let model = parse_urdf_str(&text, std::path::Path::new("chain7.urdf")).unwrap();
        let d = Dynamics::new(&model, [0.0, 0.0, -9.81], &[0.0; 7]);
        let mut q = vec![0.3, 0.5, -0.2, 0.7, 0.1, -0.4, 0.2];
        let mut qd = vec![0.0; 7];
        let e0 = d.energy(&q, &qd);
        for _ in 0..2000 {
            d.rk4_step(&mut q, &mut qd, &[0.0; 7], 5e-4);
        }
        let e1 = d.energy(&q, &qd);
        let ke = e1 - d.potential(&q);
        assert!(ke > 0.1, "the chain must swing ({ke} J)");
        assert!(
            ((e1 - e0) / ke).abs() < 1e-6,
            "drift {} of the kinetic energy",
            (e1 - e0) / ke
        );
    }
}
