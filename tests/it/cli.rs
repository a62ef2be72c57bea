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
        let summary: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(out.join(&summary_file))
                .unwrap_or_else(|e| panic!("{s}: {summary_file}: {e}")),
        )
        .unwrap();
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
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("thesis_step.summary.json")).unwrap(),
    )
    .unwrap();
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
    let json: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("thesis_damper_grid.sweep.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(json["points"].as_array().unwrap().len(), 9);
    assert!(json["thesis_comparison"]["simulated_ratio"].is_array());
}
