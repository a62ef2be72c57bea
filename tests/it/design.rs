//! Issue 16: the friction fit to the thesis's Table 4 and the section 5 design helper,
//! checked against the thesis's numbers and the closed forms (eqs. 14–17, 21).

use crate::common::{at, scratch, svasim, write};
use svasim::actuator::sva::analytic;
use svasim::actuator::sva::BenchLoad;
use svasim::actuator::{thesis, ActuatorKind};
use svasim::analysis::friction_fit::{self, Bench, FitSetup, FrictionParams};
use svasim::analysis::impedance::{self, ImpedanceSetup};
use svasim::scenario;
use svasim::sim::runner::{self, Logging};

fn table4() -> Vec<friction_fit::SteadyCell> {
    let text = std::fs::read_to_string(at("data/thesis_table4.csv")).unwrap();
    friction_fit::parse_cells("data/thesis_table4.csv", &text).unwrap()
}

fn b(name: &str) -> f64 {
    thesis::damper_preset(name).unwrap()
}

#[test]
fn the_shipped_table_4_is_the_thesis_table_with_table_3_dampers() {
    let cells = table4();
    assert_eq!(cells.len(), 9);
    for (i, b1) in ["B1H", "B1M", "B1L"].iter().enumerate() {
        for (k, b2) in ["B2H", "B2M", "B2L"].iter().enumerate() {
            let c = &cells[3 * i + k];
            assert_eq!(c.label, format!("{b1}/{b2}"));
            assert_eq!(c.b1_nms_per_rad, b(b1));
            assert_eq!(c.b2_nms_per_rad, b(b2));
            assert_eq!(c.vin_v, 10.0, "section 3.3: a 10 V step");
            assert_eq!(c.ratio, thesis::TABLE4_MEASURED_RATIO[i][k]);
        }
    }
}

#[test]
fn the_bench_stepper_without_friction_is_eqs_14_to_17() {
    let bench = Bench::default();
    for c in table4() {
        let s = friction_fit::bench_steady_state(
            &bench,
            &FrictionParams::LINEAR,
            c.b1_nms_per_rad,
            c.b2_nms_per_rad,
            c.vin_v,
        );
        assert!(s.settled, "{}", c.label);
        let p = svasim::actuator::sva::SvaParams {
            b1_nms_per_rad: c.b1_nms_per_rad,
            ..thesis::sva_b1h()
        };
        let load = BenchLoad {
            jl_kgm2: bench.jl_kgm2,
            b2_nms_per_rad: c.b2_nms_per_rad,
        };
        let exact = analytic::steady_state(&p, &load, c.vin_v);
        for (got, want) in [
            (s.omega1_rad_s, exact.omega1_rad_s),
            (s.omega2_rad_s, exact.omega2_rad_s),
            (s.tau_nm, exact.tau_nm),
        ] {
            assert!(
                (got - want).abs() <= 1e-9 * want.abs(),
                "{}: {got} vs {want}",
                c.label
            );
        }
        let eq17 = analytic::efficiency(c.b1_nms_per_rad, c.b2_nms_per_rad);
        assert!((s.ratio() - eq17).abs() < 1e-9);
    }
}

/// With linear dampers, sliding Coulomb friction τd at the gearbox output and τl on the
/// output shaft, the steady state solves
/// kv·V − τd − Beff·ω1 = B1·(ω1 − ω2) and B1·(ω1 − ω2) = B2·ω2 + τl, hence
/// ω2 = (B1·ω1 − τl)/(B1 + B2) and ω1 = (kv·V − τd − B1·τl/(B1 + B2))/(Beff + B1·B2/(B1 + B2)).
#[test]
fn the_bench_stepper_with_dry_friction_is_the_closed_form() {
    let bench = Bench::default();
    let (kv, beff) = (
        bench.drive.torque_per_volt_nm_per_v(),
        bench.drive.beff_nms_per_rad(),
    );
    let mut params = FrictionParams::LINEAR;
    params.load_coulomb_nm = 1.5e-3;
    params.drive_coulomb_nm = 0.04;
    // Gearbox friction alone does not move the ratio off eq. 17 (the load balance is
    // unchanged); the load friction does.
    for c in table4() {
        let (b1, b2, v) = (c.b1_nms_per_rad, c.b2_nms_per_rad, c.vin_v);
        let s = friction_fit::bench_steady_state(&bench, &params, b1, b2, v);
        let tl = params.load_coulomb_nm;
        let w1 =
            (kv * v - params.drive_coulomb_nm - b1 * tl / (b1 + b2)) / (beff + b1 * b2 / (b1 + b2));
        let w2 = ((b1 * w1 - tl) / (b1 + b2)).max(0.0);
        assert!(s.settled, "{}", c.label);
        assert!(
            (s.omega1_rad_s - w1).abs() < 1e-8 * w1,
            "{}: ω1 {} vs {w1}",
            c.label,
            s.omega1_rad_s
        );
        assert!(
            (s.omega2_rad_s - w2).abs() < 1e-8 * w1,
            "{}: ω2 {} vs {w2}",
            c.label,
            s.omega2_rad_s
        );
        let mut gear_only = FrictionParams::LINEAR;
        gear_only.drive_coulomb_nm = 0.04;
        let g = friction_fit::bench_steady_state(&bench, &gear_only, b1, b2, v);
        assert!((g.ratio() - b1 / (b1 + b2)).abs() < 1e-9, "{}", c.label);
    }
}

/// Table 4 and Table 5 as printed, cell by cell (rows B1H, B1M, B1L; columns B2H, B2M,
/// B2L): the thesis's own numbers, not the code's.
fn printed_cells() -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    for i in 0..3 {
        for k in 0..3 {
            out.push((
                thesis::TABLE4_MEASURED_RATIO[i][k],
                thesis::TABLE5_EXPECTED_RATIO[i][k],
            ));
        }
    }
    out
}

fn rms(e: &[f64]) -> f64 {
    (e.iter().map(|x| x * x).sum::<f64>() / e.len() as f64).sqrt()
}

fn mean_abs(e: &[f64]) -> f64 {
    e.iter().map(|x| x.abs()).sum::<f64>() / e.len() as f64
}

/// A second method for the friction-aware steady state: no time stepping, the two static
/// balances solved by bisection on the B1 slip s = ω1 − ω2, with Table 1's drive by hand
/// (kv = g·KT/R, Beff = (g·KT)²/R) and each damper τ = B·ω_r·(ω/ω_r)ⁿ:
/// kv·V − τd − bv·ω1 − Beff·ω1 = τ1(s) (the rotor, sliding) and τ1(s) = τ2(ω2) + τl (the
/// load, sliding; ω2 = 0 when τ1 at ω2 = 0 cannot break it away). Returns ω2/ω1.
fn ratio_by_bisection(p: &FrictionParams, b1: f64, b2: f64, v: f64) -> f64 {
    let gk = 837.0 / 13.0 * 0.049;
    let (kv, beff) = (gk / 120.0, gk * gk / 120.0);
    let wr = friction_fit::REFERENCE_SPEED_RAD_S;
    let damper = |b: f64, w: f64| b * wr * (w / wr).powf(p.damper_exponent);
    let omega1 = |s: f64| {
        (kv * v - p.drive_coulomb_nm - damper(b1, s)) / (beff + p.drive_viscous_nms_per_rad)
    };
    // The load at rest: s = ω1, ω1 = (kv·V − τd − τ1(ω1))/(Beff + bv), by bisection.
    let (mut lo, mut hi) = (0.0, kv * v / beff);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if omega1(mid) > mid {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let w1_stuck = 0.5 * (lo + hi);
    let load_static = p.load_coulomb_nm + p.load_static_excess_nm;
    if damper(b1, w1_stuck) <= load_static {
        return 0.0;
    }
    // Sliding: f(s) = τ1(s) − τ2(ω1(s) − s) − τl rises with s from below zero at s = 0.
    let f = |s: f64| damper(b1, s) - damper(b2, omega1(s) - s) - p.load_coulomb_nm;
    let (mut lo, mut hi) = (0.0, w1_stuck);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(mid) < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let s = 0.5 * (lo + hi);
    (omega1(s) - s) / omega1(s)
}

#[test]
fn the_friction_aware_fit_halves_the_rms_error_against_table_4() {
    let cells = table4();
    let fit = friction_fit::fit("Table 4", &cells, &FitSetup::default());
    println!("{}", fit.table());
    // The linear model's error from the thesis's printed tables alone (Table 5 is eq. 17
    // on Table 3, rounded to three digits): the 0.143.
    let printed = printed_cells();
    let linear_errors: Vec<f64> = printed.iter().map(|(m, e)| e - m).collect();
    let (rms_linear, mean_linear) = (rms(&linear_errors), mean_abs(&linear_errors));
    assert!((rms_linear - 0.143).abs() < 0.0005, "{rms_linear}");
    assert!(
        (fit.rms_linear - rms_linear).abs() < 0.001,
        "{}",
        fit.rms_linear
    );

    // Physically plausible: every torque and damping ≥ 0, static ≥ Coulomb, 0 < n ≤ 1.
    for p in &fit.params {
        assert!(p.value >= 0.0 && p.value.is_finite(), "{p:?}");
    }
    assert!(fit.load_static_nm >= fit.param("load_coulomb_nm").unwrap().value);
    assert!(fit.drive_static_nm >= fit.param("drive_coulomb_nm").unwrap().value);
    let n = fit.param("damper_exponent").unwrap();
    assert!(n.value > 0.0 && n.value <= 1.0);
    // The two effects that can move ω2/ω1 are identified, each well outside 3σ of no
    // effect (no friction, n = 1), and small beside the torques of the rig: the output-shaft
    // friction is below the 3.3 mN·m the lightest damper B1L passes at the rig's ω1.
    let load = fit.param("load_coulomb_nm").unwrap();
    assert!(load.value > 3.0 * load.sigma.unwrap(), "{load:?}");
    assert!(load.value < 1.10e-3 * 3.0, "{load:?}");
    assert!(1.0 - n.value > 3.0 * n.sigma.unwrap(), "{n:?}");

    // The fitted ratios, by a second method (static balances by bisection, no stepping),
    // against Table 4 as printed: the RMS error is at most half the linear model's.
    let fitted = FrictionParams::from_vec(std::array::from_fn(|i| fit.params[i].value));
    let mut fitted_errors = Vec::new();
    for (c, (measured, _)) in fit.cells.iter().zip(&printed) {
        assert!(c.steady.settled, "{}", c.cell.label);
        let r = ratio_by_bisection(
            &fitted,
            c.cell.b1_nms_per_rad,
            c.cell.b2_nms_per_rad,
            c.cell.vin_v,
        );
        assert!(
            (c.fitted - r).abs() < 1e-6,
            "{}: simulated {} vs static {r}",
            c.cell.label,
            c.fitted
        );
        fitted_errors.push(r - measured);
    }
    let rms_fitted = rms(&fitted_errors);
    assert!(rms_fitted <= 0.07, "fitted RMS {rms_fitted}");
    assert!(rms_fitted <= 0.5 * rms_linear);
    assert!((fit.rms_fitted - rms_fitted).abs() < 1e-6);

    // Leave-one-out: the held-out cells are still predicted better than eq. 17 does, in
    // mean |error| and in RMS.
    let held: Vec<f64> = fit
        .cells
        .iter()
        .zip(&printed)
        .map(|(c, (m, _))| c.held_out.unwrap() - m)
        .collect();
    assert!(mean_abs(&held) < mean_linear, "LOO {held:?}");
    assert!(rms(&held) < rms_linear, "LOO {held:?}");
    assert!((fit.loo_mean_abs.unwrap() - mean_abs(&held)).abs() < 1e-12);
    // A held-out prediction is a fit that never saw the cell: refit without the worst cell
    // of eq. 17 (B1L/B2M), from the fixed start, and predict it.
    let worst = 7;
    let mut rest = cells.clone();
    rest.remove(worst);
    let without = friction_fit::fit(
        "Table 4 without B1L/B2M",
        &rest,
        &FitSetup {
            leave_one_out: false,
            ..FitSetup::default()
        },
    );
    let p = FrictionParams::from_vec(std::array::from_fn(|i| without.params[i].value));
    let c = &cells[worst];
    let predicted = ratio_by_bisection(&p, c.b1_nms_per_rad, c.b2_nms_per_rad, c.vin_v);
    assert!(
        (predicted - fit.cells[worst].held_out.unwrap()).abs() < 2e-3,
        "refit {predicted} vs held out {:?}",
        fit.cells[worst].held_out
    );

    // Reproducible: the same fit again gives the same numbers, and from another start
    // the fit reaches the same optimum.
    let setup = FitSetup {
        leave_one_out: false,
        ..FitSetup::default()
    };
    let same = friction_fit::fit("Table 4", &cells, &setup);
    assert_eq!(same.params, fit.params);
    let mut other = setup.clone();
    other.start.load_coulomb_nm = 3e-3;
    other.start.drive_coulomb_nm = 0.1;
    other.start.damper_exponent = 0.95;
    let again = friction_fit::fit("Table 4", &cells, &other);
    assert!((again.rms_fitted - fit.rms_fitted).abs() < 1e-3);
    for name in ["load_coulomb_nm", "damper_exponent"] {
        let (a, b) = (
            again.param(name).unwrap().value,
            fit.param(name).unwrap().value,
        );
        assert!((a - b).abs() <= 0.02 * b, "{name}: {a} vs {b}");
    }
}

/// The rig's achieved numbers at 10 V (eqs. 15, 16 with the output held, 21 at 1 Hz), by
/// hand from Table 1 and Table 3's B1H: stall torque, no-load speed, |Z|, and the rated
/// speed against B2H (eq. 15).
fn rig_numbers() -> (f64, f64, f64, f64) {
    let g = 837.0 / 13.0;
    let gk = g * 0.049;
    let (kv, beff) = (gk / 120.0, gk * gk / 120.0);
    let b1 = 4.73e-3;
    let jd = 1.24e-4 + g * g * 4.3e-7;
    let stall = b1 * kv * 10.0 / (beff + b1);
    let w0 = 10.0 / gk;
    let s = nalgebra::Complex::new(0.0, std::f64::consts::TAU);
    let z = ((s * jd + beff) * b1 / (s * jd + beff + b1)).norm();
    let b2h = 5.40e-3;
    let rated = b1 * kv * 10.0 / (b1 * b2h + (b1 + b2h) * beff);
    (stall, w0, z, rated)
}

/// The rig's numbers as a designer would quote them (two or three digits).
const RIG_TARGETS: [&str; 10] = [
    "--torque-nm",
    "0.014",
    "--speed-rad-s",
    "3.17",
    "--impedance-nms-per-rad",
    "0.0045",
    "--at-hz",
    "1",
    "--supply-v",
    "10",
];

#[test]
fn design_with_the_thesis_rigs_targets_lists_the_rig_and_its_designs_meet_them_as_scenarios() {
    let (stall, w0, z, _) = rig_numbers();
    // The quoted targets are the rig's own numbers, rounded.
    assert!((stall - 0.014).abs() < 0.02 * stall, "{stall}");
    assert!((w0 - 3.17).abs() < 0.01 * w0, "{w0}");
    assert!((z - 0.0045).abs() < 0.01 * z, "{z}");
    let dir = scratch("design_rig");
    let out = dir.to_str().unwrap();
    let mut args = vec!["design"];
    args.extend(RIG_TARGETS);
    args.extend(["--out", out]);
    let (ok, stdout, stderr) = svasim(&args);
    assert!(ok, "{stderr}");
    println!("{stdout}");
    let listed = listed_rig_like(&dir, 3);

    // Each of the top three, loaded from the file it was written to and run by the
    // scenario runner, meets the targets and what it claims.
    let (torque_t, speed_t, z_t) = (0.014, 3.17, 0.0045);
    for l in &listed {
        let rank = l["rank"].as_u64().unwrap();
        let d = &l["design"];
        let claim = |k: &str| d[k].as_f64().unwrap();
        let path = dir.join(format!("design_{rank}.toml"));
        let scn = scenario::load(&path).unwrap();
        assert_eq!(scn.joints.len(), 1);
        // As written (the target load damping): ω2/ω1 is the claimed efficiency (eq. 17).
        let end = |s: &scenario::Scenario| {
            let log = runner::run(s, Logging::FinalOnly).unwrap();
            log.samples.last().unwrap()[0]
        };
        let e = end(&scn);
        assert!((e.omega2_rad_s / e.omega1_rad_s - claim("efficiency")).abs() < 1e-4);
        assert!((e.omega2_rad_s / claim("rated_speed_rad_s") - 1.0).abs() < 1e-3);
        // The drive's power there, τ·ω1, is the load's B2·ω2² over the efficiency (eq. 17).
        let power = e.tau_nm * e.omega1_rad_s;
        assert!((power / claim("rated_drive_power_w") - 1.0).abs() < 1e-3);
        // No load: the no-load speed, within the band.
        let mut free = scn.clone();
        free.joints[0].damping_nms_per_rad = 0.0;
        let w = end(&free).omega2_rad_s;
        assert!(
            (w - speed_t).abs() <= 0.05 * speed_t,
            "design {rank}: ω0 {w}"
        );
        assert!((w / claim("no_load_speed_rad_s") - 1.0).abs() < 1e-3);
        // Output held: the stall torque.
        let mut held = scn.clone();
        held.joints[0].damping_nms_per_rad = 1e3;
        let tau = end(&held).tau_nm;
        assert!(tau >= torque_t, "design {rank}: stall {tau}");
        assert!((tau / claim("stall_torque_nm") - 1.0).abs() < 1e-3);
        // Back-driven at 1 Hz with the motor shorted.
        let setup = ImpedanceSetup {
            joint: 0,
            actuators: vec![ActuatorKind::Sva],
            amplitude_rad_s: 1.0,
            shorted: true,
        };
        let zm = impedance::measure_frequency(&scn, &setup, ActuatorKind::Sva, 1.0)
            .unwrap()
            .norm();
        assert!(zm <= z_t, "design {rank}: |Z| {zm}");
        assert!((zm / claim("impedance_nms_per_rad") - 1.0).abs() < 1e-3);
    }
}

/// The designs `svasim design` listed in `dir/design.json`, after checking there are `n`
/// and one is within 10 % of the rig's g, B1, KT, R and Jm (Table 1, Table 3's B1H).
fn listed_rig_like(dir: &std::path::Path, n: usize) -> Vec<serde_json::Value> {
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("design.json")).unwrap()).unwrap();
    let listed = json["listed"].as_array().unwrap().clone();
    assert_eq!(listed.len(), n);
    let near = |d: &serde_json::Value, key: &str, rig: f64| {
        (d[key].as_f64().unwrap() / rig - 1.0).abs() <= 0.10
    };
    let rig_like = listed.iter().map(|l| &l["design"]).any(|d| {
        near(d, "gear_ratio", 837.0 / 13.0)
            && near(d, "b1_nms_per_rad", 4.73e-3)
            && near(d, "torque_constant_nm_per_a", 0.049)
            && near(d, "resistance_ohm", 120.0)
            && near(d, "rotor_inertia_kgm2", 4.3e-7)
    });
    assert!(
        rig_like,
        "no listed design within 10 % of the rig: {listed:#?}"
    );
    listed
}

/// The "rated" form of the speed target: the rig's speed against its heaviest load B2H.
/// The rig itself meets these targets (by hand, eqs. 15, 16, 21), so the best design found
/// can be no worse in impedance; with the no-load speed free the search goes to the fast
/// edge of the band and finds lower-impedance designs than the rig.
#[test]
fn design_with_the_rigs_rated_speed_beats_the_rig() {
    let (stall, _, z, rated) = rig_numbers();
    assert!((rated - 1.44).abs() < 0.01 * rated, "{rated}");
    assert!(stall >= 0.014 && (rated - 1.44).abs() <= 0.05 * 1.44 && z <= 0.0045);
    let dir = scratch("design_rig_rated");
    let mut args = vec!["design"];
    args.extend(RIG_TARGETS);
    args[4] = "1.44";
    args.extend(["--rated", "--out", dir.to_str().unwrap()]);
    let (ok, stdout, stderr) = svasim(&args);
    assert!(ok, "{stderr}");
    println!("{stdout}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("design.json")).unwrap()).unwrap();
    let listed = json["listed"].as_array().unwrap();
    assert_eq!(listed.len(), 3);
    let best = listed[0]["verified"]["impedance_nms_per_rad"]
        .as_f64()
        .unwrap();
    assert!(best <= z, "best |Z| {best} vs the rig's {z}");
    for l in listed {
        // As written, against B2H: the rated speed within ±5 %.
        let scn = scenario::load(&dir.join(format!("design_{}.toml", l["rank"]))).unwrap();
        let log = runner::run(&scn, Logging::FinalOnly).unwrap();
        let e = log.samples.last().unwrap()[0];
        assert!(
            (e.omega2_rad_s - 1.44).abs() <= 0.05 * 1.44,
            "{l:#?}: ωL {}",
            e.omega2_rad_s
        );
    }
}

/// Runs the svasim binary with `args`; checks it fails (non-zero exit, nothing on stdout)
/// with one line `error: …` on stderr, and returns that line.
fn fails_on_one_line(args: &[&str]) -> String {
    let (ok, stdout, stderr) = svasim(args);
    assert!(!ok && stdout.is_empty(), "{args:?}: {stdout}");
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(stderr.starts_with("error: "), "{stderr}");
    stderr.trim_end().to_string()
}

#[test]
fn design_says_which_target_cannot_be_met() {
    let dir = scratch("design_impossible");
    let mut args = vec!["design"];
    args.extend(RIG_TARGETS);
    // Above any candidate's stall torque at 10 V.
    args[2] = "5";
    args.extend(["--out", dir.to_str().unwrap()]);
    let e = fails_on_one_line(&args);
    assert!(
        e.starts_with("error: --torque-nm: 5 N·m cannot be met"),
        "{e}"
    );
    assert!(!dir.join("design.json").exists());
    // Torque and impedance each reachable, not together.
    args[2] = "0.02";
    let e = fails_on_one_line(&args);
    assert!(e.contains("cannot be met together"), "{e}");
    // A speed no gear ratio in the search gives, no-load or rated.
    args[2] = "0.014";
    args[4] = "10000";
    for extra in [None, Some("--rated")] {
        let mut a = args.clone();
        a.extend(extra);
        let e = fails_on_one_line(&a);
        assert!(
            e.starts_with("error: --speed-rad-s: 10000 rad/s (±5 %) as the "),
            "{e}"
        );
    }
}

/// Runs `svasim fit-friction` on a file `name` holding `text`; checks it fails with one line
/// and returns that line.
fn fit_friction_error(dir: &std::path::Path, name: &str, text: &str) -> String {
    let p = write(dir, name, text);
    fails_on_one_line(&[
        "fit-friction",
        p.to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
    ])
}

#[test]
fn fit_friction_names_the_file_row_and_column_of_bad_data() {
    let dir = scratch("fit_bad_csv");
    let e = fit_friction_error(
        &dir,
        "bad.csv",
        "# a comment\nb1_nms_per_rad,b2_nms_per_rad,vin_v,ratio\n4.73e-3,5.4e-3,10,0.46\n4.73e-3,5.4e-3,ten,0.5\n",
    );
    assert!(
        e.contains("bad.csv: row 2 (line 4), column 'vin_v': 'ten' is not a number"),
        "{e}"
    );
    let e = fit_friction_error(
        &dir,
        "nocol.csv",
        "b1_nms_per_rad,b2_nms_per_rad,vin_v\n1,2,3\n",
    );
    assert!(
        e.contains("nocol.csv: header (line 1): needs a column 'ratio'"),
        "{e}"
    );
    let e = fit_friction_error(
        &dir,
        "negative.csv",
        "b1_nms_per_rad,b2_nms_per_rad,vin_v,ratio\n-1e-3,1e-3,10,0.5\n",
    );
    assert!(
        e.contains("negative.csv: row 1 (line 2), column 'b1_nms_per_rad': -0.001 must be a positive number"),
        "{e}"
    );
}

#[test]
fn bad_files_and_options_of_both_commands_fail_on_one_line_naming_them() {
    let dir = scratch("design_bad_files");
    let missing = dir.join("missing.csv");
    let e = fails_on_one_line(&["fit-friction", missing.to_str().unwrap()]);
    assert!(
        e.starts_with(&format!("error: {}: (file): ", missing.display())),
        "{e}"
    );
    let e = fails_on_one_line(&["fit-friction", "--set", "damper_exponent=2"]);
    assert_eq!(e, "error: --set: damper_exponent = 2 must be in (0, 1]");
    let e = fails_on_one_line(&["fit-friction", "--fit", "friction"]);
    assert!(
        e.starts_with("error: --fit: unknown parameter 'friction' (known: "),
        "{e}"
    );

    let design = |catalogue: &std::path::Path| {
        let mut a = vec!["design"];
        a.extend(RIG_TARGETS);
        a.extend(["--catalogue", catalogue.to_str().unwrap()]);
        a.extend(["--out", dir.to_str().unwrap()]);
        fails_on_one_line(&a)
    };
    let p = write(&dir, "short.toml", "[[motor]]\nname = \"x\"\n");
    let e = design(&p);
    assert!(
        e.starts_with(&format!(
            "error: {}: motor[0]: missing field `",
            p.display()
        )),
        "{e}"
    );
    let p = write(
        &dir,
        "negative.toml",
        "[[motor]]\nname = \"x\"\ndescription = \"\"\ntorque_constant_nm_per_a = -0.049\nresistance_ohm = 120.0\nrotor_inertia_kgm2 = 4.3e-7\nsource = \"\"\n",
    );
    let e = design(&p);
    assert_eq!(
        e,
        format!(
            "error: {}: motor[0] (x).torque_constant_nm_per_a: -0.049 must be a positive number",
            p.display()
        )
    );
    let p = write(&dir, "syntax.toml", "[[motor]\n");
    let e = design(&p);
    assert!(
        e.starts_with(&format!("error: {}: line 1, column ", p.display())),
        "{e}"
    );
}

#[test]
fn fit_friction_writes_its_report_and_plot() {
    let dir = scratch("fit_outputs");
    let (ok, stdout, stderr) =
        svasim(&["fit-friction", "--no-loo", "--out", dir.to_str().unwrap()]);
    assert!(ok, "{stderr}");
    assert!(
        stdout.contains("RMS error: linear (eq. 17) 0.1434"),
        "{stdout}"
    );
    for ext in ["json", "png", "svg"] {
        assert!(dir
            .join(format!("thesis_table4.fit-friction.{ext}"))
            .exists());
    }
    let json: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("thesis_table4.fit-friction.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(json["cells"].as_array().unwrap().len(), 9);
    assert!(json["rms_fitted"].as_f64().unwrap() <= 0.07);
}
