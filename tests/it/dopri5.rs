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
        // Seven on the first step, whose first stage has nothing to reuse.
        assert!(
            report.base_substeps <= 6 * report.steps + 1,
            "{rel}: {per_step} evaluations a step"
        );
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

/// What the method does not model is refused at the start, on the command line as one
/// line naming the file and `integration.method`, with a non-zero status and no output
/// files: a patient (exo4_hold), end stops (arm4_sva's URDF limits). So are motions whose
/// stiffness cannot be checked or cannot be met: a gear ratio of 1e200 makes the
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
        ("scenarios/arm4_sva.toml", None, "does not model end stops"),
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
        let mut text = std::fs::read_to_string(at(rel))
            .unwrap()
            .replace(
                "../robots/",
                &format!("{}/robots/", env!("CARGO_MANIFEST_DIR")),
            )
            .replace("[integration]\n", "[integration]\nmethod = \"dopri5\"\n");
        if let Some((from, to)) = edit {
            assert!(text.contains(from), "{rel} has {from}");
            text = text.replace(from, to);
        }
        let name = std::path::Path::new(rel)
            .file_name()
            .unwrap()
            .to_str()
            .unwrap();
        let path = write(&dir, name, &text);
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
