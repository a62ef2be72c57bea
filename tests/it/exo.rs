//! The 4-DOF exoskeleton's free motion under gravity against an independent integration:
//! the recursive Newton–Euler equations written out here (world frame), the mass matrix
//! from unit accelerations, q̈ = −M⁻¹·b, integrated with RK4.

use crate::common::at;
use nalgebra::{DMatrix, DVector, Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};
use svasim::model::{load_urdf, ArmModel};
use svasim::physics::{DofLoad, EngineKind, Physics};

const G: [f64; 3] = [0.0, 0.0, -9.81];

/// Joint torques τ = RNEA(q, q̇, q̈) of a serial chain of revolute joints (joint i's parent
/// is joint i−1's child), with gravity `g` (world).
fn rnea(m: &ArmModel, q: &[f64], qd: &[f64], qdd: &[f64], g: [f64; 3]) -> Vec<f64> {
    let n = m.joints.len();
    let mut pose = Isometry3::identity();
    let (mut w, mut al) = (Vector3::zeros(), Vector3::zeros());
    // The base accelerates upward at g: gravity enters every link as an inertial force.
    let mut a_o = -Vector3::from(g);
    let mut p_prev = Vector3::zeros();
    let mut out = Vec::new();
    for (i, j) in m.joints.iter().enumerate() {
        let axis = j.axis.into_inner();
        pose = pose
            * j.origin
            * Isometry3::from_parts(
                Translation3::identity(),
                UnitQuaternion::from_axis_angle(&j.axis, q[i]),
            );
        let p = pose.translation.vector;
        let a = pose.rotation * axis;
        a_o += al.cross(&(p - p_prev)) + w.cross(&w.cross(&(p - p_prev)));
        let w_new = w + a * qd[i];
        al = al + a * qdd[i] + w.cross(&(a * qd[i]));
        w = w_new;
        let inr = m.link(j.child).inertial.as_ref().unwrap();
        let r = pose.rotation * inr.com_m;
        let a_c = a_o + al.cross(&r) + w.cross(&w.cross(&r));
        let rot = pose.rotation.to_rotation_matrix().into_inner();
        let iw: Matrix3<f64> = rot * inr.inertia_kgm2 * rot.transpose();
        out.push((p, a, r, inr.mass_kg, a_c, iw, w, al));
        p_prev = p;
    }
    let mut tau = vec![0.0; n];
    let (mut f_next, mut n_next, mut p_next) = (Vector3::zeros(), Vector3::zeros(), None);
    for i in (0..n).rev() {
        let (p, a, r, mass, a_c, iw, w, al) = out[i];
        let f = a_c * mass + f_next;
        let mut nn = iw * al + w.cross(&(iw * w)) + r.cross(&(a_c * mass)) + n_next;
        if let Some(pn) = p_next {
            let pn: Vector3<f64> = pn;
            nn += (pn - p).cross(&f_next);
        }
        tau[i] = a.dot(&nn);
        f_next = f;
        n_next = nn;
        p_next = Some(p);
    }
    tau
}

fn accel(m: &ArmModel, q: &[f64], qd: &[f64]) -> Vec<f64> {
    let n = q.len();
    let b = rnea(m, q, qd, &vec![0.0; n], G);
    let mut mm = DMatrix::zeros(n, n);
    for k in 0..n {
        let mut e = vec![0.0; n];
        e[k] = 1.0;
        let col = rnea(m, q, &vec![0.0; n], &e, [0.0; 3]);
        for r in 0..n {
            mm[(r, k)] = col[r];
        }
    }
    let x = mm.lu().solve(&(-DVector::from_vec(b))).unwrap();
    x.iter().copied().collect()
}

/// Max |q − q_ref| over 1 s of the unactuated exoskeleton released from a raised posture.
fn exo_free_error(engine: EngineKind, dt: f64) -> f64 {
    let mut model = load_urdf(&at("robots/exo4.urdf")).unwrap();
    // The free mechanism: the hard limits are contacts the equations above do not have,
    // and the release below swings through the elbow's.
    for j in &mut model.joints {
        j.limit = None;
    }
    let q0 = vec![0.2, 0.3, 0.1, 0.5];
    let v0 = vec![0.0, 0.0, 0.0, 0.0];
    let mut ph = Physics::build(engine, &model, G, &q0, &v0).unwrap();
    let (mut q, mut v) = (q0, v0);
    let loads = [DofLoad::default(); 4];
    let mut err: f64 = 0.0;
    for _ in 0..(1.0 / dt).round() as usize {
        ph.step(dt, &loads);
        // RK4's error (∝ dt⁴) is far below rapier's (∝ dt) at these steps.
        crate::common::rk4(|q, v| accel(&model, q, v), &mut q, &mut v, dt);
        for (i, qi) in q.iter().enumerate() {
            err = err.max((ph.q(i) - qi).abs());
        }
    }
    err
}

#[test]
fn the_exoskeleton_falls_under_gravity_as_its_equations_of_motion_say() {
    for engine in crate::common::ENGINES {
        println!("engine: {}", engine.name());
        // rapier's step is first order with a large constant on this chain (measured: 2.5e-2
        // rad at 1 ms, 2.5e-3 at 0.1 ms): 1e-3 rad over 1 s needs dt ≤ 40 µs, so the documented
        // accuracy step of exo4 is 25 µs.
        let e_50 = exo_free_error(engine, 5e-5);
        let e_25 = exo_free_error(engine, 2.5e-5);
        println!(
            "exo4 free motion under gravity, 1 s: max |q − q_rk4| = {e_50:.3e} rad at 50 µs, {e_25:.3e} rad at 25 µs"
        );
        assert!(e_25 < 1e-3, "error {e_25} rad at 25 µs");
        // Both integrate the same equations: halving dt halves the distance.
        let order = (e_50 / e_25).log2();
        assert!((order - 1.0).abs() < 0.15, "observed order {order}");
    }
}
