//! The driver interface, the safety layer and the controllers on the simulated bench.

use crate::common::at;
use std::sync::{Arc, Mutex};
use svasim::control::JointControllers;
use svasim::hw::mock::{MockFaults, MockHardware, MockTrace};
use svasim::hw::safety::{SafetyConfig, SafetyLayer};
use svasim::hw::session::{self, DriveLog, DriveOptions};
use svasim::hw::{Driver, DriverError, DriverSpec, JointCommand, Lifecycle};
use svasim::scenario::{self, Scenario};

/// A shipped scenario with some keys replaced.
pub fn scenario_with(rel: &str, keys: &[(&str, toml::Value)]) -> Scenario {
    let path = at(rel);
    let mut table = scenario::read_table(&path).unwrap();
    for (k, v) in keys {
        scenario::set_key(&path, &mut table, k, v.clone()).unwrap();
    }
    scenario::resolve_table(&path, table).unwrap()
}

fn opts(spec: DriverSpec) -> DriveOptions {
    DriveOptions {
        spec,
        bind: None,
        calibration: None,
        interrupt: None,
    }
}

/// The scenario's controllers against `spec`, through its safety layer.
pub fn drive_with(scn: &Scenario, spec: DriverSpec, periods: usize) -> Result<DriveLog, String> {
    let mut d = session::build_driver(scn, &opts(spec)).map_err(|e| e.to_string())?;
    let mut law = JointControllers::new(&session::controller_specs(scn));
    session::run(&mut d, &mut law, periods).map_err(|e| e.to_string())
}

fn mock(faults: MockFaults) -> (Driver, Arc<Mutex<MockTrace>>) {
    let (hw, trace) = MockHardware::new(vec!["j".into()], 1e-3, 1.0, faults);
    (Driver::new(Box::new(hw)), trace)
}

#[test]
fn write_before_activate_is_an_error() {
    let (mut d, trace) = mock(MockFaults::default());
    let cmd = [JointCommand::Voltage(1.0)];
    let e = d.write(&cmd).unwrap_err();
    assert!(
        matches!(
            e,
            DriverError::Lifecycle {
                call: "write",
                state: Lifecycle::Unconfigured,
                ..
            }
        ),
        "{e}"
    );
    assert!(d.read().is_err(), "read before configure");
    d.configure().unwrap();
    assert!(d.read().is_ok(), "a configured drive reports its encoders");
    let e = d.write(&cmd).unwrap_err();
    assert!(
        e.to_string()
            .contains("write is not allowed while Inactive"),
        "{e}"
    );
    {
        let mut s = d.activate().unwrap();
        s.write(&cmd).unwrap();
        assert!(s.write(&[]).is_err(), "wrong joint count");
        s.deactivate().unwrap();
    }
    assert_eq!(d.state(), Lifecycle::Inactive);
    assert!(d.write(&cmd).is_err(), "write after deactivate");
    let t = trace.lock().unwrap();
    assert_eq!(t.lifecycle, ["configure", "activate", "deactivate"]);
    // Only the one accepted command and the safe state of deactivation reached the hardware.
    assert_eq!(
        t.commands,
        vec![vec![JointCommand::Voltage(1.0)], vec![JointCommand::SAFE]]
    );
}

fn safe_last(trace: &Arc<Mutex<MockTrace>>) {
    let t = trace.lock().unwrap();
    assert_eq!(t.lifecycle.last(), Some(&"deactivate"), "{:?}", t.lifecycle);
    assert_eq!(t.commands.last(), Some(&vec![JointCommand::SAFE]));
}

#[test]
fn deactivate_runs_on_every_exit_path() {
    let scn = scenario_with("scenarios/bench_torque_step.toml", &[]);
    let specs = session::controller_specs(&scn);
    let run = |faults: MockFaults| {
        let (hw, trace) = MockHardware::new(vec!["output_shaft".into()], scn.dt_s, 1.0, faults);
        let layer = SafetyLayer::new(Box::new(hw), session::safety_config(&scn), None);
        let mut d = Driver::new(Box::new(layer));
        let result = session::run(&mut d, &mut JointControllers::new(&specs), 50);
        (result, trace)
    };
    // A normal end.
    let (r, trace) = run(MockFaults::default());
    assert_eq!(r.unwrap().periods, 50);
    safe_last(&trace);
    // A read error mid-run: the error comes back, and the motors were shorted first.
    let (r, trace) = run(MockFaults {
        fail_read_at: Some(20),
        ..Default::default()
    });
    let e = r.unwrap_err().to_string();
    assert!(e.contains("injected read failure in period 20"), "{e}");
    safe_last(&trace);
    // A write error mid-run.
    let (r, trace) = run(MockFaults {
        fail_write_at: Some(30),
        ..Default::default()
    });
    assert!(r
        .unwrap_err()
        .to_string()
        .contains("injected write failure"));
    safe_last(&trace);
    // A panic mid-run (a controller bug): the session's destructor still deactivates.
    let (hw, trace) = MockHardware::new(vec!["j".into()], 1e-3, 1.0, MockFaults::default());
    let mut d = Driver::new(Box::new(hw));
    d.configure().unwrap();
    let caught = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let mut s = d.activate().unwrap();
        s.write(&[JointCommand::Voltage(3.0)]).unwrap();
        panic!("controller bug");
    }));
    assert!(caught.is_err());
    safe_last(&trace);
}

#[test]
fn watchdog_trips_when_measurements_stop_and_latches() {
    let scn = scenario_with("scenarios/thesis_step.toml", &[]);
    let (hw, trace) = MockHardware::new(
        vec!["output_shaft".into()],
        scn.dt_s,
        1.0,
        MockFaults {
            silent_from: Some(40),
            ..Default::default()
        },
    );
    let layer = SafetyLayer::new(Box::new(hw), session::safety_config(&scn), None);
    let mut d = Driver::new(Box::new(layer));
    let log = session::run(
        &mut d,
        &mut JointControllers::new(&session::controller_specs(&scn)),
        100,
    )
    .unwrap();
    // The scenario's open-loop 10 V until the drive goes silent, then 0 V in that period.
    let written: Vec<f64> = log.samples.iter().map(|s| s[0].written.value()).collect();
    assert!(
        written[..40].iter().all(|&v| v == 10.0),
        "{:?}",
        &written[..41]
    );
    assert!(written[40..].iter().all(|&v| v == 0.0));
    assert_eq!(log.events.len(), 1, "{:?}", log.events);
    let e = &log.events[0];
    assert_eq!(
        (e.kind.as_str(), e.period, e.safe_state),
        ("watchdog", 40, true)
    );
    assert!(e.reason.contains("no fresh measurement"), "{}", e.reason);
    assert_eq!(trace.lock().unwrap().commands[40], vec![JointCommand::SAFE]);
}

#[test]
fn limits_trip_on_speed_and_torque_and_clamp_the_voltage() {
    // Open loop 10 V on the bench: ω2 reaches ~1.5 rad/s; a 1 rad/s limit must trip.
    let scn = scenario_with(
        "scenarios/thesis_step.toml",
        &[("joints.output_shaft.limits.max_speed_rad_s", 1.0.into())],
    );
    let log = drive_with(&scn, DriverSpec::Sim, 1000).unwrap();
    let e = log
        .events
        .iter()
        .find(|e| e.kind == "limit")
        .expect("a limit event");
    assert!(e.reason.contains("speed") && e.safe_state, "{e:?}");
    let k = e.period as usize;
    // The check is on the estimated speed, which lags the true one while accelerating.
    let true_speed = log.samples[k][0].truth.unwrap().omega2_rad_s;
    assert!(true_speed > 1.0 && true_speed < 1.3, "{true_speed}");
    assert!(log.samples[k - 1][0].written == JointCommand::Voltage(10.0));
    assert!(log.samples[k..]
        .iter()
        .all(|s| s[0].written == JointCommand::SAFE));
    println!("speed limit 1 rad/s tripped at t = {:.4} s (period {k}), true speed then {true_speed:.3} rad/s", e.t_s);

    let scn = scenario_with(
        "scenarios/thesis_step.toml",
        &[("joints.output_shaft.limits.max_torque_nm", 0.005.into())],
    );
    let log = drive_with(&scn, DriverSpec::Sim, 1000).unwrap();
    let e = log
        .events
        .iter()
        .find(|e| e.kind == "limit")
        .expect("a torque limit event");
    assert!(e.reason.contains("estimated damper torque"), "{e:?}");

    // A command above the voltage limit is clamped (logged once), not a fault.
    let scn = scenario_with(
        "scenarios/thesis_step.toml",
        &[("joints.output_shaft.limits.max_voltage_v", 6.0.into())],
    );
    let log = drive_with(&scn, DriverSpec::Sim, 200).unwrap();
    assert_eq!(log.events.len(), 1, "{:?}", log.events);
    assert_eq!(
        (log.events[0].kind.as_str(), log.events[0].safe_state),
        ("clamp", false)
    );
    assert!(log
        .samples
        .iter()
        .all(|s| s[0].written == JointCommand::Voltage(6.0)));
    assert!(log
        .samples
        .iter()
        .all(|s| s[0].command == JointCommand::Voltage(10.0)));
}

#[test]
fn safety_layer_wraps_any_hardware_and_ctrl_c_stops_the_loop() {
    let scn = scenario_with("scenarios/thesis_step.toml", &[]);
    let flag = Arc::new(std::sync::atomic::AtomicBool::new(false));
    let (hw, trace) = MockHardware::new(
        vec!["output_shaft".into()],
        scn.dt_s,
        1.0,
        MockFaults::default(),
    );
    let cfg = SafetyConfig {
        joints: vec![Default::default()],
        watchdog_missed_periods: 3,
        estimator_bandwidth_hz: 30.0,
    };
    let layer = SafetyLayer::new(Box::new(hw), cfg, Some(flag.clone()));
    let mut d = Driver::new(Box::new(layer));
    d.configure().unwrap();
    let mut law = JointControllers::new(&session::controller_specs(&scn));
    let mut s = d.activate().unwrap();
    for k in 0..10 {
        if k == 6 {
            flag.store(true, std::sync::atomic::Ordering::SeqCst); // what the SIGINT handler does
        }
        let m = s.read().unwrap();
        let c = law.update(&m);
        s.write(&c).unwrap();
        if s.hardware().stop_requested() {
            break;
        }
    }
    let events = s.hardware().safety_events();
    s.deactivate().unwrap();
    assert_eq!(events.len(), 1);
    assert_eq!(
        (events[0].kind.as_str(), events[0].period),
        ("interrupt", 6)
    );
    let t = trace.lock().unwrap();
    assert_eq!(
        t.commands.len(),
        7 + 1,
        "6 driven periods, the safe one, deactivation"
    );
    assert_eq!(t.commands[6], vec![JointCommand::SAFE]);
}

#[test]
fn damper_torque_loop_tracks_a_step_on_the_simulated_bench() {
    let scn = scenario_with("scenarios/bench_torque_step.toml", &[]);
    let log = drive_with(&scn, DriverSpec::Sim, scn.n_steps()).unwrap();
    assert!(log.events.is_empty(), "{:?}", log.events);
    let t: Vec<f64> = log.times_s.clone();
    let tau: Vec<f64> = log
        .samples
        .iter()
        .map(|s| s[0].truth.unwrap().tau_nm)
        .collect();
    let m = session::step_metrics(&t, &tau, 0.1, 0.0, 0.005);
    // Independent of the summary code: the true torque's own numbers.
    let peak = tau.iter().cloned().fold(f64::MIN, f64::max);
    assert!((m.overshoot_percent - 100.0 * (peak / 0.005 - 1.0)).abs() < 1e-9);
    assert!(m.rise_time_s > 0.005 && m.rise_time_s < 0.06, "{m:?}");
    assert!(m.overshoot_percent < 10.0, "{m:?}");
    assert!(m.steady_error.abs() < 0.02 * 0.005, "{m:?}");
    // The estimate against the true damper torque, once the step has settled (from 0.3 s):
    // within 2 % with the scenario's 16-bit encoders.
    let settled = |log: &DriveLog| {
        log.times_s
            .iter()
            .zip(&log.samples)
            .filter(|(t, _)| **t >= 0.3)
            .map(|(_, s)| (s[0].control.tau_nm - s[0].truth.unwrap().tau_nm).abs())
            .fold(0.0, f64::max)
    };
    let est = settled(&log);
    assert!(est < 0.02 * 0.005, "estimate error {est} N·m");
    let (max_all, rms_all) = session::estimate_error(&log, 0, 0.0).unwrap();
    // Exact encoders: only the differentiators' lag remains.
    let exact = scenario_with(
        "scenarios/bench_torque_step.toml",
        &[(
            "drive.encoder_counts_per_rev",
            toml::Value::Integer(1 << 30),
        )],
    );
    let log_exact = drive_with(&exact, DriverSpec::Sim, exact.n_steps()).unwrap();
    let est_exact = settled(&log_exact);
    assert!(est_exact < 0.002 * 0.005, "{est_exact}");
    println!(
        "torque step 5 mN·m on the bench: rise {:.1} ms, overshoot {:.2} %, steady error {:.3} %; \
         |τ̂ − τ| after 0.3 s: {:.2} % (16-bit encoders), {:.3} % (exact); over the whole run max {:.2e} N·m \
         ({:.0} % of the step, the differentiators' lag at the step), RMS {:.2e} N·m",
        1e3 * m.rise_time_s,
        m.overshoot_percent,
        100.0 * m.steady_error / 0.005,
        100.0 * est / 0.005,
        100.0 * est_exact / 0.005,
        max_all,
        100.0 * max_all / 0.005,
        rms_all
    );
}

#[test]
fn impedance_control_renders_the_virtual_spring() {
    // θ_ref = 0, K = 0.02 N·m/rad, and a 4 mN·m torque pushing the joint: at rest the
    // damper must hold −4 mN·m, so θ2 = τ_ext/K = 0.2 rad (the load damper B2 carries
    // nothing once the joint stops).
    let k = 0.02;
    let tau_ext = 0.004;
    let mut keys = vec![
        ("joints.output_shaft.controller.type", "impedance".into()),
        (
            "joints.output_shaft.controller.stiffness_nm_per_rad",
            k.into(),
        ),
        (
            "joints.output_shaft.controller.damping_nms_per_rad",
            0.004.into(),
        ),
        (
            "joints.output_shaft.backdrive.torque_nm.type",
            "constant".into(),
        ),
        (
            "joints.output_shaft.backdrive.torque_nm.value",
            tau_ext.into(),
        ),
        ("duration_s", 3.0.into()),
    ];
    let path = at("scenarios/bench_torque_step.toml");
    let mut table = scenario::read_table(&path).unwrap();
    // The torque target of the shipped scenario becomes a position target.
    let ctl = table["joints"]["output_shaft"]["controller"]
        .as_table_mut()
        .unwrap();
    ctl.remove("target_nm");
    keys.push((
        "joints.output_shaft.controller.target_rad.type",
        "constant".into(),
    ));
    keys.push((
        "joints.output_shaft.controller.target_rad.value",
        0.0.into(),
    ));
    for (key, v) in keys {
        scenario::set_key(&path, &mut table, key, v).unwrap();
    }
    let scn = scenario::resolve_table(&path, table).unwrap();
    let log = drive_with(&scn, DriverSpec::Sim, scn.n_steps()).unwrap();
    assert!(log.events.is_empty(), "{:?}", log.events);
    let last = log.samples.last().unwrap()[0].truth.unwrap();
    let stiffness = tau_ext / last.theta2_rad;
    assert!(
        (stiffness / k - 1.0).abs() < 0.02,
        "rendered {stiffness} N·m/rad, θ2 = {}",
        last.theta2_rad
    );
    assert!(
        (last.tau_nm + tau_ext).abs() < 0.02 * tau_ext,
        "{}",
        last.tau_nm
    );
    println!(
        "impedance K = {k} N·m/rad under {tau_ext} N·m: θ2 = {:.4} rad, rendered {stiffness:.5} N·m/rad ({:+.2} %)",
        last.theta2_rad,
        100.0 * (stiffness / k - 1.0)
    );
}

#[test]
fn drive_cli_writes_the_recording_and_refuses_bad_drivers_in_one_line() {
    use crate::common::{scratch, svasim};
    let out = scratch("drive-cli");
    let o = out.to_str().unwrap();
    let (ok, stdout, stderr) = svasim(&[
        "drive",
        "scenarios/bench_torque_step.toml",
        "--driver",
        "sim",
        "--out",
        o,
    ]);
    assert!(ok, "{stderr}");
    assert!(
        stdout.contains("torque step") && stdout.contains("rise"),
        "{stdout}"
    );
    let csv = std::fs::read_to_string(out.join("bench_torque_step.drive-sim.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    for col in [
        "t_s",
        "output_shaft.vin_v",
        "output_shaft.theta1_rad",
        "output_shaft.tau_ref_nm",
        "output_shaft.true_tau_nm",
    ] {
        assert!(
            header.split(',').any(|c| c == col),
            "{col} missing in {header}"
        );
    }
    assert_eq!(csv.lines().count(), 1 + 1000);
    let summary: serde_json::Value =
        crate::common::read_json(&out.join("bench_torque_step.drive-sim.summary.json"));
    assert_eq!(summary["complete"], true);
    assert!(
        summary["joints"]["output_shaft"]["torque_step"]["rise_time_s"]
            .as_f64()
            .unwrap()
            > 0.0
    );
    // Streamed as the session runs, the recording holds what the CSV holds.
    assert_eq!(
        crate::common::assert_recording_holds_csv(
            &out.join("bench_torque_step.drive-sim.rrd"),
            &out.join("bench_torque_step.drive-sim.csv"),
            ""
        ),
        1000
    );

    for (driver, needle) in [
        ("bogus", "unknown driver 'bogus'"),
        ("replay:/no/such/log.csv", "/no/such/log.csv"),
        ("udp://not-a-host", "not HOST:PORT"),
    ] {
        let bad = scratch("drive-cli-bad");
        let (ok, _, stderr) = svasim(&[
            "drive",
            "scenarios/bench_torque_step.toml",
            "--driver",
            driver,
            "--out",
            bad.to_str().unwrap(),
        ]);
        assert!(!ok, "{driver}");
        assert_eq!(stderr.lines().count(), 1, "{stderr}");
        assert!(
            stderr.starts_with("error: ") && stderr.contains(needle),
            "{driver}: {stderr}"
        );
        assert!(
            std::fs::read_dir(&bad).unwrap().next().is_none(),
            "{driver} left output"
        );
    }
}

#[test]
fn drive_refuses_a_scenario_whose_patient_and_controller_it_would_drop() {
    // `drive` runs the joints' own controllers only: with the patient, the cuffs and the
    // robot [controller] dropped, the arm would run open loop at 0 V with no verdict.
    let dir = crate::common::scratch("drive-refuses-patient");
    let out = dir.join("out");
    let (ok, stdout, stderr) = crate::common::svasim(&[
        "drive",
        "scenarios/spasm_elbow.toml",
        "--driver",
        "sim",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!ok, "drive accepted it: {stdout}");
    assert_eq!(
        stderr.trim_end().lines().count(),
        1,
        "not one line: {stderr}"
    );
    assert!(
        stderr.contains("scenarios/spasm_elbow.toml: [patient], [[cuffs]], [controller]: ")
            && stderr.contains("use svasim run"),
        "{stderr}"
    );
    let written = std::fs::read_dir(&out).map_or(0, |d| d.count());
    assert_eq!(written, 0, "files written in {}", out.display());
    // The library entry point refuses it too, before any hardware is built.
    let scn = scenario::load(&at("scenarios/spasm_elbow.toml")).unwrap();
    let e = session::refuse_dropped_sections(&scn).unwrap_err();
    assert!(matches!(e, DriverError::Scenario(_)), "{e}");
    // A scenario without them still drives.
    let bench = scenario::load(&at("scenarios/bench_torque_step.toml")).unwrap();
    assert!(session::refuse_dropped_sections(&bench).is_ok());
}
