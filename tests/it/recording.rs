//! The .rrd that `run` writes, decoded with rerun's own decoder.

use crate::common::{at, scenario_copy, scratch, svasim};
use nalgebra::Isometry3;
use svasim::format::record;
use svasim::model::{ArmModel, JointKind};
use svasim::report::link_entity_path;
use svasim::scenario;
use svasim::sim::runner::{self, Frame, Logging, Sink, SinkError};

#[test]
fn the_recording_holds_every_documented_path_with_one_row_per_step() {
    let out = scratch("rrd");
    let (ok, _, stderr) = svasim(&[
        "run",
        "scenarios/thesis_step.toml",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{stderr}");
    let scalars = record::read_rrd_scalars(&out.join("thesis_step.rrd")).unwrap();
    let csv = std::fs::read_to_string(out.join("thesis_step.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    for (c, col) in header.iter().enumerate().skip(1) {
        let (joint, channel) = col.split_once('.').unwrap();
        let path = format!("joints/{joint}/{channel}");
        let series = scalars
            .get(&path)
            .or_else(|| scalars.get(&format!("/{path}")))
            .unwrap_or_else(|| panic!("{path} missing; have {:?}", scalars.keys()));
        assert_eq!(series.len(), rows.len(), "{path}: one row per logged step");
        for (k, &(t, v)) in series.iter().enumerate() {
            assert!(
                (t - rows[k][0]).abs() < 1e-9,
                "{path} time {t} vs {}",
                rows[k][0]
            );
            assert_eq!(v, rows[k][c], "{path} row {k}");
        }
    }
}

/// World pose of every link by forward kinematics of the joint coordinates `q` (one per
/// moving joint, in model order), computed here from the model's joint origins and axes:
/// child = parent · origin · motion(axis, q).
fn forward_kinematics(model: &ArmModel, q: &[f64]) -> Vec<Isometry3<f64>> {
    let mut world = vec![Isometry3::identity(); model.links.len()];
    let mut k = 0;
    for j in &model.joints {
        let motion = match j.kind {
            JointKind::Fixed => Isometry3::identity(),
            JointKind::Prismatic => {
                Isometry3::translation(j.axis.x * q[k], j.axis.y * q[k], j.axis.z * q[k])
            }
            JointKind::Revolute | JointKind::Continuous => {
                Isometry3::rotation(j.axis.into_inner() * q[k])
            }
        };
        if j.kind != JointKind::Fixed {
            k += 1;
        }
        world[j.child.0] = world[j.parent.0] * j.origin * motion;
    }
    world
}

/// Keeps every frame's joint angles and link poses.
#[derive(Default)]
struct Capture {
    frames: Vec<(Vec<f64>, Vec<Isometry3<f64>>)>,
}

impl Sink for Capture {
    fn wants_link_poses(&self) -> bool {
        true
    }
    fn frame(&mut self, f: &Frame) -> Result<(), SinkError> {
        let q = f.joints.iter().map(|s| s.theta2_rad).collect();
        self.frames.push((q, f.link_poses.to_vec()));
        Ok(())
    }
}

#[test]
fn link_poses_agree_with_forward_kinematics_of_the_joint_angles_to_1e_9() {
    let mut scn = scenario::load(&at("scenarios/arm4_sva.toml")).unwrap();
    scn.duration_s = 2.0;
    let mut cap = Capture::default();
    runner::run_with(&scn, Logging::Every(1), &mut cap).unwrap();
    assert_eq!(cap.frames.len(), 2001);
    let (mut worst_t, mut worst_r): (f64, f64) = (0.0, 0.0);
    for (q, poses) in &cap.frames {
        let fk = forward_kinematics(&scn.robot, q);
        for (p, e) in poses.iter().zip(&fk) {
            worst_t = worst_t.max((p.translation.vector - e.translation.vector).norm());
            worst_r = worst_r.max(p.rotation.angle_to(&e.rotation));
        }
    }
    println!("link poses vs FK over 2 s of arm4: {worst_t:.2e} m, {worst_r:.2e} rad");
    assert!(
        worst_t < 1e-9 && worst_r < 1e-9,
        "{worst_t} m, {worst_r} rad"
    );
    // The arm moved, so the comparison is not of the initial pose only.
    let spread = cap.frames.iter().map(|f| f.0[1]).fold(f64::NAN, f64::max)
        - cap.frames.iter().map(|f| f.0[1]).fold(f64::NAN, f64::min);
    assert!(spread > 0.2, "shoulder flexion moved only {spread} rad");
}

#[test]
fn the_arm_recording_holds_geometry_poses_scalars_events_and_the_blueprint() {
    let dir = scratch("arm4-rrd");
    let scn_path = scenario_copy(
        &dir,
        "scenarios/arm4_sva.toml",
        &[("duration_s = 10.0", "duration_s = 5.0")],
    );
    let out = dir.join("out");
    let (ok, stdout, stderr) = svasim(&[
        "run",
        scn_path.to_str().unwrap(),
        // Full rate, stated as a rate: 5001 rows, more than one chunk.
        "--log-hz",
        "1000",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{stderr}");
    // No mesh or viewer warning. (The accuracy warning is the stepper's business: arm4
    // strikes its end stops, where the extrapolation's order drops and its estimate says so.)
    assert!(
        !stderr
            .lines()
            .any(|l| l.contains("warning") && !l.contains("warn_error_rad")),
        "{stderr}"
    );
    let rec = record::read_rrd(&out.join("arm4_sva.rrd")).unwrap();
    let scn = scenario::load(&scn_path).unwrap();
    let model = &scn.robot;
    let dt = scn.dt_s;
    let steps: Vec<i64> = (0..=5000).collect();

    // Static geometry for every link (each of arm4's links has visuals).
    let moving = model.moving_links();
    for (l, link) in model.links.iter().enumerate() {
        assert!(!link.visuals.is_empty(), "{}", link.name);
        let body = link_entity_path(&link.name);
        for k in 0..link.visuals.len() {
            let p = format!("{body}/visual/{k}");
            assert_eq!(rec.shapes.get(&p).map(Vec::len), Some(1), "{p}");
        }
        let rows = &rec.transforms[&body];
        if moving[l] {
            // One pose per logged step, at the logged times and steps.
            let got: Vec<i64> = rows.iter().map(|r| r.step.unwrap()).collect();
            assert_eq!(got, steps, "{body}");
            for r in rows {
                let t = r.t_s.unwrap();
                assert!((t - r.step.unwrap() as f64 * dt).abs() < 1e-9, "{body} {t}");
            }
        } else {
            assert_eq!(rows.len(), 1, "{body}");
            assert_eq!(rows[0].t_s, None, "{body}: static");
        }
    }
    assert_eq!(
        moving.iter().filter(|m| **m).count(),
        5,
        "4 moving links + the handle"
    );

    // The documented scalar paths, one row per logged step.
    let mut rows_at = None;
    for j in &scn.joints {
        for ch in [
            "vin_v",
            "omega1_rad_s",
            "omega2_rad_s",
            "tau_nm",
            "theta1_rad",
            "theta2_rad",
            "current_a",
        ] {
            let p = format!("/joints/{}/{ch}", j.name);
            let s = rec.scalars.get(&p).unwrap_or_else(|| panic!("{p} missing"));
            assert_eq!(s.len(), steps.len(), "{p}");
            rows_at.get_or_insert_with(|| s.iter().map(|r| r.0).collect::<Vec<_>>());
        }
    }
    assert_eq!(rec.scalars.len(), 4 * 7, "{:?}", rec.scalars.keys());

    // Logged poses are rerun's f32 rounding of the forward kinematics of the logged angles.
    let thetas: Vec<&Vec<(f64, f64)>> = scn
        .joints
        .iter()
        .map(|j| &rec.scalars[&format!("/joints/{}/theta2_rad", j.name)])
        .collect();
    let mut worst: f64 = 0.0;
    for (k, _) in steps.iter().enumerate() {
        let q: Vec<f64> = thetas.iter().map(|s| s[k].1).collect();
        let fk = forward_kinematics(model, &q);
        for (l, link) in model.links.iter().enumerate() {
            if !moving[l] {
                continue;
            }
            let r = &rec.transforms[&link_entity_path(&link.name)][k];
            let t = r.translation.unwrap();
            let e = fk[l].translation.vector;
            for i in 0..3 {
                worst = worst.max((t[i] as f64 - e[i]).abs());
            }
            let [x, y, z, w] = r.quaternion.unwrap().map(f64::from);
            let got =
                nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
            assert!(
                got.angle_to(&fk[l].rotation) < 1e-6,
                "{} step {k}",
                link.name
            );
        }
    }
    println!("logged (f32) link positions vs FK of the logged angles: {worst:.2e} m");
    assert!(worst < 2e-7, "{worst}");

    // Limit events as text entries at the times they happened (arm4 touches the shoulder
    // rotation end stop), the same the run printed.
    let events: Vec<_> = rec
        .texts
        .iter()
        .filter(|t| t.entity_path == "/events/limits")
        .collect();
    assert!(!events.is_empty(), "no events; stdout:\n{stdout}");
    for e in &events {
        let t = e.t_s.unwrap();
        assert!(
            stdout.contains(&format!(
                "event at t = {t:.4} s: {}: {}",
                e.level.as_deref().unwrap(),
                e.text
            )),
            "{t} {}",
            e.text
        );
    }

    // The blueprint: the 3-D view, the plots and the event log, and nothing the run does
    // not log. arm4 has four joints: its joint plots are tabs of at most three joints.
    use svasim::report::panels;
    for (class, name) in [
        ("3D", panels::ARM),
        ("TimeSeries", panels::TORQUE),
        ("TimeSeries", panels::SPEEDS),
        ("TimeSeries", panels::MOTOR),
        ("TimeSeries", panels::ANGLES),
        ("TextLog", panels::EVENTS),
    ] {
        let groups: Vec<&String> = rec
            .views
            .iter()
            .filter(|v| v.0 == class && v.1.starts_with(name))
            .map(|v| &v.1)
            .collect();
        let want = if class == "TimeSeries" { 2 } else { 1 };
        assert_eq!(groups.len(), want, "{class} {name:?} in {:?}", rec.views);
    }
    assert!(
        rec.views.iter().all(|v| v.1 != panels::CUFF_FORCE),
        "{:?}",
        rec.views
    );
}

/// Runs a shipped patient scenario logged at `log_hz` into a scratch folder named after
/// `test` and decodes its recording.
fn patient_recording(
    test: &str,
    shipped: &str,
    log_hz: &str,
) -> (scenario::Scenario, record::RrdContents) {
    let scn = scenario::load(&at(shipped)).unwrap();
    let out = scratch(&format!("{test}-{}-{log_hz}", scn.name));
    let (ok, _, stderr) = svasim(&[
        "run",
        shipped,
        "--log-hz",
        log_hz,
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{stderr}");
    let rec = record::read_rrd(&out.join(format!("{}.rrd", scn.name))).unwrap();
    (scn, rec)
}

/// The planar (rehab_planar2, logged at every step) and spatial (exo4, every 2nd step)
/// patient scenarios, with the logged step indices.
fn patient_cases() -> [(&'static str, &'static str, usize); 2] {
    [
        ("scenarios/spasm_elbow.toml", "1000", 1),
        ("scenarios/exo4_hold.toml", "500", 2),
    ]
}

#[test]
fn a_patient_run_records_every_segment_and_a_force_arrow_per_cuff_at_every_logged_step() {
    use svasim::patient::anthropometry::Segment;
    use svasim::report::{cuff_arrow_entity_path, patient_entity_path, CUFF_ARROW_M_PER_N};
    for (shipped, hz, every) in patient_cases() {
        let (scn, rec) = patient_recording("patient-rrd", shipped, hz);
        let p = scn.patient.as_ref().unwrap();
        let steps: Vec<i64> = (0..=scn.n_steps() as i64).step_by(every).collect();

        // One pose per segment per logged step, and its capsule: joint centre to joint
        // centre, with the radius of the solid cylinder of the segment's longitudinal
        // inertia.
        for seg in Segment::ALL {
            let link = p.model.segment_link(seg).0;
            let path = patient_entity_path(&p.model.arm.links[link].name);
            let rows = rec
                .transforms
                .get(&path)
                .unwrap_or_else(|| panic!("{shipped}: no {path}"));
            let got: Vec<i64> = rows.iter().map(|r| r.step.unwrap()).collect();
            assert_eq!(got, steps, "{shipped} {path}");
            let sp = &p.model.segments[seg as usize];
            let r = (2.0 * sp.inertia_kgm2[2] / sp.mass_kg).sqrt();
            assert_eq!(
                rec.shapes.get(&format!("{path}/segment")),
                Some(&vec![record::StaticShape::Capsule {
                    length: sp.length_m as f32,
                    radius: r as f32
                }]),
                "{shipped} {path}"
            );
        }

        // One arrow per cuff per logged step: the logged force (the scalar series) times the
        // documented scale, at the patient's attachment point, which a strap keeps within a
        // few millimetres of the robot's (|F|/k is 0.4 mm at 16 N on 40 N/mm).
        for cm in &p.cuffs {
            let path = cuff_arrow_entity_path(&cm.name);
            let arrows = rec
                .arrows
                .get(&path)
                .unwrap_or_else(|| panic!("{shipped}: no {path}"));
            let got: Vec<i64> = arrows.iter().map(|a| a.step.unwrap()).collect();
            assert_eq!(got, steps, "{shipped} {path}");
            let force: Vec<&Vec<(f64, f64)>> = ["x", "y", "z"]
                .iter()
                .map(|a| &rec.scalars[&format!("/cuffs/{}/force_{a}_n", cm.name)])
                .collect();
            let robot_link = &scn.robot.links[cm.robot_link].name;
            let robot = &rec.transforms[&link_entity_path(robot_link)];
            let mut peak: f64 = 0.0;
            for (k, a) in arrows.iter().enumerate() {
                let f: Vec<f64> = force.iter().map(|s| s[k].1).collect();
                assert_eq!(force[0][k].0, a.t_s.unwrap(), "{path} row {k}: same time");
                let expected: Vec<f64> = f.iter().map(|x| x * CUFF_ARROW_M_PER_N).collect();
                let norm = expected.iter().map(|x| x * x).sum::<f64>().sqrt();
                for i in 0..3 {
                    let err = (a.vector[i] as f64 - expected[i]).abs();
                    assert!(
                        err <= 1e-6 * norm,
                        "{path} row {k}: {:?} vs {expected:?}",
                        a.vector
                    );
                }
                peak = peak.max(norm / CUFF_ARROW_M_PER_N);
                let pose = if robot.len() == 1 {
                    &robot[0]
                } else {
                    &robot[k]
                };
                let [x, y, z, w] = pose.quaternion.unwrap().map(f64::from);
                let q = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                    w, x, y, z,
                ));
                let t = nalgebra::Vector3::from(pose.translation.unwrap().map(f64::from));
                let xr = t + q * cm.robot_point_m;
                let xp = nalgebra::Vector3::from(a.origin.unwrap().map(f64::from));
                assert!((xr - xp).norm() < 5e-3, "{path} row {k}: {xp} vs {xr}");
            }
            println!("{shipped}: cuff {} peak |F| {peak:.2} N", cm.name);
            assert!(peak > 0.5, "{path}: the cuff never loaded ({peak} N)");
        }

        // Within the default limits: the verdict is one PASS entry at the last sample.
        let verdicts: Vec<_> = rec
            .texts
            .iter()
            .filter(|t| t.entity_path == "/safety/violations")
            .collect();
        assert_eq!(verdicts.len(), 1, "{shipped}");
        assert_eq!(verdicts[0].text, "VERDICT PASS");
        assert_eq!(verdicts[0].t_s, Some(scn.n_steps() as f64 * scn.dt_s));

        // The layout plots the force per cuff and the patient's angles.
        use svasim::report::panels;
        for name in [panels::CUFF_FORCE, panels::PATIENT_ANGLES, panels::ARM] {
            assert!(
                rec.views.iter().any(|v| v.1 == name),
                "{shipped}: no view {name:?} in {:?}",
                rec.views
            );
        }
    }
}

#[test]
fn patient_segment_poses_agree_with_forward_kinematics_of_the_logged_patient_angles() {
    for (shipped, hz, _) in patient_cases() {
        let (scn, rec) = patient_recording("patient-fk", shipped, hz);
        let p = scn.patient.as_ref().unwrap();
        let arm = &p.model.arm;
        let q: Vec<&Vec<(f64, f64)>> = p
            .model
            .joints
            .iter()
            .map(|j| &rec.scalars[&format!("/patient/{}/q_rad", j.name)])
            .collect();
        let segments: Vec<usize> = svasim::patient::anthropometry::Segment::ALL
            .iter()
            .map(|&s| p.model.segment_link(s).0)
            .collect();
        let (mut worst_t, mut worst_r): (f64, f64) = (0.0, 0.0);
        for k in 0..q[0].len() {
            let qk: Vec<f64> = q.iter().map(|s| s[k].1).collect();
            let fk = forward_kinematics(arm, &qk);
            for &l in &segments {
                let path = svasim::report::patient_entity_path(&arm.links[l].name);
                let r = &rec.transforms[&path][k];
                assert_eq!(r.t_s, Some(q[0][k].0), "{path} row {k}");
                let t = nalgebra::Vector3::from(r.translation.unwrap().map(f64::from));
                worst_t = worst_t.max((t - fk[l].translation.vector).norm());
                let [x, y, z, w] = r.quaternion.unwrap().map(f64::from);
                let got = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                    w, x, y, z,
                ));
                worst_r = worst_r.max(got.angle_to(&fk[l].rotation));
            }
        }
        println!("{shipped}: logged (f32) patient segment poses vs FK: {worst_t:.2e} m, {worst_r:.2e} rad");
        assert!(
            worst_t < 1e-6 && worst_r < 1e-6,
            "{worst_t} m, {worst_r} rad"
        );
        // The elbow moved, so more than the initial pose was compared.
        let elbow = &rec.scalars["/patient/elbow/q_rad"];
        let spread = elbow.iter().map(|r| r.1).fold(f64::NAN, f64::max)
            - elbow.iter().map(|r| r.1).fold(f64::NAN, f64::min);
        assert!(
            spread > 0.01,
            "{shipped}: the elbow moved only {spread} rad"
        );
    }
}

#[test]
fn a_streamed_patient_run_logs_the_verdict_of_the_in_memory_evaluation_at_its_times() {
    use svasim::analysis::metrics;
    let dir = scratch("patient-verdict");
    // The forearm cuff's limit lowered to 5 N (transient 10 N): the spasm violates it.
    let text = std::fs::read_to_string(at("scenarios/spasm_elbow.toml"))
        .unwrap()
        .replace(
            "\"../robots/",
            &format!("\"{}/robots/", env!("CARGO_MANIFEST_DIR")),
        )
        + "\n[safety.cuffs.forearm]\nforce_limit_n = 5.0\n";
    let path = crate::common::write(&dir, "spasm_elbow.toml", &text);
    let out = dir.join("out");
    let (ok, stdout, stderr) = svasim(&[
        "run",
        path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{stderr}");
    let scn = scenario::load(&path).unwrap();
    let expected = metrics::evaluate(&scn, &runner::run(&scn, Logging::Every(1)).unwrap());
    assert!(!expected.pass());
    let summary: svasim::report::schema::RunSummary =
        crate::common::read_typed(&out.join("spasm_elbow.summary.json"));
    let got = &summary.verdict;
    let want = expected.all();
    assert_eq!(got.result, "FAIL");
    assert!(!got.diverged);
    assert_eq!(got.violations.len(), want.len());
    assert_eq!(
        got.first_violation.as_ref().map(|v| v.what.as_str()),
        Some(want[0].what.as_str())
    );
    for (g, w) in got.violations.iter().zip(&want) {
        assert_eq!((&g.what, g.t_s, g.limit), (&w.what, w.t_s, Some(w.limit)));
        // JSON's decimal form parses back to within an ulp.
        assert!(
            (g.value - w.value).abs() <= 1e-15 * w.value.abs(),
            "{} vs {}",
            g.value,
            w.value
        );
    }
    assert!(stdout.contains("verdict: FAIL"), "{stdout}");
    let rec = record::read_rrd(&out.join("spasm_elbow.rrd")).unwrap();
    let logged: Vec<_> = rec
        .texts
        .iter()
        .filter(|t| t.entity_path == "/safety/violations")
        .collect();
    assert_eq!(logged.len(), expected.violations.len());
    for (t, v) in logged.iter().zip(&expected.violations) {
        // The recording keeps its time in whole nanoseconds.
        assert!((t.t_s.unwrap() - v.t_s).abs() < 1e-9, "{}", t.text);
        assert!(
            t.text.starts_with(&format!("VERDICT FAIL: {} = ", v.what)),
            "{}",
            t.text
        );
        assert_eq!(t.level.as_deref(), Some("ERROR"));
    }
}
