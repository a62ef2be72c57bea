//! `[[faults]]`: each kind does what it says, checked against the rotor's own equations on
//! the bench rig; a fault fires at its time and not before; the protective stop (the
//! drivers' safety-layer checks in the run loop) trips on the limit the measurements cross,
//! its delay in the summary is trip time − fault time, and it holds against a runaway; the
//! drive path's simulated arm does the same behind the drivers' layer; bad input is a
//! one-line error naming file and key.

use crate::common::{at, read_typed, root, scratch, svasim, write};
use svasim::analysis::outcome::{simulate, RunOutcome};
use svasim::control::JointControllers;
use svasim::hw::session::{self, DriveOptions};
use svasim::hw::DriverSpec;
use svasim::report::schema::{CompareReport, RunSummary};
use svasim::scenario::{self, Scenario};
use svasim::signal::estimator::DamperTorqueEstimator;
use svasim::sim::monitor::{Event, EventLevel};
use svasim::sim::runner::{Frame, Logging, RunLog, Sink, SinkError};

/// A run's log with its events.
struct Capture {
    log: RunLog,
    events: Vec<Event>,
}

impl Sink for Capture {
    fn frame(&mut self, frame: &Frame) -> Result<(), SinkError> {
        self.log.frame(frame)
    }
    fn event(&mut self, event: &Event) -> Result<(), SinkError> {
        self.events.push(event.clone());
        Ok(())
    }
}

fn run(scn: &Scenario) -> (Capture, RunOutcome) {
    let mut c = Capture {
        log: RunLog::for_scenario(scn),
        events: Vec::new(),
    };
    let o = simulate(scn, Logging::Every(1), &mut c, None).unwrap();
    (c, o)
}

/// The thesis bench rig (one SVA joint, B1H/B2H, frictionless drive, 12 V supply) for 0.3 s
/// with `actuator` (`sva` or `stiff`), `rest` appended (a command or a controller, faults).
fn bench(dir: &std::path::Path, name: &str, actuator: &str, rest: &str) -> std::path::PathBuf {
    let text = format!(
        r#"name = "{name}"
robot = "{root}/robots/sva_bench.urdf"
duration_s = 0.3

[joints.output_shaft]
damping_preset = "B2H"

[joints.output_shaft.actuator]
type = "{actuator}"
sva = {{ b1_preset = "B1H" }}
friction = {{ coulomb_nm = 0.0, static_nm = 0.0, viscous_nms_per_rad = 0.0 }}

[joints.output_shaft.actuator.drive]
supply_voltage_v = 12.0

{rest}
"#,
        root = root().display()
    );
    write(dir, &format!("{name}.toml"), &text)
}

const SIX_VOLTS: &str = r#"[joints.output_shaft.command.vin_v]
type = "constant"
value = 6.0
"#;

fn fault(kind: &str, extra: &str) -> String {
    format!("[[faults]]\nkind = \"{kind}\"\njoint = \"output_shaft\"\nt_s = 0.1\n{extra}\n")
}

/// The rows of joint 0: (t, sample).
fn rows(c: &Capture) -> Vec<(f64, svasim::sim::runner::JointSample)> {
    c.log
        .times_s
        .iter()
        .zip(&c.log.samples)
        .map(|(&t, s)| (t, s[0]))
        .collect()
}

const T_FAULT: f64 = 0.1;
/// Rows strictly before the fault's control period ends.
fn before(t: f64) -> bool {
    t < T_FAULT - 1e-9
}

#[test]
fn runaway_drives_the_supply_limit_from_its_time_on_and_not_before() {
    let dir = scratch("fault-runaway-bench");
    for (direction, v) in [(1, 12.0), (-1, -12.0)] {
        let rest = format!(
            "{SIX_VOLTS}{}",
            fault("runaway", &format!("direction = {direction}"))
        );
        let scn = scenario::load(&bench(&dir, "runaway", "sva", &rest)).unwrap();
        let (c, o) = run(&scn);
        let p = o.protection.as_ref().unwrap();
        assert_eq!(p.fired_t_s, vec![Some(T_FAULT)]);
        for (t, s) in rows(&c) {
            if before(t) {
                assert_eq!(s.vin_v, 6.0, "t = {t}: the command before the fault");
            } else {
                assert_eq!(s.vin_v, v, "t = {t}: the supply limit after the fault");
            }
        }
        // The motor answers at once: the current jumps with the voltage (L = 0), from
        // (6 − gk·ω1)/R to (±12 − gk·ω1)/R.
        let d = *scn.joints[0].actuator.drive().unwrap();
        let r = rows(&c);
        let k = r.iter().position(|(t, _)| !before(*t)).unwrap();
        let after = r[k + 1].1;
        assert!(
            (after.current_a - (v - d.gk() * after.omega1_rad_s) / d.resistance_ohm).abs() < 1e-12
        );
        let e = &c.events[0];
        assert_eq!((e.level, e.source), (EventLevel::Warning, "faults"));
        assert!((e.t_s - T_FAULT).abs() < 1e-12, "{e:?}");
        assert!(e.text.contains("runaway"), "{}", e.text);
    }
}

/// `(ω1[k+1] − ω1[k])/dt` beside the rotor equation's right-hand side at the interval's
/// midpoint, `rhs(sample)/Jd`, over every interval after the fault's: the largest mismatch
/// relative to the largest |ω1'|.
fn rotor_equation_error(
    c: &Capture,
    jd: f64,
    rhs: impl Fn(&svasim::sim::runner::JointSample) -> f64,
) -> f64 {
    let r = rows(c);
    let (mut worst, mut scale) = (0.0f64, 0.0f64);
    for w in r.windows(2) {
        let ((t0, a), (t1, b)) = (w[0], w[1]);
        // From the first interval wholly under the fault (the row at the fault's instant
        // still carries the old current).
        if t0 < T_FAULT + 1e-9 {
            continue;
        }
        let lhs = (b.omega1_rad_s - a.omega1_rad_s) / (t1 - t0);
        let mid = 0.5 * (rhs(&a) + rhs(&b)) / jd;
        worst = worst.max((lhs - mid).abs());
        scale = scale.max(lhs.abs());
    }
    assert!(scale > 0.0, "the rotor decelerates");
    worst / scale
}

#[test]
fn power_loss_open_leaves_no_current_and_shorted_brakes_by_back_emf() {
    let dir = scratch("fault-power-loss");
    let mut decel = Vec::new();
    // A shorting brake (the protective stop on one joint) is the shorted power loss's 0 V.
    for (name, kind, terminals) in [
        ("open", "power_loss", "terminals = \"open\""),
        ("shorted", "power_loss", "terminals = \"shorted\""),
        ("brake_shorted", "brake", "brake = \"shorted\""),
    ] {
        let rest = format!("{SIX_VOLTS}{}", fault(kind, terminals));
        let terminals = if name == "open" { "open" } else { "shorted" };
        let scn = scenario::load(&bench(&dir, name, "sva", &rest)).unwrap();
        let d = *scn.joints[0].actuator.drive().unwrap();
        let (c, o) = run(&scn);
        assert_eq!(o.protection.unwrap().fired_t_s, vec![Some(T_FAULT)]);
        let r = rows(&c);
        for (t, s) in &r {
            if before(*t) {
                assert!(
                    *t == 0.0 || s.current_a > 0.0,
                    "t = {t}: the motor is driven before"
                );
                continue;
            }
            assert_eq!(s.vin_v, 0.0, "t = {t}");
            if *t < T_FAULT + 1e-9 {
                // The state at the fault's instant was reached under the old command.
                continue;
            }
            if terminals == "open" {
                assert_eq!(s.current_a, 0.0, "t = {t}: open terminals carry no current");
            } else {
                // 0 V: the current is the back-EMF's, −g·KT·ω1/R (L = 0).
                let i = -d.gk() * s.omega1_rad_s / d.resistance_ohm;
                assert!(
                    (s.current_a - i).abs() <= 1e-12 * i.abs().max(1e-9),
                    "t = {t}"
                );
                assert!(s.current_a < 0.0, "t = {t}: the motor brakes");
            }
        }
        // The rotor equation Jd·ω1' = e·g·KT·i − τ (no drive friction): with open
        // terminals the damper alone slows the rotor; shorted, the back-EMF too.
        let err = rotor_equation_error(&c, d.jd_kgm2(), |s| d.gk() * s.current_a - s.tau_nm);
        assert!(err < 1e-3, "{terminals}: rotor equation off by {err:.2e}");
        let k = r.iter().position(|(t, _)| !before(*t)).unwrap();
        decel.push(r[k].1.omega1_rad_s - r[k + 50].1.omega1_rad_s);
    }
    assert!(
        decel[1] > 2.0 * decel[0],
        "the back-EMF brakes the shorted motor harder: {decel:?}"
    );
    assert_eq!(
        decel[1], decel[2],
        "a shorting brake is 0 V, as a shorted power loss"
    );
}

#[test]
fn a_mechanical_brake_locks_the_gearbox_output() {
    let dir = scratch("fault-brake");
    let rest = format!("{SIX_VOLTS}{}", fault("brake", "brake = \"mechanical\""));
    // SVA: ω1 = 0 from the next period, θ1 held; the joint feels the damper alone,
    // τ = −B1·ω2.
    let scn = scenario::load(&bench(&dir, "brake_sva", "sva", &rest)).unwrap();
    let b1 = match scn.joints[0].actuator {
        svasim::actuator::ActuatorModel::Sva(p) => p.b1_nms_per_rad,
        _ => unreachable!(),
    };
    let (c, _) = run(&scn);
    let r = rows(&c);
    let k = r.iter().position(|(t, _)| !before(*t)).unwrap();
    assert!(
        r[k].1.omega1_rad_s > 1.0,
        "the rotor turned before the brake"
    );
    let theta1 = r[k + 1].1.theta1_rad;
    let mut moving = false;
    for (t, s) in &r[k + 1..] {
        assert_eq!(s.omega1_rad_s, 0.0, "t = {t}");
        assert!((s.theta1_rad - theta1).abs() < 1e-12, "t = {t}: θ1 held");
        assert!(
            (s.tau_nm + b1 * s.omega2_rad_s).abs() <= 1e-12 * s.tau_nm.abs().max(1e-12),
            "t = {t}: τ = {} vs −B1·ω2 = {}",
            s.tau_nm,
            -b1 * s.omega2_rad_s
        );
        moving |= s.omega2_rad_s.abs() > 1e-3;
    }
    assert!(moving, "the load still turns behind the damper");
    // Stiff: the gearbox output is the joint, so the joint stops.
    let scn = scenario::load(&bench(&dir, "brake_stiff", "stiff", &rest)).unwrap();
    let (c, _) = run(&scn);
    let r = rows(&c);
    let k = r.iter().position(|(t, _)| !before(*t)).unwrap();
    let w0 = r[k].1.omega2_rad_s;
    assert!(w0 > 1.0, "the joint turned before the brake: {w0}");
    for (t, s) in &r[k + 1..] {
        assert!(
            s.omega2_rad_s.abs() < 1e-4 * w0,
            "t = {t}: ω2 = {} under the brake",
            s.omega2_rad_s
        );
    }
}

/// The bench under the robot's impedance controller holding 0.5 rad.
const IMPEDANCE: &str = r#"[controller]
type = "impedance"
[controller.joints.output_shaft]
stiffness_nm_per_rad = 0.05
damping_nms_per_rad = 0.002
reference_rad = { type = "constant", value = 0.5 }
"#;

#[test]
fn a_gain_fault_multiplies_the_controllers_torque() {
    let dir = scratch("fault-gain");
    let rest = format!("{IMPEDANCE}{}", fault("gain", "factor = 2.5"));
    let scn = scenario::load(&bench(&dir, "gain", "sva", &rest)).unwrap();
    let d = *scn.joints[0].actuator.drive().unwrap();
    let (c, _) = run(&scn);
    let r = rows(&c);
    // The voltage held over period k was computed at its start from the state at row k − 1:
    // V = R·f·τ_d/(g·KT) + g·KT·ω1 (the rotor's steady state, lossless), τ_d = K·(0.5 − θ2)
    // − D·ω2, with f = 2.5 from the control period that starts at the fault's time on.
    let mut checked = [0, 0];
    for w in r.windows(2) {
        let ((t0, a), (_, b)) = (w[0], w[1]);
        let f = if before(t0) { 1.0 } else { 2.5 };
        let tau = 0.05 * (0.5 - a.theta2_rad) - 0.002 * a.omega2_rad_s;
        let v = d.resistance_ohm * f * tau / d.gk() + d.gk() * a.omega1_rad_s;
        assert!(
            (b.vin_cmd_v - v).abs() < 1e-9 * v.abs().max(1.0),
            "t = {t0}: V = {} vs {v} (factor {f})",
            b.vin_cmd_v
        );
        checked[(f != 1.0) as usize] += 1;
    }
    assert!(checked[0] > 50 && checked[1] > 50, "{checked:?}");
}

/// The bench under a stiffer impedance controller holding 0.5 rad, with a 0.5 rad/s speed
/// limit, and an encoder loss at `t_s`.
fn encoder_bench(dir: &std::path::Path, name: &str, t_s: f64) -> Scenario {
    let rest = format!(
        r#"[controller]
type = "impedance"
[controller.joints.output_shaft]
stiffness_nm_per_rad = 0.5
damping_nms_per_rad = 0.0
reference_rad = {{ type = "constant", value = 0.5 }}

[joints.output_shaft.limits]
max_speed_rad_s = 0.5

[[faults]]
kind = "encoder_loss"
joint = "output_shaft"
t_s = {t_s}
"#
    );
    scenario::load(&bench(dir, name, "sva", &rest)).unwrap()
}

#[test]
fn an_encoder_loss_freezes_what_the_controller_and_the_stop_see_and_nothing_catches_it() {
    let dir = scratch("fault-encoder");
    // Lost from the start: the controller reads θ2 = 0 and zero speeds for ever, so it
    // holds one voltage while the joint turns past the speed limit, unseen.
    let scn = encoder_bench(&dir, "encoder_lost", 0.0);
    let (c, o) = run(&scn);
    let r = rows(&c);
    let v = r[1].1.vin_cmd_v;
    assert!(v > 1.0, "the controller pushes toward 0.5 rad: {v} V");
    for (t, s) in &r[1..] {
        assert_eq!(
            s.vin_cmd_v, v,
            "t = {t}: the controller sees frozen encoders"
        );
    }
    let fastest = r
        .iter()
        .map(|(_, s)| s.omega2_rad_s.abs())
        .fold(0.0, f64::max);
    assert!(
        fastest > 0.5,
        "the joint crossed the speed limit: {fastest} rad/s"
    );
    let p = o.protection.unwrap();
    assert!(p.layer_active && p.checks > 250);
    assert_eq!(
        p.trip, None,
        "a frozen encoder reads zero speed: the speed check cannot see the motion"
    );
    // The same arm with its encoders working until 0.25 s: the stop sees the speed.
    let scn = encoder_bench(&dir, "encoder_late", 0.25);
    let (_, o) = run(&scn);
    let trip = o
        .protection
        .unwrap()
        .trip
        .expect("a measured speed trips the stop");
    assert_eq!(trip.violation.check, "speed");
    assert!(trip.t_s < 0.25, "{}", trip.t_s);
    assert_eq!(
        trip.after_fault, None,
        "it tripped before the encoder was lost"
    );
}

/// The layer's estimators run over the logged encoder angles (one row per control period,
/// as the layer reads them): the first period at which a joint's estimate crosses its limit.
fn first_crossing(scn: &Scenario, c: &Capture) -> Option<(f64, usize, &'static str)> {
    let bw = scn.drive.estimator_bandwidth_hz;
    let mut est: Vec<_> = scn
        .joints
        .iter()
        .map(|j| DamperTorqueEstimator::new(j.limits.b1_nms_per_rad.unwrap_or(0.0), bw))
        .collect();
    let mut prev = None;
    for (t, s) in c.log.times_s.iter().zip(&c.log.samples) {
        let dt = prev.map_or(0.0, |p| t - p);
        prev = Some(*t);
        let mut hit = None;
        for (j, js) in scn.joints.iter().enumerate() {
            let e = est[j].update(s[j].theta1_rad, s[j].theta2_rad, dt);
            let l = js.limits;
            if l.max_speed_rad_s.is_some_and(|m| e.omega2_rad_s.abs() > m) && hit.is_none() {
                hit = Some((*t, j, "speed"));
            }
            if l.max_torque_nm.is_some_and(|m| e.tau_nm.abs() > m) && hit.is_none() {
                hit = Some((*t, j, "damper_torque"));
            }
        }
        if hit.is_some() {
            return hit;
        }
    }
    None
}

#[test]
fn the_protective_stop_trips_when_the_limits_are_crossed_and_holds_against_the_runaway() {
    let scn = scenario::load(&at("scenarios/exo4_runaway.toml")).unwrap();
    let (c, o) = run(&scn);
    let p = o.protection.clone().unwrap();
    let fired = p.fired_t_s[0].unwrap();
    assert!((fired - 0.4).abs() < 1e-12);
    let trip = p.trip.clone().expect("the protective stop trips");
    // The delay is trip time − fault time, and the trip is where the estimates first cross
    // the limits (the same estimators over the logged angles).
    assert_eq!(trip.delay_s, Some(trip.t_s - fired));
    assert!(trip.delay_s.unwrap() > 0.0 && trip.delay_s.unwrap() < 0.05);
    let (t, j, check) = first_crossing(&scn, &c).unwrap();
    assert!((t - trip.t_s).abs() < 1e-12, "{t} vs {}", trip.t_s);
    assert_eq!((j, check), (trip.violation.joint, trip.violation.check));
    assert!(trip.violation.value.abs() > trip.violation.limit);
    let elbow = scn.joints.iter().position(|j| j.name == "elbow").unwrap();
    for (t, s) in c.log.times_s.iter().zip(&c.log.samples) {
        let v = s[elbow].vin_v;
        if *t < fired - 1e-9 {
            assert!(v.abs() < 48.0, "t = {t}: no runaway before the fault");
        } else if *t < trip.t_s - 1e-9 {
            assert_eq!(v, 48.0, "t = {t}: the runaway until the stop");
        } else if *t > trip.t_s + 1e-9 {
            // The stop shorts every motor, the runaway one included.
            assert!(s.iter().all(|j| j.vin_v == 0.0), "t = {t}: shorted");
        }
    }
    let levels: Vec<_> = c.events.iter().map(|e| (e.source, e.level)).collect();
    assert!(
        levels.contains(&("faults", EventLevel::Warning)),
        "{levels:?}"
    );
    assert!(
        levels.contains(&("safety_layer", EventLevel::Error)),
        "{levels:?}"
    );
}

#[test]
fn the_summary_and_the_comparison_report_the_protective_stop() {
    let out = scratch("fault-cli");
    let o = out.to_str().unwrap();
    let (ok, stdout, stderr) = svasim(&["run", "scenarios/exo4_runaway.toml", "--out", o]);
    assert!(ok, "{stderr}");
    assert!(stdout.contains("ERROR: protective stop"), "{stdout}");
    let s: RunSummary = read_typed(&out.join("exo4_runaway.summary.json"));
    let f = &s.faults.as_ref().unwrap()[0];
    assert_eq!((f.kind.as_str(), f.joint.as_str()), ("runaway", "elbow"));
    assert_eq!(f.vin_v, Some(48.0));
    let ps = s.protective_stop.as_ref().unwrap();
    assert!(ps.active && ps.tripped);
    let delay = ps.delay_s.unwrap();
    assert!((delay - (ps.t_s.unwrap() - f.fired_t_s.unwrap())).abs() < 1e-12);
    assert!(ps.value.unwrap().abs() > ps.limit.unwrap());
    assert_eq!(ps.events[0].level, "ERROR");
    assert!(s
        .events
        .iter()
        .any(|e| e.level == "WARN" && e.text.contains("fault 0: runaway")));

    // Limits the runaway never reaches: the stop says it never tripped.
    let path = crate::common::scenario_copy(
        &out,
        "scenarios/exo4_runaway.toml",
        &[
            ("max_torque_nm = 6.0", "max_torque_nm = 60.0"),
            ("max_speed_rad_s = 1.0", "max_speed_rad_s = 10.0"),
            ("name = \"exo4_runaway\"", "name = \"exo4_runaway_no_trip\""),
        ],
    );
    let (_, stdout, stderr) = svasim(&["run", path.to_str().unwrap(), "--out", o]);
    assert!(
        stdout.contains("protective stop: never tripped"),
        "{stdout}{stderr}"
    );
    let s: RunSummary = read_typed(&out.join("exo4_runaway_no_trip.summary.json"));
    let ps = s.protective_stop.unwrap();
    assert!(ps.active && !ps.tripped && ps.periods_checked == 1000);
    assert_eq!((ps.t_s, ps.delay_s, ps.events.len()), (None, None, 0));

    let (ok, stdout, stderr) = svasim(&[
        "compare",
        "scenarios/exo4_runaway.toml",
        "--actuators",
        "sva,stiff,sea",
        "--out",
        o,
    ]);
    assert!(ok, "{stderr}");
    assert!(stdout.contains("protective_stop_delay_s"), "{stdout}");
    let r: CompareReport = read_typed(&out.join("exo4_runaway.compare.json"));
    for kind in ["sva", "stiff", "sea"] {
        let ps = r.outcomes[kind].protective_stop.as_ref().unwrap();
        assert!(ps.tripped, "{kind}");
        assert!(ps.delay_s.unwrap() > 0.0, "{kind}");
    }
    // The stiff drive has no damper to estimate a torque from: its stop comes from speed.
    assert_eq!(
        r.outcomes["stiff"]
            .protective_stop
            .as_ref()
            .unwrap()
            .check
            .as_deref(),
        Some("speed")
    );
}

#[test]
fn the_simulated_driver_applies_the_fault_and_its_relay_holds_after_the_trip() {
    let text = std::fs::read_to_string(at("scenarios/bench_torque_step.toml"))
        .unwrap()
        .replace("\"../robots/", &format!("\"{}/robots/", root().display()));
    let dir = scratch("fault-drive");
    let path = write(
        &dir,
        "drive.toml",
        &format!(
            "{}\n{}",
            // A torque limit the runaway's damper torque crosses (it heads for B2·ω2 ≈
            // 9.6 mN·m at 12 V, with ω2 = B1·ω1/(B1 + B2)) and the torque step's 5 mN·m
            // does not.
            text.replace("max_torque_nm = 0.05", "max_torque_nm = 0.007"),
            fault("runaway", "").replace("0.1", "0.3")
        ),
    );
    let scn = scenario::load(&path).unwrap();
    let opts = DriveOptions {
        spec: DriverSpec::Sim,
        bind: None,
        calibration: None,
        interrupt: None,
    };
    let mut d = session::build_driver(&scn, &opts).unwrap();
    let mut law = JointControllers::new(&session::controller_specs(&scn));
    let log = session::run_with_faults(&mut d, &mut law, scn.n_steps(), &scn.faults).unwrap();
    let trip = log
        .events
        .iter()
        .find(|e| e.safe_state)
        .expect("the layer trips on the runaway");
    assert_eq!(trip.kind, "limit");
    assert!(trip.t_s > 0.3 && trip.t_s < 0.4, "{trip:?}");
    for (k, (t, s)) in log.times_s.iter().zip(&log.samples).enumerate() {
        let applied = s[0].truth.unwrap().vin_v;
        if *t < 0.3 - 1e-9 {
            assert!(applied.abs() < 12.0, "t = {t}: the controller's voltage");
        } else if (k as u64) < trip.period {
            // The runaway overrides what the controller writes.
            assert_eq!(applied, 12.0, "t = {t}");
        } else {
            assert_eq!(applied, 0.0, "t = {t}: the relay shorts the runaway motor");
        }
    }
    let sim = match log.report.driver {
        Some(svasim::hw::report::DriverReport::Sim(s)) => s,
        other => panic!("{other:?}"),
    };
    assert!(sim.relay_engaged);
    assert!((sim.faults[0].fired_t_s.unwrap() - 0.3).abs() < 1e-9);
    // A real drive gets no simulated faults.
    let opts = DriveOptions {
        spec: DriverSpec::Mock,
        ..opts
    };
    let e = session::build_driver(&scn, &opts)
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("faults") && e.contains("--driver sim"), "{e}");
}

#[test]
fn bad_faults_are_one_line_errors_naming_file_and_key() {
    let dir = scratch("fault-bad");
    let cases: [(&str, &str, &str, &str); 12] = [
        (
            "no_actuator",
            "none",
            "kind = \"runaway\"\njoint = \"output_shaft\"\nt_s = 0.1",
            "faults[0].joint: 'output_shaft' has no actuator",
        ),
        (
            "past_end",
            "sva",
            "kind = \"runaway\"\njoint = \"output_shaft\"\nt_s = 0.5",
            "faults[0].t_s: 0.5 s is outside the run",
        ),
        (
            "negative_time",
            "sva",
            "kind = \"runaway\"\njoint = \"output_shaft\"\nt_s = -0.1",
            "faults[0].t_s",
        ),
        (
            "unknown_kind",
            "sva",
            "kind = \"meltdown\"\njoint = \"output_shaft\"\nt_s = 0.1",
            "faults[0].kind: unknown variant `meltdown`",
        ),
        (
            "unknown_joint",
            "sva",
            "kind = \"runaway\"\njoint = \"wrist\"\nt_s = 0.1",
            "faults[0].joint: 'wrist' is not a moving joint",
        ),
        (
            "no_factor",
            "sva",
            "kind = \"gain\"\njoint = \"output_shaft\"\nt_s = 0.1",
            "faults[0].factor: a gain fault needs the factor",
        ),
        (
            "nan_factor",
            "sva",
            "kind = \"gain\"\njoint = \"output_shaft\"\nt_s = 0.1\nfactor = nan",
            "faults[0].factor: must be a finite number",
        ),
        (
            "unit_factor",
            "sva",
            "kind = \"gain\"\njoint = \"output_shaft\"\nt_s = 0.1\nfactor = 1.0",
            "faults[0].factor: 1 leaves the gains",
        ),
        (
            "bad_direction",
            "sva",
            "kind = \"runaway\"\njoint = \"output_shaft\"\nt_s = 0.1\ndirection = 2",
            "faults[0].direction: must be 1 or -1",
        ),
        (
            "foreign_key",
            "sva",
            "kind = \"runaway\"\njoint = \"output_shaft\"\nt_s = 0.1\nfactor = 2.0",
            "faults[0].factor: does not apply to kind = \"runaway\"",
        ),
        (
            "bad_terminals",
            "sva",
            "kind = \"power_loss\"\njoint = \"output_shaft\"\nt_s = 0.1\nterminals = \"floating\"",
            "faults[0].terminals: unknown variant `floating`",
        ),
        (
            "unknown_key",
            "sva",
            "kind = \"brake\"\njoint = \"output_shaft\"\nt_s = 0.1\nforce = 3",
            "faults[0].force: unknown field `force`",
        ),
    ];
    for (name, actuator, body, needle) in cases {
        // A joint without an actuator takes no command either.
        let command = if actuator == "none" { "" } else { SIX_VOLTS };
        let rest = format!("{command}[[faults]]\n{body}\n");
        let path = bench(&dir, name, actuator, &rest);
        let (ok, _, stderr) = svasim(&["check", path.to_str().unwrap()]);
        assert!(!ok, "{name} passed check");
        let lines: Vec<&str> = stderr.lines().collect();
        assert_eq!(lines.len(), 1, "{name}: {stderr}");
        assert!(
            lines[0].contains(&format!("{name}.toml")),
            "{name}: {stderr}"
        );
        assert!(
            lines[0].contains(needle),
            "{name}: expected '{needle}' in {stderr}"
        );
    }
    // A gain fault on an open-loop joint has nothing to multiply; `run` refuses it too.
    let path = bench(
        &dir,
        "open_loop_gain",
        "sva",
        &format!("{SIX_VOLTS}{}", fault("gain", "factor = 2.0")),
    );
    let out = dir.join("out");
    let (ok, _, stderr) = svasim(&[
        "run",
        path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!ok && stderr.lines().count() == 1, "{stderr}");
    assert!(
        stderr.contains("faults[0].kind: a gain fault multiplies a controller's gains"),
        "{stderr}"
    );
}

#[test]
fn a_power_loss_drops_the_arm_until_the_stop_shorts_the_open_motor() {
    let dir = scratch("fault-power-loss-exo");
    let path = crate::common::scenario_copy(
        &dir,
        "scenarios/exo4_runaway.toml",
        &[(
            "kind = \"runaway\"\njoint = \"elbow\"\nt_s = 0.4\ndirection = 1",
            "kind = \"power_loss\"\njoint = \"shoulder_flexion\"\nt_s = 0.4",
        )],
    );
    let scn = scenario::load(&path).unwrap();
    let j = scn
        .joints
        .iter()
        .position(|j| j.name == "shoulder_flexion")
        .unwrap();
    let d = *scn.joints[j].actuator.drive().unwrap();
    let (c, o) = run(&scn);
    let p = o.protection.unwrap();
    let trip = p.trip.expect("the falling arm trips the stop");
    assert_eq!(trip.violation.check, "speed");
    assert!(trip.delay_s.unwrap() > 0.0);
    let mut open_rows = 0;
    for (t, s) in c.log.times_s.iter().zip(&c.log.samples) {
        let s = s[j];
        if *t > 0.4 + 1e-9 && *t < trip.t_s - 1e-9 {
            // Open terminals: no current, no braking, while the shoulder carries the arm.
            assert_eq!(s.current_a, 0.0, "t = {t}");
            open_rows += 1;
        } else if *t > trip.t_s + 1e-9 {
            // The stop's relay shorts the open motor: the back-EMF current brakes it.
            let i = -d.gk() * s.omega1_rad_s / d.resistance_ohm;
            assert!(
                (s.current_a - i).abs() <= 1e-9 * i.abs().max(1e-9),
                "t = {t}"
            );
        }
    }
    assert!(open_rows > 0, "the arm fell for a while before the stop");
}
