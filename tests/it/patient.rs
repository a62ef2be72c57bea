//! The patient arm, the cuffs, the rehab robot's free dynamics, the safety verdicts and the
//! issue-4 scenarios (spasm, transparency), each against an independent computation.

use crate::common::{at, scratch, svasim};
use svasim::actuator::ActuatorKind;
use svasim::analysis::compare;
use svasim::analysis::metrics;
use svasim::model::load_urdf;
use svasim::patient::anthropometry::{segments, Sex};
use svasim::patient::cuff::CuffState;
use svasim::physics::{ArmId, DofLoad, EngineKind, Physics};
use svasim::scenario::{self, Scenario};
use svasim::sim::runner::{self, Logging};

/// Rounds to `digits` decimals (the table's printed precision).
fn round(x: f64, digits: i32) -> f64 {
    let s = 10f64.powi(digits);
    (x * s).round() / s
}

/// Whether `x` prints as `printed` with `digits` decimals (half a unit either side; exact
/// halves such as 1.215 → 1.22 count, whichever way binary round-off tips them).
fn prints_as(x: f64, printed: f64, digits: i32) -> bool {
    (x - printed).abs() <= 0.5 * 10f64.powi(-digits) + 1e-12
}

#[test]
fn de_leva_segments_of_a_75_kg_male_match_the_table() {
    // The fractions, at the table's printed precision (4 digits for mass and CoM, 3 for r_g).
    let s = segments(75.0, 1.75, Sex::Male, None);
    let table = [
        (0.0271, 0.5772, [0.285, 0.269, 0.158]),
        (0.0162, 0.4574, [0.276, 0.265, 0.121]),
        (0.0061, 0.7900, [0.628, 0.513, 0.401]),
    ];
    for (seg, (mf, cf, rg)) in s.iter().zip(table) {
        assert_eq!(round(seg.mass_kg / 75.0, 4), mf);
        assert_eq!(round(seg.com_m / seg.length_m, 4), cf);
        for (i, r_table) in seg.inertia_kgm2.iter().zip(rg) {
            let r = (i / seg.mass_kg).sqrt() / seg.length_m;
            assert_eq!(round(r, 3), r_table);
        }
    }
    // Lengths: de Leva's means scaled by height / mean stature 1.741 m.
    assert!((s[0].length_m - 0.2817 * 1.75 / 1.741).abs() < 1e-12);
    // With de Leva's mean lengths, de Leva's (1996, Table 4) worked example, digit by
    // digit: mass (2 decimals), CoM (3), inertias (4).
    let m = segments(75.0, 1.741, Sex::Male, Some([0.2817, 0.2689, 0.0862]));
    let expect = [
        (2.03, 0.163, [0.0131, 0.0117, 0.0040]),
        (1.22, 0.123, [0.0067, 0.0062, 0.0013]),
        // The sheet prints 0.0006 for the hand's longitudinal inertia; 0.4575 kg ×
        // (0.401 × 0.0862 m)² = 0.000547, which prints as 0.0005: a rounding slip there.
        (0.46, 0.068, [0.0013, 0.0009, 0.0005]),
    ];
    for (seg, (mass, com, inertia)) in m.iter().zip(expect) {
        assert!(
            prints_as(seg.mass_kg, mass, 2),
            "{:?} mass {}",
            seg.segment,
            seg.mass_kg
        );
        assert!(
            prints_as(seg.com_m, com, 3),
            "{:?} com {}",
            seg.segment,
            seg.com_m
        );
        for (i, printed) in seg.inertia_kgm2.iter().zip(inertia) {
            assert!(prints_as(*i, printed, 4), "{:?}: {i}", seg.segment);
        }
    }
    // Forearm + hand about the elbow ≈ 0.078 kg·m² (sheet, parallel-axis theorem).
    let (f, h) = (&m[1], &m[2]);
    let i_elbow = f.inertia_kgm2[0]
        + f.mass_kg * f.com_m.powi(2)
        + h.inertia_kgm2[0]
        + h.mass_kg * (f.length_m + h.com_m).powi(2);
    assert_eq!(round(i_elbow, 3), 0.078);
}

/// The planar two-link robot written out by hand: M(q)·q̈ + C(q, q̇) = 0 in the horizontal
/// plane (gravity along the joint axes does no work).
struct Planar {
    m1: f64,
    c1: f64,
    i1: f64,
    l1: f64,
    m2: f64,
    c2: f64,
    i2: f64,
}

impl Planar {
    fn accel(&self, q: [f64; 2], v: [f64; 2]) -> [f64; 2] {
        let cq = q[1].cos();
        let a = self.i1 + self.m1 * self.c1 * self.c1 + self.m2 * self.l1 * self.l1;
        let b = self.m2 * self.l1 * self.c2;
        let d = self.i2 + self.m2 * self.c2 * self.c2;
        let m11 = a + d + 2.0 * b * cq;
        let m12 = d + b * cq;
        let m22 = d;
        let h = b * q[1].sin();
        let r = [h * (2.0 * v[0] * v[1] + v[1] * v[1]), -h * v[0] * v[0]];
        let det = m11 * m22 - m12 * m12;
        [
            (m22 * r[0] - m12 * r[1]) / det,
            (m11 * r[1] - m12 * r[0]) / det,
        ]
    }
}

/// Max |q − q_rk4| over 1 s of the unactuated rehab_planar2 (gravity on) at step `dt`.
fn planar_free_error(engine: EngineKind, dt: f64) -> f64 {
    // The URDF's stated inertials.
    let arm = Planar {
        m1: 0.571,
        c1: 0.2159,
        i1: 4.12e-3,
        l1: 0.2832,
        m2: 0.313,
        c2: 0.1566,
        i2: 1.75e-3,
    };
    let model = load_urdf(&at("robots/rehab_planar2.urdf")).unwrap();
    let (q0, v0) = ([0.6, 1.2], [0.8, 0.6]);
    let mut ph = Physics::build(engine, &model, [0.0, 0.0, -9.81], &q0, &v0).unwrap();
    let (mut q, mut v) = (q0, v0);
    let mut err: f64 = 0.0;
    let loads = [DofLoad::default(); 2];
    let n = (1.0 / dt).round() as usize;
    let accel = |q: &[f64], v: &[f64]| arm.accel([q[0], q[1]], [v[0], v[1]]).to_vec();
    for _ in 0..n {
        ph.step(dt, &loads);
        for _ in 0..10 {
            crate::common::rk4(accel, &mut q, &mut v, dt / 10.0);
        }
        err = err.max((ph.q(0) - q[0]).abs()).max((ph.q(1) - q[1]).abs());
    }
    err
}

#[test]
fn the_planar_rehab_robot_moves_freely_as_its_equations_of_motion_say() {
    for engine in crate::common::ENGINES {
        println!("engine: {}", engine.name());
        let e_fine = planar_free_error(engine, 1e-4);
        let e_ms = planar_free_error(engine, 1e-3);
        println!("rehab_planar2 free motion, 1 s: max |q − q_rk4| = {e_fine:.3e} rad at 0.1 ms, {e_ms:.3e} rad at 1 ms");
        assert!(e_fine < 1e-3, "error {e_fine} rad at 0.1 ms");
    }
}

fn spasm() -> Scenario {
    scenario::load(&at("scenarios/spasm_elbow.toml")).unwrap()
}

#[test]
fn a_cuff_reports_k_times_its_stretch_equal_and_opposite_on_the_two_bodies() {
    for engine in crate::common::ENGINES {
        println!("engine: {}", engine.name());
        let scn = spasm();
        let setup = scn.patient.as_ref().unwrap();
        // The scenario's posture (45°, 90°), as written in the file.
        let q0 = [scn.joints[0].q0, scn.joints[1].q0];
        let mut ph = Physics::build(engine, &scn.robot, [0.0; 3], &q0, &[0.0; 2]).unwrap();
        let pq0: Vec<f64> = setup.model.joints.iter().map(|j| j.q0_rad).collect();
        let arm = ph.add_arm(&setup.model.arm, &pq0, &[0.0; 2]).unwrap();
        assert_eq!(arm, ArmId(1));
        let cuff = &setup.cuffs[1];
        assert_eq!(cuff.name, "forearm");
        let mut st = CuffState::strap(cuff, &ph, arm);
        // The stated points agree to the URDF's 0.1 mm (0.1352 m vs half the 0.2703 m forearm).
        assert!(
            st.misalignment_m < 1e-4,
            "misalignment {}",
            st.misalignment_m
        );
        // Turn the robot's elbow by δ: the cuff point on the forearm link (0.1352 m from the
        // elbow) moves by a chord of that circle; the patient does not move.
        let d = 0.01;
        ph.set_state(&[q0[0], q0[1] + d], &[0.0; 2]);
        st.update(cuff, &ph, arm, 0.0);
        let w = st.wrench(cuff);
        let (a0, a1) = (q0[0] + q0[1], q0[0] + q0[1] + d);
        let r = 0.1352;
        let dx = [r * (a1.cos() - a0.cos()), r * (a1.sin() - a0.sin()), 0.0];
        for (a, d) in dx.iter().enumerate() {
            let expect = cuff.stiffness_n_per_m * d;
            assert!(
                (w.force_n[a] - expect).abs() < 1e-9 * cuff.stiffness_n_per_m,
                "axis {a}: {} vs k·Δx = {expect}",
                w.force_n[a]
            );
        }
        // The rotation: δ about +z, torque k_θ·δ.
        assert!((w.torque_nm.z - cuff.rot_stiffness_nm_per_rad * d).abs() < 1e-9);
        assert!(w.torque_nm.x.abs() < 1e-12 && w.torque_nm.y.abs() < 1e-12);
        // Default k: ISO/TS 15066 Table A.3, lower arm 40 N/mm.
        assert_eq!(cuff.stiffness_n_per_m, 40e3);
        let [on_patient, on_robot] = w.link_wrenches(cuff, arm);
        for a in 0..3 {
            assert_eq!(on_patient.force_n[a], -on_robot.force_n[a]);
            assert_eq!(on_patient.torque_nm[a], -on_robot.torque_nm[a]);
        }
        assert_eq!(on_robot.arm, ArmId::ROBOT);
        assert_eq!(on_patient.arm, arm);
    }
}

#[test]
fn in_a_spasm_the_svas_torque_stays_within_its_damper_bound_and_the_comparison_is_fair() {
    let scn = spasm();
    let v = compare::run(&scn, &[ActuatorKind::Sva, ActuatorKind::Stiff]).unwrap();
    let forearm = |i: usize| v[i].safety().cuffs[1].peak_force_n;
    let (sva, stiff) = (forearm(0), forearm(1));
    // The SVA's torque on the elbow is B1·(ω1 − ω2) at every sample, so bounded by
    // B1·max|Δω|; the cuff force it can cause is that over the lever arm.
    let elbow = 1;
    let b1 = 2.0;
    let log = &v[0].log;
    let max_slip = log
        .samples
        .iter()
        .map(|s| (s[elbow].omega1_rad_s - s[elbow].omega2_rad_s).abs())
        .fold(0.0, f64::max);
    let max_tau = log
        .samples
        .iter()
        .map(|s| s[elbow].tau_nm.abs())
        .fold(0.0, f64::max);
    let lever = 0.1352;
    let bound = b1 * max_slip / lever;
    println!(
        "spasm_elbow forearm cuff: SVA {sva:.3} N, stiff {stiff:.3} N, stiff/SVA = {:.3}; \
         B1·max|Δω| = {:.3} N·m, / lever {lever} m = {bound:.3} N; SVA peak torque {max_tau:.3} N·m",
        stiff / sva,
        b1 * max_slip
    );
    assert!(max_tau <= b1 * max_slip * (1.0 + 1e-9));
    // Both drives do the task (sized to hold through the spasm), so the comparison is
    // fair: under this 20 N.m/rad impedance the rendered impedance, not the actuator, sets
    // the slow spasm's cuff force, and the two agree within 5 %. (With the first version's
    // B1 = 0.5 the SVA's 40 % lower force came from its drive giving up at the supply limit.)
    assert!(v[0].counts() && v[1].counts());
    assert!(
        (sva - stiff).abs() < 0.05 * stiff,
        "SVA {sva} N vs stiff {stiff} N"
    );
    // The robot's forearm link has inertia of its own: to follow the patient it is
    // accelerated by the cuff too, so the cuff force may pass B1·max|Δω|/lever by the
    // link's inertial torque I_link·|α| / lever (I_link about the elbow from the URDF:
    // 1.75e-3 + 0.313 × 0.1566² kg·m², α the link's absolute angular acceleration).
    let i_link = 1.75e-3 + 0.313 * 0.1566f64.powi(2);
    let t = &log.times_s;
    let max_alpha = (1..t.len())
        .map(|k| {
            let w = |k: usize| log.samples[k][0].omega2_rad_s + log.samples[k][1].omega2_rad_s;
            ((w(k) - w(k - 1)) / (t[k] - t[k - 1])).abs()
        })
        .fold(0.0, f64::max);
    let inertial = i_link * max_alpha / lever;
    println!(
        "  forearm link inertial term I·max|α|/lever = {inertial:.3} N (max |α| = {max_alpha:.1} rad/s²); \
         SVA force over the damper bound: {:.3} N",
        sva - bound
    );
    assert!(
        sva < bound + inertial,
        "SVA {sva} N vs bound {bound} + {inertial} N"
    );
    // Both produce a verdict; the default ISO limits are far away here.
    for x in &v {
        assert!(x.safety().pass(), "{:?}", x.safety().first());
    }
}

#[test]
fn transparency_the_sva_disturbs_the_patients_reach_less_than_the_stiff_actuator() {
    let scn = scenario::load(&at("scenarios/transparency.toml")).unwrap();
    let reference = runner::run(&scn.without_cuffs(), Logging::Every(1)).unwrap();
    let v = compare::run(&scn, &[ActuatorKind::Sva, ActuatorKind::Stiff]).unwrap();
    let (sva_max, sva_rms) = v[0].outcome.transparency.expect("a reach");
    let (st_max, st_rms) = v[1].outcome.transparency.expect("a reach");
    // The full-rate figure is the logged one here: one substep, logged at every step.
    assert_eq!(scn.substeps, 1);
    assert_eq!(
        (sva_max, sva_rms),
        metrics::path_deviation(&v[0].log, &reference)
    );
    println!(
        "transparency: hand path deviation from the unassisted reach: SVA max {sva_max:.4} m rms {sva_rms:.4} m; \
         stiff max {st_max:.4} m rms {st_rms:.4} m"
    );
    assert!(sva_max < st_max && sva_rms < st_rms);
    // The unassisted reach itself ends where it was sent (the patient controller works).
    let last = reference.patient.last().unwrap();
    assert!(
        (last[0].q_rad - 1.309).abs() < 0.05
            && (last[1].q_rad - std::f64::consts::FRAC_PI_3).abs() < 0.05
    );
}

#[test]
fn every_patient_scenario_runs_and_gives_a_verdict_in_the_summary_and_compare_json() {
    let out = scratch("patient-scenarios");
    let o = out.to_str().unwrap();
    for name in [
        "spasm_elbow",
        "transparency",
        "passive_rom",
        "tremor",
        "reach_assist",
        "exo4_hold",
    ] {
        let path = format!("scenarios/{name}.toml");
        let (ok, stdout, stderr) = svasim(&["run", &path, "--out", o]);
        assert!(ok, "{name}: {stderr}");
        let (ok, cmp_out, stderr) =
            svasim(&["compare", &path, "--actuators", "sva,stiff,sea", "--out", o]);
        assert!(
            ok && cmp_out.matches("verdict: ").count() == 3,
            "{name}: {stderr}"
        );
        assert!(stdout.contains("verdict: "), "{name}: {stdout}");
        let json: serde_json::Value =
            crate::common::read_json(&out.join(format!("{name}.summary.json")));
        let r = json["verdict"]["result"].as_str().unwrap();
        assert!(r == "PASS" || r == "FAIL");
        for cuff in ["upper_arm", "forearm"] {
            for key in [
                "peak_force_n",
                "rms_force_n",
                "peak_pressure_n_per_cm2",
                "transferred_energy_j",
                "peak_contact_energy_j",
                "contact_energy_limit_j",
            ] {
                assert!(
                    json["cuffs"][cuff][key].as_f64().is_some(),
                    "{name}: cuffs.{cuff}.{key}"
                );
            }
        }
    }
    let (ok, _, stderr) = svasim(&[
        "compare",
        "scenarios/spasm_elbow.toml",
        "--actuators",
        "sva,stiff,sea",
        "--out",
        o,
    ]);
    assert!(ok, "{stderr}");
    let json: serde_json::Value = crate::common::read_json(&out.join("spasm_elbow.compare.json"));
    for k in ["sva", "stiff", "sea"] {
        assert!(json["outcomes"][k]["verdict"]["result"].is_string());
        assert!(json["safety"][k]["cuffs"]["forearm"]["peak_force_n"]
            .as_f64()
            .is_some());
    }
}

#[test]
fn the_reference_hand_path_is_the_unstrapped_runs_hand_at_every_substep() {
    let scn = scenario::load(&at("scenarios/transparency.toml")).unwrap();
    let full = runner::run(&scn.without_cuffs(), Logging::Every(1)).unwrap();
    let path = svasim::analysis::outcome::reference_hand_path(&scn)
        .unwrap()
        .unwrap();
    assert_eq!(scn.substeps, 1);
    assert_eq!(path, full.hand_m);
    // With 3 substeps, one entry per substep.
    let mut three = scn.clone();
    three.substeps = 3;
    let p3 = svasim::analysis::outcome::reference_hand_path(&three)
        .unwrap()
        .unwrap();
    assert_eq!(p3.len(), 3 * (path.len() - 1) + 1);
    // The streamed deviation is the in-memory one.
    let mut d = metrics::PathDeviation::new(&path);
    let shifted: Vec<[f64; 3]> = path.iter().map(|h| [h[0] + 1e-3, h[1], h[2]]).collect();
    for &h in &shifted {
        d.push(h);
    }
    let (max, rms) = d.finish();
    assert!(
        (max - 1e-3).abs() < 1e-12 && (rms - 1e-3).abs() < 1e-12,
        "{max} {rms}"
    );
    // A patient who does not reach has none.
    let hold = scenario::load(&at("scenarios/spasm_elbow.toml")).unwrap();
    assert!(svasim::analysis::outcome::reference_hand_path(&hold)
        .unwrap()
        .is_none());
}

#[test]
fn a_low_force_limit_fails_with_the_first_violation_time_value_and_limit() {
    let scn = crate::common::shipped_with(
        "scenarios/spasm_elbow.toml",
        "safety.cuffs.forearm.force_limit_n",
        toml::Value::Float(5.0),
    );
    let log = runner::run(&scn, Logging::Every(1)).unwrap();
    let report = metrics::evaluate(&scn, &log);
    assert!(!report.pass());
    let first = report.first().unwrap();
    // Independently: the first sample where |F| exceeds the transient limit 2 × 5 N.
    let k = log
        .cuffs
        .iter()
        .position(|c| c[1].force_magnitude_n() > 10.0)
        .unwrap();
    assert_eq!(first.what, "cuff forearm: force (transient)");
    assert_eq!(first.t_s, log.times_s[k]);
    assert_eq!(first.limit, 10.0);
    assert_eq!(first.value, log.cuffs[k][1].force_magnitude_n());
    assert!(!report.pass());
    assert_eq!(
        report.first().map(|v| v.what.as_str()),
        Some("cuff forearm: force (transient)")
    );
}

#[test]
fn bad_patient_input_is_a_one_line_error_naming_file_and_key() {
    let dir = scratch("patient-errors");
    let text = std::fs::read_to_string(at("scenarios/spasm_elbow.toml"))
        .unwrap()
        .replace(
            "../robots/",
            &format!("{}/robots/", env!("CARGO_MANIFEST_DIR")),
        );
    for (from, to, key) in [
        ("sex = \"male\"", "sex = \"robot\"", "patient.sex"),
        (
            "robot_link = \"fore_link\"",
            "robot_link = \"nope\"",
            "cuffs[1].robot_link",
        ),
        (
            "peak_nm = 4.0",
            "peak_nm = 4.0\nwat = 1",
            "patient.behaviours",
        ),
        ("mas = 2.0", "mas = 7.0", "patient.mas"),
        (
            "type = \"impedance\"",
            "type = \"magic\"",
            "controller.type",
        ),
        (
            "region = \"forearm\"",
            "region = \"knee\"",
            "cuffs[1].region",
        ),
        (
            "[controller]",
            "[joints.elbow.command]\nvin_v = { type = \"constant\", value = 1.0 }\n[controller]",
            "joints.elbow",
        ),
    ] {
        let p = crate::common::write(&dir, "bad.toml", &text.replace(from, to));
        let e = scenario::load(&p).unwrap_err().to_string();
        assert!(e.contains("bad.toml") && e.contains(key), "{e}");
        assert!(!e.contains('\n'), "{e}");
    }
}

/// The spasm scenario at another step (and substeps), everything else equal.
fn spasm_at(dt: f64, substeps: i64) -> Result<Vec<compare::Variant>, compare::CompareError> {
    spasm_with(dt, substeps, None)
}

/// One Euler step past the forearm cuff's stability limit on `spasm_elbow`, s.
const DT_UNSTABLE_S: f64 = 4e-3;

/// [`spasm_at`] with another `integration.method`.
fn spasm_with(
    dt: f64,
    substeps: i64,
    method: Option<&str>,
) -> Result<Vec<compare::Variant>, compare::CompareError> {
    let path = at("scenarios/spasm_elbow.toml");
    let mut table = scenario::read_table(&path).unwrap();
    if let Some(m) = method {
        scenario::set_key(&path, &mut table, "integration.method", m.into()).unwrap();
    }
    scenario::set_key(
        &path,
        &mut table,
        "integration.dt_s",
        toml::Value::Float(dt),
    )
    .unwrap();
    scenario::set_key(
        &path,
        &mut table,
        "integration.substeps",
        toml::Value::Integer(substeps),
    )
    .unwrap();
    let scn = scenario::resolve_table(&path, table).unwrap();
    compare::run(&scn, &[ActuatorKind::Sva, ActuatorKind::Stiff])
}

#[test]
fn the_explicit_cuffs_are_stable_and_converged_up_to_2_ms_and_an_unstable_step_stops() {
    let fine = spasm_at(2.5e-4, 1).unwrap();
    // Within 0.5 %, and 1 % at 4 ms (where the controller also runs 4× less often, at
    // 250 Hz: a different controller, not only a different step).
    for (dt, sub, tol) in [(1e-3, 1, 5e-3), (2e-3, 1, 5e-3), (4e-3, 4, 1e-2)] {
        let v = spasm_at(dt, sub).unwrap();
        for (a, b) in v.iter().zip(&fine) {
            let (x, y) = (
                a.safety().cuffs[1].peak_force_n,
                b.safety().cuffs[1].peak_force_n,
            );
            println!(
                "dt {dt} s × {sub}: {} peak forearm force {x:.4} N (0.25 ms: {y:.4} N)",
                a.kind.name()
            );
            assert!(
                (x - y).abs() < tol * y,
                "{} at dt {dt}: {x} vs {y}",
                a.kind.name()
            );
        }
    }
    // A step past the forearm cuff's stability limit (40 N/mm) in one Euler step: the run
    // stops at the cuff stretch bound and says so, instead of reporting kilonewtons as a
    // result. (The default extrapolated step runs shorter substeps inside and survives it.)
    let v = spasm_with(DT_UNSTABLE_S, 1, Some("euler")).unwrap();
    let d = v
        .iter()
        .find_map(|x| x.outcome.divergence.as_ref())
        .expect("a variant diverges");
    assert!(d.what.contains("cuff"), "{d:?}");
}

#[test]
fn the_generated_planar_arm_moves_as_its_segments_say() {
    for engine in crate::common::ENGINES {
        println!("engine: {}", engine.name());
        // The patient's multibody (from de Leva) against the hand-written planar model with
        // link 2 = forearm + hand lumped by the parallel-axis theorem.
        let scn = spasm();
        let m = &scn.patient.as_ref().unwrap().model;
        let [u, f, h] = &m.segments;
        let m2 = f.mass_kg + h.mass_kg;
        let xh = f.length_m + h.com_m;
        let c2 = (f.mass_kg * f.com_m + h.mass_kg * xh) / m2;
        let i2 = f.inertia_kgm2[0]
            + f.mass_kg * (f.com_m - c2).powi(2)
            + h.inertia_kgm2[0]
            + h.mass_kg * (xh - c2).powi(2);
        let arm = Planar {
            m1: u.mass_kg,
            c1: u.com_m,
            i1: u.inertia_kgm2[0],
            l1: u.length_m,
            m2,
            c2,
            i2,
        };
        let (q0, v0) = ([0.5, 1.0], [1.0, -1.0]);
        let dt = 1e-4;
        let mut ph = Physics::build(engine, &m.arm, [0.0, 0.0, -9.81], &q0, &v0).unwrap();
        let (mut q, mut v) = (q0, v0);
        let accel = |q: &[f64], v: &[f64]| arm.accel([q[0], q[1]], [v[0], v[1]]).to_vec();
        let mut err: f64 = 0.0;
        for _ in 0..5000 {
            ph.step(dt, &[DofLoad::default(); 2]);
            crate::common::rk4(accel, &mut q, &mut v, dt);
            err = err.max((ph.q(0) - q[0]).abs()).max((ph.q(1) - q[1]).abs());
        }
        assert!(
            err < 1e-3,
            "patient arm free motion error {err} rad over 0.5 s"
        );
        // The patient's internal model (the reach feed-forward) is the same arm: the free
        // accelerations of the hand-written model make its M·q̈ + C vanish.
        for (q, v) in [([0.3, 1.2], [0.5, -1.0]), ([1.0, 0.2], [-2.0, 0.7])] {
            let a = arm.accel(q, v);
            let tau = m.planar_dynamics(&q, &v, &a);
            assert!(tau[0].abs() < 1e-12 && tau[1].abs() < 1e-12, "{tau:?}");
        }
    }
}

#[test]
fn behaviour_torques_follow_their_equations() {
    use svasim::patient::behaviour::{Reach, Spasm};
    // Minimum jerk: peak speed 1.875·D/T at mid-movement, at rest at both ends.
    let r = Reach {
        start_s: 0.0,
        duration_s: 0.5,
        from_rad: vec![0.0],
        to_rad: vec![0.4],
        kp_nm_per_rad: 0.0,
        kd_nms_per_rad: 0.0,
        delay_s: 0.0,
        strength_nm: 1.0,
    };
    let (q, v, a) = r.desired(0, 0.25);
    assert!((q - 0.2).abs() < 1e-12 && (v - 1.875 * 0.4 / 0.5).abs() < 1e-12 && a.abs() < 1e-12);
    assert_eq!(r.desired(0, 0.5), (0.4, 0.0, 0.0));
    // Spasm: zero before onset, half the peak at half the rise, the peak on the plateau.
    let s = Spasm {
        joint: 0,
        onset_s: 1.0,
        rise_s: 0.1,
        peak_nm: 4.0,
        duration_s: 0.5,
    };
    assert_eq!(s.torque(0.99), 0.0);
    assert!((s.torque(1.05) - 2.0).abs() < 1e-12);
    assert_eq!(s.torque(1.3), 4.0);
    assert!((s.torque(1.45) - 2.0).abs() < 1e-12);
    assert_eq!(s.torque(1.51), 0.0);
    // Passive joint: spring about rest inside the range, the end stop beyond it.
    let m = &spasm().patient.unwrap().model;
    let p = m.joints[1].passive;
    let (f_in, d_in) = p.load(p.rest_rad + 0.1);
    assert!((f_in + 0.1 * p.stiffness_nm_per_rad).abs() < 1e-12);
    assert_eq!(d_in, p.damping_nms_per_rad);
    let beyond = p.rom_rad[1] + 0.02;
    let (f_out, d_out) = p.load(beyond);
    let expect =
        -p.stiffness_nm_per_rad * (beyond - p.rest_rad) - p.stop_stiffness_nm_per_rad * 0.02;
    assert!((f_out - expect).abs() < 1e-12);
    assert_eq!(d_out, p.damping_nms_per_rad + p.stop_damping_nms_per_rad);
    // McCrea at MAS 2 for 75 kg: K 2.60 N·m/rad, B 0.72 N·m·s/rad (McCrea, Eng & Hodgson 2003).
    assert!(prints_as(p.stiffness_nm_per_rad, 2.60, 2));
    assert!(prints_as(p.damping_nms_per_rad, 0.72, 2));
}

/// The spasticity's reflex switches on where the delayed angle crosses its dynamic
/// threshold, and its damping term jumps there: the stepper is told where, to round-off,
/// from the delay line alone; and a delay reads that instant again one delay later.
#[test]
fn a_reflex_recruitment_and_its_echo_one_delay_later_are_located_from_the_delay_line() {
    use svasim::patient::behaviour::{self, Behaviour, PatientState};
    let scn = scenario::load(&at("scenarios/passive_rom.toml")).unwrap();
    let model = &scn.patient.as_ref().unwrap().model;
    let Some(Behaviour::Spasticity(s)) = model.behaviours.first().cloned() else {
        panic!("passive_rom's behaviour is the elbow's spasticity");
    };
    let (j, n) = (s.joint, model.joints.len());
    // The elbow extending at a steady 0.5 rad/s from 1.5 rad: a stretch of 0.5 rad/s, so
    // the reflex is recruited once q(t − d) < γ + μ·0.5, at t* = d + (1.5 − γ − μ·0.5)/0.5.
    let (q0, speed) = (1.5, 0.5);
    let t_star = s.delay_s + (q0 - s.gamma_rad - s.mu_s * speed) / speed;
    assert!(t_star > 0.1 && t_star < 0.9, "{t_star}");
    let dt = 1e-3;
    let mut state = PatientState::with_step(model, dt);
    let mut q = vec![0.0; n];
    let mut v = vec![0.0; n];
    for k in 0..=1000 {
        let t = k as f64 * dt;
        q[j] = q0 - speed * t;
        v[j] = -speed;
        state.record(t, &q, &v);
        state.commit_step();
        let t_next = t + dt;
        // The step under way is the one after the newest sample.
        if t < t_star && t_next > t_star {
            let (ts, level) = behaviour::next_switch(model, &state, t, t_next)
                .expect("the recruitment inside the step");
            println!("recruitment at {ts:.15} s (exact {t_star:.15}), level {level}");
            assert!((ts - t_star).abs() < 1e-12, "{ts} vs {t_star}");
            assert_eq!(level, 0);
            // Just past it the reflex acts, its damping term included; just before, not.
            let mut before = vec![0.0; n];
            let mut after = vec![0.0; n];
            behaviour::torques(model, &state, t_star - 1e-9, &mut before);
            behaviour::torques(model, &state, ts, &mut after);
            assert_eq!(before[j], 0.0);
            assert!(
                (after[j] - s.damping_nms_per_rad * speed).abs() < 1e-6,
                "the jump is b·stretch: {} vs {}",
                after[j],
                s.damping_nms_per_rad * speed
            );
            state.add_break(ts, level);
        } else if t + dt <= t_star || t > t_star + s.delay_s + dt {
            assert_eq!(
                behaviour::next_switch(model, &state, t, t_next),
                None,
                "t = {t}"
            );
        }
        // One delay later the reflex's own jump comes back as a corner.
        let echo = t_star + s.delay_s;
        if t < echo && t_next > echo && t > t_star + dt {
            let (ts, level) = behaviour::next_switch(model, &state, t, t_next)
                .expect("the breakpoint's echo inside the step");
            assert!((ts - echo).abs() < 1e-12, "{ts} vs {echo}");
            assert_eq!(level, 1);
        }
    }
}
