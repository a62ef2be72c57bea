//! rapier's multibody against the independent reference (recursive Newton–Euler + RK4,
//! `svasim::reference`) on the shipped robots: free dynamics under gravity.

use crate::common::at;
use svasim::model::load_urdf;
use svasim::physics::{DofLoad, Physics};
use svasim::reference::Dynamics;

/// Max |q − q_ref| over 1 s of free swing at step `dt`, against RK4 at 1e-4 s.
fn free_swing_error(robot: &str, dt: f64) -> f64 {
    let model = load_urdf(&at(robot)).unwrap();
    let n = model.moving_joints().count();
    let damping: Vec<f64> = model
        .moving_joints()
        .map(|j| model.joint(j).damping)
        .collect();
    let q0: Vec<f64> = (0..n).map(|i| if i % 2 == 0 { 0.5 } else { 0.3 }).collect();
    let reference = Dynamics::new(&model, [0.0, 0.0, -9.81], &damping);
    let h_ref = 1e-4;
    let per = (dt / h_ref).round() as usize;
    let (mut qr, mut vr) = (q0.clone(), vec![0.0; n]);
    let mut ph = Physics::build(&model, [0.0, 0.0, -9.81], &q0, &vec![0.0; n]).unwrap();
    // Joint damping enters rapier the way svasim applies it: implicit, per DoF.
    let loads: Vec<DofLoad> = damping
        .iter()
        .map(|&b| DofLoad {
            force: 0.0,
            damping: b,
        })
        .collect();
    let mut err: f64 = 0.0;
    for _ in 0..(1.0 / dt).round() as usize {
        ph.step(dt, &loads);
        for _ in 0..per {
            reference.rk4_step(&mut qr, &mut vr, &vec![0.0; n], h_ref);
        }
        for (i, q_ref) in qr.iter().enumerate() {
            err = err.max((ph.q(i) - q_ref).abs());
        }
    }
    err
}

#[test]
fn rapier_converges_to_the_reference_at_first_order_on_the_shipped_arms() {
    for robot in ["robots/two_link_arm.urdf", "robots/chain7.urdf"] {
        let coarse = free_swing_error(robot, 1e-3);
        let fine = free_swing_error(robot, 2e-4);
        let order = (coarse / fine).ln() / 5f64.ln();
        println!("{robot}: max |q − q_ref| over 1 s: {coarse:.3e} rad at 1 ms, {fine:.3e} rad at 0.2 ms (order {order:.2})");
        assert!((order - 1.0).abs() < 0.2, "{robot}: order {order}");
        assert!(fine < 2e-2, "{robot}: {fine} rad at 0.2 ms");
    }
}
