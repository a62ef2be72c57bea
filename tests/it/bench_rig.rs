//! The thesis bench rig against the exact solution of its state equations (eq. 8).

use crate::common::at;
use nalgebra::Vector2;
use svasim::actuator::sva::analytic;
use svasim::actuator::sva::{BenchLoad, SvaParams};
use svasim::actuator::{ActuatorModel, CouplingScheme};
use svasim::scenario::{self, Scenario};
use svasim::sim::runner::{self, Logging};
use svasim::sim::stepping::Method;

fn bench(dt: f64, coupling: CouplingScheme) -> Scenario {
    let mut scn = scenario::load(&at("scenarios/thesis_step.toml")).unwrap();
    scn.dt_s = dt;
    // The θ-method's own order is the subject here: the Euler method runs it alone.
    scn.stepping.method = Method::Euler;
    scn.coupling = coupling;
    scn
}

pub(crate) fn sva(scn: &Scenario) -> SvaParams {
    match scn.joints[0].actuator {
        ActuatorModel::Sva(p) => p,
        _ => panic!("bench joint has an SVA"),
    }
}

pub(crate) fn load(scn: &Scenario) -> BenchLoad {
    let child = scn.robot.joints[0].child;
    let jl = scn
        .robot
        .link(child)
        .inertial
        .as_ref()
        .unwrap()
        .inertia_kgm2[(2, 2)];
    BenchLoad {
        jl_kgm2: jl,
        b2_nms_per_rad: scn.joints[0].damping_nms_per_rad,
    }
}

/// Max error of ω1, ω2 and τ over every sample, each as a share of its steady value.
pub(crate) fn max_rel_errors(scn: &Scenario) -> [f64; 3] {
    let p = sva(scn);
    let l = load(scn);
    let ss = analytic::steady_state(&p, &l, 10.0);
    let log = runner::run(scn, Logging::Every(1)).unwrap();
    let mut e = [0.0f64; 3];
    for (k, &t) in log.times_s.iter().enumerate() {
        let x = analytic::exact_response(&p, &l, Vector2::zeros(), 10.0, t);
        let s = log.samples[k][0];
        let tau = p.b1_nms_per_rad * (x[0] - x[1]);
        e[0] = e[0].max((s.omega1_rad_s - x[0]).abs() / ss.omega1_rad_s);
        e[1] = e[1].max((s.omega2_rad_s - x[1]).abs() / ss.omega2_rad_s);
        e[2] = e[2].max((s.tau_nm - tau).abs() / ss.tau_nm);
    }
    e
}

#[test]
fn the_bench_rig_has_the_documented_parameters() {
    let scn = bench(1e-3, CouplingScheme::Trapezoidal);
    let p = sva(&scn);
    let l = load(&scn);
    assert_eq!(p.drive.gear_ratio, 837.0 / 13.0);
    assert_eq!(p.drive.torque_constant_nm_per_a, 0.049);
    assert_eq!(p.drive.resistance_ohm, 120.0);
    assert_eq!(p.b1_nms_per_rad, 4.73e-3);
    assert_eq!(l.b2_nms_per_rad, 5.40e-3);
    assert!((l.jl_kgm2 - 1e-4).abs() < 1e-12);
    // Jd = Jg + g²·Jm, not on the joint: the multibody sees only Jl.
    let jd = 1.24e-4 + (837.0f64 / 13.0).powi(2) * 4.3e-7;
    assert!((p.drive.jd_kgm2() - jd).abs() < 1e-15);
}

#[test]
fn step_response_matches_the_exact_solution_at_1_ms_and_0_1_ms() {
    let e1 = max_rel_errors(&bench(1e-3, CouplingScheme::Trapezoidal));
    let e01 = max_rel_errors(&bench(1e-4, CouplingScheme::Trapezoidal));
    println!("max error / steady at 1 ms: {e1:?}; at 0.1 ms: {e01:?}");
    for q in 0..3 {
        assert!(e1[q] < 5e-3, "1 ms: quantity {q} error {}", e1[q]);
        assert!(e01[q] < 5e-4, "0.1 ms: quantity {q} error {}", e01[q]);
    }
}

#[test]
fn error_shrinks_at_the_claimed_order() {
    for scheme in [CouplingScheme::Trapezoidal, CouplingScheme::BackwardEuler] {
        let coarse = max_rel_errors(&bench(2e-3, scheme));
        let fine = max_rel_errors(&bench(1e-3, scheme));
        for q in 0..3 {
            let observed = (coarse[q] / fine[q]).log2();
            println!("{scheme:?} quantity {q}: observed order {observed:.3}");
            let claimed = scheme.order() as f64;
            assert!(
                (observed - claimed).abs() < 0.25,
                "{scheme:?}: observed order {observed} for quantity {q}, claimed {claimed}"
            );
        }
    }
}

#[test]
fn steady_state_matches_eqs_14_to_16_at_any_dt() {
    for dt in [2e-3, 1e-3, 1e-4] {
        for scheme in [CouplingScheme::Trapezoidal, CouplingScheme::BackwardEuler] {
            let scn = bench(dt, scheme);
            let ss = analytic::steady_state(&sva(&scn), &load(&scn), 10.0);
            let s = runner::run(&scn, Logging::FinalOnly)
                .unwrap()
                .last(0)
                .unwrap();
            for (sim, exact) in [
                (s.omega1_rad_s, ss.omega1_rad_s),
                (s.omega2_rad_s, ss.omega2_rad_s),
                (s.tau_nm, ss.tau_nm),
            ] {
                assert!(
                    ((sim - exact) / exact).abs() < 1e-4,
                    "dt {dt} {scheme:?}: {sim} vs {exact}"
                );
            }
        }
    }
}

#[test]
fn stiff_coupling_stays_bounded_and_settles() {
    // Jl = 1e-6 kg·m², B1 = 0.05 N·m·s/rad, dt = 2 ms: B1·dt/Jl = 100.
    let stiff = stiff_bench("stiff");
    // Every method: the Euler step with either coupling, and the extrapolating ones over
    // their backward-Euler base (B1·h/Jl = 100 is far outside any explicit method's
    // stability region).
    for (method, scheme) in [
        (Method::Euler, CouplingScheme::Trapezoidal),
        (Method::Euler, CouplingScheme::BackwardEuler),
        (
            Method::Extrapolated { order: 4 },
            CouplingScheme::BackwardEuler,
        ),
        (
            Method::Adaptive {
                tolerance_rad: 1e-7,
                max_order: 6,
            },
            CouplingScheme::BackwardEuler,
        ),
    ] {
        let mut scn = stiff.clone();
        scn.stepping.method = method;
        scn.coupling = scheme;
        let p = sva(&scn);
        let l = load(&scn);
        assert!((l.jl_kgm2 - 1e-6).abs() < 1e-15);
        let ss = analytic::steady_state(&p, &l, 10.0);
        let log = runner::run(&scn, Logging::Every(1)).unwrap();
        let peak_tau = log
            .samples
            .iter()
            .map(|s| s[0].tau_nm.abs())
            .fold(0.0, f64::max);
        // The damper can never carry more than the stall torque at 10 V.
        let stall = p.drive.torque_per_volt_nm_per_v() * 10.0;
        assert!(
            peak_tau <= stall * 1.0001,
            "{method:?}, {scheme:?}: peak τ {peak_tau} > stall {stall}"
        );
        let s = log.last(0).unwrap();
        assert!(
            ((s.omega2_rad_s - ss.omega2_rad_s) / ss.omega2_rad_s).abs() < 1e-6,
            "{method:?}"
        );
        assert!(
            ((s.tau_nm - ss.tau_nm) / ss.tau_nm).abs() < 1e-6,
            "{method:?}"
        );
    }
}

/// Exact response of the bench with terminal inductance: x = [i, ω1, ω2], by the matrix
/// exponential of the input-augmented 4×4 system (nalgebra's `exp`, independent of the
/// θ-method and of the 2×2 closed form).
fn exact_with_inductance(p: &SvaParams, l: &BenchLoad, vin: f64, t: f64) -> nalgebra::Vector3<f64> {
    let d = &p.drive;
    let gk = d.gear_ratio * d.torque_constant_nm_per_a;
    let (jd, b1, b2, jl, ind, r) = (
        d.jd_kgm2(),
        p.b1_nms_per_rad,
        l.b2_nms_per_rad,
        l.jl_kgm2,
        d.inductance_h,
        d.resistance_ohm,
    );
    #[rustfmt::skip]
    let m = nalgebra::Matrix4::new(
        -r / ind, -gk / ind,   0.0,               vin / ind,
        gk / jd,  -b1 / jd,    b1 / jd,           0.0,
        0.0,      b1 / jl,     -(b1 + b2) / jl,   0.0,
        0.0,      0.0,         0.0,               0.0,
    );
    let x = (m * t).exp() * nalgebra::Vector4::new(0.0, 0.0, 0.0, 1.0);
    nalgebra::Vector3::new(x[0], x[1], x[2])
}

#[test]
fn terminal_inductance_matches_the_exact_three_state_response() {
    // L = 7.3 mH: the maxon A-max 22 winding at KT = 0.049 (its datasheets' L scaled by KT²), L/R = 61 µs.
    // Until h resolves L/R the current's first transient is only roughly followed (the
    // θ-method stays stable, and the mechanical states filter it); at 10 µs it is resolved.
    for (dt, tol) in [(1e-3, 1e-2), (1e-4, 1e-3), (1e-5, 1e-5)] {
        let mut scn = bench(dt, CouplingScheme::Trapezoidal);
        scn.duration_s = 0.5;
        if let ActuatorModel::Sva(p) = &mut scn.joints[0].actuator {
            p.drive.inductance_h = 7.3e-3;
        }
        let p = sva(&scn);
        let l = load(&scn);
        let ss = analytic::steady_state(&p, &l, 10.0);
        let log = runner::run(&scn, Logging::Every(1)).unwrap();
        let mut worst: f64 = 0.0;
        for (k, &t) in log.times_s.iter().enumerate() {
            let x = exact_with_inductance(&p, &l, 10.0, t);
            let s = log.samples[k][0];
            worst = worst
                .max((s.omega1_rad_s - x[1]).abs() / ss.omega1_rad_s)
                .max((s.omega2_rad_s - x[2]).abs() / ss.omega2_rad_s)
                .max((s.tau_nm - p.b1_nms_per_rad * (x[1] - x[2])).abs() / ss.tau_nm);
        }
        println!("inductance, dt {dt}: worst error / steady {worst:.3e}");
        assert!(worst < tol, "dt {dt}: {worst}");
        // Inductance does not change the steady state (eqs. 14-16), and the current settles
        // at (Vin − g·KT·ω1)/R.
        let last = log.last(0).unwrap();
        assert!(((last.tau_nm - ss.tau_nm) / ss.tau_nm).abs() < 1e-6);
        let i_ss = (10.0 - p.drive.gear_ratio * p.drive.torque_constant_nm_per_a * ss.omega1_rad_s)
            / p.drive.resistance_ohm;
        assert!(
            ((last.current_a - i_ss) / i_ss).abs() < 1e-6,
            "{} vs {i_ss}",
            last.current_a
        );
    }
}

#[test]
fn the_supply_limit_clamps_the_terminal_voltage() {
    let mut scn = bench(1e-3, CouplingScheme::Trapezoidal);
    if let ActuatorModel::Sva(p) = &mut scn.joints[0].actuator {
        p.drive.supply_voltage_v = Some(4.0);
    }
    let ss = analytic::steady_state(&sva(&scn), &load(&scn), 4.0);
    let log = runner::run(&scn, Logging::Every(100)).unwrap();
    assert!(log.samples.iter().all(|s| s[0].vin_v == 4.0));
    let last = log.last(0).unwrap();
    assert!(((last.omega1_rad_s - ss.omega1_rad_s) / ss.omega1_rad_s).abs() < 1e-6);
}

#[test]
fn substeps_are_steps_of_dt_over_substeps() {
    let mut coarse = bench(1e-3, CouplingScheme::Trapezoidal);
    coarse.substeps = 10;
    let fine = bench(1e-4, CouplingScheme::Trapezoidal);
    let a = runner::run(&coarse, Logging::Every(1)).unwrap();
    let b = runner::run(&fine, Logging::Every(10)).unwrap();
    assert_eq!(a.times_s.len(), b.times_s.len());
    for k in 0..a.times_s.len() {
        assert!((a.times_s[k] - b.times_s[k]).abs() < 1e-12);
        let (x, y) = (a.samples[k][0], b.samples[k][0]);
        assert!((x.omega2_rad_s - y.omega2_rad_s).abs() < 1e-9 * (1.0 + y.omega2_rad_s.abs()));
        assert!((x.tau_nm - y.tau_nm).abs() < 1e-12);
    }
}

#[test]
fn initial_state_comes_from_the_scenario() {
    let mut scn = bench(1e-3, CouplingScheme::Trapezoidal);
    scn.joints[0].q0 = 0.3;
    scn.joints[0].qd0 = 2.0;
    scn.joints[0].omega1_0_rad_s = 1.5;
    let log = runner::run(&scn, Logging::Every(1)).unwrap();
    let s0 = log.samples[0][0];
    assert_eq!(s0.theta2_rad, 0.3);
    assert_eq!(s0.omega2_rad_s, 2.0);
    assert_eq!(s0.omega1_rad_s, 1.5);
    // θ1 starts where the joint is, so the damper starts untwisted at the same angle.
    assert_eq!(s0.theta1_rad, 0.3);
    assert_eq!(s0.tau_nm, 4.73e-3 * (1.5 - 2.0));
}

#[test]
fn the_step_response_meets_the_foundation_accuracy_at_1_ms_in_every_method() {
    // The foundation's bound at 1 ms (5e-3 of steady for ω1, ω2, τ against eq. 8), in every
    // method that claims at least first order; the extrapolated ones must also beat the
    // Euler step by the margin their order promises.
    let mut euler = [0.0; 3];
    for method in [
        Method::Euler,
        Method::Extrapolated { order: 2 },
        Method::Extrapolated { order: 4 },
        Method::Adaptive {
            tolerance_rad: 1e-8,
            max_order: 6,
        },
    ] {
        let mut scn = scenario::load(&at("scenarios/thesis_step.toml")).unwrap();
        scn.stepping.method = method;
        let e = max_rel_errors(&scn);
        println!(
            "{method:?}: max error / steady of ω1 {:.2e}, ω2 {:.2e}, τ {:.2e}",
            e[0], e[1], e[2]
        );
        for (q, err) in ["ω1", "ω2", "τ"].iter().zip(e) {
            assert!(err < 5e-3, "{method:?}: {q} {err}");
        }
        match method {
            Method::Euler => euler = e,
            Method::Extrapolated { order: 4 } | Method::Adaptive { .. } => {
                for (a, b) in e.iter().zip(euler) {
                    assert!(*a < 1e-1 * b, "{method:?}: {a} vs Euler {b}");
                }
            }
            _ => {}
        }
    }
}

/// The stiff bench of [`stiff_coupling_stays_bounded_and_settles`] (Jl = 1e-6 kg·m²,
/// B1 = 0.05 N·m·s/rad, dt = 2 ms: B1·dt/Jl = 100).
pub(crate) fn stiff_bench(name: &str) -> Scenario {
    let dir = crate::common::scratch(name).keep();
    let urdf = std::fs::read_to_string(at("robots/sva_bench.urdf"))
        .unwrap()
        .replace("ixx=\"9.1667e-5\"", "ixx=\"1.0e-6\"")
        .replace("iyy=\"9.1667e-5\"", "iyy=\"1.0e-6\"")
        .replace("izz=\"1.0e-4\"", "izz=\"1.0e-6\"");
    crate::common::write(&dir, "stiff.urdf", &urdf);
    let toml = std::fs::read_to_string(at("scenarios/thesis_step.toml"))
        .unwrap()
        .replace("../robots/sva_bench.urdf", "stiff.urdf")
        .replace("b1_preset = \"B1H\"", "b1_nms_per_rad = 0.05")
        .replace("dt_s = 0.001", "dt_s = 0.002");
    scenario::load(&crate::common::write(&dir, "stiff.toml", &toml)).unwrap()
}

/// Issue 12's must-show on the default method, on both engines: the bench step at 1 ms
/// within 1e-6 of steady of the exact solution of eq. 8 (ω1, ω2, τ, at every sample); the
/// stiff bench at 2 ms bounded and τ within 1 % of the exact solution at every sample
/// after the first step (MuJoCo's RK4 diverges there, its implicitfast is 73 % off).
#[test]
fn the_default_method_is_exact_to_1e_6_on_the_bench_and_right_to_1_percent_when_stiff() {
    use svasim::physics::EngineKind;
    let default = svasim::sim::stepping::Stepping::default().method;
    let stiff = stiff_bench("stiff-default");
    let p = sva(&stiff);
    let l = load(&stiff);
    assert!(p.b1_nms_per_rad * stiff.dt_s / l.jl_kgm2 >= 100.0 - 1e-9);
    for engine in [EngineKind::Articulated, EngineKind::Rapier] {
        let mut scn = scenario::load(&at("scenarios/thesis_step.toml")).unwrap();
        assert_eq!(scn.stepping.method, default);
        assert_eq!(scn.dt_s, 1e-3);
        scn.engine = engine;
        let e = max_rel_errors(&scn);
        println!(
            "{}: bench step at 1 ms, max error / steady: ω1 {:.2e}, ω2 {:.2e}, τ {:.2e}",
            engine.name(),
            e[0],
            e[1],
            e[2]
        );
        for (q, err) in ["ω1", "ω2", "τ"].iter().zip(e) {
            assert!(err <= 1e-6, "{}: {q} {err:.3e}", engine.name());
        }

        let mut s = stiff.clone();
        s.engine = engine;
        assert_eq!(s.stepping.method, default);
        let log = runner::run(&s, Logging::Every(1)).unwrap();
        let mut worst: f64 = 0.0;
        for (k, &t) in log.times_s.iter().enumerate().skip(1) {
            let x = analytic::exact_response(&p, &l, Vector2::zeros(), 10.0, t);
            let tau = p.b1_nms_per_rad * (x[0] - x[1]);
            worst = worst.max((log.samples[k][0].tau_nm - tau).abs() / tau.abs());
        }
        let bounded = log
            .samples
            .iter()
            .all(|s| s[0].omega2_rad_s.is_finite() && s[0].omega2_rad_s.abs() < 1e3);
        println!(
            "{}: stiff bench (B1·h/Jl = 100) at 2 ms: worst |τ − τ_exact| / τ_exact from the end of the first step on {worst:.2e}",
            engine.name()
        );
        assert!(bounded, "{}", engine.name());
        assert!(worst <= 0.01, "{}: {worst:.3e}", engine.name());
    }
}
