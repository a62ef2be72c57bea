//! The comparison actuators (stiff, SEA, ideal) beside the SVA: impedance measured in
//! simulation against the closed forms, drive friction, reflected inertia, energy balance,
//! and `compare` on the shipped back-drive scenario.

use crate::common::{at, scratch, svasim};
use nalgebra::Complex;
use svasim::actuator::{ActuatorKind, ActuatorModel};
use svasim::analysis::compare;
use svasim::analysis::impedance::{self, ImpedanceSetup};
use svasim::scenario::{self, Scenario};
use svasim::sim::runner::{self, Logging};

fn impedance_scenario() -> Scenario {
    scenario::load(&at("scenarios/thesis_impedance.toml")).unwrap()
}

fn setup(kinds: &[ActuatorKind]) -> ImpedanceSetup {
    ImpedanceSetup {
        joint: 0,
        actuators: kinds.to_vec(),
        amplitude_rad_s: 1.0,
        shorted: true,
    }
}

#[test]
fn simulated_impedance_matches_the_closed_forms_from_0_1_to_50_hz() {
    let scn = impedance_scenario();
    let kinds = [ActuatorKind::Sva, ActuatorKind::Stiff, ActuatorKind::Sea];
    let freqs = [0.1, 0.7, 5.0, 50.0];
    let jobs: Vec<(ActuatorKind, f64)> = kinds
        .iter()
        .flat_map(|&k| freqs.iter().map(move |&f| (k, f)))
        .collect();
    let st = setup(&kinds);
    use rayon::prelude::*;
    let results: Vec<_> = jobs
        .par_iter()
        .map(|&(k, f)| impedance::measure_frequency(&scn, &st, k, f).unwrap())
        .collect();
    for (&(k, f), z) in jobs.iter().zip(results) {
        let model = scn.joints[0].spec.model(k).unwrap();
        let exact = model.impedance_shorted(Complex::new(0.0, std::f64::consts::TAU * f));
        let mag_err = (z.norm() - exact.norm()) / exact.norm();
        let phase_err = (z.arg() - exact.arg()).to_degrees();
        println!(
            "{:>5} {f:>5} Hz: |Z| {:.5e} vs {:.5e} ({mag_err:+.2e}), phase error {phase_err:+.3}°",
            k.name(),
            z.norm(),
            exact.norm()
        );
        assert!(
            mag_err.abs() < 0.01,
            "{} at {f} Hz: |Z| error {mag_err}",
            k.name()
        );
        assert!(
            phase_err.abs() < 1.0,
            "{} at {f} Hz: phase error {phase_err}°",
            k.name()
        );
    }
}

/// The bench SVA with drive friction τc (and breakaway τs) at the gearbox output.
fn sva_with_friction(coulomb: f64, stat: f64) -> Scenario {
    let mut scn = impedance_scenario();
    let spec = &mut scn.joints[0].spec;
    spec.friction.coulomb_nm = coulomb;
    spec.friction.static_nm = stat;
    scn.joints[0].actuator = spec.model(ActuatorKind::Sva).unwrap();
    scn
}

#[test]
fn coulomb_friction_shows_as_tau_c_over_speed_in_the_back_driven_impedance() {
    let tc = 1e-3;
    let scn = sva_with_friction(tc, tc);
    let ActuatorModel::Sva(p) = scn.joints[0].actuator else {
        panic!()
    };
    let (b1, beff) = (p.b1_nms_per_rad, p.drive.beff_nms_per_rad());
    let z0 = b1 * beff / (b1 + beff);
    let st = setup(&[ActuatorKind::Sva]);
    let speeds: Vec<f64> = (1..=9).map(|w| w as f64).collect();
    use rayon::prelude::*;
    let zs: Vec<_> = speeds
        .par_iter()
        .map(|&w| impedance::measure_speed(&scn, &st, ActuatorKind::Sva, w).unwrap())
        .collect();
    for (&w, &z) in speeds.iter().zip(&zs) {
        // Steady shorted rotor sliding at ω1 > 0: 0 = −Beff·ω1 − τc + B1·(ω2 − ω1), so the
        // damper passes τ = B1·(Beff·ω2 + τc)/(B1 + Beff): Z = Z(0) + [B1/(B1+Beff)]·τc/ω.
        // The friction sits before the damper, so it reaches the joint scaled by
        // B1/(B1 + Beff): the figure 8 shape, Z(0) plus a constant torque over speed.
        let expected = z0 + b1 / (b1 + beff) * tc / w;
        println!("ω = {w} rad/s: Z = {z:.6e}, Z(0) + [B1/(B1+Beff)]·τc/ω = {expected:.6e}, Z(0) + τc/ω = {:.6e}", z0 + tc / w);
        assert!(
            ((z - expected) / expected).abs() < 0.02,
            "at {w} rad/s: {z} vs {expected}"
        );
    }
    // The 1/ω shape itself: Z·ω is affine in ω with slope Z(0).
    let slope = (zs[8] * 9.0 - zs[0] * 1.0) / 8.0;
    assert!(
        ((slope - z0) / z0).abs() < 0.02,
        "slope {slope} vs Z(0) {z0}"
    );
}

#[test]
fn a_stuck_gearbox_leaves_exactly_the_damper() {
    // Breakaway far above anything the damper can pass at these speeds.
    let scn = sva_with_friction(0.5, 1.0);
    let ActuatorModel::Sva(p) = scn.joints[0].actuator else {
        panic!()
    };
    let st = setup(&[ActuatorKind::Sva]);
    for w in [1.0, 5.0, 9.0] {
        let z = impedance::measure_speed(&scn, &st, ActuatorKind::Sva, w).unwrap();
        assert!(
            ((z - p.b1_nms_per_rad) / p.b1_nms_per_rad).abs() < 1e-12,
            "{z} at {w} rad/s"
        );
    }
    // And the rotor really does not move: no creep.
    let mut v = scn.clone();
    v.joints[0].backdrive = svasim::scenario::Backdrive::Speed {
        profile: svasim::signal::profile::Profile::new(
            svasim::signal::profile::ProfileFile::Constant { value: 5.0 },
        )
        .unwrap(),
        servo_nms_per_rad: 1e4,
    };
    let log = runner::run(&v, Logging::Every(1)).unwrap();
    assert!(log
        .samples
        .iter()
        .all(|s| s[0].omega1_rad_s == 0.0 && s[0].theta1_rad == 0.0));
}

#[test]
fn ideal_with_zero_command_puts_no_torque_on_the_environment() {
    let mut scn = scenario::load(&at("scenarios/thesis_compare_backdrive.toml")).unwrap();
    scn.joints[0].actuator = scn.joints[0].spec.model(ActuatorKind::Ideal).unwrap();
    let log = runner::run(&scn, Logging::Every(1)).unwrap();
    assert!(log.samples.iter().all(|s| s[0].tau_nm == 0.0));
    // What the environment feels is the bare shaft: Jl·ω2'.
    let jl = 1e-4;
    for k in 1..log.times_s.len() {
        let acc = (log.samples[k][0].omega2_rad_s - log.samples[k - 1][0].omega2_rad_s)
            / (log.times_s[k] - log.times_s[k - 1]);
        assert!(
            (log.samples[k][0].env_tau_nm - jl * acc).abs() < 1e-6,
            "sample {k}"
        );
    }
}

#[test]
fn the_stiff_actuator_reflects_jd_onto_the_joint() {
    // A 10 V step into the stiff bench with no load damper: (Jl + Jd)·ω' = (gKT/R)·V − Beff·ω.
    let mut scn = scenario::load(&at("scenarios/thesis_step.toml")).unwrap();
    scn.dt_s = 1e-4;
    scn.duration_s = 0.2;
    scn.joints[0].damping_nms_per_rad = 0.0;
    scn.joints[0].actuator = scn.joints[0].spec.model(ActuatorKind::Stiff).unwrap();
    let ActuatorModel::Stiff(p) = scn.joints[0].actuator else {
        panic!()
    };
    let j = 1e-4 + p.drive.jd_kgm2();
    let w_inf = p.drive.torque_per_volt_nm_per_v() * 10.0 / p.drive.beff_nms_per_rad();
    let tc = j / p.drive.beff_nms_per_rad();
    let log = runner::run(&scn, Logging::Every(1)).unwrap();
    let mut worst: f64 = 0.0;
    for (k, &t) in log.times_s.iter().enumerate() {
        let exact = w_inf * (1.0 - (-t / tc).exp());
        worst = worst.max((log.samples[k][0].omega2_rad_s - exact).abs() / w_inf);
    }
    println!("stiff step: J = Jl + Jd = {j:.4e} kg·m², worst error {worst:.2e} of the final speed");
    assert!(worst < 1e-4);
    // Without Jd the joint would be ~20× faster: the check is not blind to it.
    let wrong_tc = 1e-4 / p.drive.beff_nms_per_rad();
    let exact_wrong = w_inf * (1.0 - (-0.01 / wrong_tc).exp());
    let k = log
        .times_s
        .iter()
        .position(|&t| (t - 0.01).abs() < 1e-9)
        .unwrap();
    assert!((log.samples[k][0].omega2_rad_s - exact_wrong).abs() > 0.1 * w_inf);
}

/// Electrical energy in = mechanical energy out + dissipated + Δstored, by the trapezoidal
/// rule over the logged power flows of a driven, back-driven run.
fn energy_residual(kind: ActuatorKind, friction: bool) -> (f64, f64) {
    let mut scn = scenario::load(&at("scenarios/thesis_compare_backdrive.toml")).unwrap();
    scn.dt_s = 1e-4;
    let js = &mut scn.joints[0];
    js.command =
        svasim::signal::profile::Profile::new(svasim::signal::profile::ProfileFile::Sine {
            amplitude: 12.0,
            frequency_hz: 1.3,
            offset: 2.0,
            phase_deg: 0.0,
        })
        .unwrap();
    if friction {
        js.spec.friction.coulomb_nm = 2e-3;
        js.spec.friction.static_nm = 3e-3;
        js.spec.friction.viscous_nms_per_rad = 1e-3;
    }
    js.actuator = js.spec.model(kind).unwrap();
    let log = runner::run(&scn, Logging::Every(1)).unwrap();
    let t = &log.times_s;
    let int = |f: &dyn Fn(usize) -> f64| {
        (1..t.len())
            .map(|k| 0.5 * (f(k) + f(k - 1)) * (t[k] - t[k - 1]))
            .sum::<f64>()
    };
    let s = |k: usize| log.samples[k][0];
    let e_in = int(&|k| s(k).electrical_w);
    let e_out = int(&|k| s(k).mechanical_w);
    let e_diss = int(&|k| s(k).dissipated_w);
    let d_stored = s(t.len() - 1).stored_j - s(0).stored_j;
    let residual = e_in - (e_out + e_diss + d_stored);
    // Scale: the largest of the flows.
    let scale = e_in.abs().max(e_out.abs()).max(e_diss.abs());
    println!("{:>5} friction {friction}: in {e_in:.5e} J, out {e_out:.5e}, dissipated {e_diss:.5e}, Δstored {d_stored:.3e}, residual {:.2e} of the flows", kind.name(), residual / scale);
    (residual, scale)
}

#[test]
fn each_actuator_balances_its_energy() {
    for (kind, friction) in [
        (ActuatorKind::Sva, false),
        (ActuatorKind::Sva, true),
        (ActuatorKind::Sea, false),
        (ActuatorKind::Sea, true),
        (ActuatorKind::Stiff, false),
        (ActuatorKind::Ideal, false),
    ] {
        let (res, scale) = energy_residual(kind, friction);
        assert!(scale > 1e-3, "{kind:?}: the run must move energy");
        assert!(
            (res / scale).abs() < 5e-3,
            "{kind:?} friction {friction}: residual {}",
            res / scale
        );
    }
}

#[test]
fn compare_shows_the_sva_bounded_by_its_damper_and_below_the_stiff_actuator() {
    let out = scratch("compare");
    let (ok, stdout, stderr) = svasim(&[
        "compare",
        "scenarios/thesis_compare_backdrive.toml",
        "--actuators",
        "sva,stiff,sea,ideal",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{stderr}");
    assert!(stdout.contains("peak_env_torque_nm"));
    let json: serde_json::Value =
        crate::common::read_json(&out.join("thesis_compare_backdrive.compare.json"));
    let m = |kind: &str, key: &str| json["metrics"][kind]["output_shaft"][key].as_f64().unwrap();
    // Independently of the metrics code: recompute the SVA's bound from its CSV.
    let csv = std::fs::read_to_string(out.join("thesis_compare_backdrive.sva.csv")).unwrap();
    let rows: Vec<Vec<f64>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    let (b1, jl) = (4.73e-3, 1e-4);
    let max_slip = rows.iter().map(|r| (r[2] - r[3]).abs()).fold(0.0, f64::max);
    let max_acc = rows
        .windows(2)
        .map(|w| ((w[1][3] - w[0][3]) / (w[1][0] - w[0][0])).abs())
        .fold(0.0, f64::max);
    let sva_peak = m("sva", "peak_env_torque_nm");
    let stiff_peak = m("stiff", "peak_env_torque_nm");
    println!("SVA peak env torque {sva_peak:.4e} N·m ≤ B1·max|ω1−ω2| + Jl·max|ω2'| = {:.4e}; stiff {stiff_peak:.4e} N·m ({:.1}× the SVA); SEA {:.4e}; ideal {:.4e}",
        b1 * max_slip + jl * max_acc, stiff_peak / sva_peak, m("sea", "peak_env_torque_nm"), m("ideal", "peak_env_torque_nm"));
    assert!(
        (m("sva", "peak_actuator_torque_nm") - b1 * max_slip).abs() < 1e-12 + 1e-9 * b1 * max_slip
    );
    // Newton on the shaft bounds the torque at the environment by the damper's plus the
    // load inertia's. The acceleration here is a finite difference of 1 ms samples, which
    // misses the instantaneous peak by about h·|jerk|/2, hence a small allowance.
    let bound = b1 * max_slip + jl * max_acc;
    println!("SVA peak / bound = {:.9}", sva_peak / bound);
    assert!(sva_peak <= bound * (1.0 + 1e-4), "{sva_peak} vs {bound}");
    assert!(
        stiff_peak > 5.0 * sva_peak,
        "stiff {stiff_peak} vs sva {sva_peak}"
    );
    // The recording holds every variant under its prefix.
    let scalars =
        svasim::format::record::read_rrd_scalars(&out.join("thesis_compare_backdrive.rrd"))
            .unwrap();
    for kind in ["sva", "stiff", "sea", "ideal"] {
        let key = format!("/{kind}/joints/output_shaft/tau_nm");
        assert_eq!(
            scalars.get(&key).map(|v| v.len()),
            Some(rows.len()),
            "{key}"
        );
        // Written from spooled rows after the variants ran: the same numbers as each CSV.
        crate::common::assert_recording_holds_csv(
            &out.join("thesis_compare_backdrive.rrd"),
            &out.join(format!("thesis_compare_backdrive.{kind}.csv")),
            &format!("{kind}/"),
        );
    }
}

#[test]
fn compare_refuses_an_actuator_the_scenario_cannot_build() {
    let scn = scenario::load(&at("scenarios/thesis_step.toml")).unwrap();
    let err = compare::variant(&scn, ActuatorKind::Sea)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("thesis_step.toml") && err.contains("spring_nm_per_rad"),
        "{err}"
    );
    assert!(svasim::cmd::common::actuator_kind("hydraulic")
        .unwrap_err()
        .contains("hydraulic"));
    assert!(
        svasim::cmd::common::distinct_kinds(&[ActuatorKind::Sva, ActuatorKind::Sva])
            .unwrap_err()
            .to_string()
            .contains("twice")
    );
}

#[test]
fn impedance_writes_a_real_bode_plot_and_rejects_bad_arguments_before_running() {
    let out = scratch("bode");
    let o = out.to_str().unwrap();
    let (ok, stdout, stderr) = svasim(&[
        "impedance",
        "scenarios/thesis_impedance.toml",
        "--joint",
        "output_shaft",
        "--fmin",
        "1",
        "--fmax",
        "20",
        "--points",
        "3",
        "--out",
        o,
    ]);
    assert!(ok, "{stderr}");
    assert!(stdout.contains("wrote"));
    let img = image::open(out.join("thesis_impedance.impedance.png"))
        .unwrap()
        .to_rgb8();
    assert_eq!(img.dimensions(), (900, 840));
    let colored = img
        .pixels()
        .filter(|p| p.0[0] as i32 - p.0[2] as i32 > 80)
        .count();
    assert!(
        colored > 500,
        "the stiff curve (red) is drawn: {colored} pixels"
    );
    // The recording holds the same curves, one row per frequency on the `point` timeline.
    let rec = svasim::format::record::read_rrd_scalars_indexed(
        &out.join("thesis_impedance.impedance.rrd"),
        "point",
    )
    .unwrap();
    let f = &rec["/impedance/f_hz"];
    assert_eq!(
        f.iter().map(|r| r.0).collect::<Vec<_>>(),
        vec![0.0, 1.0, 2.0]
    );
    assert!((f[0].1 - 1.0).abs() < 1e-12 && (f[2].1 - 20.0).abs() < 1e-9);
    assert_eq!(rec["/impedance/stiff/mag_measured_nms_per_rad"].len(), 3);
    let csv = std::fs::read_to_string(out.join("thesis_impedance.impedance.csv")).unwrap();
    assert!(csv.starts_with("f_Hz,sva.mag_measured_nms_per_rad,sva.phase_measured_deg,sva.mag_analytic_nms_per_rad,sva.phase_analytic_deg,stiff."));
    assert_eq!(csv.lines().count(), 4);
    // The JSON holds the same measurement, typed; its SVA closed form at 20 Hz is eq. 21
    // as the CSV has it, and the recording's stiff magnitudes are its.
    let json: svasim::report::schema::ImpedanceReport =
        crate::common::read_typed(&out.join("thesis_impedance.impedance.json"));
    assert_eq!((json.mode.as_str(), json.points.len()), ("frequency", 3));
    assert!(json.shorted);
    let last_row: Vec<f64> = csv
        .lines()
        .nth(3)
        .unwrap()
        .split(',')
        .map(|c| c.parse().unwrap())
        .collect();
    assert_eq!(json.points[2], last_row[0]);
    // serde_json parses a decimal to within an ulp (its default, not `float_roundtrip`);
    // the CSV and the recording hold the exact doubles.
    let ulp = |a: f64, b: f64| (a - b).abs() <= 2.0 * f64::EPSILON * b.abs();
    let sva = json.curves["sva"][2].mag_analytic_nms_per_rad;
    assert!(ulp(sva, last_row[3]), "{sva} vs {}", last_row[3]);
    let stiff = &rec["/impedance/stiff/mag_measured_nms_per_rad"];
    for (k, p) in json.curves["stiff"].iter().enumerate() {
        assert!(ulp(p.mag_measured_nms_per_rad, stiff[k].1), "point {k}");
    }

    for (args, needle) in [
        (
            vec!["--joint", "output_shaft", "--fmin", "10", "--fmax", "5"],
            "--fmax",
        ),
        (vec!["--joint", "elbow"], "no moving joint 'elbow'"),
        (
            vec!["--joint", "output_shaft", "--actuators", "sva,hydraulic"],
            "hydraulic",
        ),
        (
            vec!["--joint", "output_shaft", "--fmax", "900"],
            "cannot be resolved",
        ),
        (vec!["--joint", "output_shaft", "--mode", "chirp"], "--mode"),
    ] {
        let dir = scratch(&format!("bad-imp-{}", needle.len()));
        let mut all = vec!["impedance", "scenarios/thesis_impedance.toml"];
        all.extend(args.iter());
        all.extend(["--out", dir.to_str().unwrap()]);
        let (ok, stdout, stderr) = svasim(&all);
        assert!(!ok, "{args:?} ran");
        assert!(stdout.is_empty(), "{args:?}: {stdout}");
        assert_eq!(stderr.lines().count(), 1, "{stderr}");
        assert!(stderr.contains(needle), "{args:?}: {stderr}");
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
    }
}

#[test]
fn the_thesis_within_1_percent_claim_holds_only_for_r_12_ohm() {
    let r =
        svasim::analysis::sweep::run(&at("scenarios/thesis_discussion_impedance.toml")).unwrap();
    let rows = r.within_1_percent();
    assert_eq!(rows.len(), 6);
    for w in rows {
        let r_ohm: f64 = w.settings[0].1.parse().unwrap();
        let short = w.z_simulated_nms_per_rad / w.b1_nms_per_rad - 1.0;
        // Simulated steady impedance equals eq. 21 at s = 0.
        assert!(
            ((w.z_simulated_nms_per_rad - w.z_eq21_nms_per_rad) / w.z_eq21_nms_per_rad).abs()
                < 1e-6
        );
        if r_ohm == 12.0 {
            assert!(short.abs() < 0.01, "{w:?}");
        } else if w.settings[1].1 == "B1H" {
            assert!((short + 0.054).abs() < 0.001, "{w:?}");
        }
    }
}
