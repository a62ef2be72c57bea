//! `svasim identify`: the thesis's damper characterisation (section 3.2, Tables 2 and 3).

use crate::common::{scratch, svasim};
use crate::drive::{drive_with, scenario_with};
use std::fmt::Write as _;
use std::path::Path;
use svasim::analysis::identify::{self, IdentifyOptions};
use svasim::format::riglog::{Calibration, RigLog};
use svasim::hw::DriverSpec;
use svasim::util::prng::SplitMix64;

/// A gage calibration that is not linear, so the table matters: τ = 0.02·v + 0.001·v².
fn calibration() -> Calibration {
    Calibration::new(
        (0..=10)
            .map(|i| i as f64 * 0.5)
            .map(|v| (v, 0.02 * v + 0.001 * v * v))
            .collect(),
    )
    .unwrap()
}

/// The gage voltage for torque `tau` under [`calibration`] (inverse by bisection).
fn gage_v(cal: &Calibration, tau: f64) -> f64 {
    let (mut a, mut b) = (-10.0, 20.0);
    for _ in 0..100 {
        let m = 0.5 * (a + b);
        if cal.torque_nm(m) < tau {
            a = m;
        } else {
            b = m;
        }
    }
    0.5 * (a + b)
}

fn write_calibration(path: &Path, cal: &Calibration) {
    let mut s = String::from("# test calibration table\ngage_v,torque_nm\n");
    for (v, t) in &cal.points {
        writeln!(s, "{v},{t}").unwrap();
    }
    std::fs::write(path, s).unwrap();
}

fn identify_cli(log: &Path, out: &Path) -> serde_json::Value {
    let (ok, stdout, stderr) = svasim(&[
        "identify",
        log.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{stderr}");
    assert!(stdout.contains("cf. thesis Table 3"), "{stdout}");
    let stem = log.file_stem().unwrap().to_string_lossy();
    assert!(out.join(format!("{stem}.identify.png")).exists());
    crate::common::read_json(&out.join(format!("{stem}.identify.json")))
}

#[test]
fn identify_recovers_b1_from_simulated_logs_with_quantisation_and_noise() {
    let dir = scratch("identify-sim");
    let cal = calibration();
    for (preset, b1) in [("B1H", 4.73e-3), ("B1L", 1.10e-3)] {
        let scn = scenario_with(
            "scenarios/thesis_damper_characterisation.toml",
            &[
                ("joints.output_shaft.actuator.sva.b1_preset", preset.into()),
                ("drive.encoder_counts_per_rev", toml::Value::Integer(8192)),
                ("drive.gage_noise_nm", 1e-4.into()),
            ],
        );
        let log = drive_with(&scn, DriverSpec::Sim, scn.n_steps()).unwrap();
        // The rig's log: command voltage, both encoders, the gage as a raw voltage.
        let mut csv = String::from("# simulated thesis damper rig, 2 kHz\nt_s,shaft.vin_v,shaft.theta1_rad,shaft.theta2_rad,shaft.gage_v\n");
        for (t, s) in log.times_s.iter().zip(&log.samples) {
            let m = s[0].measured;
            writeln!(
                csv,
                "{t:?},{:?},{:?},{:?},{:?}",
                s[0].written.value(),
                m.theta1_rad,
                m.theta2_rad,
                gage_v(&cal, m.gage_nm.unwrap())
            )
            .unwrap();
        }
        let path = dir.join(format!("rig_{preset}.csv"));
        std::fs::write(&path, csv).unwrap();
        write_calibration(&dir.join(format!("rig_{preset}.calibration.csv")), &cal);
        let json = identify_cli(&path, &dir);
        let b = json["table3_line_through_steps"]["b_nms_per_rad"]
            .as_f64()
            .unwrap();
        let err = b / b1 - 1.0;
        assert!(err.abs() < 0.02, "{preset}: identified {b}, true {b1}");
        assert_eq!(json["steps"].as_array().unwrap().len(), 3);
        assert_eq!(json["speed_from"], "theta1 - theta2");
        println!("identify on a simulated {preset} log (8192-count encoders, 0.1 mN·m gage noise, nonlinear calibration): B = {:.4} mN·m·s/rad, error {:+.3} %", 1e3 * b, 100.0 * err);
    }
}

/// Thesis Table 2 (mN·m·s/rad at 4, 7, 10 V) and Table 3 (B1M's 3.14 is not π).
#[allow(clippy::approx_constant)]
const TABLE2: [(&str, [f64; 3], f64); 6] = [
    ("B1H", [7.90, 5.38, 4.45], 4.73),
    ("B1M", [4.67, 3.51, 2.94], 3.14),
    ("B1L", [1.54, 1.17, 1.05], 1.10),
    ("B2H", [7.60, 6.22, 5.00], 5.40),
    ("B2M", [4.22, 3.56, 2.90], 3.11),
    ("B2L", [0.95, 1.32, 0.89], 1.01),
];

/// A log like the thesis's stair test: 0/4/7/10 V for 2 s each at 2 kHz, the far end held
/// (no θ2 column), the damper's speed reaching each plateau with a 30 ms lag, its torque
/// B_step·ω (the shear-thinned B of each step), a noisy gage with spikes, an 8192-count
/// encoder.
fn thesis_like_log(path: &Path, b_mnms: [f64; 3], speeds: [f64; 3], seed: u64) {
    let cal = calibration();
    let mut rng = SplitMix64::new(seed);
    let q = std::f64::consts::TAU / 8192.0;
    let dt = 5e-4;
    let levels = [0.0, 4.0, 7.0, 10.0];
    let mut s = String::from("t_s,rig.vin_v,rig.theta1_rad,rig.gage_v\n");
    let (mut theta, mut omega) = (0.0f64, 0.0f64);
    for k in 0..16000 {
        let t = k as f64 * dt;
        let step = (k / 4000).min(3);
        let (target, b) = if step == 0 {
            (0.0, 0.0)
        } else {
            (speeds[step - 1], 1e-3 * b_mnms[step - 1])
        };
        omega += (target - omega) * (dt / 0.03);
        theta += omega * dt;
        let mut v = gage_v(&cal, b * omega) + 0.01 * rng.normal();
        if k % 97 == 0 {
            v += 0.5; // a spike: what the median filter is for
        }
        writeln!(
            s,
            "{t:?},{:?},{:?},{v:?}",
            levels[step],
            (theta / q).floor() * q
        )
        .unwrap();
    }
    std::fs::write(path, s).unwrap();
    write_calibration(
        &path.with_file_name(format!(
            "{}.calibration.csv",
            path.file_stem().unwrap().to_string_lossy()
        )),
        &cal,
    );
}

#[test]
fn identify_reproduces_the_table3_procedure_on_thesis_like_stair_logs() {
    let dir = scratch("identify-thesis");
    // Plateau speeds in the ratio 1.5 : 4.5 : 7.5 (a drive with ~2.5 V of dead band).
    let speeds = [0.6, 1.8, 3.0];
    for (i, (name, b2, b3_printed)) in TABLE2.iter().enumerate() {
        let path = dir.join(format!("stair_{name}.csv"));
        thesis_like_log(&path, *b2, speeds, 11 + i as u64);
        let rig = RigLog::read(&path).unwrap();
        let cal = Calibration::read(&RigLog::sidecar_calibration(&path).unwrap()).unwrap();
        let id = identify::identify(&rig, Some(&cal), &IdentifyOptions::default()).unwrap();
        assert_eq!(id.steps.len(), 3);
        for (st, b) in id.steps.iter().zip(b2) {
            let e = 1e3 * st.b_nms_per_rad / b - 1.0;
            assert!(
                e.abs() < 0.01,
                "{name} at {} V: {} vs Table 2 {b}",
                st.vin_v,
                1e3 * st.b_nms_per_rad
            );
        }
        // Table 3 as the thesis computed it: the line through the origin over the three
        // (ω, τ) points, Σ B_i·ω_i² / Σ ω_i² — computed here from Table 2 directly.
        let expected = b2.iter().zip(speeds).map(|(b, w)| b * w * w).sum::<f64>()
            / speeds.iter().map(|w| w * w).sum::<f64>();
        let got = 1e3 * id.table3.param("b_nms_per_rad");
        assert!(
            (got / expected - 1.0).abs() < 0.005,
            "{name}: {got} vs {expected}"
        );
        assert!(
            (got / b3_printed - 1.0).abs() < 0.015,
            "{name}: {got} vs printed Table 3 {b3_printed}"
        );
        println!(
            "{name}: steps {:.3} {:.3} {:.3} (Table 2 {:?}), line through the steps {got:.3} (from Table 2: {expected:.3}, printed Table 3: {b3_printed}), power law n = {:.3}",
            1e3 * id.steps[0].b_nms_per_rad,
            1e3 * id.steps[1].b_nms_per_rad,
            1e3 * id.steps[2].b_nms_per_rad,
            b2,
            id.power_law.param("n")
        );
    }
}

#[test]
fn fits_match_independent_computations() {
    let mut rng = SplitMix64::new(5);
    // Shear thinning, τ = 0.01·ω^0.7, with noise, over both directions.
    let pts: Vec<(f64, f64)> = (0..400)
        .map(|i| {
            let w = (0.2 + 4.8 * (i % 200) as f64 / 199.0) * if i < 200 { 1.0 } else { -1.0 };
            (
                w,
                0.01 * w.abs().powf(0.7) * w.signum() + 2e-4 * rng.normal(),
            )
        })
        .collect();
    let pl = identify::fit_power_law(&pts);
    // Independently: a plain grid over n with the least-squares c for each n.
    let sse = |c: f64, n: f64| {
        pts.iter()
            .map(|&(w, t)| (t - c * w.abs().powf(n) * w.signum()).powi(2))
            .sum::<f64>()
    };
    let (mut best_n, mut best) = (0.0, f64::MAX);
    for i in 0..=30000 {
        let n = 0.4 + 0.6 * i as f64 / 30000.0;
        let f: Vec<f64> = pts
            .iter()
            .map(|&(w, _)| w.abs().powf(n) * w.signum())
            .collect();
        let c = pts.iter().zip(&f).map(|(p, f)| p.1 * f).sum::<f64>()
            / f.iter().map(|f| f * f).sum::<f64>();
        let e = sse(c, n);
        if e < best {
            best = e;
            best_n = n;
        }
    }
    assert!(
        (pl.param("n") - best_n).abs() < 1e-4,
        "{} vs {best_n}",
        pl.param("n")
    );
    assert!((pl.param("n") - 0.7).abs() < 0.02);
    assert!((pl.param("c_nm_per_rad_s_pow_n") / 0.01 - 1.0).abs() < 0.02);
    let mean = pts.iter().map(|p| p.1).sum::<f64>() / pts.len() as f64;
    let sst: f64 = pts.iter().map(|p| (p.1 - mean).powi(2)).sum();
    assert!((pl.r2 - (1.0 - best / sst)).abs() < 1e-6);

    // Coulomb + viscous, τ = 2 mN·m·sgn ω + 4 mN·m·s/rad·ω: against nalgebra's SVD solve.
    let pts: Vec<(f64, f64)> = (0..300)
        .map(|i| {
            let w = -3.0 + 6.0 * i as f64 / 299.0 + 1e-3;
            (w, 0.002 * w.signum() + 0.004 * w + 1e-4 * rng.normal())
        })
        .collect();
    let cv = identify::fit_coulomb_viscous(&pts);
    let a = nalgebra::DMatrix::from_fn(pts.len(), 2, |r, c| {
        if c == 0 {
            pts[r].0.signum()
        } else {
            pts[r].0
        }
    });
    let y = nalgebra::DVector::from_iterator(pts.len(), pts.iter().map(|p| p.1));
    let x = a.svd(true, true).solve(&y, 1e-15).unwrap();
    assert!((cv.param("coulomb_nm") - x[0]).abs() < 1e-12);
    assert!((cv.param("b_nms_per_rad") - x[1]).abs() < 1e-12);
    assert!((cv.param("coulomb_nm") - 0.002).abs() < 1e-4);
    let lin = identify::fit_linear(&pts);
    assert!(
        cv.r2 > lin.r2,
        "the Coulomb term must explain more than a line"
    );
}

#[test]
fn median_filter_and_speed_use_the_following_window() {
    let x = [5.0, 1.0, 2.0, 100.0, 3.0, 4.0];
    assert_eq!(
        identify::median_following(&x, 3),
        vec![2.0, 2.0, 3.0, 4.0, 3.5, 4.0]
    );
    let t = [0.0, 1.0, 2.0, 3.0];
    let x = [0.0, 1.0, 4.0, 9.0];
    assert_eq!(
        identify::forward_difference(&t, &x, 1),
        vec![1.0, 3.0, 5.0, 5.0]
    );
    assert_eq!(
        identify::forward_difference(&t, &x, 2),
        vec![2.0, 4.0, 5.0, 5.0]
    );
}

#[test]
fn identify_errors_are_one_line_and_name_the_file() {
    let dir = scratch("identify-bad");
    let cases = [
        (
            "no_gage.csv",
            "t_s,a.vin_v,a.theta1_rad\n0,1,0\n0.1,1,0.1\n",
            "no joint has a torque gage",
        ),
        (
            "no_cal.csv",
            "t_s,a.vin_v,a.theta1_rad,a.gage_v\n0,1,0,0\n0.1,1,0.1,0\n",
            "needs a calibration table",
        ),
        (
            "bad_number.csv",
            "t_s,a.vin_v,a.theta1_rad\n0,1,x\n",
            "line 2, column 'a.theta1_rad'",
        ),
        (
            "time_back.csv",
            "t_s,a.vin_v,a.theta1_rad\n0,1,0\n0,1,0\n",
            "strictly increasing",
        ),
    ];
    for (name, text, needle) in cases {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        let out = dir.join(format!("out-{name}"));
        let (ok, _, stderr) = svasim(&[
            "identify",
            p.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(!ok, "{name}");
        assert_eq!(stderr.lines().count(), 1, "{stderr}");
        assert!(
            stderr.contains(name) && stderr.contains(needle),
            "{name}: {stderr}"
        );
        assert!(!stderr.contains("panicked"));
        assert!(!out.exists() || std::fs::read_dir(&out).unwrap().next().is_none());
    }
}

/// The rig log shipped in `tests/data/riglogs` (written as a data-acquisition program writes
/// one: comment lines, a blank line, spaces after the commas, CRLF line ends; see
/// `make_bench_stair.py`) and its calibration sheet beside it are read and identified: each
/// step's B is the thesis's Table 2 value for B1H the log was made from.
#[test]
fn identify_reads_the_shipped_rig_log_and_its_calibration_sheet() {
    let dir = scratch("identify-shipped");
    let log = crate::common::at("tests/data/riglogs/bench_stair.csv");
    let json = identify_cli(&log, &dir);
    let steps = json["steps"].as_array().unwrap();
    assert_eq!(steps.len(), 3);
    for (st, b) in steps.iter().zip([7.90e-3, 5.38e-3, 4.45e-3]) {
        let got = st["b_nms_per_rad"].as_f64().unwrap();
        assert!((got / b - 1.0).abs() < 0.01, "{got} vs Table 2 {b}");
    }
    // Read directly: 2000 samples at 2 kHz, the comment lines between the steps skipped.
    let rig = RigLog::read(&log).unwrap();
    assert_eq!(rig.times_s.len(), 2000);
    assert_eq!(rig.times_s[1999], 0.9995);
    assert_eq!(rig.joints[0].name, "output_shaft");
    assert_eq!(rig.joints[0].vin_v[500], 4.0);
    let cal = Calibration::read(&RigLog::sidecar_calibration(&log).unwrap()).unwrap();
    assert_eq!(cal.points.len(), 11);
    assert_eq!(cal.points[1], (0.5, 0.01025));
}

/// Reader errors through the rig-log reader still name the file, the line of the file
/// (comment and blank lines counted) and the reason, on one line.
#[test]
fn rig_log_errors_name_the_file_the_line_and_the_reason() {
    let dir = scratch("riglog-errors");
    let header = "# a rig\n\n\"t_s\",\"a,b.vin_v\",a.theta1_rad\n";
    let cases = [
        (
            "bad_number.csv",
            format!("{header}0,1,0\n# note\n0.1,1,zero\n"),
            "line 6, column 'a.theta1_rad': 'zero' is not a number",
        ),
        (
            "empty_cell.csv",
            format!("{header}0,1,0\n0.1,,0\n"),
            "line 5, column 'a,b.vin_v': an empty cell is not a number",
        ),
        (
            "short_row.csv",
            format!("{header}0,1,0\n\n0.1,1\n"),
            "line 6: 2 fields, the header has 3",
        ),
        (
            "first_column.csv",
            "# a rig\ntime,a.vin_v,a.theta1_rad\n0,1,0\n".to_string(),
            "line 2: the first column must be t_s, got 'time'",
        ),
        (
            "not_utf8.csv",
            format!("{header}0,1,0\n0.1,1,\u{e9}\n"),
            "line 5: cell 3 is not valid UTF-8 text",
        ),
        (
            "empty.csv",
            "# nothing\n\n".to_string(),
            "(file): no header line",
        ),
    ];
    for (name, text, needle) in cases {
        let p = dir.join(name);
        // Written as Latin-1, so that the é of the UTF-8 case is one byte, not UTF-8.
        let latin1: Vec<u8> = text.chars().map(|c| u8::try_from(c).unwrap()).collect();
        std::fs::write(&p, latin1).unwrap();
        let msg = RigLog::read(&p).unwrap_err().to_string();
        assert!(!msg.contains('\n'), "{msg}");
        assert!(msg.starts_with(&p.display().to_string()), "{msg}");
        assert!(msg.contains(needle), "{name}: {msg}");
    }
    let cal = dir.join("cal.csv");
    std::fs::write(&cal, "# sheet\ngage_v , torque_nm\n0,0\n\n1,x\n").unwrap();
    let msg = Calibration::read(&cal).unwrap_err().to_string();
    assert!(
        msg.ends_with("line 5: expected two finite numbers gage_v,torque_nm, got '1,x'"),
        "{msg}"
    );
    std::fs::write(&cal, "gage_v;torque_nm\n0;0\n").unwrap();
    let msg = Calibration::read(&cal).unwrap_err().to_string();
    assert!(
        msg.ends_with("line 1: the header must be 'gage_v,torque_nm', got 'gage_v;torque_nm'"),
        "{msg}"
    );
}
