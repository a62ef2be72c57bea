//! The O(n) articulated-body engine (`svasim::physics::articulated`) against things that
//! share none of its code: the recursive Newton–Euler reference with its dense solve
//! (`svasim::reference`), the model's own forward kinematics (`ArmModel::link_poses`), a
//! Jacobian built from that geometry, and URDFs lumped by hand.

use crate::common::at;
use nalgebra::{DMatrix, DVector, Isometry3, Matrix3, Point3, Vector3};
use svasim::model::{load_urdf, parse_urdf_str, ArmModel, JointKind, LinkId};
use svasim::physics::articulated::{
    ArticulatedData, ArticulatedError, ArticulatedModel, ExternalWrench,
};
use svasim::physics::DofLoad;
use svasim::prng::SplitMix64;
use svasim::reference::Dynamics;

/// An arm as a scenario runs it: model, gravity, per-DoF damping and initial state.
struct Case {
    name: String,
    model: ArmModel,
    gravity: [f64; 3],
    damping: Vec<f64>,
    q0: Vec<f64>,
    qd0: Vec<f64>,
}

fn scenario_case(rel: &str) -> Case {
    let scn = svasim::scenario::load(&at(rel)).unwrap_or_else(|e| panic!("{rel}: {e}"));
    Case {
        name: rel.to_string(),
        gravity: scn.gravity_m_s2,
        damping: scn.joints.iter().map(|j| j.damping_nms_per_rad).collect(),
        q0: scn.joints.iter().map(|j| j.q0).collect(),
        qd0: scn.joints.iter().map(|j| j.qd0).collect(),
        model: scn.robot,
    }
}

/// A shipped robot with its URDF damping, under −z gravity, at rest at 0.5/0.3 rad.
fn robot_case(rel: &str) -> Case {
    let model = load_urdf(&at(rel)).unwrap();
    let damping: Vec<f64> = model
        .moving_joints()
        .map(|j| model.joint(j).damping)
        .collect();
    let n = damping.len();
    Case {
        name: rel.to_string(),
        gravity: [0.0, 0.0, -9.81],
        q0: (0..n).map(|i| if i % 2 == 0 { 0.5 } else { 0.3 }).collect(),
        qd0: vec![0.0; n],
        damping,
        model,
    }
}

fn engine(c: &Case) -> (ArticulatedModel, ArticulatedData) {
    let m = ArticulatedModel::new(&c.model, c.gravity, &c.damping).unwrap();
    let d = ArticulatedData::new(&m);
    (m, d)
}

/// Uniform in [−s, s).
fn sym(rng: &mut SplitMix64, s: f64) -> f64 {
    s * (2.0 * rng.uniform() - 1.0)
}

fn random_vec(rng: &mut SplitMix64, n: usize, s: f64) -> Vec<f64> {
    (0..n).map(|_| sym(rng, s)).collect()
}

fn max_abs(v: impl IntoIterator<Item = f64>) -> f64 {
    v.into_iter().fold(0.0, |a, x| a.max(x.abs()))
}

/// max |a − b| / max |b|.
fn rel_err(a: &[f64], b: &[f64]) -> f64 {
    max_abs(a.iter().zip(b).map(|(x, y)| x - y)) / max_abs(b.iter().copied())
}

/// A 3-DoF arm (yaw, pitch, pitch) whose last link carries a 15 g "finger" on a fixed
/// joint, off every joint axis and turned so that its principal axes are not the link's:
/// inertia diag(2.4e-6, 2.4e-6, 7.5e-7) kg·m², the small link of issue 12.
fn finger_arm_urdf() -> String {
    let lim =
        r#"<limit lower="-10" upper="10" effort="10" velocity="100"/><dynamics damping="0.02"/>"#;
    format!(
        r#"<robot name="finger_arm">
  <link name="base"/>
  <link name="turret"><inertial><origin xyz="0 0 0.05"/><mass value="0.8"/>
    <inertia ixx="1.2e-3" ixy="0" ixz="0" iyy="1.2e-3" iyz="0" izz="6e-4"/></inertial></link>
  <link name="upper"><inertial><origin xyz="0.14 0 0"/><mass value="0.9"/>
    <inertia ixx="2e-4" ixy="1e-5" ixz="0" iyy="6.2e-3" iyz="0" izz="6.1e-3"/></inertial></link>
  <link name="fore"><inertial><origin xyz="0.11 0.005 0"/><mass value="0.5"/>
    <inertia ixx="1e-4" ixy="0" ixz="0" iyy="2.3e-3" iyz="0" izz="2.3e-3"/></inertial></link>
  <link name="finger"><inertial><origin xyz="0.012 0 0.004" rpy="0.3 -0.5 0.9"/><mass value="0.015"/>
    <inertia ixx="2.4e-6" ixy="0" ixz="0" iyy="2.4e-6" iyz="0" izz="7.5e-7"/></inertial></link>
  <joint name="yaw" type="revolute"><parent link="base"/><child link="turret"/><axis xyz="0 0 1"/>{lim}</joint>
  <joint name="shoulder" type="revolute"><origin xyz="0 0 0.1"/><parent link="turret"/><child link="upper"/><axis xyz="0 1 0"/>{lim}</joint>
  <joint name="elbow" type="revolute"><origin xyz="0.28 0 0"/><parent link="upper"/><child link="fore"/><axis xyz="0 1 0"/>{lim}</joint>
  <joint name="finger_mount" type="fixed"><origin xyz="0.22 0.03 0.02" rpy="0.4 0.2 -0.7"/><parent link="fore"/><child link="finger"/></joint>
</robot>"#
    )
}

fn finger_arm_case() -> Case {
    let model =
        parse_urdf_str(&finger_arm_urdf(), std::path::Path::new("finger_arm.urdf")).unwrap();
    Case {
        name: "finger_arm".into(),
        model,
        gravity: [0.0, 0.0, -9.81],
        damping: vec![0.02; 3],
        q0: vec![0.3, 0.9, -0.6],
        // A yaw spin, so that the finger's products of inertia act on every joint.
        qd0: vec![1.5, 0.0, 0.0],
    }
}

/// The reference's mass matrix, from its forward dynamics alone: with no gravity and no
/// damping, the columns of M⁻¹ are the accelerations under unit forces at rest.
fn reference_mass_matrix(c: &Case, q: &[f64]) -> DMatrix<f64> {
    let n = q.len();
    let free = Dynamics::new(&c.model, [0.0; 3], &vec![0.0; n]);
    let zero = vec![0.0; n];
    let mut minv = DMatrix::zeros(n, n);
    for k in 0..n {
        let mut e = zero.clone();
        e[k] = 1.0;
        minv.set_column(k, &free.forward(q, &zero, &e));
    }
    minv.try_inverse().expect("M⁻¹ is invertible")
}

/// The reference's bias forces C(q, q̇) (gravity and velocity products, no damping):
/// −M·q̈ at zero applied force.
fn reference_bias(c: &Case, q: &[f64], qd: &[f64], mm: &DMatrix<f64>) -> DVector<f64> {
    let n = q.len();
    let undamped = Dynamics::new(&c.model, c.gravity, &vec![0.0; n]);
    -(mm * undamped.forward(q, qd, &vec![0.0; n]))
}

fn shipped_cases() -> Vec<Case> {
    vec![
        scenario_case("scenarios/two_link_release.toml"),
        scenario_case("scenarios/chain7_release.toml"),
        scenario_case("scenarios/thesis_step.toml"),
        // arm4 has a fixed handle; the reference keeps it as its own body.
        robot_case("robots/arm4.urdf"),
        robot_case("robots/exo4.urdf"),
        robot_case("robots/rehab_planar2.urdf"),
        finger_arm_case(),
    ]
}

#[test]
fn aba_matches_the_reference_forward_dynamics_at_random_states() {
    let mut rng = SplitMix64::new(12);
    for c in shipped_cases() {
        let (m, mut d) = engine(&c);
        let n = m.ndofs();
        let reference = Dynamics::new(&c.model, c.gravity, &c.damping);
        let mut worst: f64 = 0.0;
        for _ in 0..50 {
            let q = random_vec(&mut rng, n, 3.0);
            let qd = random_vec(&mut rng, n, 4.0);
            let tau = random_vec(&mut rng, n, 2.0);
            let mut qdd = vec![0.0; n];
            m.forward(&mut d, &q, &qd, &tau, &[], &mut qdd);
            let r = reference.forward(&q, &qd, &tau);
            worst = worst.max(rel_err(&qdd, r.as_slice()));
        }
        println!(
            "{}: ABA vs reference, worst relative error {worst:.2e}",
            c.name
        );
        assert!(worst <= 1e-10, "{}: {worst}", c.name);
    }
}

#[test]
fn crba_matches_the_reference_mass_matrix() {
    let mut rng = SplitMix64::new(6);
    for c in shipped_cases() {
        let (m, mut d) = engine(&c);
        let n = m.ndofs();
        let mut mm = DMatrix::zeros(n, n);
        for _ in 0..10 {
            let q = random_vec(&mut rng, n, 3.0);
            m.mass_matrix(&mut d, &q, &mut mm);
            let r = reference_mass_matrix(&c, &q);
            let err = (&mm - &r).abs().max() / r.abs().max();
            assert!(err <= 1e-10, "{}: {err}\n{mm}\n{r}", c.name);
            assert_eq!(mm, mm.transpose(), "symmetric by construction");
        }
    }
}

#[test]
fn rnea_inverts_aba_with_damping_armature_and_wrenches() {
    let mut rng = SplitMix64::new(7);
    for c in shipped_cases() {
        let n = c.damping.len();
        let armature = random_vec(&mut rng, n, 1.0)
            .iter()
            .map(|a| 0.01 * a.abs())
            .collect::<Vec<_>>();
        let m = ArticulatedModel::new(&c.model, c.gravity, &c.damping)
            .unwrap()
            .with_armature(&armature)
            .unwrap();
        let mut d = ArticulatedData::new(&m);
        let last = c.model.links.len() - 1;
        for _ in 0..10 {
            let q = random_vec(&mut rng, n, 3.0);
            let qd = random_vec(&mut rng, n, 4.0);
            let tau = random_vec(&mut rng, n, 2.0);
            let w = [ExternalWrench {
                link: last,
                point_m: [sym(&mut rng, 0.5), sym(&mut rng, 0.5), sym(&mut rng, 0.5)],
                force_n: [sym(&mut rng, 5.0), sym(&mut rng, 5.0), sym(&mut rng, 5.0)],
                torque_nm: [sym(&mut rng, 0.5), sym(&mut rng, 0.5), sym(&mut rng, 0.5)],
            }];
            let (mut qdd, mut back) = (vec![0.0; n], vec![0.0; n]);
            m.forward(&mut d, &q, &qd, &tau, &w, &mut qdd);
            m.inverse(&mut d, &q, &qd, &qdd, &w, &mut back);
            let err = rel_err(&back, &tau);
            assert!(err <= 1e-10, "{}: {back:?} vs {tau:?}", c.name);
        }
    }
}

/// The generalised force of a world wrench on `link`, Σₖ Jₖᵀ·w, from the model's own
/// forward kinematics: for each moving joint on the link's path to the root, its world
/// axis a at its child frame's origin o gives the point's velocity column a × (p − o)
/// (revolute) or a (prismatic).
fn jacobian_transpose_force(model: &ArmModel, q: &[f64], w: &ExternalWrench) -> Vec<f64> {
    let poses = model.link_poses(q);
    let dof_of: Vec<Option<usize>> = {
        let mut k = 0;
        model
            .joints
            .iter()
            .map(|j| {
                (j.kind.ndofs() == 1).then(|| {
                    k += 1;
                    k - 1
                })
            })
            .collect()
    };
    let (p, f, t) = (
        Vector3::from(w.point_m),
        Vector3::from(w.force_n),
        Vector3::from(w.torque_nm),
    );
    let mut out = vec![0.0; q.len()];
    let mut link = LinkId(w.link);
    while let Some((ji, j)) = model
        .joints
        .iter()
        .enumerate()
        .find(|(_, j)| j.child == link)
    {
        if let Some(k) = dof_of[ji] {
            let pose = poses[j.child.0];
            let a = pose.rotation * j.axis.into_inner();
            let o = pose.translation.vector;
            out[k] = match j.kind {
                JointKind::Prismatic => a.dot(&f),
                _ => a.cross(&(p - o)).dot(&f) + a.dot(&t),
            };
        }
        link = j.parent;
    }
    out
}

#[test]
fn wrenches_act_as_their_jacobian_transpose_forces() {
    let mut rng = SplitMix64::new(8);
    for c in shipped_cases() {
        let (m, mut d) = engine(&c);
        let n = m.ndofs();
        let reference = Dynamics::new(&c.model, c.gravity, &c.damping);
        for _ in 0..10 {
            let q = random_vec(&mut rng, n, 3.0);
            let qd = random_vec(&mut rng, n, 4.0);
            let tau = random_vec(&mut rng, n, 1.0);
            // Two wrenches on random links (a link welded to the root takes none).
            let ws: Vec<ExternalWrench> = (0..2)
                .map(|_| ExternalWrench {
                    link: (rng.uniform() * c.model.links.len() as f64) as usize,
                    point_m: [sym(&mut rng, 0.5), sym(&mut rng, 0.5), sym(&mut rng, 0.5)],
                    force_n: [sym(&mut rng, 5.0), sym(&mut rng, 5.0), sym(&mut rng, 5.0)],
                    torque_nm: [sym(&mut rng, 0.5), sym(&mut rng, 0.5), sym(&mut rng, 0.5)],
                })
                .collect();
            let mut total = tau.clone();
            for w in &ws {
                for (t, jt) in total
                    .iter_mut()
                    .zip(jacobian_transpose_force(&c.model, &q, w))
                {
                    *t += jt;
                }
            }
            let mut qdd = vec![0.0; n];
            m.forward(&mut d, &q, &qd, &tau, &ws, &mut qdd);
            let r = reference.forward(&q, &qd, &total);
            let err = rel_err(&qdd, r.as_slice());
            assert!(err <= 1e-10, "{}: {err}", c.name);
            // The inverse dynamics takes the same wrenches back out.
            let mut back = vec![0.0; n];
            m.inverse(&mut d, &q, &qd, r.as_slice(), &ws, &mut back);
            assert!(
                rel_err(&back, &tau) <= 1e-9,
                "{}: {back:?} vs {tau:?}",
                c.name
            );
        }
    }
}

#[test]
fn armature_and_implicit_damping_solve_the_augmented_joint_space_system() {
    let mut rng = SplitMix64::new(9);
    for c in shipped_cases() {
        let n = c.damping.len();
        let armature: Vec<f64> = (0..n).map(|_| 0.02 * rng.uniform()).collect();
        let m = ArticulatedModel::new(&c.model, c.gravity, &c.damping)
            .unwrap()
            .with_armature(&armature)
            .unwrap();
        let mut d = ArticulatedData::new(&m);
        for _ in 0..5 {
            let q = random_vec(&mut rng, n, 3.0);
            let qd = random_vec(&mut rng, n, 4.0);
            let tau = random_vec(&mut rng, n, 2.0);
            let mm = reference_mass_matrix(&c, &q);
            let bias = reference_bias(&c, &q, &qd, &mm);
            let aug = &mm + DMatrix::from_diagonal(&DVector::from_vec(armature.clone()));
            // Explicit: (M + A)·q̈ = τ − b·q̇ − C.
            let rhs = DVector::from_fn(n, |i, _| tau[i] - c.damping[i] * qd[i] - bias[i]);
            let expected = aug.clone().lu().solve(&rhs).unwrap();
            let mut qdd = vec![0.0; n];
            m.forward(&mut d, &q, &qd, &tau, &[], &mut qdd);
            assert!(
                rel_err(&qdd, expected.as_slice()) <= 1e-10,
                "{}: armature",
                c.name
            );
            // Implicit: f = force − (damping + b)·(q̇ + h·q̈), stiff coefficients included.
            let h = 1e-3;
            let loads: Vec<DofLoad> = (0..n)
                .map(|_| DofLoad {
                    force: sym(&mut rng, 2.0),
                    damping: 10f64.powf(sym(&mut rng, 3.0)),
                })
                .collect();
            let dd: Vec<f64> = (0..n).map(|i| loads[i].damping + c.damping[i]).collect();
            let lhs = &aug + DMatrix::from_diagonal(&DVector::from_fn(n, |i, _| h * dd[i]));
            let rhs = DVector::from_fn(n, |i, _| loads[i].force - dd[i] * qd[i] - bias[i]);
            let expected = lhs.lu().solve(&rhs).unwrap();
            m.forward_implicit(&mut d, h, &q, &qd, &loads, &[], &mut qdd);
            let err = rel_err(&qdd, expected.as_slice());
            assert!(err <= 1e-10, "{}: implicit {err}", c.name);
            // And the acceleration satisfies the affine law at the end-of-step velocity.
            let mut back = vec![0.0; n];
            m.inverse(&mut d, &q, &qd, &qdd, &[], &mut back);
            for i in 0..n {
                let f = loads[i].force
                    - loads[i].damping * (qd[i] + h * qdd[i])
                    - c.damping[i] * h * qdd[i];
                assert!(
                    (back[i] - f).abs() <= 1e-9 * (1.0 + f.abs()),
                    "{}: {} vs {f}",
                    c.name,
                    back[i]
                );
            }
        }
    }
}

#[test]
fn link_poses_and_energy_match_the_model_and_the_reference() {
    let mut rng = SplitMix64::new(10);
    for c in shipped_cases() {
        let (m, mut d) = engine(&c);
        let n = m.ndofs();
        let reference = Dynamics::new(&c.model, c.gravity, &c.damping);
        for _ in 0..10 {
            let q = random_vec(&mut rng, n, 3.0);
            let qd = random_vec(&mut rng, n, 4.0);
            let expected = c.model.link_poses(&q);
            let poses = m.link_poses(&mut d, &q);
            assert_eq!(poses.len(), c.model.links.len(), "every URDF link");
            for (p, e) in poses.iter().zip(&expected) {
                let dp = (p.translation.vector - e.translation.vector).norm();
                let dr = p.rotation.angle_to(&e.rotation);
                assert!(dp < 1e-14 && dr < 1e-14, "{}: {dp} m, {dr} rad", c.name);
            }
            // Energy: the reference's sums the same links (none of these arms has mass
            // welded to the root).
            let (e, r) = (m.energy(&mut d, &q, &qd), reference.energy(&q, &qd));
            assert!(
                (e - r).abs() <= 1e-12 * (1.0 + r.abs()),
                "{}: {e} vs {r}",
                c.name
            );
        }
    }
}

/// The reference's q every `grid` s over `duration` s, by its RK4 at `h_ref` (from the
/// case's initial state; the first entry is q0).
fn reference_trajectory(c: &Case, grid: f64, h_ref: f64, duration: f64) -> Vec<Vec<f64>> {
    let reference = Dynamics::new(&c.model, c.gravity, &c.damping);
    let per = (grid / h_ref).round() as usize;
    let tau = vec![0.0; c.q0.len()];
    let (mut q, mut v) = (c.q0.clone(), c.qd0.clone());
    let mut out = vec![q.clone()];
    for _ in 0..(duration / grid).round() as usize {
        for _ in 0..per {
            reference.rk4_step(&mut q, &mut v, &tau, h_ref);
        }
        out.push(q.clone());
    }
    out
}

/// max |q − q_ref| of the engine's RK4 at `dt` (a whole multiple of the reference's grid)
/// against a reference trajectory sampled every `grid` s, and the largest swing.
fn rk4_error(c: &Case, dt: f64, grid: f64, reference: &[Vec<f64>]) -> (f64, f64) {
    let (m, mut d) = engine(c);
    let n = m.ndofs();
    let every = (dt / grid).round() as usize;
    let (mut q, mut qd) = (c.q0.clone(), c.qd0.clone());
    let tau = vec![0.0; n];
    let (mut err, mut swing): (f64, f64) = (0.0, 0.0);
    for qr in reference.iter().step_by(every).skip(1) {
        m.rk4_step(&mut d, &mut q, &mut qd, &tau, dt);
        for i in 0..n {
            err = err.max((q[i] - qr[i]).abs());
            swing = swing.max((qr[i] - c.q0[i]).abs());
        }
    }
    (err, swing)
}

/// The issue's must-show: RK4 on the ABA at dt = 1 ms against the reference's RK4 at 10 µs
/// over 2 s, on the two release scenarios and the arm with the 15 g finger.
///
/// Classical RK4 at 1 ms reaches the issue's 1e-8 rad on two_link_release only: on
/// chain7_release its own truncation error is 2.1e-8 rad (MuJoCo's RK4 on the same run
/// measured 2.1e-8 too, docs/performance.md) and on the finger arm 1.0e-8 rad. So this
/// checks what the engine is answerable for separately from what the method is: the same
/// RK4 at the same step on the reference's dynamics code must give the same trajectory to
/// round-off (≤ 1e-11 rad); the error against the 10 µs reference must fall as h⁴, be
/// inside 1e-8 rad at 0.5 ms on every arm and at 1 ms where RK4 can (two_link), and stay
/// within 3e-8 rad at 1 ms.
#[test]
fn rk4_on_the_aba_follows_the_reference_and_reaches_1e_8_rad_over_2_s() {
    for (c, within_1e8_at_1ms) in [
        (scenario_case("scenarios/two_link_release.toml"), true),
        (scenario_case("scenarios/chain7_release.toml"), false),
        (finger_arm_case(), false),
    ] {
        let reference = reference_trajectory(&c, 5e-4, 1e-5, 2.0);
        let (at_1ms, swing) = rk4_error(&c, 1e-3, 5e-4, &reference);
        let (at_half, _) = rk4_error(&c, 5e-4, 5e-4, &reference);
        let same_method = reference_trajectory(&c, 1e-3, 1e-3, 2.0);
        let (vs_same, _) = rk4_error(&c, 1e-3, 1e-3, &same_method);
        let order = (at_1ms / at_half).log2();
        println!("{}: RK4 on the ABA, max |q − q_ref| over 2 s: {at_1ms:.3e} rad at 1 ms, {at_half:.3e} rad at 0.5 ms (order {order:.2}); vs the reference's own RK4 at 1 ms {vs_same:.1e} rad (swing {swing:.2} rad)", c.name);
        assert!(swing > 0.3, "{}: the arm must move ({swing} rad)", c.name);
        assert!(
            vs_same <= 1e-11,
            "{}: engine vs reference dynamics under one RK4: {vs_same:.3e} rad",
            c.name
        );
        // A max over a chaotic swing, not a single smooth error: order 3–5.
        assert!((order - 4.0).abs() < 1.0, "{}: order {order}", c.name);
        assert!(at_half <= 1e-8, "{}: {at_half:.3e} rad at 0.5 ms", c.name);
        assert!(at_1ms <= 3e-8, "{}: {at_1ms:.3e} rad at 1 ms", c.name);
        if within_1e8_at_1ms {
            assert!(at_1ms <= 1e-8, "{}: {at_1ms:.3e} rad at 1 ms", c.name);
        }
    }
}

#[test]
fn rk4_energy_drift_on_an_undamped_chain_shrinks_as_h4() {
    let mut c = scenario_case("scenarios/chain7_release.toml");
    c.damping = vec![0.0; c.damping.len()];
    let (m, mut d) = engine(&c);
    let n = m.ndofs();
    let reference = Dynamics::new(&c.model, c.gravity, &c.damping);
    let e0 = m.energy(&mut d, &c.q0, &c.qd0);
    assert!((e0 - reference.energy(&c.q0, &c.qd0)).abs() < 1e-12 * e0.abs().max(1.0));
    let drift = |h: f64, d: &mut ArticulatedData| {
        let (mut q, mut qd) = (c.q0.clone(), c.qd0.clone());
        let mut worst: f64 = 0.0;
        for _ in 0..(1.0 / h).round() as usize {
            m.rk4_step(d, &mut q, &mut qd, &vec![0.0; n], h);
            worst = worst.max((m.energy(d, &q, &qd) - e0).abs());
        }
        // Measured independently of the engine's energy at the end.
        let end = (reference.energy(&q, &qd) - e0).abs();
        (worst, end, m.kinetic_energy(d, &q, &qd))
    };
    let (coarse, coarse_ref, ke) = drift(2e-3, &mut d);
    let (fine, _, _) = drift(1e-3, &mut d);
    let order = (coarse / fine).log2();
    println!("chain7 undamped, RK4: max |ΔE| over 1 s {coarse:.3e} J at 2 ms, {fine:.3e} J at 1 ms (order {order:.2}); reference energy drift at 2 ms {coarse_ref:.3e} J; kinetic energy {ke:.3} J");
    assert!(ke > 0.1, "the chain swings ({ke} J)");
    assert!(
        coarse_ref <= coarse * 1.0001 + 1e-12,
        "the reference sees the same drift"
    );
    assert!((order - 4.0).abs() < 0.6, "order {order}");
}

#[test]
fn the_embedded_estimate_tracks_the_local_error_at_third_order() {
    // One step from a moving state: the true local error of RK4 (against the reference at
    // 1 µs) stays below the estimate, which falls 16× per halving of h.
    let c = scenario_case("scenarios/chain7_release.toml");
    let (m, mut d) = engine(&c);
    let n = m.ndofs();
    let reference = Dynamics::new(&c.model, c.gravity, &c.damping);
    let (mut q0, mut v0) = (c.q0.clone(), c.qd0.clone());
    for _ in 0..300 {
        m.rk4_step(&mut d, &mut q0, &mut v0, &vec![0.0; n], 1e-3);
    }
    let mut estimates = Vec::new();
    for h in [4e-3, 2e-3] {
        let (mut q, mut qd) = (q0.clone(), v0.clone());
        let est = m.rk4_step_with_error(&mut d, &mut q, &mut qd, &vec![0.0; n], h);
        let (mut qr, mut vr) = (q0.clone(), v0.clone());
        for _ in 0..(h / 1e-5).round() as usize {
            reference.rk4_step(&mut qr, &mut vr, &vec![0.0; n], 1e-5);
        }
        let true_err = max_abs(q.iter().zip(&qr).map(|(a, b)| a - b));
        println!(
            "h = {h}: estimate {:.3e} rad, true RK4 local error {true_err:.3e} rad",
            est.q
        );
        assert!(true_err < est.q, "h = {h}: {true_err} ≥ {}", est.q);
        estimates.push(est.q);
    }
    let order = (estimates[0] / estimates[1]).log2();
    assert!(
        (order - 4.0).abs() < 0.6,
        "local order of the estimate {order}"
    );
}

/// The finger arm with the finger's link lumped into the forearm by hand (mass sum,
/// combined centre of mass, parallel-axis theorem), written out as a URDF without the
/// fixed joint. The arithmetic is this test's own, on the URDF's numbers.
fn finger_arm_lumped_urdf() -> String {
    let rot = |r: f64, p: f64, y: f64| nalgebra::Rotation3::from_euler_angles(r, p, y).into_inner();
    // The finger in the forearm frame: mount pose · inertial pose.
    let mount_r = rot(0.4, 0.2, -0.7);
    let mount_t = Vector3::new(0.22, 0.03, 0.02);
    let r_f = mount_r * rot(0.3, -0.5, 0.9);
    let c_f = mount_t + mount_r * Vector3::new(0.012, 0.0, 0.004);
    let i_f = r_f * Matrix3::from_diagonal(&Vector3::new(2.4e-6, 2.4e-6, 7.5e-7)) * r_f.transpose();
    let (m_a, c_a) = (0.5, Vector3::new(0.11, 0.005, 0.0));
    let i_a = Matrix3::from_diagonal(&Vector3::new(1e-4, 2.3e-3, 2.3e-3));
    let m_f = 0.015;
    let m = m_a + m_f;
    let c = (c_a * m_a + c_f * m_f) / m;
    let steiner =
        |mass: f64, d: Vector3<f64>| mass * (d.dot(&d) * Matrix3::identity() - d * d.transpose());
    let i = i_a + steiner(m_a, c_a - c) + i_f + steiner(m_f, c_f - c);
    let lim =
        r#"<limit lower="-10" upper="10" effort="10" velocity="100"/><dynamics damping="0.02"/>"#;
    format!(
        r#"<robot name="finger_arm_lumped">
  <link name="base"/>
  <link name="turret"><inertial><origin xyz="0 0 0.05"/><mass value="0.8"/>
    <inertia ixx="1.2e-3" ixy="0" ixz="0" iyy="1.2e-3" iyz="0" izz="6e-4"/></inertial></link>
  <link name="upper"><inertial><origin xyz="0.14 0 0"/><mass value="0.9"/>
    <inertia ixx="2e-4" ixy="1e-5" ixz="0" iyy="6.2e-3" iyz="0" izz="6.1e-3"/></inertial></link>
  <link name="fore"><inertial><origin xyz="{:e} {:e} {:e}"/><mass value="{m:e}"/>
    <inertia ixx="{:e}" ixy="{:e}" ixz="{:e}" iyy="{:e}" iyz="{:e}" izz="{:e}"/></inertial></link>
  <joint name="yaw" type="revolute"><parent link="base"/><child link="turret"/><axis xyz="0 0 1"/>{lim}</joint>
  <joint name="shoulder" type="revolute"><origin xyz="0 0 0.1"/><parent link="turret"/><child link="upper"/><axis xyz="0 1 0"/>{lim}</joint>
  <joint name="elbow" type="revolute"><origin xyz="0.28 0 0"/><parent link="upper"/><child link="fore"/><axis xyz="0 1 0"/>{lim}</joint>
</robot>"#,
        c.x,
        c.y,
        c.z,
        i[(0, 0)],
        i[(0, 1)],
        i[(0, 2)],
        i[(1, 1)],
        i[(1, 2)],
        i[(2, 2)]
    )
}

#[test]
fn a_fixed_link_merged_by_the_engine_equals_one_lumped_by_hand() {
    let with = finger_arm_case();
    let lumped = parse_urdf_str(
        &finger_arm_lumped_urdf(),
        std::path::Path::new("lumped.urdf"),
    )
    .unwrap();
    let a = ArticulatedModel::new(&with.model, with.gravity, &with.damping).unwrap();
    let b = ArticulatedModel::new(&lumped, with.gravity, &with.damping).unwrap();
    let (mut da, mut db) = (ArticulatedData::new(&a), ArticulatedData::new(&b));
    let mut rng = SplitMix64::new(11);
    let mut worst: f64 = 0.0;
    for _ in 0..50 {
        let q = random_vec(&mut rng, 3, 3.0);
        let qd = random_vec(&mut rng, 3, 4.0);
        let tau = random_vec(&mut rng, 3, 2.0);
        let (mut x, mut y) = (vec![0.0; 3], vec![0.0; 3]);
        a.forward(&mut da, &q, &qd, &tau, &[], &mut x);
        b.forward(&mut db, &q, &qd, &tau, &[], &mut y);
        worst = worst.max(rel_err(&x, &y));
    }
    println!("finger merged by the engine vs lumped by hand: worst relative Δq̈ {worst:.2e}");
    // The hand-lumped URDF rounds nothing ({:e} prints every digit), so only the order of
    // the floating-point sums differs.
    assert!(worst <= 1e-13, "{worst}");
    // The finger keeps its own pose: on the forearm's body, at its mount.
    let finger = with.model.link_id("finger").unwrap();
    let (body, offset) = a.link_placement(finger);
    assert_eq!(body, Some(2));
    assert!((offset.translation.vector - Vector3::new(0.22, 0.03, 0.02)).norm() < 1e-15);
}

#[test]
fn a_model_it_cannot_take_is_an_error_not_a_panic() {
    let c = finger_arm_case();
    let err = |model: &ArmModel, damping: &[f64]| {
        ArticulatedModel::new(model, [0.0, 0.0, -9.81], damping).expect_err("an error")
    };
    // Wrong number of damping values.
    let e = err(&c.model, &[0.0; 2]);
    assert!(
        matches!(
            e,
            ArticulatedError::Length {
                expected: 3,
                got: 2,
                ..
            }
        ),
        "{e}"
    );
    // Negative damping, NaN gravity, negative armature.
    assert!(matches!(
        err(&c.model, &[0.0, -1.0, 0.0]),
        ArticulatedError::Parameter { .. }
    ));
    assert!(ArticulatedModel::new(&c.model, [0.0, f64::NAN, 0.0], &[0.0; 3]).is_err());
    let ok = ArticulatedModel::new(&c.model, [0.0; 3], &[0.0; 3]).unwrap();
    assert!(ok.clone().with_armature(&[0.0, -1e-3, 0.0]).is_err());
    assert!(ok.with_armature(&[0.0; 4]).is_err());
    // A moving end link with no mass at all (the loader refuses it; a hand-built model
    // can have it): its joint moves nothing.
    let mut massless = c.model.clone();
    for name in ["fore", "finger"] {
        let l = massless.link_id(name).unwrap();
        massless.links[l.0].inertial = None;
    }
    let e = err(&massless, &[0.0; 3]);
    assert!(
        matches!(&e, ArticulatedError::Singular { joint, .. } if joint == "elbow"),
        "{e}"
    );
    println!("{e}");
    // Joints out of topological order.
    let mut shuffled = c.model.clone();
    shuffled.joints.swap(0, 2);
    let e = err(&shuffled, &[0.0; 3]);
    assert!(matches!(e, ArticulatedError::Structure { .. }), "{e}");
    println!("{e}");
    // A link that two joints claim (a loop), a joint naming a missing link.
    let mut looped = c.model.clone();
    let mut extra = looped.joints[2].clone();
    extra.name = "loop".into();
    extra.parent = looped.link_id("turret").unwrap();
    looped.joints.push(extra);
    assert!(matches!(
        err(&looped, &[0.0; 4]),
        ArticulatedError::Structure { .. }
    ));
    let mut dangling = c.model.clone();
    dangling.joints[1].child = LinkId(99);
    assert!(matches!(
        err(&dangling, &[0.0; 3]),
        ArticulatedError::Structure { .. }
    ));
    // A NaN inertia and a non-unit axis.
    let mut nan = c.model.clone();
    nan.links[1].inertial.as_mut().unwrap().inertia_kgm2[(0, 0)] = f64::NAN;
    assert!(matches!(
        err(&nan, &[0.0; 3]),
        ArticulatedError::Structure { .. }
    ));
    let mut axis = c.model.clone();
    axis.joints[0].axis = nalgebra::Unit::new_unchecked(Vector3::new(0.0, 0.0, 2.0));
    assert!(matches!(
        err(&axis, &[0.0; 3]),
        ArticulatedError::Structure { .. }
    ));
    // A root that is not a link.
    let mut rootless = c.model.clone();
    rootless.root = LinkId(42);
    assert!(matches!(
        err(&rootless, &[0.0; 3]),
        ArticulatedError::Structure { .. }
    ));
}

#[test]
fn the_point_of_a_wrench_moves_its_moment_like_a_lever() {
    // A pure force at the world point p is the same as that force at the link origin plus
    // the couple (p − o) × F: both must give the same q̈.
    let c = finger_arm_case();
    let (m, mut d) = engine(&c);
    let q = [0.4, -0.3, 0.8];
    let finger = c.model.link_id("finger").unwrap().0;
    let pose: Isometry3<f64> = c.model.link_poses(&q)[finger];
    let p = pose.transform_point(&Point3::new(0.05, -0.01, 0.02)).coords;
    let o = pose.translation.vector;
    let f = Vector3::new(1.0, -2.0, 0.5);
    let at_point = [ExternalWrench {
        link: finger,
        point_m: p.into(),
        force_n: f.into(),
        torque_nm: [0.0; 3],
    }];
    let at_origin = [ExternalWrench {
        link: finger,
        point_m: o.into(),
        force_n: f.into(),
        torque_nm: (p - o).cross(&f).into(),
    }];
    let (mut a, mut b) = ([0.0; 3], [0.0; 3]);
    m.forward(&mut d, &q, &[0.0; 3], &[0.0; 3], &at_point, &mut a);
    m.forward(&mut d, &q, &[0.0; 3], &[0.0; 3], &at_origin, &mut b);
    assert!(rel_err(&a, &b) < 1e-13, "{a:?} vs {b:?}");
    // And it does something: not the free motion.
    let mut free = [0.0; 3];
    m.forward(&mut d, &q, &[0.0; 3], &[0.0; 3], &[], &mut free);
    assert!(rel_err(&a, &free) > 1e-3);
}
