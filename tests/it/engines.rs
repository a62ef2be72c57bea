//! The two multibody engines against each other (issue 12, item 4): every shipped scenario
//! on the articulated engine (svasim's ABA) and on rapier3d-f64's multibodies, compared in
//! joint angles, patient joint angles, peak cuff forces and verdicts.
//!
//! The engines share nothing below the run loop's affine loads: different mass-matrix
//! algorithms (ABA vs rapier's dense multibody), different impulse solvers for the stops
//! and the friction. Both take the same base substep, so their trajectories differ by the
//! two integration errors and round-off. The tolerance is therefore built from each run's
//! own accumulated error estimate (the sum of its local estimates, `AccuracyReport`),
//! plus, for each end-stop contact the stepper located, the contact band
//! ([`STOP_CONTACT_BAND`]): a located contact ends anywhere within the band of the stop,
//! and the joint stops dead there, a local position error the tableau does not see. The
//! sum of both runs' local errors is multiplied by 10 (the motion can amplify a local
//! error: a 4-DoF arm swinging for 10 s does), plus a floor of 1e-9 rad for round-off.

use crate::common::at;
use svasim::analysis::outcome::{self, RunOutcome};
use svasim::physics::{EngineKind, STOP_CONTACT_BAND};
use svasim::scenario::{self, Scenario};
use svasim::sim::runner::Logging;
use svasim::sim::sink::RunLog;

/// A run on one engine: its log at 1 ms and its outcome.
fn on(scn: &Scenario, engine: EngineKind) -> (RunLog, RunOutcome) {
    let mut s = scn.clone();
    s.engine = engine;
    // Sweep and drive tables do not matter to a plain run; the reference path of a
    // transparency scenario is the engine's own unassisted run.
    let reference = outcome::reference_hand_path(&s).unwrap();
    outcome::simulate_in_memory(&s, Logging::Every(1), reference.as_deref()).unwrap()
}

/// The run's accumulated local errors, rad: the tableau's estimate and the contact band
/// of every located stop contact.
fn accumulated(o: &RunOutcome) -> f64 {
    o.accuracy.as_ref().map_or(0.0, |a| {
        a.accumulated_rad().unwrap_or(0.0) + a.stop_contacts as f64 * STOP_CONTACT_BAND
    })
}

/// Largest difference over the common samples of `f` (one value per joint and sample).
fn max_diff<T>(a: &[Vec<T>], b: &[Vec<T>], f: impl Fn(&T) -> f64) -> f64 {
    a.iter()
        .zip(b)
        .flat_map(|(x, y)| x.iter().zip(y).map(|(p, q)| (f(p) - f(q)).abs()))
        .fold(0.0, f64::max)
}

#[test]
fn every_shipped_scenario_agrees_on_both_engines_within_their_error_estimates() {
    let mut names: Vec<_> = std::fs::read_dir(at("scenarios"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    names.sort();
    assert!(names.len() >= 18, "{names:?}");
    let mut failures = Vec::new();
    for path in &names {
        let scn = scenario::load(path).unwrap();
        let (la, oa) = on(&scn, EngineKind::Articulated);
        let (lr, or) = on(&scn, EngineKind::Rapier);
        let (ea, er) = (accumulated(&oa), accumulated(&or));
        let tol = 10.0 * (ea + er) + 1e-9;
        let q = max_diff(&la.samples, &lr.samples, |s| s.theta2_rad);
        let qp = max_diff(&la.patient, &lr.patient, |s| s.q_rad);
        let peak = |o: &RunOutcome| -> Vec<f64> {
            o.safety
                .as_ref()
                .map(|r| r.cuffs.iter().map(|c| c.peak_force_n).collect())
                .unwrap_or_default()
        };
        let (pa, pr) = (peak(&oa), peak(&or));
        let force = pa
            .iter()
            .zip(&pr)
            .map(|(a, b)| (a - b).abs() / b.abs().max(1.0))
            .fold(0.0, f64::max);
        println!(
            "{:<32} steps {:>6}  |Δq| {:.2e} rad, patient {:.2e} rad (tolerance {:.2e}: estimates {:.2e} + {:.2e}); peak cuff force Δ {:.1e} (relative); verdicts {:?} / {:?}",
            scn.name,
            la.samples.len(),
            q,
            qp,
            tol,
            ea,
            er,
            force,
            oa.verdict(),
            or.verdict()
        );
        assert_eq!(la.samples.len(), lr.samples.len(), "{}", scn.name);
        assert!(oa.complete() && or.complete(), "{}", scn.name);
        if q > tol || qp > tol {
            failures.push(format!(
                "{}: |Δq| {q:.2e}, patient {qp:.2e} > {tol:.2e}",
                scn.name
            ));
        }
        // A cuff force follows from the stretch, i.e. from the same angle differences
        // times the cuff stiffness over the limb lever; 1e-4 of the peak is far above
        // that at these tolerances and far below any safety margin.
        if force > 1e-4 {
            failures.push(format!(
                "{}: peak cuff force differs by {force:.1e}",
                scn.name
            ));
        }
        if oa.verdict() != or.verdict() {
            failures.push(format!("{}: verdicts differ", scn.name));
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

/// Max |q − q_ref| over every logged step of `scn` on `engine`, against the independent
/// reference (`svasim::physics::reference`: recursive Newton–Euler + RK4 at 10 µs, sharing
/// no code with either engine), and the run's own accumulated estimate.
fn error_vs_reference(scn: &Scenario, engine: EngineKind, reference: &[Vec<f64>]) -> (f64, f64) {
    let (log, outcome) = on(scn, engine);
    assert_eq!(log.samples.len(), reference.len(), "{}", scn.name);
    let err = log
        .samples
        .iter()
        .zip(reference)
        .flat_map(|(s, r)| s.iter().zip(r).map(|(j, q)| (j.theta2_rad - q).abs()))
        .fold(0.0, f64::max);
    (err, accumulated(&outcome))
}

/// Issue 12's must-show: the release scenarios at dt = 1 ms on the default method stay
/// within 1e-8 rad of the reference over 2 s, and so do the SVA-driven chain and the bench
/// rig (their rotors in the reference's RK4 stages), and an arm with a 15 g finger
/// (inertia diag(2.4e-6, 2.4e-6, 7.5e-7) kg·m², off the joint axes, principal axes turned),
/// on both engines: the small link's inertia is oriented right in both (rapier's own
/// eigensolver put it about the wrong axes: 1.6e-4 rad).
#[test]
fn the_release_scenarios_and_a_small_link_follow_the_reference_to_1e_8_rad_at_1_ms() {
    let dir = crate::common::scratch("engines-finger");
    crate::common::write(
        &dir,
        "finger_arm.urdf",
        &crate::articulated::finger_arm_urdf(),
    );
    let finger = crate::common::write(
        &dir,
        "finger_arm.toml",
        r#"name = "finger_arm"
robot = "finger_arm.urdf"
duration_s = 2.0
[joints.yaw]
q0_rad = 0.3
qd0_rad_s = 1.5
[joints.shoulder]
q0_rad = 0.9
[joints.elbow]
q0_rad = -0.6
"#,
    );
    let default = svasim::sim::stepping::Stepping::default().method;
    for path in [
        at("scenarios/two_link_release.toml"),
        at("scenarios/chain7_release.toml"),
        finger,
        // Driven by SVAs: the reference integrates their rotors from eqs. 7 and 9 itself.
        at("scenarios/chain7_sva.toml"),
        at("scenarios/thesis_step.toml"),
    ] {
        let scn = scenario::load(&path).unwrap();
        assert_eq!(scn.engine, EngineKind::Articulated, "the default engine");
        assert_eq!(scn.stepping.method, default, "the default method");
        assert_eq!(scn.dt_s, 1e-3);
        assert!(scn.duration_s >= 1.0);
        let reference = svasim::analysis::workprec::reference(&scn, scn.dt_s, 1e-5);
        let swing = reference
            .iter()
            .flat_map(|r| r.iter().zip(&reference[0]).map(|(q, q0)| (q - q0).abs()))
            .fold(0.0, f64::max);
        let (ea, est_a) = error_vs_reference(&scn, EngineKind::Articulated, &reference);
        let (er, est_r) = error_vs_reference(&scn, EngineKind::Rapier, &reference);
        println!(
            "{}: max |q − q_ref| over {} s at 1 ms: articulated {ea:.2e} rad (estimate {est_a:.1e}), rapier {er:.2e} rad (estimate {est_r:.1e}); swing {swing:.2} rad",
            scn.name, scn.duration_s
        );
        assert!(swing > 0.3, "{}: the arm must move", scn.name);
        assert!(ea <= 1e-8, "{}: articulated {ea:.3e} rad", scn.name);
        assert!(er <= 1e-8, "{}: rapier {er:.3e} rad", scn.name);
    }
}

/// Dry friction through the run loop, on both engines: a slider (2 kg, gravity normal to its
/// rail) launched at 0.9 m/s against 3 N of Coulomb friction (URDF `<dynamics friction>`)
/// stops at t = m·v0/F = 0.6 s, x = m·v0²/(2F) = 0.27 m and stays. Before the stop the motion
/// is quadratic in t, which the tableau integrates exactly; the stop falls inside a substep,
/// where the friction impulse needed to hold the slider is below its bound F·h, so it
/// stops dead there. The run's own error estimate must cover the error it makes (up to
/// round-off, 1e-12 m: the order is not lost silently).
#[test]
fn dry_friction_in_the_run_loop_stops_where_coulomb_says_and_the_estimate_covers_the_error() {
    let dir = crate::common::scratch("engines-friction");
    crate::common::write(
        &dir,
        "slider.urdf",
        r#"<robot name="slider">
  <link name="base"/>
  <link name="carriage"><inertial><mass value="2.0"/>
    <inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial></link>
  <joint name="rail" type="prismatic"><parent link="base"/><child link="carriage"/>
    <axis xyz="1 0 0"/><limit lower="-10" upper="10" effort="100" velocity="10"/>
    <dynamics damping="0" friction="3.0"/></joint>
</robot>"#,
    );
    let path = crate::common::write(
        &dir,
        "slider.toml",
        "robot = \"slider.urdf\"\nduration_s = 1.0\n[joints.rail]\nqd0_rad_s = 0.9\n",
    );
    let scn = scenario::load(&path).unwrap();
    assert_eq!(scn.joints[0].friction_nm, 3.0);
    let x_stop = 2.0 * 0.9 * 0.9 / (2.0 * 3.0);
    for engine in [EngineKind::Articulated, EngineKind::Rapier] {
        let (log, outcome) = on(&scn, engine);
        let last = log.samples.last().unwrap()[0];
        let err = (last.theta2_rad - x_stop).abs();
        let est = accumulated(&outcome);
        println!(
            "{}: x at 1 s {:.9} m (Coulomb {x_stop} m), error {err:.2e} m, speed {:.1e} m/s; estimate {est:.2e} m",
            engine.name(),
            last.theta2_rad,
            last.omega2_rad_s
        );
        assert!(
            last.omega2_rad_s.abs() < 1e-9,
            "{}: it stays stopped",
            engine.name()
        );
        assert!(
            err <= est + 1e-12,
            "{}: error {err:.3e} > estimate {est:.3e}",
            engine.name()
        );
        assert!(err < 1e-3, "{}: {err}", engine.name());
    }
}

/// `workprec` takes the arms its reference models and refuses the rest in one line naming
/// the file (and the joint): a patient, or a drive with an inductance.
#[test]
fn workprec_refuses_what_its_reference_does_not_model() {
    let (ok, _, err) = crate::common::svasim(&[
        "workprec",
        "--quiet",
        &at("scenarios/exo4_hold.toml").display().to_string(),
    ]);
    assert!(
        !ok && err.contains("exo4_hold.toml") && err.contains("patient"),
        "{err}"
    );
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    let dir = crate::common::scratch("workprec-refuses");
    let inductive = crate::common::scenario_copy(
        &dir,
        "scenarios/thesis_step.toml",
        &[(
            "resistance_ohm = 120.0",
            "resistance_ohm = 120.0\ninductance_h = 1e-3",
        )],
    );
    let (ok, _, err) =
        crate::common::svasim(&["workprec", "--quiet", &inductive.display().to_string()]);
    assert!(
        !ok && err.contains("output_shaft") && err.contains("inductance"),
        "{err}"
    );
    assert_eq!(err.trim().lines().count(), 1, "{err}");
}

/// `svasim bench --json`: every case of every engine, typed, with the thread's CPU time and
/// the method; `--method` in place of each scenario's own.
#[test]
fn bench_writes_its_cases_as_typed_json() {
    let dir = crate::common::scratch("bench-json");
    let out = dir.join("bench.json");
    let (ok, stdout, err) = crate::common::svasim(&[
        "bench",
        "--quiet",
        "--off-only",
        "--repeat",
        "2",
        "--duration-s",
        "0.05",
        "--json",
        &out.display().to_string(),
        &at("scenarios/thesis_step.toml").display().to_string(),
    ]);
    assert!(ok, "{stdout}{err}");
    let r: svasim::report::schema::BenchReportJson = crate::common::read_typed(&out);
    assert_eq!(r.repeat, 2);
    assert_eq!(r.cases.len(), 2, "one case per engine");
    for (c, engine) in r.cases.iter().zip(["articulated", "rapier"]) {
        assert_eq!((c.engine.as_str(), c.recording.as_str()), (engine, "off"));
        assert_eq!(c.steps, 50);
        assert!((c.us_per_step - 1e6 * c.median_s / 50.0).abs() < 1e-6 * c.us_per_step);
        assert!((c.real_time_factor - 0.05 / c.median_s).abs() < 1e-9 * c.real_time_factor);
        // The thread ran the whole time it was timed, and no longer than the wall time.
        assert!(
            c.thread_cpu_s > 0.0 && c.thread_cpu_s <= 1.5 * c.median_s,
            "{c:?}"
        );
        assert_eq!(c.method, "extrapolated-5", "the scenario's own");
    }
    // `--method` runs every scenario under the named method, and says so; a scenario the
    // method cannot run is refused as `svasim run` refuses it.
    let (ok, stdout, err) = crate::common::svasim(&[
        "bench",
        "--quiet",
        "--off-only",
        "--repeat",
        "1",
        "--duration-s",
        "0.05",
        "--engines",
        "articulated",
        "--method",
        "dopri5",
        "--json",
        &out.display().to_string(),
        &at("scenarios/thesis_step.toml").display().to_string(),
    ]);
    assert!(ok, "{stdout}{err}");
    let r: svasim::report::schema::BenchReportJson = crate::common::read_typed(&out);
    assert_eq!(r.cases.len(), 1);
    assert_eq!(r.cases[0].method, "dopri5");
    let row = stdout
        .lines()
        .find(|l| l.starts_with("thesis_step"))
        .unwrap();
    assert!(row.contains(" dopri5 "), "{row}");
    let (ok, _, err) = crate::common::svasim(&[
        "bench",
        "--quiet",
        "--off-only",
        "--method",
        "dopri5",
        &at("scenarios/exo4_hold.toml").display().to_string(),
    ]);
    assert!(!ok && err.contains("does not model a patient"), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
}
