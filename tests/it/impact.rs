//! A robot joint slamming into its URDF end stop with a patient strapped in: the peak cuff
//! force must be a property of the motion, not of the step (issue 10, item 6).

use crate::common::at;
use svasim::analysis::metrics;
use svasim::scenario::{self, Scenario};
use svasim::sim::runner::{self, Logging, RunLog};
use svasim::sim::stepping::Method;

/// What one run of `endstop_impact` shows about its impact.
struct Impact {
    /// Peak |F| of the forearm cuff over the run, N.
    peak_n: f64,
    /// Peak |F| of the forearm cuff before the elbow reached its stop, N.
    before_n: f64,
    /// Highest elbow speed before the stop, rad/s.
    speed_rad_s: f64,
    /// Highest elbow angle over the run, rad.
    q_max_rad: f64,
    /// Elbow speed at the first logged sample at the stop, rad/s.
    speed_after_rad_s: f64,
    /// Located end-stop contacts.
    contacts: u64,
    /// Base substeps per step.
    cost: f64,
}

fn impact(scn: &Scenario) -> Impact {
    let log: RunLog = runner::run(scn, Logging::Every(1)).unwrap();
    let elbow = log.joint_names.iter().position(|n| n == "elbow").unwrap();
    let forearm = log.cuff_names.iter().position(|n| n == "forearm").unwrap();
    let upper = scn.robot.joints.iter().find(|j| j.name == "elbow").unwrap();
    let upper = upper.limit.unwrap().upper;
    // The first sample at the stop (within a micro-radian: the contact band is 10 nrad).
    let k = log
        .samples
        .iter()
        .position(|s| s[elbow].theta2_rad > upper - 1e-6)
        .expect("the elbow reaches its stop");
    let force = |k: usize| log.cuffs[k][forearm].force_magnitude_n();
    let report = metrics::evaluate(scn, &log);
    let acc = log.accuracy.unwrap();
    Impact {
        peak_n: report.cuffs[forearm].peak_force_n,
        before_n: (0..k).map(force).fold(0.0, f64::max),
        speed_rad_s: log.samples[..k]
            .iter()
            .map(|s| s[elbow].omega2_rad_s)
            .fold(0.0, f64::max),
        q_max_rad: log
            .samples
            .iter()
            .map(|s| s[elbow].theta2_rad)
            .fold(f64::MIN, f64::max),
        speed_after_rad_s: log.samples[k][elbow].omega2_rad_s,
        contacts: acc.stop_contacts,
        cost: acc.base_substeps as f64 / acc.steps as f64,
    }
}

#[test]
fn an_end_stop_impact_gives_the_same_peak_cuff_force_at_dt_and_dt_over_4() {
    let scn = scenario::load(&at("scenarios/endstop_impact.toml")).unwrap();
    assert_eq!(scn.stepping.method, Method::Extrapolated { order: 5 });
    let upper = scn.robot.joints.iter().find(|j| j.name == "elbow").unwrap();
    let upper = upper.limit.unwrap().upper;
    let at_dt = |div: f64, method: Method| {
        let mut s = scn.clone();
        s.dt_s = scn.dt_s / div;
        s.stepping.method = method;
        impact(&s)
    };
    let default = scn.stepping.method;
    let coarse = at_dt(1.0, default);
    let fine = at_dt(4.0, default);
    // A second method: the first-order base step, 16 times finer.
    let euler = at_dt(16.0, Method::Euler);
    let adaptive = at_dt(
        1.0,
        Method::Adaptive {
            tolerance_rad: 1e-7,
            max_order: 6,
        },
    );
    for (name, i) in [
        ("extrapolated dt", &coarse),
        ("extrapolated dt/4", &fine),
        ("euler dt/16", &euler),
        ("adaptive dt", &adaptive),
    ] {
        println!(
            "{name}: peak forearm cuff force {:.1} N (before the impact {:.1} N); elbow at {:.2} rad/s into its stop, \
             {:.2e} rad past it at most, {:.2e} rad/s at the first sample there; {} contacts located; {:.1} base substeps per step",
            i.peak_n,
            i.before_n,
            i.speed_rad_s,
            i.q_max_rad - upper,
            i.speed_after_rad_s,
            i.contacts,
            i.cost
        );
    }
    // Not vacuous: the elbow hit its stop at about 10 rad/s and stayed there; the impact,
    // not the swing, made the peak.
    for i in [&coarse, &fine, &euler, &adaptive] {
        assert!(i.speed_rad_s > 8.0, "impact speed {}", i.speed_rad_s);
        assert!(i.speed_after_rad_s.abs() < 1e-3, "{}", i.speed_after_rad_s);
        assert!(
            i.q_max_rad - upper < 1e-5,
            "overshoot {}",
            i.q_max_rad - upper
        );
        assert!(
            i.peak_n > 3.0 * i.before_n,
            "{} vs {}",
            i.peak_n,
            i.before_n
        );
        assert!(i.contacts >= 1);
    }
    let rel = |a: f64, b: f64| (a - b).abs() / b;
    assert!(
        rel(coarse.peak_n, fine.peak_n) <= 0.05,
        "dt {} N vs dt/4 {} N",
        coarse.peak_n,
        fine.peak_n
    );
    assert!(
        rel(coarse.peak_n, euler.peak_n) <= 0.02,
        "{} vs {}",
        coarse.peak_n,
        euler.peak_n
    );
    assert!(
        rel(adaptive.peak_n, euler.peak_n) <= 0.02,
        "{} vs {}",
        adaptive.peak_n,
        euler.peak_n
    );
}
