//! The shipped robots and scenarios through the binary, as a user runs them.

use crate::common::{at, scratch, svasim};

fn shipped(dir: &str, ext: &str) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(at(dir))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == ext))
        .map(|p| format!("{dir}/{}", p.file_name().unwrap().to_string_lossy()))
        .collect();
    v.sort();
    v
}

#[test]
fn every_shipped_urdf_passes_check() {
    let urdfs = shipped("robots", "urdf");
    assert!(urdfs.len() >= 3);
    for u in urdfs {
        let (ok, stdout, stderr) = svasim(&["check", &u]);
        assert!(ok, "{u}: {stderr}");
        assert!(stdout.contains("parent"), "{u}: no joint table:\n{stdout}");
    }
}

#[test]
fn check_prints_the_bench_joint_table() {
    let (ok, stdout, _) = svasim(&["check", "robots/sva_bench.urdf"]);
    assert!(ok);
    let row = stdout
        .lines()
        .find(|l| l.contains("output_shaft"))
        .expect("a row for the joint");
    for field in ["continuous", "bench", "load", "0.0054", "0.82", "15.2"] {
        assert!(
            row.contains(field) || row.contains(&field.replace("0.0054", "5.4")),
            "'{field}' missing in {row}"
        );
    }
}

/// `svasim check` says where `method = "dopri5"` could run a scenario that uses the
/// default, and only there: the 7-SVA chain and the bench rig, not the exoskeleton with its
/// patient, not arm4_sva (too stiff at 1 ms), not a scenario that names dopri5 already.
#[test]
fn check_hints_at_dopri5_where_it_qualifies() {
    for (rel, hint) in [
        ("scenarios/chain7_sva.toml", true),
        ("scenarios/thesis_step.toml", true),
        ("scenarios/exo4_hold.toml", false),
        ("scenarios/arm4_sva.toml", false),
        ("tests/data/dopri5_bench.toml", false),
    ] {
        let (ok, stdout, err) = svasim(&["check", rel]);
        assert!(ok, "{rel}: {err}");
        let lines: Vec<&str> = stdout.lines().filter(|l| l.contains("hint:")).collect();
        assert_eq!(lines.len(), usize::from(hint), "{rel}: {stdout}");
        if hint {
            assert!(
                lines[0].contains("\"dopri5\"") && lines[0].contains("15 base substeps"),
                "{}",
                lines[0]
            );
        }
    }
}

#[test]
fn every_shipped_scenario_checks_and_runs() {
    let scenarios = shipped("scenarios", "toml");
    assert!(scenarios.len() >= 3);
    for s in scenarios {
        let (ok, _, stderr) = svasim(&["check", &s]);
        assert!(ok, "{s}: {stderr}");
        let out = scratch(&format!("run-{}", s.replace('/', "_")));
        let stem = std::path::Path::new(&s)
            .file_stem()
            .unwrap()
            .to_string_lossy()
            .into_owned();
        let (ok, stdout, stderr) = svasim(&["run", &s, "--out", out.to_str().unwrap()]);
        let summary_file = if ok {
            format!("{stem}.summary.json")
        } else {
            // A closed-loop scenario is refused by `run`, in one line naming the controller
            // and the command that runs it.
            assert!(
                stderr.contains(".controller:") && stderr.contains("svasim drive"),
                "{s}: {stderr}"
            );
            assert_eq!(std::fs::read_dir(&out).unwrap().count(), 0);
            let (ok, _, stderr) = svasim(&[
                "drive",
                &s,
                "--driver",
                "sim",
                "--out",
                out.to_str().unwrap(),
            ]);
            assert!(ok, "{s}: {stderr}");
            format!("{stem}.drive-sim.summary.json")
        };
        assert!(!ok || stdout.contains("wrote"), "{s}: {stdout}");
        let summary: serde_json::Value = crate::common::read_json(&out.join(&summary_file));
        assert_eq!(summary["complete"], true, "{s}");
    }
}

#[test]
fn run_writes_the_documented_csv_and_prints_the_steady_state() {
    let out = scratch("thesis-step");
    let (ok, stdout, stderr) = svasim(&[
        "run",
        "scenarios/thesis_step.toml",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{stderr}");
    let csv = std::fs::read_to_string(out.join("thesis_step.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    assert_eq!(
        header,
        "t_s,output_shaft.vin_v,output_shaft.omega1_rad_s,output_shaft.omega2_rad_s,\
         output_shaft.tau_nm,output_shaft.theta1_rad,output_shaft.theta2_rad"
    );
    assert_eq!(
        csv.lines().count(),
        1 + 1001,
        "header + one row per step including t = 0"
    );
    // The printed ratio row: simulated and eq. 17 agree.
    let ratio_row = stdout
        .lines()
        .find(|l| l.contains("omega2/omega1"))
        .expect("ratio row");
    let nums: Vec<f64> = ratio_row
        .split_whitespace()
        .filter_map(|w| w.parse().ok())
        .collect();
    let b1 = 4.73e-3;
    let b2 = 5.40e-3;
    assert!((nums[0] - b1 / (b1 + b2)).abs() < 1e-6, "{ratio_row}");
    assert!((nums[1] - b1 / (b1 + b2)).abs() < 1e-6, "{ratio_row}");
    // The summary carries the same comparison.
    let summary = crate::common::read_json(&out.join("thesis_step.summary.json"));
    let rel = summary["joints"]["output_shaft"]["steady_state"]["rel_error"]["tau"]
        .as_f64()
        .unwrap();
    assert!(rel.abs() < 1e-4, "τ steady error {rel}");
}

#[test]
fn sweep_writes_csv_and_json_and_prints_the_thesis_tables() {
    let out = scratch("grid");
    let (ok, stdout, stderr) = svasim(&[
        "sweep",
        "scenarios/thesis_damper_grid.toml",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{stderr}");
    assert!(stdout.contains("Thesis Table 4"), "{stdout}");
    assert!(stdout.contains("cf. thesis Table 6"), "{stdout}");
    let csv = std::fs::read_to_string(out.join("thesis_damper_grid.sweep.csv")).unwrap();
    assert_eq!(csv.lines().count(), 10);
    let json = crate::common::read_json(&out.join("thesis_damper_grid.sweep.json"));
    assert_eq!(json["points"].as_array().unwrap().len(), 9);
    assert!(json["thesis_comparison"]["simulated_ratio"].is_array());
}

#[test]
fn log_hz_decimates_the_csv_and_the_recording() {
    let out = scratch("log-hz");
    let (ok, stdout, stderr) = svasim(&[
        "run",
        "scenarios/thesis_step.toml",
        "--log-hz",
        "100",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{stderr}");
    assert!(stdout.contains("101 samples logged"), "{stdout}");
    let csv = std::fs::read_to_string(out.join("thesis_step.csv")).unwrap();
    let times: Vec<f64> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    assert_eq!(times.len(), 101);
    for (k, t) in times.iter().enumerate() {
        assert!((t - k as f64 * 0.01).abs() < 1e-12, "row {k}: {t}");
    }
    let rec = svasim::format::record::read_rrd(&out.join("thesis_step.rrd")).unwrap();
    assert!(rec.scalars.values().all(|s| s.len() == 101));
    let summary = crate::common::read_json(&out.join("thesis_step.summary.json"));
    assert_eq!(summary["samples"], 101);
    assert_eq!(summary["log_every_n_steps"], 10);

    for bad in ["0", "-5", "nan"] {
        let (ok, _, stderr) = svasim(&[
            "run",
            "scenarios/thesis_step.toml",
            &format!("--log-hz={bad}"),
            "--out",
            out.join("bad").to_str().unwrap(),
        ]);
        assert!(!ok);
        assert_eq!(stderr.lines().count(), 1, "{stderr}");
        assert!(
            stderr.contains("--log-hz: must be a positive number"),
            "{stderr}"
        );
        assert!(!out.join("bad").exists());
    }
}

#[test]
fn spawn_without_a_viewer_says_how_to_install_one_and_still_writes_the_file() {
    let out = scratch("spawn");
    // An empty PATH: no `rerun` anywhere.
    let empty = scratch("spawn-empty-path");
    let (ok, stdout, stderr) = crate::common::svasim_env(
        &[
            "run",
            "scenarios/thesis_step.toml",
            "--spawn",
            "--out",
            out.to_str().unwrap(),
        ],
        &[("PATH", empty.as_os_str())],
    );
    assert!(ok, "{stderr}");
    assert!(stderr.contains("pip install rerun-sdk==0.36.3"), "{stderr}");
    assert!(
        stderr.contains("rerun ") && stderr.contains("thesis_step.rrd"),
        "{stderr}"
    );
    assert!(stdout.contains("wrote"), "{stdout}");
    svasim::format::record::read_rrd(&out.join("thesis_step.rrd")).unwrap();
}

#[test]
fn a_bad_viewer_url_is_a_one_line_error_and_leaves_no_output() {
    let out = scratch("connect");
    let (ok, _, stderr) = svasim(&[
        "run",
        "scenarios/thesis_step.toml",
        "--connect",
        "http://localhost:1/nope",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!ok);
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(stderr.contains("not a rerun proxy URL"), "{stderr}");
    assert!(std::fs::read_dir(&out).unwrap().next().is_none());
}

#[test]
fn crossing_a_urdf_limit_is_an_event_at_the_step_it_happens() {
    // The bench rig's URDF velocity limit lowered to 1 rad/s: the 10 V step's joint speed
    // (steady 1.44 rad/s) crosses it once, on the way up.
    let dir = scratch("limit-event");
    let urdf = std::fs::read_to_string(at("robots/sva_bench.urdf"))
        .unwrap()
        .replace("velocity=\"15.2\"", "velocity=\"1.0\"");
    crate::common::write(&dir, "bench.urdf", &urdf);
    let toml = std::fs::read_to_string(at("scenarios/thesis_step.toml"))
        .unwrap()
        .replace("../robots/sva_bench.urdf", "bench.urdf");
    let path = crate::common::write(&dir, "thesis_step.toml", &toml);
    let out = dir.join("out");
    let (ok, stdout, stderr) = svasim(&[
        "run",
        path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{stderr}");
    let csv = std::fs::read_to_string(out.join("thesis_step.csv")).unwrap();
    let first = csv
        .lines()
        .skip(1)
        .map(|l| {
            l.split(',')
                .map(|v| v.parse::<f64>().unwrap())
                .collect::<Vec<_>>()
        })
        .find(|r| r[3].abs() > 1.0)
        .expect("ω2 passes 1 rad/s");
    let rec = svasim::format::record::read_rrd(&out.join("thesis_step.rrd")).unwrap();
    assert_eq!(rec.texts.len(), 1, "{:?}", rec.texts);
    let e = &rec.texts[0];
    assert_eq!(e.entity_path, "/events/limits");
    assert_eq!(e.level.as_deref(), Some("WARN"));
    assert!(
        (e.t_s.unwrap() - first[0]).abs() < 1e-9,
        "{:?} vs t = {}",
        e.t_s,
        first[0]
    );
    assert!(
        e.text.contains("joint 'output_shaft'") && e.text.contains("|omega2_rad_s|"),
        "{}",
        e.text
    );
    assert!(stdout.contains(&e.text), "{stdout}");
    let summary = crate::common::read_json(&out.join("thesis_step.summary.json"));
    assert_eq!(summary["events_total"], 1);
    assert_eq!(summary["events"][0]["text"], e.text.as_str());
}

#[test]
fn bench_refuses_a_duration_that_is_not_a_positive_number_of_seconds() {
    for bad in ["0", "-1", "nan"] {
        let arg = format!("--duration-s={bad}");
        let (ok, _, stderr) =
            svasim(&["bench", "scenarios/thesis_step.toml", "--repeat", "1", &arg]);
        assert!(!ok, "{bad}");
        assert!(
            stderr.contains("--duration-s: must be a positive number of seconds"),
            "{bad}: {stderr}"
        );
        assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
    }
}

/// A bench-rig sweep over `duration_s`, in `dir`: points of unequal length finish out of
/// grid order on several threads.
fn uneven_sweep(dir: &std::path::Path, durations_s: &[f64]) -> std::path::PathBuf {
    let values: Vec<String> = durations_s.iter().map(|d| format!("{d:?}")).collect();
    crate::common::write(
        dir,
        "uneven.toml",
        &format!(
            r#"name = "uneven"
robot = "{}"
duration_s = 0.1

[integration]
dt_s = 0.001

[joints.output_shaft]
damping_preset = "B2H"

[joints.output_shaft.actuator]
type = "sva"
sva = {{ b1_preset = "B1H" }}

[joints.output_shaft.command]
vin_v = {{ type = "constant", value = 10.0 }}

[[sweep.axis]]
key = "duration_s"
values = [{}]
"#,
            at("robots/sva_bench.urdf").display(),
            values.join(", ")
        ),
    )
}

#[test]
fn a_sweep_keeps_grid_order_when_a_long_point_finishes_last() {
    let dir = scratch("uneven-order");
    // The long point first: on more than one thread the short ones finish before it.
    let durations = [1.5, 0.05, 0.1, 0.15, 0.2, 0.25];
    let path = uneven_sweep(&dir, &durations);
    let result = svasim::analysis::sweep::run(&path).unwrap();
    assert_eq!(result.points.len(), durations.len());
    for (p, d) in result.points.iter().zip(durations) {
        assert_eq!(p.settings, [("duration_s".to_string(), format!("{d:?}"))]);
        // Each result is the run of its own point: it simulated that point's duration.
        assert!(
            (p.outcome.t_end_s - d).abs() < 1e-9,
            "{:?}: ran to {} s",
            p.settings,
            p.outcome.t_end_s
        );
    }
}

/// Runs the svasim binary under a pseudo-terminal (util-linux `script`), so that standard
/// error is a terminal; returns everything it printed, or `None` without `script`.
fn svasim_on_a_terminal(args: &[&str]) -> Option<String> {
    let line = std::iter::once(env!("CARGO_BIN_EXE_svasim"))
        .chain(args.iter().copied())
        .map(|a| format!("'{a}'"))
        .collect::<Vec<_>>()
        .join(" ");
    let out = std::process::Command::new("script")
        .args(["-qec", &line, "/dev/null"])
        .current_dir(at(""))
        .stdin(std::process::Stdio::null())
        .output()
        .ok()?;
    assert!(out.status.success(), "{line}");
    Some(String::from_utf8_lossy(&out.stdout).into_owned())
}

#[test]
fn progress_is_drawn_on_a_terminal_only_and_quiet_silences_it() {
    let dir = scratch("progress");
    let path = uneven_sweep(&dir, &[0.3, 0.05, 0.05]);
    let (p, out) = (path.to_str().unwrap(), dir.to_str().unwrap());
    // Standard error captured, not a terminal: the normal output and nothing else.
    let (ok, stdout, stderr) = svasim(&["sweep", p, "--out", out]);
    assert!(ok, "{stderr}");
    assert_eq!(stderr, "", "no progress off a terminal");
    let json = std::fs::read_to_string(dir.join("uneven.sweep.json")).unwrap();
    // --quiet before or after the subcommand: the same output, no progress.
    for args in [
        vec!["--quiet", "sweep", p, "--out", out],
        vec!["sweep", p, "--out", out, "--quiet"],
    ] {
        let (ok, quiet_stdout, quiet_stderr) = svasim(&args);
        assert!(ok, "{quiet_stderr}");
        assert_eq!(quiet_stderr, "");
        assert_eq!(quiet_stdout, stdout);
        assert_eq!(
            std::fs::read_to_string(dir.join("uneven.sweep.json")).unwrap(),
            json
        );
    }
    let bar = "3/3 points";
    let Some(shown) = svasim_on_a_terminal(&["sweep", p, "--out", out]) else {
        println!("no `script` on PATH: the terminal half of this test did not run");
        return;
    };
    assert!(shown.contains(bar), "no bar on a terminal:\n{shown}");
    let quiet = svasim_on_a_terminal(&["--quiet", "sweep", p, "--out", out]).unwrap();
    assert!(!quiet.contains(bar) && !quiet.contains("ETA"), "{quiet}");
    assert!(quiet.contains("wrote"), "{quiet}");
    // The run's bar counts simulated time.
    let run = svasim_on_a_terminal(&["run", "scenarios/thesis_step.toml", "--out", out]).unwrap();
    assert!(run.contains("s simulated"), "{run}");
}

/// Checks every cell of the CSV at `path` with the `csv` crate's reader: a number is the
/// shortest decimal that reads back as its double (one significant digit fewer, rounded to
/// nearest, reads back as another double), not-a-number and the infinities are `NaN`, `inf`
/// and `-inf`; other cells are text. Returns (header, rows).
fn check_csv_numbers(path: &std::path::Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut r = csv::Reader::from_path(path).unwrap();
    let header: Vec<String> = r.headers().unwrap().iter().map(str::to_owned).collect();
    let rows: Vec<Vec<String>> = r
        .records()
        .map(|rec| rec.unwrap().iter().map(str::to_owned).collect())
        .collect();
    for cell in rows.iter().flatten() {
        let Ok(v) = cell.parse::<f64>() else {
            continue;
        };
        if !v.is_finite() {
            assert!(
                ["NaN", "inf", "-inf"].contains(&cell.as_str()),
                "{path:?}: {cell}"
            );
            continue;
        }
        let mantissa = cell.split(['e', 'E']).next().unwrap();
        let digits: String = mantissa.chars().filter(char::is_ascii_digit).collect();
        let significant = digits.trim_start_matches('0').trim_end_matches('0').len();
        assert!(significant <= 17, "{path:?}: {cell}");
        if significant >= 2 {
            let shorter = format!("{:.*e}", significant - 2, v);
            assert_ne!(
                shorter.parse::<f64>().unwrap().to_bits(),
                v.to_bits(),
                "{path:?}: {cell} has a shorter form {shorter}"
            );
        }
    }
    (header, rows)
}

#[test]
fn every_csv_number_is_the_shortest_text_that_reads_back_as_its_double() {
    let dir = scratch("csv-numbers");
    let o = dir.to_str().unwrap();
    for args in [
        vec!["run", "scenarios/thesis_step.toml", "--out", o],
        vec!["sweep", "scenarios/thesis_damper_grid.toml", "--out", o],
        vec![
            "impedance",
            "scenarios/thesis_impedance.toml",
            "--joint",
            "output_shaft",
            "--mode",
            "speed",
            "--out",
            o,
        ],
        vec![
            "workprec",
            "scenarios/two_link_release.toml",
            "--reference-step-s",
            "1e-4",
            "--export-reference",
            &format!("{o}/reference.csv"),
        ],
    ] {
        let (ok, _, stderr) = svasim(&args);
        assert!(ok, "{args:?}: {stderr}");
    }
    let (header, rows) = check_csv_numbers(&dir.join("thesis_step.csv"));
    assert_eq!(header[0], "t_s");
    assert_eq!(rows.len(), 1001);
    let (header, rows) = check_csv_numbers(&dir.join("thesis_damper_grid.sweep.csv"));
    assert_eq!(rows.len(), 9);
    // Per column: the relative error of eq. 17 is tiny, written in exponent form.
    let k = header
        .iter()
        .position(|h| h == "output_shaft.ratio_rel_error")
        .unwrap();
    assert!(rows.iter().all(|r| r[k].contains('e')), "{rows:?}");
    let (_, rows) = check_csv_numbers(&dir.join("thesis_impedance.impedance_speed.csv"));
    // The SEA has no closed form under a speed backdrive: NaN.
    assert!(rows.iter().flatten().any(|c| c == "NaN"));
    let (header, rows) = check_csv_numbers(&dir.join("reference.csv"));
    assert_eq!(header, ["t_s", "shoulder", "elbow"]);
    assert_eq!(rows[0][0], "0.0");
    assert_eq!(rows[1][0], "0.001");
}

#[test]
fn a_sweep_that_sweeps_one_key_twice_is_refused_before_any_run() {
    let dir = scratch("sweep-twice");
    let path = uneven_sweep(&dir, &[0.05]);
    let text = std::fs::read_to_string(&path).unwrap()
        + "\n[[sweep.axis]]\nkey = \"duration_s\"\nvalues = [0.1]\n";
    std::fs::write(&path, text).unwrap();
    let out = dir.join("out");
    let (ok, stdout, stderr) = svasim(&[
        "sweep",
        path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!ok, "{stdout}");
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(
        stderr.contains("uneven.toml")
            && stderr.contains("'duration_s' is already the key of sweep.axis[0]"),
        "{stderr}"
    );
    assert!(!out.exists());
}
