//! Generalised joint torque into rapier (`Physics::step` with a `DofLoad`), checked against
//! statics and against the work–energy theorem.

use crate::common::{scratch, write};
use svasim::model::load_urdf;
use svasim::physics::{DofLoad, Physics};

/// One link of mass m, centre of mass l along x from a joint about y.
fn pendulum_urdf(m: f64, l: f64, iyy: f64) -> String {
    format!(
        r#"<robot name="pendulum">
  <link name="base"/>
  <link name="arm">
    <inertial><origin xyz="{l} 0 0"/><mass value="{m}"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="{iyy}" iyz="0" izz="{iyy}"/></inertial>
  </link>
  <joint name="hinge" type="continuous">
    <parent link="base"/><child link="arm"/>
    <origin xyz="0 0 0.5" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <dynamics damping="0" friction="0"/>
  </joint>
</robot>"#
    )
}

const G: f64 = 9.81;

#[test]
fn a_holding_torque_m_g_l_keeps_a_horizontal_link_still() {
    for engine in crate::common::ENGINES {
        println!("engine: {}", engine.name());
        let (m, l) = (2.0, 0.25);
        let dir = scratch("holding");
        let model = load_urdf(&write(&dir, "p.urdf", &pendulum_urdf(m, l, 0.01))).unwrap();
        let mut ph = Physics::build(engine, &model, [0.0, 0.0, -G], &[0.0], &[0.0]).unwrap();
        // Gravity at x = l pulls down: its torque about +y is r × F = +m·g·l, so hold with −m·g·l.
        let hold = [DofLoad {
            force: -m * G * l,
            damping: 0.0,
        }];
        for _ in 0..2000 {
            ph.step(1e-3, &hold);
        }
        assert!(ph.q(0).abs() < 1e-9, "drifted to {}", ph.q(0));
        assert!(ph.qd(0).abs() < 1e-9);

        // And without it the link falls the way gravity says (q grows: x rotates towards −z).
        let mut free = Physics::build(engine, &model, [0.0, 0.0, -G], &[0.0], &[0.0]).unwrap();
        for _ in 0..100 {
            free.step(1e-3, &[DofLoad::default()]);
        }
        assert!(free.q(0) > 1e-3, "q = {}", free.q(0));
    }
}

#[test]
fn a_torque_driven_joint_gains_the_work_done_on_it() {
    for engine in crate::common::ENGINES {
        println!("engine: {}", engine.name());
        let (m, l, iyy) = (1.5, 0.2, 0.004);
        let j_pivot = iyy + m * l * l;
        let dir = scratch("work");
        let model = load_urdf(&write(&dir, "p.urdf", &pendulum_urdf(m, l, iyy))).unwrap();
        let mut ph = Physics::build(engine, &model, [0.0, 0.0, -G], &[0.3], &[0.0]).unwrap();
        // Mechanical energy from the joint state alone: ½·J·q̇² + m·g·z, with z of the centre
        // of mass = 0.5 − l·sin q for a rotation about +y.
        let energy = |q: f64, qd: f64| 0.5 * j_pivot * qd * qd + m * G * (0.5 - l * q.sin());
        let e0 = energy(ph.q(0), ph.qd(0));
        let dt = 1e-4;
        let mut work = 0.0;
        for k in 0..20_000 {
            let t = k as f64 * dt;
            let tau = 2.0 * (3.0 * t).sin() + 0.5;
            let w0 = ph.qd(0);
            ph.step(
                dt,
                &[DofLoad {
                    force: tau,
                    damping: 0.0,
                }],
            );
            // ∫τ·ω dt over the step by the trapezoidal rule (τ is held over the step).
            work += tau * 0.5 * (w0 + ph.qd(0)) * dt;
        }
        let gained = energy(ph.q(0), ph.qd(0)) - e0;
        println!("work {work} J, energy gained {gained} J");
        assert!(work.abs() > 0.5, "the test must do real work ({work} J)");
        assert!(
            ((gained - work) / work).abs() < 5e-3,
            "gained {gained} vs work {work}"
        );
    }
}

#[test]
fn an_implicit_damping_load_is_backward_euler_exact() {
    for engine in crate::common::ENGINES {
        println!("engine: {}", engine.name());
        // J·(v⁺ − v) = h·(f − d·v⁺) on a joint with no gravity torque (vertical axis).
        let dir = scratch("implicit");
        let urdf = pendulum_urdf(1.0, 0.1, 0.002).replace("xyz=\"0 1 0\"", "xyz=\"0 0 1\"");
        let model = load_urdf(&write(&dir, "p.urdf", &urdf)).unwrap();
        let j = 0.002 + 1.0 * 0.1 * 0.1;
        let mut ph = Physics::build(engine, &model, [0.0, 0.0, -G], &[0.0], &[1.0]).unwrap();
        let (f, d, h) = (0.3, 5.0, 1e-3);
        let v0 = ph.qd(0);
        ph.step(
            h,
            &[DofLoad {
                force: f,
                damping: d,
            }],
        );
        let expected = (j * v0 + h * f) / (j + h * d);
        assert!(
            (ph.qd(0) - expected).abs() < 1e-12,
            "{} vs {expected}",
            ph.qd(0)
        );
    }
}
