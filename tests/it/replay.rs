//! The replay driver, and the same controller code on all four drivers.

use crate::common::scratch;
use crate::drive::{drive_with, scenario_with};
use nalgebra::Vector2;
use svasim::actuator::sva::analytic;
use svasim::actuator::sva::BenchLoad;
use svasim::actuator::ActuatorModel;
use svasim::hw::fake_drive::{self, FakeDriveConfig, FakeFaults};
use svasim::hw::DriverSpec;
use svasim::report::{self, RunFiles};

fn stair(substeps: i64) -> svasim::scenario::Scenario {
    let stair = toml::toml! { type = "stair"
    levels = [0.0, 4.0, 7.0, 10.0]
    hold_s = 0.25 };
    scenario_with(
        "scenarios/thesis_step.toml",
        &[
            (
                "joints.output_shaft.command.vin_v",
                toml::Value::Table(stair),
            ),
            ("integration.substeps", toml::Value::Integer(substeps)),
        ],
    )
}

fn write_log(
    dir: &std::path::Path,
    name: &str,
    log: &svasim::hw::session::DriveLog,
) -> std::path::PathBuf {
    let files = RunFiles::new(dir, name, false, true);
    report::write_drive(
        &files,
        "svasim-test",
        log,
        &serde_json::json!({"complete": true}),
    )
    .unwrap();
    files.csv.unwrap()
}

#[test]
fn replay_of_a_simulated_log_reproduces_it_within_the_integration_error() {
    let dir = scratch("replay");
    // The "rig": the bench at 1 ms with 20 substeps, exact encoders and gage.
    let rig = stair(20);
    let rig_log = drive_with(&rig, DriverSpec::Sim, rig.n_steps()).unwrap();
    let csv = write_log(&dir, "rig", &rig_log);

    // Replayed with the same settings: the same numbers, to round-off (the replay takes its
    // substep times from the log's, the simulator from the step count).
    let same = drive_with(&rig, DriverSpec::Replay(csv.clone()), usize::MAX).unwrap();
    let r = replay_joint(&same, "output_shaft");
    assert!(r.theta1_rad.max_abs < 1e-12, "{r:?}");
    // A few ulps of the ~1 N·m torque: the tableau's weights sum round-off.
    assert!(r.tau_vs_gage_nm.max_abs < 1e-14, "{r:?}");
    assert_eq!(
        same.periods,
        rig.n_steps() - 1,
        "one period per logged interval"
    );

    // Replayed with one substep: the difference is the integration error. Bound it
    // independently with the exact solution of eq. 8 under the logged (held) voltages.
    let coarse = stair(1);
    let replay = drive_with(&coarse, DriverSpec::Replay(csv), usize::MAX).unwrap();
    let r = replay_joint(&replay, "output_shaft");
    let tau_err = r.tau_vs_gage_nm.max_abs;
    let th2_err = r.theta2_rad.max_abs;
    let js = &coarse.joints[0];
    let ActuatorModel::Sva(p) = js.actuator else {
        panic!("an SVA")
    };
    let load = BenchLoad {
        jl_kgm2: 1.0e-4,
        b2_nms_per_rad: js.damping_nms_per_rad,
    };
    let mut x = Vector2::zeros();
    let (mut e_rig, mut e_replay) = (0.0f64, 0.0f64);
    for k in 0..rig_log.samples.len() {
        let exact_tau = analytic::tau_from_state(p.b1_nms_per_rad, x);
        e_rig = e_rig.max((rig_log.samples[k][0].measured.gage_nm.unwrap() - exact_tau).abs());
        if let Some(t) = replay.samples.get(k).and_then(|s| s[0].truth) {
            e_replay = e_replay.max((t.tau_nm - exact_tau).abs());
        }
        x = analytic::exact_response(
            &p,
            &load,
            x,
            rig_log.samples[k][0].written.value(),
            rig.dt_s,
        );
    }
    let steady = analytic::steady_state(&p, &load, 10.0).tau_nm;
    println!(
        "replay at 1 substep of a 20-substep log: max |τ_sim − τ_gage| = {tau_err:.3e} N·m ({:.3} % of the 10 V steady torque), \
         max |Δθ2| = {th2_err:.3e} rad; against the exact solution: log {e_rig:.3e}, replay {e_replay:.3e} N·m",
        100.0 * tau_err / steady
    );
    assert!(
        tau_err <= e_rig + e_replay + 1e-12,
        "{tau_err} > {e_rig} + {e_replay}"
    );
    assert!(tau_err < 0.005 * steady, "{tau_err}");
    assert!(
        e_rig < 0.2 * e_replay,
        "the 20-substep log must be the accurate one"
    );
}

/// The mean torque estimate of joint 0 over the periods `range`.
fn mean_tau(log: &svasim::hw::session::DriveLog, range: std::ops::Range<usize>) -> f64 {
    let n = range.len() as f64;
    log.samples[range]
        .iter()
        .map(|s| s[0].control.tau_nm)
        .sum::<f64>()
        / n
}

#[test]
fn the_same_controller_runs_unchanged_on_sim_mock_replay_and_udp() {
    let dir = scratch("four-drivers");
    let scn = scenario_with("scenarios/bench_torque_step.toml", &[]);
    // sim
    let sim = drive_with(&scn, DriverSpec::Sim, scn.n_steps()).unwrap();
    let csv = write_log(&dir, "bench", &sim);
    // mock: commands mirrored to states (θ1 turning at 0.2 rad/s per volt, the output
    // held); the loop closes on them
    let mock_scn = scenario_with(
        "scenarios/bench_torque_step.toml",
        &[("drive.mock_rad_s_per_v", 0.2.into())],
    );
    let mock = drive_with(&mock_scn, DriverSpec::Mock, 300).unwrap();
    for k in 1..mock.periods {
        let echoed = mock.samples[k][0].measured.applied_vin_v.unwrap();
        assert_eq!(echoed, mock.samples[k - 1][0].written.value(), "period {k}");
    }
    // replay of the sim log: fed the same measurements, the controller must give the
    // very commands it gave on the simulator.
    let replay = drive_with(&scn, DriverSpec::Replay(csv), usize::MAX).unwrap();
    let r = replay_joint(&replay, "output_shaft");
    assert_eq!(r.controller_minus_logged_vin_v.max_abs, 0.0, "{r:?}");
    assert_eq!(r.controller_minus_logged_vin_v.samples, scn.n_steps() - 1);
    // udp to the fake drive simulating the same bench (real time, 0.2 s). The drive is
    // spawned only once the real-time lock is held: its clock starts at spawn, and a
    // drive left running while another real-time test holds the cores would have spent
    // its period budget (or its state) before this controller's first period.
    let tolerant = scenario_with(
        "scenarios/bench_torque_step.toml",
        // This test is about the controller, not timing: a stalled test machine must
        // not trip the watchdog (its latency has its own test in udp.rs).
        &[
            ("drive.watchdog_missed_periods", toml::Value::Integer(50)),
            ("drive.stale_after_periods", toml::Value::Integer(50)),
        ],
    );
    let mut udp = None;
    crate::udp::with_retries("udp leg", || {
        let _rt = crate::udp::REALTIME
            .lock()
            .unwrap_or_else(|e| e.into_inner());
        let fake = fake_drive::spawn(FakeDriveConfig {
            scenario: scn.clone(),
            listen: "127.0.0.1:0".parse().unwrap(),
            counts_per_rev: 1 << 16,
            watchdog_periods: 50,
            max_periods: Some(2000),
            faults: FakeFaults::default(),
        })
        .map_err(|e| e.to_string())?;
        let log = drive_with(&tolerant, DriverSpec::Udp(fake.addr), 200);
        let report = fake.stop().map_err(|e| e.to_string())?;
        let log = log.map_err(|e| e.to_string())?;
        // A real-time run on a loaded machine may lose periods; that is udp.rs's
        // business, so such an attempt is repeated rather than judged here.
        let mean = mean_tau(&log, 150..200);
        let last = log
            .samples
            .get(199)
            .map_or(f64::NAN, |s| s[0].control.tau_nm);
        let sim_last = sim.samples[199][0].control.tau_nm;
        if !log.events.is_empty()
            || (mean / 0.005 - 1.0).abs() >= 0.25
            // NaN (no period 199) counts as a failed attempt too.
            || (last - sim_last).abs().is_nan()
            || (last - sim_last).abs() >= 0.1 * 0.005
        {
            return Err(format!(
                "events {:?}, τ̂ {mean}, τ̂(199) {last} vs sim {sim_last}, drive: {} periods, \
                 {} commands, {} watchdog periods",
                log.events, report.periods, report.commands_received, report.drive_watchdog_periods
            ));
        }
        let figures = format!("τ̂ {mean}, {} periods", log.periods);
        udp = Some(log);
        Ok(figures)
    });
    let udp = udp.expect("with_retries returns only after a success");
    for (name, log) in [
        ("sim", &sim),
        ("mock", &mock),
        ("replay", &replay),
        ("udp", &udp),
    ] {
        assert!(log.periods >= 200, "{name}");
        assert!(log.events.is_empty(), "{name}: {:?}", log.events);
        let mean = mean_tau(log, 150..200);
        // Each closes the loop on its own measurements: the estimate reaches the target.
        assert!((mean / 0.005 - 1.0).abs() < 0.25, "{name}: τ̂ {mean}");
        println!("{name}: τ̂ over 0.15–0.2 s = {:.3} mN·m", 1e3 * mean);
    }
    // On the sim, the udp drive and the replay, the same physics: the torques agree.
    let tau_at = |log: &svasim::hw::session::DriveLog, k: usize| log.samples[k][0].control.tau_nm;
    assert!((tau_at(&sim, 199) - tau_at(&replay, 199)).abs() < 1e-15);
    assert!((tau_at(&sim, 199) - tau_at(&udp, 199)).abs() < 0.1 * 0.005);
}

/// The replay report of joint `name` in a drive log.
fn replay_joint(
    log: &svasim::hw::session::DriveLog,
    name: &str,
) -> svasim::hw::report::ReplayJointReport {
    match &log.report.driver {
        Some(svasim::hw::report::DriverReport::Replay(r)) => r.sim_minus_log[name].clone(),
        other => panic!("not a replay report: {other:?}"),
    }
}

/// A run whose joint name needs quoting in CSV (quotes and a comma): `svasim run` and
/// `svasim drive` write the header quoted, the `csv` crate reads the names back, the rig-log
/// reader finds the joint and reads the numbers bit for bit, and `drive --driver replay:`
/// replays the drive log of the same arm.
#[test]
fn a_csv_with_quoted_column_names_is_read_back_by_the_rig_log_reader_and_replayed() {
    use crate::common::{at, read_json, svasim, write};
    use svasim::format::riglog::RigLog;
    let dir = scratch("replay-quoted");
    let joint = "output \"shaft\", 1";
    let urdf = std::fs::read_to_string(at("robots/sva_bench.urdf"))
        .unwrap()
        .replace(
            "name=\"output_shaft\"",
            "name=\"output &quot;shaft&quot;, 1\"",
        );
    let urdf = write(&dir, "bench.urdf", &urdf);
    let robot = toml::Value::String(urdf.display().to_string());
    let scn = std::fs::read_to_string(at("scenarios/thesis_step.toml"))
        .unwrap()
        .replace(
            "robot = \"../robots/sva_bench.urdf\"",
            &format!("robot = {robot}"),
        )
        .replace(
            "[joints.output_shaft",
            "[joints.\"output \\\"shaft\\\", 1\"",
        )
        .replace("duration_s = 1.0", "duration_s = 0.2")
        // (A rerun entity path cannot hold this name unescaped: CSV only.)
        .replace("rrd = true", "rrd = false");
    let scn = write(&dir, "quoted.toml", &scn);
    let out = dir.join("out");
    let (s, o) = (scn.to_str().unwrap(), out.to_str().unwrap());
    let (ok, _, stderr) = svasim(&["run", s, "--out", o]);
    assert!(ok, "{stderr}");
    let run_csv = out.join("thesis_step.csv");
    let text = std::fs::read_to_string(&run_csv).unwrap();
    assert!(
        text.starts_with(
            "t_s,\"output \"\"shaft\"\", 1.vin_v\",\"output \"\"shaft\"\", 1.omega1_rad_s\","
        ),
        "{}",
        text.lines().next().unwrap()
    );
    // The `csv` crate, independently: the names as the scenario spells them, and the numbers.
    let mut r = csv::Reader::from_path(&run_csv).unwrap();
    let names: Vec<String> = r.headers().unwrap().iter().map(str::to_owned).collect();
    assert_eq!(names[1], format!("{joint}.vin_v"));
    assert_eq!(names[5], format!("{joint}.theta1_rad"));
    let theta1: Vec<f64> = r
        .records()
        .map(|rec| rec.unwrap()[5].parse().unwrap())
        .collect();
    let rig = RigLog::read(&run_csv).unwrap();
    assert_eq!(rig.joints.len(), 1);
    assert_eq!(rig.joints[0].name, joint);
    assert_eq!(rig.times_s.len(), 201);
    assert_eq!(
        rig.joints[0]
            .theta1_rad
            .iter()
            .map(|v| v.to_bits())
            .collect::<Vec<_>>(),
        theta1.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
    );

    // The drive log of the same arm (gage included) replays on the same scenario.
    let (ok, _, stderr) = svasim(&["drive", s, "--driver", "sim", "--out", o]);
    assert!(ok, "{stderr}");
    let log = out.join("thesis_step.drive-sim.csv");
    let replay = format!("replay:{}", log.display());
    let (ok, stdout, stderr) = svasim(&["drive", s, "--driver", &replay, "--out", o]);
    assert!(ok, "{stdout}\n{stderr}");
    let summary = read_json(&out.join("thesis_step.drive-replay.summary.json"));
    let d = &summary["report"]["driver"]["sim_minus_log"][joint];
    assert!(
        d["theta1_rad"]["max_abs"].as_f64().unwrap() < 1e-12,
        "{summary}"
    );
}

/// `svasim drive --driver replay:` reads the rig log shipped in `tests/data/riglogs` (comments,
/// blank line, spaces, CRLF) and its calibration sheet: one period per logged interval.
#[test]
fn replay_reads_the_shipped_rig_log() {
    use crate::common::{read_json, svasim};
    let dir = scratch("replay-shipped");
    let o = dir.to_str().unwrap();
    let (ok, stdout, stderr) = svasim(&[
        "drive",
        "scenarios/thesis_damper_characterisation.toml",
        "--driver",
        "replay:tests/data/riglogs/bench_stair.csv",
        "--out",
        o,
    ]);
    assert!(ok, "{stdout}\n{stderr}");
    let summary = read_json(&dir.join("thesis_damper_characterisation.drive-replay.summary.json"));
    assert_eq!(summary["periods"], 1999, "{summary}");
    let driver = &summary["report"]["driver"];
    assert_eq!(driver["rows"], 2000, "{summary}");
    assert!(
        driver["calibration"]
            .as_str()
            .is_some_and(|c| c.ends_with("bench_stair.calibration.csv")),
        "{summary}"
    );
}
