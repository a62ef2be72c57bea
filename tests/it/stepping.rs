//! The stepping methods against the independent reference (`svasim::physics::reference`: recursive
//! Newton–Euler + RK4 at a small step, sharing nothing with rapier): accuracy, energy,
//! and whether the error estimate tells the truth.

use crate::common::at;
use svasim::physics::reference::Dynamics;
use svasim::scenario::{self, Scenario};
use svasim::sim::runner::{self, Logging};
use svasim::sim::stepping::{Method, DEFAULT_ORDER};

/// The reference trajectory of `scn`'s free arm (no actuators, no load): joint angles at
/// every multiple of `scn.dt_s`, by RK4 at `h`.
fn reference(scn: &Scenario, h: f64) -> Vec<Vec<f64>> {
    svasim::analysis::workprec::reference(scn, scn.dt_s, h)
}

fn max_error(scn: &Scenario, reference: &[Vec<f64>]) -> (f64, runner::RunLog) {
    let log = runner::run(scn, Logging::Every(1)).unwrap();
    let mut e: f64 = 0.0;
    for (k, s) in log.samples.iter().enumerate() {
        for (j, js) in s.iter().enumerate() {
            e = e.max((js.theta2_rad - reference[k][j]).abs());
        }
    }
    (e, log)
}

#[test]
fn the_default_step_follows_the_chaotic_two_link_release_to_1e_3_rad_and_keeps_its_energy() {
    let scn = scenario::load(&at("scenarios/two_link_release.toml")).unwrap();
    assert_eq!(scn.stepping.method, Method::Extrapolated { order: 5 });
    assert_eq!(scn.dt_s, 1e-3);
    // The reference's own error: RK4 at 10 µs vs 20 µs differ by 16× its error.
    let r = reference(&scn, 1e-5);
    let r2 = reference(&scn, 2e-5);
    let ref_err = r
        .iter()
        .zip(&r2)
        .flat_map(|(a, b)| a.iter().zip(b).map(|(x, y)| (x - y).abs()))
        .fold(0.0, f64::max);
    let (err, log) = max_error(&scn, &r);
    let d = Dynamics::new(&scn.robot, scn.gravity_m_s2, &[0.0, 0.0]);
    let energy: Vec<f64> = log
        .samples
        .iter()
        .map(|s| {
            let q: Vec<f64> = s.iter().map(|j| j.theta2_rad).collect();
            let v: Vec<f64> = s.iter().map(|j| j.omega2_rad_s).collect();
            d.energy(&q, &v)
        })
        .collect();
    // Scale: the largest kinetic energy of the swing (the potential's zero is arbitrary).
    let peak_ke = log
        .samples
        .iter()
        .zip(&energy)
        .map(|(s, e)| {
            let q: Vec<f64> = s.iter().map(|j| j.theta2_rad).collect();
            e - d.energy(&q, &[0.0, 0.0])
        })
        .fold(0.0, f64::max);
    let drift = energy
        .iter()
        .map(|e| (e - energy[0]).abs())
        .fold(0.0, f64::max)
        / peak_ke;
    let euler = {
        let mut s = scn.clone();
        s.stepping.method = Method::Euler;
        max_error(&s, &r).0
    };
    println!(
        "two-link 90°/90° release, 2 s at 1 ms: max |q − q_ref| {err:.3e} rad (Euler {euler:.3e} rad; \
         reference self-check {ref_err:.1e} rad); max energy drift {:.3e} % of the peak kinetic energy {peak_ke:.3} J",
        100.0 * drift
    );
    assert!(ref_err < 1e-7, "{ref_err}");
    assert!(err < 1e-3, "{err} rad");
    assert!(drift < 1e-3, "{drift}");
    assert!(euler > 10.0 * err, "the Euler step must be the coarse one");
}

#[test]
fn the_error_estimate_tracks_the_true_error_and_warns_when_the_step_is_too_coarse() {
    // A regular (non-chaotic) swing: 45°/45°, where errors add up roughly linearly.
    let mut scn = scenario::load(&at("scenarios/two_link_release.toml")).unwrap();
    for j in &mut scn.joints {
        j.q0 = std::f64::consts::FRAC_PI_4;
    }
    let r = reference(&scn, 1e-5);
    for (method, dt) in [
        (Method::Euler, 1e-3),
        (Method::Euler, 2.5e-4),
        (Method::Extrapolated { order: 2 }, 1e-3),
        (Method::Extrapolated { order: 4 }, 1e-3),
        (Method::Extrapolated { order: 4 }, 4e-3),
    ] {
        let mut s = scn.clone();
        s.stepping.method = method;
        s.stepping.estimate_every_n_steps = 1;
        s.dt_s = dt;
        let rr: Vec<Vec<f64>> = if dt < 1e-3 {
            reference(&s, 2.5e-5)
        } else {
            r.iter().step_by((dt / 1e-3) as usize).cloned().collect()
        };
        let (err, log) = max_error(&s, &rr);
        let acc = log.accuracy.unwrap();
        let est = acc.accumulated_rad().unwrap();
        println!(
            "{method:?} at {dt} s: true max error {err:.3e} rad, accumulated estimate {est:.3e} rad \
             (largest local {:.2e}), warns at 1e-3: {}",
            acc.local_max_rad,
            acc.warns(1e-3)
        );
        // Never an underestimate by more than 2×; for the Euler step (which estimates
        // its own error) within a factor 3 of the truth. The extrapolated methods' is the
        // error of the order K−1 companion, so an upper bound that is loose at low K.
        assert!(est > 0.5 * err, "{method:?} {dt}: {est} vs {err}");
        if method == Method::Euler {
            assert!(est < 3.0 * err, "{method:?} {dt}: {est} vs {err}");
        }
        assert_eq!(acc.warns(1e-3), est > 1e-3);
    }
}

#[test]
fn a_run_reports_its_error_estimate_and_warns_on_standard_error_when_the_step_is_too_coarse() {
    let dir = crate::common::scratch("stepping-warn");
    let text = std::fs::read_to_string(at("scenarios/chain7_release.toml"))
        .unwrap()
        .replace("../robots/", &format!("{}/", at("robots").display()))
        .replace("duration_s = 2.0", "duration_s = 0.5");
    for (name, method, warns) in [("fine", "extrapolated", false), ("coarse", "euler", true)] {
        let t = text.replace(
            "dt_s = 0.001",
            &format!("dt_s = 0.001\nmethod = \"{method}\""),
        );
        let p = crate::common::write(&dir, &format!("{name}.toml"), &t);
        let out = dir.join(name);
        let (ok, stdout, stderr) =
            crate::common::svasim(&["run", p.to_str().unwrap(), "--out", out.to_str().unwrap()]);
        assert!(ok, "{stderr}");
        assert!(stdout.contains(&format!("stepping: {method}")), "{stdout}");
        assert_eq!(
            stderr.contains("exceeds integration.warn_error_rad"),
            warns,
            "{stderr}"
        );
        let json: serde_json::Value =
            crate::common::read_json(&out.join("chain7_release.summary.json"));
        let est = &json["stepping"]["error_estimate"];
        assert_eq!(est["warning"], warns, "{est}");
        assert!(est["accumulated_rad"].as_f64().unwrap() > 0.0, "{est}");
    }
}

#[test]
fn stepping_options_that_do_not_fit_the_method_are_refused_with_their_key() {
    let dir = crate::common::scratch("stepping-bad");
    let base = std::fs::read_to_string(at("scenarios/two_link_release.toml"))
        .unwrap()
        .replace("../robots/", &format!("{}/", at("robots").display()));
    for (extra, key, why) in [
        (
            "method = \"euler\"\norder = 4",
            "integration.order",
            "applies to method",
        ),
        (
            "coupling = \"trapezoidal\"",
            "integration.coupling",
            "applies to method = \"euler\"",
        ),
        ("order = 9", "integration.order", "outside 2..=8"),
        (
            "method = \"adaptive\"\ntolerance_rad = -1e-6",
            "integration.tolerance_rad",
            "",
        ),
        ("method = \"rk45\"", "integration.method", ""),
        (
            "method = \"adaptive\"\ntolerance_rad = 1e-300",
            "integration.tolerance_rad",
            "must be ≥ 1e-14 rad",
        ),
        ("warn_error_rad = 0.0", "integration.warn_error_rad", ""),
    ] {
        let t = base.replace("dt_s = 0.001", &format!("dt_s = 0.001\n{extra}"));
        let p = crate::common::write(&dir, "bad.toml", &t);
        let e = scenario::load(&p).unwrap_err().to_string();
        assert!(
            e.contains("bad.toml") && e.contains(key) && e.contains(why),
            "{extra}: {e}"
        );
    }
}

#[test]
fn the_accuracy_warning_states_only_what_holds_and_advises_what_the_method_can_change() {
    let mut scn = scenario::load(&at("scenarios/chain7_release.toml")).unwrap();
    scn.duration_s = 0.2;
    // An extrapolated run past a (deliberately tiny) threshold: the estimate does exceed it.
    scn.stepping.warn_error_rad = 1e-12;
    let log = runner::run(&scn, Logging::FinalOnly).unwrap();
    let est = log.accuracy.unwrap().accumulated_rad().unwrap();
    assert!(est > 1e-12, "{est}");
    let w = svasim::analysis::summary::accuracy_lines(&scn, log.accuracy.as_ref())
        .1
        .expect("a warning");
    println!("{w}");
    assert!(
        w.contains(&format!(
            "error {est:.2e} rad exceeds integration.warn_error_rad = 1e-12 rad"
        )),
        "{w}"
    );
    assert!(!w.contains("method = \"extrapolated\""), "{w}");
    assert!(
        w.contains(&format!("integration.order (now {DEFAULT_ORDER}")),
        "{w}"
    );
    assert!(w.contains("method = \"adaptive\""), "{w}");

    // An adaptive run whose pieces did not reach the tolerance while the estimate stays
    // below warn_error_rad: the warning is about the tolerance, not an "exceeds" it did not.
    scn.stepping.warn_error_rad = 1e-3;
    scn.stepping.method = Method::Adaptive {
        tolerance_rad: 1e-14,
        max_order: 6,
    };
    let mut log = runner::RunLog::for_scenario(&scn);
    log.accuracy = Some(svasim::sim::stepping::AccuracyReport {
        steps: 100,
        estimated_steps: 100,
        local_max_rad: 1e-13,
        local_sum_rad: 7.8e-12,
        unresolved: 3,
        ..Default::default()
    });
    let w = svasim::analysis::summary::accuracy_lines(&scn, log.accuracy.as_ref())
        .1
        .expect("a warning");
    println!("{w}");
    assert!(!w.contains("exceeds"), "{w}");
    assert!(
        w.contains("3 pieces of the 100 steps did not reach integration.tolerance_rad = 1e-14 rad"),
        "{w}"
    );
    assert!(w.contains("7.80e-12 rad"), "{w}");
    assert!(w.contains("a larger integration.tolerance_rad"), "{w}");
    assert!(!w.contains("method = \"adaptive\""), "{w}");
}

/// The patient scenarios (the exoskeleton with its patient, cuffs and spasm; the planar
/// robot under a spasm, a tremor, a voluntary reach with and without assistance, and a
/// passive range of motion against a spastic elbow) have no independent reference — the
/// reference dynamics know no patient — so their runs are checked against a converged run
/// of the same model: the default method's tableau one order higher (order 6) at an eighth
/// of the step. That is self-convergence, not a second model; what it checks is the
/// stepping: that each order's accumulated estimate bounds its true distance from the
/// converged motion, that the distance falls with the order as the expansion says, and
/// that the safety numbers do not depend on it. The delayed feedbacks (reach, spasticity)
/// and the reflex's switching are where this failed before their treatment (the delay
/// line interpolated, the switches located, see `svasim::patient::behaviour`): on
/// `transparency` order 5 was 3.9e-3 rad off (its estimate 1.3e-5), on `passive_rom`
/// 1.1e-3, and a higher order was further off, not nearer.
#[test]
fn on_every_patient_scenario_the_error_estimate_bounds_the_distance_to_a_converged_run() {
    use svasim::analysis::outcome;
    for name in [
        "exo4_hold",
        "spasm_elbow",
        "tremor",
        "transparency",
        "reach_assist",
        "passive_rom",
    ] {
        let scn = scenario::load(&at(&format!("scenarios/{name}.toml"))).unwrap();
        assert_eq!(scn.substeps, 1);
        assert_eq!(
            scn.stepping.method,
            Method::Extrapolated {
                order: DEFAULT_ORDER
            }
        );
        let converged = {
            let mut s = scn.clone();
            s.substeps = 8;
            s.stepping.method = Method::Extrapolated { order: 6 };
            s
        };
        let (rlog, rout) =
            outcome::simulate_in_memory(&converged, Logging::Every(1), None).unwrap();
        // Joint angles of the robot and of the patient: the estimate's norm.
        let angles = |log: &runner::RunLog, k: usize| -> Vec<f64> {
            let robot = log.samples[k].iter().map(|j| j.theta2_rad);
            robot
                .chain(log.patient[k].iter().map(|p| p.q_rad))
                .collect()
        };
        let peaks = |o: &outcome::RunOutcome| -> Vec<f64> {
            o.safety
                .as_ref()
                .unwrap()
                .cuffs
                .iter()
                .map(|c| c.peak_force_n)
                .collect()
        };
        let mut last = f64::INFINITY;
        for order in [3, 4, DEFAULT_ORDER] {
            let mut s = scn.clone();
            s.stepping.method = Method::Extrapolated { order };
            let (log, out) = outcome::simulate_in_memory(&s, Logging::Every(1), None).unwrap();
            assert_eq!(log.times_s.len(), rlog.times_s.len());
            let err = (0..log.times_s.len())
                .flat_map(|k| {
                    let (a, b) = (angles(&log, k), angles(&rlog, k));
                    a.into_iter()
                        .zip(b)
                        .map(|(x, y)| (x - y).abs())
                        .collect::<Vec<_>>()
                })
                .fold(0.0, f64::max);
            let acc = log.accuracy.unwrap();
            let est = acc.accumulated_rad().unwrap();
            if name == "passive_rom" {
                // The spastic elbow's reflex is recruited and released every cycle.
                assert!(acc.behaviour_switches > 10, "{}", acc.behaviour_switches);
            }
            let dpeak = peaks(&out)
                .iter()
                .zip(peaks(&rout))
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            println!(
                "{name}, extrapolated order {order}: max |q − q_converged| {err:.2e} rad over \
                 robot and patient, accumulated estimate {est:.2e} rad; peak cuff forces \
                 within {dpeak:.1e} N; {:?}",
                out.verdict()
            );
            // The estimate is the order K−1 companion's error, so it bounds the order-K
            // result (here by 4–550×; an underestimate would be a false assurance).
            assert!(
                err < est,
                "{name}, order {order}: {err} rad against the estimate {est} rad"
            );
            // Each order removes one power of h: at least a factor 5 per order at this step
            // (measured 8–76).
            assert!(
                err < last / 5.0,
                "{name}, order {order}: {err} after {last}"
            );
            last = err;
            // A cuff's force moves with the strap's stretch: at most its stiffness (40 N/mm
            // at the forearm) times the ≈ 0.3 m lever of a joint angle's error. (The
            // converged run checks 8 substeps a millisecond, so its peaks also see the
            // instants between this run's: about 2e-4 N of the difference on exo4_hold.)
            assert!(
                dpeak < 40e3 * 0.3 * est,
                "{name}, order {order}: peaks off by {dpeak} N"
            );
            assert_eq!(out.verdict(), rout.verdict(), "{name}, order {order}");
        }
        // The shipped order is within 1e-7 rad of the converged motion (measured 1.6e-10
        // to 2.6e-8).
        assert!(last < 1e-7, "{name}: {last}");
    }
}

/// `benches/exo4_robot_sva.toml`, the model `benches/mujoco_compare.py --sva` builds in
/// MuJoCo to stand for exo4_hold's robot, is exo4_hold's robot and drives: the same URDF,
/// joints, SVAs and initial posture (what it leaves out, it says at its top); and its
/// motion under the default method is the independent reference's (recursive
/// Newton–Euler + RK4 at 10 µs with the SVA rotors in its stages), within 1e-9 rad.
#[test]
fn the_benchmark_stand_in_for_exo4_hold_is_its_robot_and_follows_the_reference() {
    let bench = scenario::load(&at("benches/exo4_robot_sva.toml")).unwrap();
    let hold = scenario::load(&at("scenarios/exo4_hold.toml")).unwrap();
    assert!(bench.patient.is_none() && hold.patient.is_some());
    assert_eq!(bench.robot.joints, hold.robot.joints);
    assert_eq!(bench.joints.len(), hold.joints.len());
    for (b, h) in bench.joints.iter().zip(&hold.joints) {
        assert_eq!(b.name, h.name);
        assert_eq!(b.q0, h.q0, "{}", b.name);
        assert_eq!(
            format!("{:?}", b.actuator),
            format!("{:?}", h.actuator),
            "{}: the same drive and damper",
            b.name
        );
    }
    assert_eq!((bench.dt_s, bench.substeps), (hold.dt_s, hold.substeps));
    let r = reference(&bench, 1e-5);
    let (err, log) = max_error(&bench, &r);
    let moved = log
        .samples
        .iter()
        .flat_map(|s| {
            s.iter()
                .zip(&bench.joints)
                .map(|(j, js)| (j.theta2_rad - js.q0).abs())
        })
        .fold(0.0, f64::max);
    println!("exo4_robot_sva: max |q − q_ref| {err:.2e} rad over a motion of up to {moved:.3} rad");
    assert!(moved > 0.1, "the voltages move the arm: {moved} rad");
    assert!(err < 1e-9, "{err} rad");
}
