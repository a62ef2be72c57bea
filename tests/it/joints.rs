//! Joint types and limits through the multibody, on both engines: prismatic joints, position limits, dry friction.

use crate::common::{scratch, write};
use svasim::model::load_urdf;
use svasim::physics::{DofLoad, Physics};

fn slider_urdf(limit: &str) -> String {
    format!(
        r#"<robot name="slider">
  <link name="base"/>
  <link name="carriage">
    <inertial><origin xyz="0.05 0.02 0"/><mass value="2.0"/>
      <inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
  </link>
  <joint name="rail" type="prismatic">
    <parent link="base"/><child link="carriage"/>
    <origin xyz="0 0 0.2" rpy="0 0 0.3"/><axis xyz="1 0 0"/>
    {limit}
  </joint>
</robot>"#
    )
}

/// The slider with `limit`, loaded through the URDF loader from a scratch folder `name`.
fn slider(name: &str, limit: &str) -> svasim::model::ArmModel {
    load_urdf(&write(&scratch(name), "s.urdf", &slider_urdf(limit))).unwrap()
}

#[test]
fn a_force_on_a_prismatic_joint_accelerates_it_as_f_over_m() {
    for engine in crate::common::ENGINES {
        println!("engine: {}", engine.name());
        let model = slider(
            "prismatic",
            r#"<limit lower="-10" upper="10" effort="100" velocity="10"/>"#,
        );
        // Gravity is normal to the rail, so only the applied force moves the carriage.
        let mut ph = Physics::build(engine, &model, [0.0, 0.0, -9.81], &[0.0], &[0.0]).unwrap();
        let (f, m, h) = (3.0, 2.0, 1e-3);
        for _ in 0..1000 {
            ph.step(
                h,
                &[DofLoad {
                    force: f,
                    damping: 0.0,
                }],
            );
        }
        assert!((ph.qd(0) - f / m).abs() < 1e-9, "v = {}", ph.qd(0));
        // Symplectic Euler puts x at h²·a·n(n+1)/2: exact to 1/n.
        let x = 0.5 * f / m;
        assert!(((ph.q(0) - x) / x).abs() < 2e-3, "x = {}", ph.q(0));
        // The carriage moved along the rotated rail (rpy yaw 0.3), not along world x.
        let p = ph.link_pose(1).translation.vector;
        assert!((p.y - ph.q(0) * 0.3f64.sin()).abs() < 1e-6, "{p:?}");
    }
}

#[test]
fn position_limits_stop_the_joint() {
    for engine in crate::common::ENGINES {
        println!("engine: {}", engine.name());
        let model = slider(
            "limits",
            r#"<limit lower="-0.1" upper="0.25" effort="100" velocity="10"/>"#,
        );
        let mut ph = Physics::build(engine, &model, [0.0, 0.0, -9.81], &[0.0], &[0.0]).unwrap();
        let mut peak: f64 = 0.0;
        for _ in 0..2000 {
            ph.step(
                1e-3,
                &[DofLoad {
                    force: 5.0,
                    damping: 0.0,
                }],
            );
            peak = peak.max(ph.q(0));
        }
        println!("limit 0.25 m: peak {peak}, final {}", ph.q(0));
        assert!(peak < 0.25 + 5e-3, "overshoot to {peak}");
        assert!((ph.q(0) - 0.25).abs() < 5e-3, "rests at {}", ph.q(0));
    }
}

/// Dry friction F on the slider (mass m = 2 kg, gravity normal to the rail), against
/// Coulomb's law in closed form: launched at v0 it decelerates at F/m and stops dead at
/// t = m·v0/F, x = m·v0²/(2F); a push below F then does not move it, one above F
/// accelerates it at (f − F)/m.
#[test]
fn dry_friction_stops_and_holds_the_joint_as_coulomb_says() {
    let model = slider(
        "dry-friction",
        r#"<limit lower="-10" upper="10" effort="100" velocity="10"/>"#,
    );
    let (m, f_dry, v0, h) = (2.0, 3.0, 0.9, 1e-4);
    let (t_stop, x_stop) = (m * v0 / f_dry, m * v0 * v0 / (2.0 * f_dry));
    for engine in crate::common::ENGINES {
        let mut ph = Physics::build(engine, &model, [0.0, 0.0, -9.81], &[0.0], &[v0]).unwrap();
        ph.set_dry_friction(&[f_dry]);
        let free = [DofLoad::default()];
        let mut stopped_at = None;
        let mut worst_v: f64 = 0.0;
        for k in 1..=(1.0 / h) as usize {
            ph.step(h, &free);
            let t = k as f64 * h;
            let v_exact = (v0 - f_dry / m * t).max(0.0);
            worst_v = worst_v.max((ph.qd(0) - v_exact).abs());
            // rapier's friction row leaves ~4e-10 m/s after one solver iteration.
            if stopped_at.is_none() && ph.qd(0).abs() < 1e-9 {
                stopped_at = Some(t);
            }
        }
        let t = stopped_at.expect("friction stops the slider");
        println!(
            "{}: stopped at {t:.4} s (Coulomb {t_stop:.4} s), x = {:.6} m (Coulomb {x_stop:.6} m), worst |v − v_exact| {worst_v:.2e} m/s",
            engine.name(),
            ph.q(0)
        );
        assert!((t - t_stop).abs() <= 1.5 * h, "{}: {t}", engine.name());
        assert!(
            worst_v <= f_dry / m * h * 1.01,
            "{}: {worst_v}",
            engine.name()
        );
        assert!(
            (ph.q(0) - x_stop).abs() <= v0 * h,
            "{}: {}",
            engine.name(),
            ph.q(0)
        );
        assert!(ph.qd(0).abs() < 1e-9, "{}: it stays stopped", engine.name());
        // Held: a push of 0.9 F moves nothing; one of 2 F accelerates at F/m.
        let x_held = ph.q(0);
        let push = |f: f64| {
            [DofLoad {
                force: f,
                damping: 0.0,
            }]
        };
        for _ in 0..1000 {
            ph.step(h, &push(0.9 * f_dry));
        }
        assert!((ph.q(0) - x_held).abs() < 1e-9, "{}: held", engine.name());
        for _ in 0..1000 {
            ph.step(h, &push(2.0 * f_dry));
        }
        let a = ph.qd(0) / 0.1;
        assert!((a - f_dry / m).abs() < 1e-8, "{}: a = {a}", engine.name());
    }
}
