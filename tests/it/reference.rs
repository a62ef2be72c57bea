//! rapier's multibody against the independent reference (recursive Newton–Euler + RK4,
//! `svasim::physics::reference`) on the shipped robots: free dynamics under gravity.

use crate::common::at;
use svasim::model::load_urdf;
use svasim::physics::reference::Dynamics;
use svasim::physics::{DofLoad, EngineKind, Physics};

/// Max |q − q_ref| over 1 s of free swing at step `dt`, against RK4 at 1e-4 s.
fn free_swing_error(engine: EngineKind, robot: &str, dt: f64) -> f64 {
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
    let mut ph = Physics::build(engine, &model, [0.0, 0.0, -9.81], &q0, &vec![0.0; n]).unwrap();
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
    for engine in crate::common::ENGINES {
        println!("engine: {}", engine.name());
        for robot in ["robots/two_link_arm.urdf", "robots/chain7.urdf"] {
            let coarse = free_swing_error(engine, robot, 1e-3);
            let fine = free_swing_error(engine, robot, 2e-4);
            let order = (coarse / fine).ln() / 5f64.ln();
            println!("{robot}: max |q − q_ref| over 1 s: {coarse:.3e} rad at 1 ms, {fine:.3e} rad at 0.2 ms (order {order:.2})");
            assert!((order - 1.0).abs() < 0.2, "{robot}: order {order}");
            assert!(fine < 2e-2, "{robot}: {fine} rad at 0.2 ms");
        }
    }
}

/// A three-joint chain whose middle link is a massless virtual link (no `<inertial>`)
/// between two revolute joints with different axes, as exported humanoid and exoskeleton
/// URDFs have them; `virtual_mass` gives that link a tiny mass instead (`None`: massless).
fn virtual_link_chain_urdf(virtual_mass: Option<f64>) -> String {
    let inertial = |m: f64, com: &str, i: f64| {
        format!(
            r#"<inertial><origin xyz="{com}"/><mass value="{m}"/><inertia ixx="{i}" ixy="0" ixz="0" iyy="{}" iyz="0" izz="{}"/></inertial>"#,
            1.5 * i,
            1.2 * i
        )
    };
    let virt = virtual_mass.map_or(String::new(), |m| inertial(m, "0 0 0", m * 1e-3));
    let lim = r#"<limit lower="-100" upper="100" effort="10" velocity="100"/>"#;
    format!(
        r#"<robot name="virtual_chain">
  <link name="base"/>
  <link name="l1">{}</link>
  <link name="virtual">{virt}</link>
  <link name="l2">{}</link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>{lim}</joint>
  <joint name="j2" type="revolute"><origin xyz="0.3 0 0"/><parent link="l1"/><child link="virtual"/><axis xyz="0 1 0"/>{lim}</joint>
  <joint name="j3" type="revolute"><origin xyz="0.05 0 0"/><parent link="virtual"/><child link="l2"/><axis xyz="1 0 0"/>{lim}</joint>
</robot>"#,
        inertial(1.0, "0.15 0 0", 8e-3),
        inertial(0.8, "0.12 0.03 -0.02", 5e-3),
    )
}

fn virtual_link_chain(virtual_mass: Option<f64>) -> svasim::model::ArmModel {
    let text = virtual_link_chain_urdf(virtual_mass);
    svasim::model::parse_urdf_str(&text, std::path::Path::new("virtual_chain.urdf")).unwrap()
}

/// q(t) of a 1 s free swing of `model` on `engine` at step `dt`, sampled every step.
fn swing(
    engine: EngineKind,
    model: &svasim::model::ArmModel,
    q0: &[f64],
    dt: f64,
) -> Vec<Vec<f64>> {
    let n = q0.len();
    let mut ph = Physics::build(engine, model, [0.0, 0.0, -9.81], q0, &vec![0.0; n]).unwrap();
    let loads = vec![DofLoad::default(); n];
    (0..(1.0 / dt).round() as usize)
        .map(|_| {
            ph.step(dt, &loads);
            (0..n).map(|i| ph.q(i)).collect()
        })
        .collect()
}

#[test]
fn a_massless_virtual_link_between_two_revolute_joints_simulates_like_its_reference() {
    for engine in crate::common::ENGINES {
        println!("engine: {}", engine.name());
        let q0 = [0.3, 0.5, 0.4];
        let massless = virtual_link_chain(None);
        assert!(
            massless.links[2].inertial.is_none(),
            "the virtual link stays massless"
        );
        // Independent check: rapier against the recursive Newton–Euler reference (which takes
        // the zero mass as it is), at two steps: first-order convergence as on the shipped arms.
        let reference = Dynamics::new(&massless, [0.0, 0.0, -9.81], &[0.0; 3]);
        let error_at = |dt: f64| {
            let h_ref = 1e-4;
            let per = (dt / h_ref).round() as usize;
            let (mut qr, mut vr) = (q0.to_vec(), vec![0.0; 3]);
            let mut err: f64 = 0.0;
            for q in swing(engine, &massless, &q0, dt) {
                for _ in 0..per {
                    reference.rk4_step(&mut qr, &mut vr, &[0.0; 3], h_ref);
                }
                for i in 0..3 {
                    err = err.max((q[i] - qr[i]).abs());
                }
            }
            err
        };
        let (coarse, fine) = (error_at(1e-3), error_at(2e-4));
        let order = (coarse / fine).ln() / 5f64.ln();
        println!(
            "massless virtual link: max |q − q_ref| over 1 s {coarse:.3e} rad at 1 ms, {fine:.3e} rad at 0.2 ms (order {order:.2})"
        );
        assert!((order - 1.0).abs() < 0.2, "order {order}");
        assert!(fine < 2e-2, "{fine} rad at 0.2 ms");
        // The massless link is the limit of a light one: the same chain with a 1 µg virtual link
        // moves the same in rapier to well below its discretisation error.
        let light = virtual_link_chain(Some(1e-9));
        let (a, b) = (
            swing(engine, &massless, &q0, 1e-3),
            swing(engine, &light, &q0, 1e-3),
        );
        let diff = a
            .iter()
            .zip(&b)
            .flat_map(|(x, y)| x.iter().zip(y).map(|(p, q)| (p - q).abs()))
            .fold(0.0, f64::max);
        println!("massless vs 1e-9 kg virtual link in rapier: max |Δq| {diff:.3e} rad");
        assert!(diff < 1e-6, "{diff}");
        // And the motion is real: the chain swings by far more than these errors.
        let swing = a.iter().map(|q| (q[1] - q0[1]).abs()).fold(0.0, f64::max);
        assert!(swing > 0.3, "j2 swings {swing} rad");
        // Under svasim's default stepping (extrapolated, order 4) at 1 ms, as a scenario runs
        // it: within 1e-6 rad of the reference over the second.
        let dir = crate::common::scratch("virtual-chain");
        let urdf = crate::common::write(&dir, "virtual_chain.urdf", &virtual_link_chain_urdf(None));
        let joints: String = ["j1", "j2", "j3"]
            .iter()
            .zip(q0)
            .map(|(j, q)| format!("[joints.{j}]\nq0_rad = {q}\ndamping_nms_per_rad = 0.0\n"))
            .collect();
        let scn = crate::common::write(
            &dir,
            "virtual_chain.toml",
            &format!(
                "robot = \"{}\"\nduration_s = 1.0\n[integration]\ndt_s = 0.001\n{joints}",
                urdf.display()
            ),
        );
        let scn = svasim::scenario::load(&scn).unwrap();
        let method = svasim::analysis::workprec::parse_method("extrapolated-4").unwrap();
        let report =
            svasim::analysis::workprec::measure(&scn, &[method], &[1e-3], 1e-5, 1).unwrap();
        let err = report.rows[0].max_error_rad;
        println!(
            "massless virtual link, extrapolated-4 at 1 ms: max |q − q_ref| over 1 s {err:.3e} rad (reference self-error {:.1e})",
            report.reference_self_error_rad
        );
        assert!(err < 1e-6, "{err}");
    }
}
