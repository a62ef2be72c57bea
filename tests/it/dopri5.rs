//! `method = "dopri5"`: the explicit Dormand–Prince 5(4) pair on the robot and its SVA
//! rotors, against the independent reference and the exact bench solution, and what it
//! refuses.

use crate::common::{at, scratch, write};
use svasim::physics::EngineKind;
use svasim::scenario::{self, Scenario};
use svasim::sim::runner::{self, Logging};
use svasim::sim::stepping::Method;

fn dopri5(rel: &str) -> Scenario {
    let mut scn = scenario::load(&at(rel)).unwrap();
    assert_eq!(scn.engine, EngineKind::Articulated, "{rel}");
    scn.stepping.method = Method::Dopri5;
    scn
}

/// Issue 12's accuracy must-show on this method: the release scenarios, the 7-SVA chain
/// and the bench rig at dt = 1 ms within 1e-8 rad of the reference (recursive
/// Newton–Euler + RK4 at 10 µs, the rotors in its stages) over the run, at six
/// right-hand-side evaluations a step (the last stage reused as the next step's first
/// wherever the command allows it), and the run's own estimate above the error it makes
/// on the non-chaotic runs.
#[test]
fn dopri5_follows_the_reference_to_1e_8_rad_at_1_ms_in_six_evaluations_a_step() {
    for rel in [
        "scenarios/two_link_release.toml",
        "scenarios/chain7_release.toml",
        "scenarios/chain7_sva.toml",
        "scenarios/thesis_step.toml",
    ] {
        let scn = dopri5(rel);
        assert_eq!(scn.dt_s, 1e-3);
        let reference = svasim::analysis::workprec::reference(&scn, scn.dt_s, 1e-5);
        let (log, outcome) =
            svasim::analysis::outcome::simulate_in_memory(&scn, Logging::Every(1), None).unwrap();
        let report = outcome.accuracy.unwrap();
        assert_eq!(log.samples.len(), reference.len(), "{rel}");
        let err = log
            .samples
            .iter()
            .zip(&reference)
            .flat_map(|(s, r)| s.iter().zip(r).map(|(j, q)| (j.theta2_rad - q).abs()))
            .fold(0.0, f64::max);
        let per_step = report.base_substeps as f64 / report.steps as f64;
        let estimate = report.accumulated_rad().unwrap();
        println!(
            "{rel}: dopri5 at 1 ms, max |q − q_ref| {err:.2e} rad, own estimate {estimate:.1e} rad, {per_step:.2} evaluations a step"
        );
        assert!(err <= 1e-8, "{rel}: {err:.3e} rad");
        // Seven on the first step, whose first stage has nothing to reuse; and each
        // mid-run stiffness check its evaluations. The screen calls for a few where
        // nothing is stiff (the passive double pendulum: 4 in 2 000 steps, |λ|·h ≈ 0.02),
        // none hands a step over.
        let checks = report.stiffness_checks;
        assert!(
            report.base_substeps
                <= 6 * report.steps + 1 + checks * (svasim::sim::dopri5::KRYLOV_DIM as u64 + 1),
            "{rel}: {per_step} evaluations a step"
        );
        assert!(checks * 100 <= report.steps, "{rel}: {checks} checks");
        assert_eq!(report.stiff_steps, 0, "{rel}: nothing too stiff");
        assert_eq!(
            report.estimated_steps, report.steps,
            "{rel}: every step estimated"
        );
        if rel.contains("sva") || rel.contains("thesis") {
            assert!(
                estimate >= err,
                "{rel}: estimate {estimate:.2e} below {err:.2e}"
            );
        }
    }
}

/// The thesis bench step at 1 ms within 1e-6 of steady of the exact solution of eq. 8
/// (ω1, ω2, τ at every sample), and the stiff bench (Jl = 1e-6 kg·m², B1 = 0.05, 2 ms:
/// λ·h ≈ −100) refused at the start with the reason and a step that would pass, rather
/// than run unstable.
#[test]
fn dopri5_is_exact_to_1e_6_on_the_bench_and_refuses_the_stiff_bench() {
    let scn = dopri5("scenarios/thesis_step.toml");
    let e = crate::bench_rig::max_rel_errors(&scn);
    println!(
        "dopri5 bench step at 1 ms, max error / steady: ω1 {:.2e}, ω2 {:.2e}, τ {:.2e}",
        e[0], e[1], e[2]
    );
    for (q, err) in ["ω1", "ω2", "τ"].iter().zip(e) {
        assert!(err <= 1e-6, "{q} {err:.3e}");
    }
    let mut stiff = crate::bench_rig::stiff_bench("dopri5-stiff");
    stiff.stepping.method = Method::Dopri5;
    let msg = runner::run(&stiff, Logging::Every(1))
        .err()
        .unwrap()
        .to_string();
    println!("{msg}");
    assert!(msg.contains("stiff.toml: integration.method:"), "{msg}");
    assert!(
        msg.contains("too stiff") && msg.contains("\"extrapolated\""),
        "{msg}"
    );
    assert!(!msg.contains('\n'), "one line: {msg}");
    // The step it names passes the check, and the run there follows eq. 8.
    let below: f64 = msg
        .split("a step of ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .unwrap()
        .parse()
        .unwrap();
    assert!(below < stiff.dt_s / 30.0, "{below}");
    stiff.dt_s = below;
    let log = runner::run(&stiff, Logging::Every(1)).unwrap();
    let p = crate::bench_rig::sva(&stiff);
    let l = crate::bench_rig::load(&stiff);
    let mut worst: f64 = 0.0;
    for (k, &t) in log.times_s.iter().enumerate().skip(1) {
        let x = svasim::actuator::sva::analytic::exact_response(
            &p,
            &l,
            nalgebra::Vector2::zeros(),
            10.0,
            t,
        );
        let tau = p.b1_nms_per_rad * (x[0] - x[1]);
        worst = worst.max((log.samples[k][0].tau_nm - tau).abs() / tau.abs());
    }
    println!("stiff bench under dopri5 at the named step {below:e} s: worst |τ − τ_exact| / τ_exact {worst:.2e}");
    assert!(worst <= 1e-4, "{worst:.3e}");
}

/// A robot URDF of the repository with one joint given end stops, and a scenario of the
/// repository on it under `method`, written to `dir`.
fn with_stops(
    dir: &std::path::Path,
    rel: &str,
    joint: &str,
    stops: [f64; 2],
    method: &str,
) -> Scenario {
    let text = std::fs::read_to_string(at(rel)).unwrap();
    let robot = text
        .lines()
        .find_map(|l| l.strip_prefix("robot = \"../"))
        .and_then(|r| r.strip_suffix('"'))
        .unwrap();
    let urdf = std::fs::read_to_string(at(robot)).unwrap();
    let open = format!("<joint name=\"{joint}\" type=\"continuous\">");
    let start = urdf.find(&open).unwrap();
    let end = start + urdf[start..].find("</joint>").unwrap();
    // The joint's own <limit> (effort and speed only, on a continuous joint) goes.
    let body: String = urdf[start + open.len()..end]
        .lines()
        .filter(|l| !l.contains("<limit"))
        .collect::<Vec<_>>()
        .join("\n");
    let urdf = format!(
        "{}<joint name=\"{joint}\" type=\"revolute\">{body}\n    <limit lower=\"{}\" upper=\"{}\" effort=\"100\" velocity=\"100\"/>\n  {}",
        &urdf[..start],
        stops[0],
        stops[1],
        &urdf[end..]
    );
    let urdf_path = write(dir, "stops.urdf", &urdf);
    let scn_text = text
        .replace(
            &format!("robot = \"../{robot}\""),
            &format!("robot = {:?}", urdf_path.display().to_string()),
        )
        .replace(
            "[integration]\n",
            &format!("[integration]\nmethod = \"{method}\"\n"),
        );
    let name = format!("{method}.toml");
    scenario::load(&write(dir, &name, &scn_text)).unwrap()
}

/// With end stops, dopri5 steps until a joint reaches one, the stepper locates the contact
/// (the piece before it a dopri5 step ending inside the contact band), and the steps while
/// a joint is at its stop are the default method's, whose engine applies the stop's
/// impulses: the same motion as the default method's throughout, at dopri5's cost where
/// no stop acts.
///
/// Three cases. The bench rig with its shaft stopped at ±0.3 rad: the SVA drives it into
/// the stop and holds it there, its rotor slipping through the damper, which from then on
/// follows the closed form of eq. 7 at ω2 = 0 (ω1 relaxes to kv·V/(Beff + bv + B1) with
/// the time constant Jd/(Beff + bv + B1)) from sample to sample. And the passive two-link
/// release with the elbow stopped at −1.2 and 1.6 rad: two impacts it leaves at once. And
/// the planar rehabilitation arm thrown into its own URDF stops (the fuzzer's dopri5 seed
/// `tests/data/dopri5_stops.toml`): the shoulder stays at its stop while the elbow swings
/// on. Against the default: the joint angles within both runs' error estimates plus the
/// contact band per located contact (where a located contact may end).
#[test]
fn dopri5_steps_through_end_stops_as_the_default_does() {
    let dir = scratch("dopri5-stops");
    for (rel, joint, stops, contacts) in [
        ("scenarios/thesis_step.toml", "output_shaft", [-0.3, 0.3], 1),
        ("scenarios/two_link_release.toml", "elbow", [-1.2, 1.6], 2),
        (
            "tests/data/dopri5_stops.toml",
            "shoulder",
            [-0.6981, 2.3562],
            1,
        ),
    ] {
        let case = dir.join(joint);
        std::fs::create_dir_all(&case).unwrap();
        let runs: Vec<_> = ["dopri5", "extrapolated"]
            .iter()
            .map(|m| {
                let scn = if rel.starts_with("tests/") {
                    // Its own URDF's stops; the seed names dopri5.
                    let mut scn = scenario::load(&at(rel)).unwrap();
                    if *m == "extrapolated" {
                        scn.stepping.method = Method::Extrapolated { order: 5 };
                    }
                    scn
                } else {
                    with_stops(&case, rel, joint, stops, m)
                };
                let (log, outcome) =
                    svasim::analysis::outcome::simulate_in_memory(&scn, Logging::Every(1), None)
                        .unwrap();
                (scn, log, outcome.accuracy.unwrap())
            })
            .collect();
        let [(dp_scn, dp, dp_acc), (_, ex, ex_acc)] = &runs[..] else {
            unreachable!()
        };
        assert_eq!(dp_scn.stepping.method, Method::Dopri5);
        let j = dp.joint_names.iter().position(|n| n == joint).unwrap();
        let diff = max_angle_difference(dp, ex);
        let band = svasim::physics::STOP_CONTACT_BAND;
        let allowed = dp_acc.accumulated_rad().unwrap()
            + ex_acc.accumulated_rad().unwrap()
            + (dp_acc.stop_contacts + ex_acc.stop_contacts) as f64 * band;
        let q_max = dp
            .samples
            .iter()
            .map(|s| s[j].theta2_rad)
            .fold(f64::MIN, f64::max);
        let q_min = dp
            .samples
            .iter()
            .map(|s| s[j].theta2_rad)
            .fold(f64::MAX, f64::min);
        let own = (dp_acc.base_substeps - dp_acc.stop_step_substeps) as f64
            / (dp_acc.steps - dp_acc.stop_steps) as f64;
        println!(
            "{rel}, {joint} stopped at {stops:?}: dopri5 against the default, max |Δq| {diff:.2e} rad (allowed {allowed:.2e}); \
             {} and {} contacts located; {} of {} steps at a stop by the default method; {own:.2} evaluations a dopri5 step; q in [{q_min:.6}, {q_max:.6}]",
            dp_acc.stop_contacts, ex_acc.stop_contacts, dp_acc.stop_steps, dp_acc.steps
        );
        assert!(diff <= allowed, "{rel}: {diff:.3e} > {allowed:.3e}");
        assert_eq!(dp_acc.stop_contacts, contacts, "{rel}");
        assert_eq!(ex_acc.stop_contacts, contacts, "{rel}");
        // Not vacuous: the stop was reached, held the joint, and dopri5 took the other steps.
        assert!(
            q_max <= stops[1] + 1e-6 && q_min >= stops[0] - 1e-6,
            "{rel}"
        );
        assert!(
            stops
                .iter()
                .any(|s| (q_max - s).abs() < 1e-6 || (q_min - s).abs() < 1e-6),
            "{rel}: a stop reached"
        );
        assert!(
            dp_acc.stop_steps >= 1 && dp_acc.stop_steps < dp_acc.steps,
            "{rel}"
        );
        assert!(own <= 6.2, "{rel}: {own} evaluations a dopri5 step");
        if joint == "output_shaft" {
            // Held at the stop from the impact on, the rotor relaxing by eq. 7 with ω2 = 0.
            let p = crate::bench_rig::sva(dp_scn);
            let d = &p.drive;
            let damping = d.beff_nms_per_rad() + p.friction.viscous_nms_per_rad + p.b1_nms_per_rad;
            let tc = d.jd_kgm2() / damping;
            let k = dp
                .samples
                .iter()
                .position(|s| s[0].theta2_rad > stops[1] - 1e-6)
                .unwrap();
            let mut worst: f64 = 0.0;
            for w in (k + 1..dp.samples.len()).collect::<Vec<_>>().windows(2) {
                let (a, b) = (&dp.samples[w[0]][0], &dp.samples[w[1]][0]);
                assert!(b.omega2_rad_s.abs() < 1e-9, "held: ω2 = {}", b.omega2_rad_s);
                let steady = d.torque_per_volt_nm_per_v() * b.vin_v / damping;
                let dt = dp.times_s[w[1]] - dp.times_s[w[0]];
                let next = steady + (a.omega1_rad_s - steady) * (-dt / tc).exp();
                worst = worst.max((b.omega1_rad_s - next).abs() / steady);
            }
            println!("  held: ω1 against eq. 7's closed form from sample to sample, worst {worst:.2e} of steady");
            assert!(worst <= 1e-8, "{worst:.3e}");
        }
    }
}

/// `svasim run --method dopri5` runs a scenario as the same scenario with
/// `method = "dopri5"` in its `[integration]` table runs: the same CSV, byte for byte, and
/// a summary that names the method.
#[test]
fn run_method_overrides_the_scenario_s_method() {
    let dir = scratch("dopri5-run-method");
    let edited = crate::common::scenario_copy(
        &dir,
        "scenarios/thesis_step.toml",
        &[("[integration]\n", "[integration]\nmethod = \"dopri5\"\n")],
    );
    let (a, b) = (dir.join("flag"), dir.join("edited"));
    let (ok, out, err) = crate::common::svasim(&[
        "run",
        "--quiet",
        "--method",
        "dopri5",
        "--out",
        &a.display().to_string(),
        "scenarios/thesis_step.toml",
    ]);
    assert!(ok, "{out}{err}");
    assert!(out.contains("stepping: dopri5 (order 5)"), "{out}");
    let (ok, out, err) = crate::common::svasim(&[
        "run",
        "--quiet",
        "--out",
        &b.display().to_string(),
        &edited.display().to_string(),
    ]);
    assert!(ok, "{out}{err}");
    let csv = |d: &std::path::Path| std::fs::read(d.join("thesis_step.csv")).unwrap();
    assert_eq!(csv(&a), csv(&b), "the same run");
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(a.join("thesis_step.summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["stepping"]["method"], "dopri5");
}

/// What the method does not model is refused at the start, on the command line as one
/// line naming the file and `integration.method`, with a non-zero status and no output
/// files: a patient (exo4_hold). So are motions too stiff for the step (arm4_sva, an SVA
/// on every joint of a 4-DoF arm: |λ|·h = 2.9 at 1 ms) and motions whose stiffness cannot
/// be checked or cannot be met: a gear ratio of 1e200 makes the
/// linearisation NaN (on which the eigenvalue iteration once ran for ever), a damping of
/// 1e300 N·m·s/rad an eigenvalue no step down to 1e-9·h resolves. `svasim check` refuses
/// each with the same line.
#[test]
fn dopri5_refuses_what_it_does_not_model_before_writing_anything() {
    let dir = scratch("dopri5-refuse");
    let ratio = "gear_ratio = 64.384615384615385";
    let damping = "damping_preset = \"B2H\"";
    for (rel, edit, why) in [
        ("scenarios/exo4_hold.toml", None, "does not model a patient"),
        (
            "scenarios/arm4_sva.toml",
            None,
            "too stiff for its step: the linearised motion has an eigenvalue λ = -2.948e3",
        ),
        (
            "scenarios/thesis_step.toml",
            Some((ratio, "gear_ratio = 1e200")),
            "linearised motion at the initial state is not finite",
        ),
        (
            "scenarios/thesis_step.toml",
            Some((damping, "damping_nms_per_rad = 1e300")),
            "|λ|·h = 1.000e301 at h = 1e-3 s (at most 0.5, and no growth beyond e^(λh)); no step down to 1e-12 s passes",
        ),
    ] {
        let method = ("[integration]\n", "[integration]\nmethod = \"dopri5\"\n");
        let edits: Vec<(&str, &str)> = std::iter::once(method).chain(edit).collect();
        let path = crate::common::scenario_copy(&dir, rel, &edits);
        let name = path.file_name().unwrap().to_str().unwrap();
        let out = dir.join(format!("out-{name}"));
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_svasim"))
            .args(["run", "--quiet", "--out"])
            .arg(&out)
            .arg(&path)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&o.stderr);
        println!("{rel}: {}", stderr.trim());
        assert!(!o.status.success(), "{rel}");
        let lines: Vec<&str> = stderr.lines().collect();
        assert_eq!(lines.len(), 1, "{stderr}");
        assert!(
            lines[0].starts_with("error: ")
                && lines[0].contains(&format!("{name}: integration.method:")),
            "{stderr}"
        );
        assert!(lines[0].contains(why), "{stderr}");
        let written = std::fs::read_dir(&out).map(|d| d.count()).unwrap_or(0);
        assert_eq!(written, 0, "{rel}: nothing written");
        // `svasim check` refuses it with the same line, before any step is taken.
        let c = std::process::Command::new(env!("CARGO_BIN_EXE_svasim"))
            .arg("check")
            .arg(&path)
            .output()
            .unwrap();
        assert!(!c.status.success(), "check {rel}");
        assert_eq!(String::from_utf8_lossy(&c.stderr), stderr, "check {rel}");
    }
}

/// The stiffness of a motion changes with its pose, and dopri5 watches it during the run,
/// not only at the start: on `tests/data/dopri5_stiffening.toml` (an elbow SVA thrown
/// toward stretched out on a free shoulder; |λ|·h 0.24 at the start, 2.5 by 1.5 s), the
/// steps from where the motion became too stiff for the explicit step are the default
/// method's, and the run is the default's run to within both runs' error estimates
/// (without the check it diverged at 1.69 s).
///
/// Checked against the exact eigenvalues (the start check's, by Schur decomposition of the
/// whole Jacobian) at states of the run: the mid-run estimate of the dominant eigenvalue,
/// by Arnoldi's method in 12 dimensions, within 1 % of their largest modulus, here and on
/// the shipped arms (chain7_sva's state has 28 components; arm4_sva is too stiff for
/// dopri5 at its step, so a large |λ| is tried too);
/// where the run first handed over, the exact |λ|·h above 0.5, and at 0.5 s, before the
/// pose stiffened the motion, below it.
#[test]
fn dopri5_hands_a_motion_that_stiffens_to_the_default_method() {
    use svasim::sim::dopri5::{Dopri5, MAX_STIFFNESS};
    use svasim::sim::state::SimState;
    let base = scenario::load(&at("tests/data/dopri5_stiffening.toml")).unwrap();
    assert_eq!(base.stepping.method, Method::Dopri5);
    let mut ex_scn = base.clone();
    ex_scn.stepping.method = Method::Extrapolated { order: 5 };
    let run = |scn: &Scenario| {
        let (log, outcome) =
            svasim::analysis::outcome::simulate_in_memory(scn, Logging::Every(1), None).unwrap();
        (log, outcome.accuracy.unwrap())
    };
    let ((dp, dp_acc), (ex, ex_acc)) = (run(&base), run(&ex_scn));
    let diff = max_angle_difference(&dp, &ex);
    let allowed = dp_acc.accumulated_rad().unwrap() + ex_acc.accumulated_rad().unwrap();
    let from = dp_acc.stiff_from_s.expect("the run handed over");
    println!(
        "dopri5 against the default: max |Δq| {diff:.2e} rad (allowed {allowed:.2e}); {} of {} steps too stiff, from t = {from} s; {} mid-run checks",
        dp_acc.stiff_steps, dp_acc.steps, dp_acc.stiffness_checks
    );
    assert_eq!(dp.samples.len(), ex.samples.len(), "the whole run");
    assert!(diff <= allowed, "{diff:.3e} > {allowed:.3e}");
    assert!(dp_acc.stiff_steps > 0 && dp_acc.stiff_steps < dp_acc.steps);
    // On the command line: one info event at the hand-over (the recording's Events panel
    // and the summary's events), and the console line.
    let out = scratch("dopri5-stiffening");
    let (ok, stdout, err) = crate::common::svasim(&[
        "run",
        "--out",
        &out.display().to_string(),
        "tests/data/dopri5_stiffening.toml",
    ]);
    assert!(ok, "{stdout}{err}");
    assert!(stdout.contains("steps too stiff for dopri5"), "{stdout}");
    let summary = crate::common::read_json(&out.join("dopri5_stiffening.summary.json"));
    let events = summary["events"].as_array().unwrap();
    assert_eq!(events.len(), 1, "{events:?}");
    assert!(
        events[0]["text"].as_str().unwrap().contains(&format!(
            "too stiff for the explicit step at t = {from:.4} s"
        )),
        "{events:?}"
    );
    assert!((events[0]["t_s"].as_f64().unwrap() - (from + base.dt_s)).abs() < 1e-9);

    // The exact and estimated rates at the run's state at `t` (joint angles and speeds
    // from the dopri5 run), 1/s; the method is built at a step it admits at every pose
    // here, and takes one step for the estimate's start vector.
    let rates_at = |scn: &Scenario, log: Option<(&runner::RunLog, f64)>| {
        let mut scn = scn.clone();
        if let Some((log, t)) = log {
            let k = log
                .times_s
                .iter()
                .position(|&s| (s - t).abs() < 1e-9)
                .unwrap();
            for (js, s) in scn.joints.iter_mut().zip(&log.samples[k]) {
                js.q0 = s.theta2_rad;
                js.qd0 = s.omega2_rad_s;
            }
        }
        scn.dt_s = 1e-5;
        let mut sim = SimState::new(&scn).unwrap();
        let mut m = Dopri5::new(&sim, &scn).unwrap();
        m.step(&mut sim, &scn, scn.dt_s, &|_, _| 0.0).unwrap();
        (m.largest_rate(&sim).unwrap(), m.dominant_rate(&sim))
    };
    let h = base.dt_s;
    let (before, _) = rates_at(&base, Some((&dp, 0.5)));
    let (at_handover, _) = rates_at(&base, Some((&dp, from)));
    println!(
        "exact |λ|·h at 0.5 s {:.3}, where it handed over {:.3}",
        before * h,
        at_handover * h
    );
    assert!(before * h < MAX_STIFFNESS && at_handover * h > MAX_STIFFNESS);
    let mut cases: Vec<(String, f64, f64)> = [0.0, 0.5, from, 1.0, 1.5]
        .iter()
        .map(|&t| {
            let (exact, power) = rates_at(&base, Some((&dp, t)));
            (format!("stiffening arm at {t} s"), exact, power)
        })
        .collect();
    for rel in [
        "scenarios/thesis_step.toml",
        "scenarios/chain7_sva.toml",
        "scenarios/chain7_release.toml",
        "scenarios/arm4_sva.toml",
    ] {
        let (exact, power) = rates_at(&scenario::load(&at(rel)).unwrap(), None);
        cases.push((rel.to_string(), exact, power));
    }
    for (what, exact, power) in &cases {
        println!(
            "{what}: largest |λ| {exact:.4e} 1/s, Arnoldi {power:.4e} ({:+.1e} relative)",
            power / exact - 1.0
        );
        assert!(
            (power / exact - 1.0).abs() <= 0.01,
            "{what}: {power:.4e} against {exact:.4e}"
        );
    }
}

/// The largest |θ2 − θ2'| over the samples and joints two runs logged alike, rad.
fn max_angle_difference(a: &runner::RunLog, b: &runner::RunLog) -> f64 {
    a.samples
        .iter()
        .zip(&b.samples)
        .flat_map(|(sa, sb)| {
            sa.iter()
                .zip(sb)
                .map(|(x, y)| (x.theta2_rad - y.theta2_rad).abs())
        })
        .fold(0.0, f64::max)
}
