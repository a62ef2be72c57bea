//! The udp driver against the fake drive on loopback: real time, short (≤ 0.3 s each) and
//! bounded in packets. 127.0.0.1 only.

use crate::drive::scenario_with;
use svasim::control::JointControllers;
use svasim::hw::fake_drive::{self, FakeDriveConfig, FakeDriveReport, FakeFaults};
use svasim::hw::protocol::Mode;
use svasim::hw::session::{self, DriveOptions};
use svasim::hw::DriverSpec;
use svasim::scenario::Scenario;

macro_rules! check {
    ($cond:expr, $($fmt:tt)+) => {
        let ok: bool = $cond;
        if !ok {
            return Err(format!($($fmt)+));
        }
    };
}

/// The real-time tests run one at a time: each has a drive thread and a host loop, and on
/// two shared cores they would otherwise delay each other's packets by whole periods.
pub static REALTIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn fake(scn: &Scenario, faults: FakeFaults) -> fake_drive::FakeDriveHandle {
    fake_drive::spawn(FakeDriveConfig {
        scenario: scn.clone(),
        listen: "127.0.0.1:0".parse().unwrap(),
        counts_per_rev: 1 << 16,
        watchdog_periods: 50,
        // A bound even if the test fails half-way: 2 s at 1 kHz.
        max_periods: Some(2000),
        faults,
    })
    .unwrap()
}

fn run_udp(
    scn: &Scenario,
    faults: FakeFaults,
    periods: usize,
) -> (session::DriveLog, FakeDriveReport) {
    let _rt = REALTIME.lock().unwrap_or_else(|e| e.into_inner());
    let handle = fake(scn, faults);
    let opts = DriveOptions {
        spec: DriverSpec::Udp(handle.addr),
        bind: None,
        calibration: None,
        interrupt: None,
    };
    let mut d = session::build_driver(scn, &opts).unwrap();
    let mut law = JointControllers::new(&session::controller_specs(scn));
    let log = session::run(&mut d, &mut law, periods).unwrap();
    (log, handle.stop().unwrap())
}

#[test]
fn the_torque_loop_runs_in_real_time_against_the_fake_drive() {
    // A watchdog that tolerates a scheduling hiccup of the test machine; the watchdog's own
    // latency is the next test's business.
    let scn = scenario_with(
        "scenarios/bench_torque_step.toml",
        &[("drive.watchdog_missed_periods", toml::Value::Integer(5))],
    );
    with_retries("real-time loop", || {
        let started = std::time::Instant::now();
        let (log, report) = run_udp(&scn, FakeFaults::default(), 250);
        let wall = started.elapsed().as_secs_f64();
        let r = udp_report(&log);
        check!(log.periods == 250, "{} periods", log.periods);
        check!(log.events.is_empty(), "{:?}", log.events);
        check!(r.malformed_total == 0 && r.foreign == 0, "{r:?}");
        // Nearly every period had its fresh sample.
        let accepted = r.accepted;
        check!(accepted >= 240, "{r:?}");
        let rate = r.fresh_sample_rate_hz;
        check!((rate - 1000.0).abs() < 50.0, "{rate} Hz");
        // The controller tracked the 5 mN·m step that starts at 0.1 s (as the drive's
        // gage measured it).
        let tail: Vec<f64> = log.samples[200..]
            .iter()
            .filter_map(|s| s[0].measured.gage_nm)
            .collect();
        let mean = tail.iter().sum::<f64>() / tail.len() as f64;
        check!((mean / 0.005 - 1.0).abs() < 0.15, "gage {mean}");
        check!(report.commands_received >= 240, "{report:?}");
        Ok(format!(
            "{} periods in {wall:.3} s, {accepted} fresh samples at {rate:.1} Hz (the drive's mean period {:.1} µs), \
             {} commands received by the drive, torque over 0.2–0.25 s {:.3} mN·m",
            log.periods,
            1e6 * report.mean_period_s,
            report.commands_received,
            1e3 * mean
        ))
    });
}

/// Runs `attempt` up to five times and passes on the first success. A 1 kHz loop on a
/// non-real-time machine shared with other tests can be stalled for milliseconds, and on
/// two cores the suite's heaviest tests can hold both for a second: a failed attempt waits
/// a little longer each time before the next (0.25, 0.5, 1, 2 s), so that a burst passes.
/// Each attempt checks the strict property, and every failed attempt is printed.
pub fn with_retries(name: &str, mut attempt: impl FnMut() -> Result<String, String>) {
    let mut failures = Vec::new();
    for i in 1..=5 {
        if i > 1 {
            std::thread::sleep(std::time::Duration::from_millis(125 << (i - 1)));
        }
        match attempt() {
            Ok(figures) => {
                println!("{name} (attempt {i}): {figures}");
                return;
            }
            Err(why) => {
                println!("{name}: attempt {i} failed: {why}");
                failures.push(why);
            }
        }
    }
    panic!("{name}: every attempt failed: {failures:#?}");
}

#[test]
fn a_silent_drive_gets_the_safe_state_within_two_control_periods() {
    // Open loop 10 V (thesis_step), the drive stops answering after 100 periods.
    let scn = scenario_with("scenarios/thesis_step.toml", &[]);
    with_retries("watchdog", || {
        let (log, report) = run_udp(
            &scn,
            FakeFaults {
                mute_from: Some(100),
                ..Default::default()
            },
            160,
        );
        let safety = log.report.safety.as_ref().ok_or("no safety summary")?;
        let safe = safety
            .safe_state_period
            .ok_or("the safe state was never commanded")?;
        let last_fresh = safety.last_fresh_period_before_safe_state.unwrap_or(0);
        check!(
            log.events.len() == 1 && log.events[0].kind == "watchdog",
            "events {:?}",
            log.events
        );
        check!(
            safe - last_fresh <= 2,
            "safe state {} periods after the last sample",
            safe - last_fresh
        );
        // On the drive's side: the first shorted command after the last state it sent.
        let last_sent = report.last_state_sent_s.ok_or("no state sent")?;
        let (t_safe, _) = report
            .commands
            .iter()
            .find(|(t, m)| *t > last_sent && m.iter().all(|m| *m == Mode::Short))
            .ok_or("no safe command reached the drive")?;
        let latency = t_safe - last_sent;
        check!(latency < 2.0 * scn.dt_s, "latency {latency} s");
        // Every command before the silence was the 10 V of the scenario.
        check!(
            report
                .commands
                .iter()
                .filter(|(t, _)| *t < last_sent)
                .all(|(_, m)| m == &vec![Mode::Voltage(10.0)]),
            "a command other than 10 V before the silence"
        );
        Ok(format!(
            "last sample in period {last_fresh}, safe state commanded in period {safe}; \
             the drive received 0 V {:.3} ms ({:.2} periods) after its last state packet",
            1e3 * latency,
            latency / scn.dt_s
        ))
    });
}

#[test]
fn malformed_stale_replayed_and_foreign_packets_are_dropped_and_counted() {
    // Stale means the injected ten-period-old samples here, not a late packet of a busy
    // test machine; nor may the watchdog trip on one.
    let scn = scenario_with(
        "scenarios/thesis_step.toml",
        &[
            ("drive.stale_after_periods", toml::Value::Integer(6)),
            ("drive.watchdog_missed_periods", toml::Value::Integer(20)),
        ],
    );
    let at = |ks: &[u64]| ks.to_vec();
    let faults = FakeFaults {
        corrupt_at: at(&[20, 40, 60]),
        wrong_version_at: at(&[25]),
        truncated_at: at(&[30, 70]),
        duplicate_at: at(&[35, 75, 95]),
        out_of_order_at: at(&[45, 85]),
        stale_at: at(&[50, 90]),
        foreign_at: at(&[55, 65, 80, 100]),
        ..Default::default()
    };
    with_retries("packet checks", || {
        let (log, report) = run_udp(&scn, faults.clone(), 130);
        let r = udp_report(&log);
        let expect = [
            (r.malformed.get("crc").copied().unwrap_or(0), 3),
            (r.malformed.get("version").copied().unwrap_or(0), 1),
            (r.malformed.get("length").copied().unwrap_or(0), 2),
            (r.duplicate, 3),
            (r.out_of_order, 2),
            (r.stale, 2),
            (r.foreign, 4),
        ];
        for (got, want) in expect {
            check!(got == want, "expected {want}, counters {r:?}");
        }
        // Everything else was accepted, and nothing went backwards in time.
        let accepted = r.accepted;
        check!(
            accepted >= 120 && accepted <= report.states_sent,
            "{accepted} of {}",
            report.states_sent
        );
        let fresh_t: Vec<f64> = log
            .times_s
            .iter()
            .zip(&log.fresh)
            .filter(|(_, f)| **f)
            .map(|(t, _)| *t)
            .collect();
        check!(
            fresh_t.windows(2).all(|w| w[1] > w[0]),
            "a sample went back in time"
        );
        check!(
            log.events.iter().all(|e| e.kind != "watchdog"),
            "{:?}",
            log.events
        );
        Ok(format!("counters {r:?}"))
    });
}

/// The UDP driver's counters in a drive log.
fn udp_report(log: &svasim::hw::session::DriveLog) -> svasim::hw::report::UdpReport {
    match &log.report.driver {
        Some(svasim::hw::report::DriverReport::Udp(r)) => r.clone(),
        other => panic!("not a udp report: {other:?}"),
    }
}
