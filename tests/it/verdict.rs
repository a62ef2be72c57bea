//! A verdict a safety engineer can sign: checked at every substep whatever the logging
//! rate, given for every run (a diverged one included), and read beside whether the robot
//! did its task.

use crate::common::{at, read_json, scenario_copy, scratch, svasim};
use svasim::actuator::ActuatorKind;
use svasim::analysis::compare;
use svasim::analysis::outcome::{self, Verdict};
use svasim::scenario;
use svasim::sim::runner::{self, Logging};

const PATIENT_SCENARIOS: [&str; 6] = [
    "spasm_elbow",
    "transparency",
    "passive_rom",
    "tremor",
    "reach_assist",
    "exo4_hold",
];

/// The exit status of the svasim binary and its output.
fn svasim_status(args: &[&str]) -> (Option<i32>, String, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_svasim"))
        .args(args)
        .current_dir(crate::common::root())
        .output()
        .expect("the svasim binary runs");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn the_verdict_and_every_peak_are_the_same_at_every_logging_rate() {
    for name in PATIENT_SCENARIOS {
        let scn = scenario::load(&at(&format!("scenarios/{name}.toml"))).unwrap();
        let reference = outcome::reference_hand_path(&scn).unwrap();
        let steps_per_s = (1.0 / scn.dt_s).round() as u32;
        // Full rate, then 100, 10 and 1 Hz (every 10th, 100th, 1000th step at 1 ms).
        let rates = [1, steps_per_s / 100, steps_per_s / 10, steps_per_s];
        let outcomes: Vec<_> = rates
            .iter()
            .map(|&every| {
                let (log, o) =
                    outcome::simulate_in_memory(&scn, Logging::Every(every), reference.as_deref())
                        .unwrap();
                assert!(o.complete(), "{name}");
                (log.times_s.len(), o)
            })
            .collect();
        let (n_full, full) = &outcomes[0];
        for ((n, o), every) in outcomes.iter().zip(rates).skip(1) {
            // The logs differ (so the test is not vacuous) …
            assert!(n < n_full, "{name}: {n} vs {n_full} rows");
            // … the judgement does not, to the bit.
            assert_eq!(o.safety, full.safety, "{name} logged every {every} steps");
            assert_eq!(o.task, full.task, "{name} logged every {every} steps");
            assert_eq!(o.transparency, full.transparency, "{name}");
            // (Debug form: the samples hold NaN where a quantity does not apply.)
            assert_eq!(
                format!("{:?}", o.final_joints),
                format!("{:?}", full.final_joints),
                "{name}"
            );
            assert_eq!(o.verdict(), full.verdict(), "{name}");
        }
        // Every substep was checked: the initial state and one per substep.
        assert_eq!(
            full.states_checked,
            1 + scn.n_steps() * scn.substeps as usize,
            "{name}"
        );
    }
}

#[test]
fn at_one_substep_the_full_rate_report_is_the_report_over_the_full_log() {
    // Independent of the streaming path: the in-memory evaluation over a log of every step.
    let scn = crate::common::shipped_with(
        "scenarios/spasm_elbow.toml",
        "safety.cuffs.forearm.force_limit_n",
        toml::Value::Float(7.0),
    );
    assert_eq!(scn.substeps, 1);
    let log = runner::run(&scn, Logging::Every(1)).unwrap();
    let expected = svasim::analysis::metrics::evaluate(&scn, &log);
    let (_, o) = outcome::simulate_in_memory(&scn, Logging::Every(1000), None).unwrap();
    assert_eq!(o.safety.as_ref(), Some(&expected));
    assert_eq!(o.verdict(), Verdict::Fail);
    // The reproducer: at 1 Hz logging the peak used to read 5 N and PASS.
    let peak = expected.cuffs[1].peak_force_n;
    assert!(peak > 14.0, "peak forearm force {peak} N");
}

#[test]
fn a_low_limit_fails_from_the_command_line_at_any_log_rate() {
    let out = scratch("verdict-log-hz");
    let scn = scenario_copy(
        &out,
        "scenarios/spasm_elbow.toml",
        &[(
            "[patient]",
            "[safety.cuffs.forearm]\nforce_limit_n = 7.0\n\n[patient]",
        )],
    );
    let s = scn.to_str().unwrap();
    let mut firsts = Vec::new();
    for hz in ["1000", "1", "0.1"] {
        let dir = out.join(format!("hz-{hz}"));
        let (code, stdout, stderr) =
            svasim_status(&["run", s, "--log-hz", hz, "--out", dir.to_str().unwrap()]);
        assert_eq!(code, Some(0), "{stderr}");
        assert!(stdout.contains("verdict: FAIL"), "{hz} Hz: {stdout}");
        let j = read_json(&dir.join("spasm_elbow.summary.json"));
        assert_eq!(j["verdict"]["result"], "FAIL");
        firsts.push((
            j["verdict"]["first_violation"].clone(),
            j["cuffs"]["forearm"]["peak_force_n"].clone(),
            j["joints"]["elbow"]["final"].clone(),
        ));
    }
    assert!(firsts.windows(2).all(|w| w[0] == w[1]), "{firsts:?}");
}

/// The spasm scenario with a spasm far beyond any arm: `peak_nm`.
fn violent_spasm(dir: &std::path::Path, peak_nm: &str) -> std::path::PathBuf {
    scenario_copy(
        dir,
        "scenarios/spasm_elbow.toml",
        &[("peak_nm = 4.0", &format!("peak_nm = {peak_nm}"))],
    )
}

#[test]
fn a_diverging_run_writes_its_files_up_to_the_divergence_with_a_fail_verdict() {
    let out = scratch("verdict-diverged");
    let scn = violent_spasm(&out, "400.0");
    let (code, stdout, stderr) =
        svasim_status(&["run", scn.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(code, Some(3), "{stdout}\n{stderr}");
    assert!(stderr.contains("simulation diverged"), "{stderr}");
    assert_eq!(
        stderr.matches("simulation diverged").count(),
        1,
        "each cause once: {stderr}"
    );
    let j = read_json(&out.join("spasm_elbow.summary.json"));
    assert_eq!(j["complete"], false);
    assert_eq!(j["verdict"]["result"], "FAIL");
    assert_eq!(j["verdict"]["diverged"], true);
    let first = &j["verdict"]["first_violation"];
    let t_div = first["t_s"].as_f64().unwrap();
    assert!(
        first["what"].as_str().unwrap().contains("diverged"),
        "{first}"
    );
    assert_eq!(j["divergence"]["t_s"], first["t_s"]);
    assert!(
        t_div > 0.3 && t_div < 1.5,
        "the spasm starts at 0.3 s: {t_div}"
    );
    // The CSV is complete up to the divergence: every row before it, none after.
    let csv = std::fs::read_to_string(out.join("spasm_elbow.csv")).unwrap();
    let last_t: f64 = csv
        .lines()
        .last()
        .unwrap()
        .split(',')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    let rows = csv.lines().count() - 1;
    assert!(
        last_t < t_div && t_div - last_t <= 1.5e-3,
        "{last_t} vs {t_div}"
    );
    assert_eq!(rows, (last_t / 1e-3).round() as usize + 1);
    assert!(out.join("spasm_elbow.rrd").exists());
}

#[test]
fn compare_keeps_every_variant_when_one_diverges() {
    let dir = scratch("verdict-compare-diverged");
    let path = violent_spasm(&dir, "400.0");
    let scn = scenario::load(&path).unwrap();
    let kinds = [
        ActuatorKind::Sva,
        ActuatorKind::Stiff,
        ActuatorKind::Sea,
        ActuatorKind::Ideal,
    ];
    let v = compare::run(&scn, &kinds).unwrap();
    assert_eq!(v.len(), 4);
    let diverged: Vec<_> = v.iter().filter(|x| !x.outcome.complete()).collect();
    assert!(!diverged.is_empty(), "the 400 N.m spasm diverges somewhere");
    for x in &v {
        assert_eq!(x.outcome.verdict(), Verdict::Fail, "{:?}", x.kind);
        assert!(!x.log.times_s.is_empty());
        if !x.outcome.complete() {
            assert!(!x.counts());
            let d = x.outcome.divergence.as_ref().unwrap();
            assert!(x.log.times_s.last().unwrap() < &d.t_s);
        }
    }
    let (code, stdout, stderr) = svasim_status(&[
        "compare",
        path.to_str().unwrap(),
        "--actuators",
        "sva,stiff,sea,ideal",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(3), "{stderr}");
    let j = read_json(&dir.join("spasm_elbow.compare.json"));
    for k in ["sva", "stiff", "sea", "ideal"] {
        assert_eq!(j["outcomes"][k]["verdict"]["result"], "FAIL", "{k}");
    }
    assert_eq!(j["complete"], false);
    assert!(stdout.contains("DIVERGED"), "{stdout}");
}

#[test]
fn a_drive_too_weak_for_its_task_is_flagged_and_its_saturation_measured() {
    let dir = scratch("verdict-weak-drive");
    // A 6 V supply cannot hold the arm against gravity through a 0.5 N.m.s/rad damper.
    let path = scenario_copy(
        &dir,
        "scenarios/spasm_elbow.toml",
        &[("supply_voltage_v = 48.0", "supply_voltage_v = 3.0")],
    );
    let scn = scenario::load(&path).unwrap();
    let (log, o) = outcome::simulate_in_memory(&scn, Logging::Every(1), None).unwrap();
    assert!(!o.task.achieved, "{:?}", o.task);
    // Independently of the monitor: the share of logged steps whose terminal voltage sits
    // at the 3 V supply (one substep, so the steps are the substeps).
    for (j, js) in scn.joints.iter().enumerate() {
        let at_limit = log.samples[1..]
            .iter()
            .filter(|s| (s[j].vin_v.abs() - 3.0).abs() < 1e-12)
            .count() as f64
            / (log.samples.len() - 1) as f64;
        let (name, jt) = &o.task.joints[j];
        assert_eq!(name, &js.name);
        assert!(
            (jt.supply_limit_fraction - at_limit).abs() < 1e-9,
            "{name}: {} vs {at_limit}",
            jt.supply_limit_fraction
        );
    }
    assert!(o.task.shortfalls.iter().any(|s| s.contains("supply")));
    // And compare says so beside the safety numbers.
    let v = compare::run(&scn, &[ActuatorKind::Sva, ActuatorKind::Stiff]).unwrap();
    let table = compare::table(&scn, &v);
    assert!(table.contains("TASK FAILED"), "{table}");
    assert!(table.contains("not comparable"), "{table}");
}

#[test]
fn every_shipped_patient_scenario_does_its_task_with_every_actuator() {
    // passive_rom is the declared saturation case (see its header): its SVA cannot move the
    // spastic elbow, and compare must say so rather than show its lower force as a win.
    let scn = scenario::load(&at("scenarios/passive_rom.toml")).unwrap();
    let v = compare::run(&scn, &[ActuatorKind::Sva, ActuatorKind::Stiff]).unwrap();
    assert!(!v[0].counts() && v[0].outcome.task.saturated_fraction[1] > 0.3);
    assert!(v[1].counts(), "{:?}", v[1].outcome.task.shortfalls);
    assert!(compare::table(&scn, &v).contains("TASK FAILED"));
    for name in PATIENT_SCENARIOS.iter().filter(|&&n| n != "passive_rom") {
        let scn = scenario::load(&at(&format!("scenarios/{name}.toml"))).unwrap();
        let kinds = [ActuatorKind::Sva, ActuatorKind::Stiff, ActuatorKind::Sea];
        if name == &"exo4_hold" {
            // Holds within a few degrees before its spasm (the task window).
            assert_eq!(scn.task.window_s, Some([0.0, 1.2]));
            assert!(scn.task.tracking_error_limit_rad <= 5f64.to_radians());
        }
        for v in compare::run(&scn, &kinds).unwrap() {
            let t = &v.outcome.task;
            assert!(
                v.outcome.complete() && t.achieved,
                "{name} with {}: {:?}",
                v.kind.name(),
                t.shortfalls
            );
        }
    }
}

#[test]
fn the_final_state_is_the_end_of_the_simulation_not_the_last_logged_row() {
    let out = scratch("verdict-final");
    let full = out.join("full");
    let sparse = out.join("sparse");
    for (dir, hz) in [(&full, "1000"), (&sparse, "0.1")] {
        let (ok, _, stderr) = svasim(&[
            "run",
            "scenarios/thesis_step.toml",
            "--log-hz",
            hz,
            "--out",
            dir.to_str().unwrap(),
        ]);
        assert!(ok, "{stderr}");
    }
    let a = read_json(&full.join("thesis_step.summary.json"));
    let b = read_json(&sparse.join("thesis_step.summary.json"));
    assert_eq!(b["samples"], 1, "0.1 Hz over 1 s logs t = 0 only");
    assert_eq!(
        a["joints"]["output_shaft"]["final"],
        b["joints"]["output_shaft"]["final"]
    );
    assert_eq!(b["final_t_s"].as_f64(), Some(1.0));
    // And it is not zero: the motor is running at its steady speed.
    assert!(
        b["joints"]["output_shaft"]["final"]["omega2_rad_s"]
            .as_f64()
            .unwrap()
            > 1.0
    );
}

#[test]
fn arm_runs_print_no_bench_table_and_compare_hides_quantities_that_do_not_apply() {
    let out = scratch("verdict-console");
    let (ok, stdout, stderr) = svasim(&[
        "run",
        "scenarios/spasm_elbow.toml",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{stderr}");
    assert!(!stdout.contains("eqs. 14-17"), "{stdout}");
    assert!(!stdout.contains("not settled"), "{stdout}");
    assert!(stdout.contains("contact E [J]"), "{stdout}");
    assert!(stdout.contains("task: ACHIEVED"), "{stdout}");
    let (ok, stdout, stderr) = svasim(&[
        "compare",
        "scenarios/spasm_elbow.toml",
        "--actuators",
        "sva,stiff",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{stderr}");
    assert!(!stdout.contains("peak_env_torque_nm"), "{stdout}");
    let j = read_json(&out.join("spasm_elbow.compare.json"));
    assert!(j["metrics"]["sva"]["elbow"]["peak_env_torque_nm"].is_null());
    // The contact energy is judged against its own limit.
    let s = read_json(&out.join("spasm_elbow.summary.json"));
    let c = &s["cuffs"]["forearm"];
    assert!(
        c["peak_contact_energy_j"].as_f64().unwrap()
            < c["contact_energy_limit_j"].as_f64().unwrap()
    );
    assert!(c.get("energy_j").is_none() && c.get("energy_limit_j").is_none());
}

#[test]
fn a_damper_sweep_on_a_patient_scenario_reports_forces_task_and_verdict_per_point() {
    let out = scratch("verdict-sweep");
    let path = scenario_copy(&out, "scenarios/spasm_elbow.toml", &[]);
    let mut text = std::fs::read_to_string(&path).unwrap();
    text.push_str(
        "\n[sweep]\n[[sweep.axis]]\nkey = \"joints.elbow.actuator.sva.b1_nms_per_rad\"\nvalues = [2.0, 6.0]\n",
    );
    std::fs::write(&path, text).unwrap();
    let (ok, stdout, stderr) = svasim(&[
        "sweep",
        path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{stderr}");
    // No bench-rig ratio on an arm with a controller and a patient.
    assert!(!stdout.contains("eq. 17"), "{stdout}");
    assert!(!stdout.contains("not settled"), "{stdout}");
    assert!(stdout.contains("forearm F [N]"), "{stdout}");
    let j = read_json(&out.join("spasm_elbow.sweep.json"));
    let points = j["points"].as_array().unwrap();
    assert_eq!(points.len(), 2);
    let mut peaks = Vec::new();
    for p in points {
        assert!(p["verdict"]["result"].is_string(), "{p}");
        assert!(p["task"]["achieved"].is_boolean(), "{p}");
        peaks.push(p["cuffs"]["forearm"]["peak_force_n"].as_f64().unwrap());
    }
    // Each point's numbers are its own run's: the same as a single run of that point.
    let one = scenario::load(&path).unwrap();
    let (_, o) = outcome::simulate_in_memory(&one, Logging::Every(1), None).unwrap();
    // (JSON's decimal form parses back to within an ulp.)
    let single = o.safety.unwrap().cuffs[1].peak_force_n;
    assert!(
        (peaks[0] - single).abs() <= 1e-15 * single,
        "{} vs {single}",
        peaks[0]
    );
    assert_ne!(peaks[0], peaks[1]);
    let csv = std::fs::read_to_string(out.join("spasm_elbow.sweep.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    for col in [
        "verdict",
        "task_achieved",
        "cuff.forearm.peak_force_n",
        "elbow.saturated_fraction",
    ] {
        assert!(header.split(',').any(|h| h == col), "{col} in {header}");
    }
}

#[test]
fn a_diverging_run_without_a_patient_is_a_fail_with_its_cause_and_exit_status_3() {
    let out = scratch("verdict-diverges-bench");
    let (code, stdout, stderr) = svasim_status(&[
        "run",
        "tests/data/diverges.toml",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(3), "{stdout}\n{stderr}");
    let lines: Vec<&str> = stderr.lines().collect();
    assert_eq!(lines.len(), 1, "{stderr}");
    assert!(
        lines[0].starts_with("error: ") && lines[0].contains("diverges.toml"),
        "{stderr}"
    );
    assert!(stdout.contains("verdict: FAIL"), "{stdout}");
    let j = read_json(&out.join("diverges.summary.json"));
    assert_eq!(j["complete"], false);
    assert_eq!(j["verdict"]["result"], "FAIL");
    assert!(j["divergence"]["what"]
        .as_str()
        .unwrap()
        .contains("output_shaft"));
    // A complete run without a patient has nothing to judge but its own integrity.
    let (code, _, stderr) = svasim_status(&[
        "run",
        "scenarios/thesis_step.toml",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(0), "{stderr}");
    let j = read_json(&out.join("thesis_step.summary.json"));
    assert_eq!(j["verdict"]["result"], "NOT_APPLICABLE");
    assert_eq!(j["complete"], true);
}

#[test]
fn a_patient_runs_summary_reports_each_cuffs_misalignment_at_t0() {
    let out = scratch("verdict-registration");
    let (ok, stdout, stderr) = svasim(&[
        "run",
        "scenarios/transparency.toml",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{stderr}");
    assert!(stdout.contains("registration (as given)"), "{stdout}");
    let j = read_json(&out.join("transparency.summary.json"));
    let r = &j["registration"];
    assert_eq!(r["place_patient"], "as_given");
    // Independently: the scenario's own registration, to the bit.
    let scn = scenario::load(&at("scenarios/transparency.toml")).unwrap();
    for c in &scn.patient.as_ref().unwrap().registration {
        let got = r["cuffs"][&c.name]["distance_m"].as_f64().unwrap();
        // (JSON's decimal form parses back to within an ulp.)
        assert!(
            (got - c.distance_m).abs() <= 1e-15 * c.distance_m,
            "{got} vs {}",
            c.distance_m
        );
        assert!(c.distance_m < c.tolerance_m);
    }
}

#[test]
fn compare_metrics_are_the_same_at_every_logging_rate() {
    let full = crate::common::shipped_with(
        "scenarios/thesis_compare_backdrive.toml",
        "output.log_every_n_steps",
        toml::Value::Integer(1),
    );
    let sparse = crate::common::shipped_with(
        "scenarios/thesis_compare_backdrive.toml",
        "output.log_every_n_steps",
        toml::Value::Integer(50),
    );
    let kinds = [ActuatorKind::Sva, ActuatorKind::Stiff];
    let (a, b) = (
        compare::run(&full, &kinds).unwrap(),
        compare::run(&sparse, &kinds).unwrap(),
    );
    for (x, y) in a.iter().zip(&b) {
        assert!(y.log.times_s.len() * 10 < x.log.times_s.len());
        assert_eq!(x.metrics, y.metrics, "{}", x.kind.name());
    }
    // And they are the peaks of the full log (computed here, not by the metrics code).
    let peak = a[0]
        .log
        .samples
        .iter()
        .map(|s| s[0].tau_nm.abs())
        .fold(0.0, f64::max);
    assert_eq!(a[0].metrics[0].peak_actuator_torque_nm, peak);
}
