//! The recording as the viewer opens it: meshes read into triangles (COLLADA with its unit
//! and up axis, the URDF scale), logged once per file and instanced; the blueprint's panels
//! per run, read back from the file; the camera framing the scene; the verdict's levels.

use crate::common::{at, scratch, svasim};
use svasim::format::record::{self, RrdContents, StaticShape};
use svasim::report::panels;

/// Runs `scenario` into a scratch folder named after `tag` and decodes `<name>.rrd`.
fn recording(tag: &str, scenario: &str, name: &str, extra: &[&str]) -> (RrdContents, String) {
    let out = scratch(tag);
    let mut args = vec!["run", scenario, "--quiet", "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    let (ok, stdout, stderr) = svasim(&args);
    assert!(ok, "{stdout}\n{stderr}");
    let rec = record::read_rrd(&out.join(format!("{name}.rrd"))).unwrap();
    (rec, stderr)
}

/// The static meshes of a recording, by entity.
fn meshes(rec: &RrdContents) -> Vec<(&String, &StaticShape)> {
    rec.shapes
        .iter()
        .flat_map(|(k, v)| v.iter().map(move |s| (k, s)))
        .filter(|(_, s)| matches!(s, StaticShape::Mesh { .. }))
        .collect()
}

#[test]
fn a_collada_mesh_is_logged_once_in_metres_z_up_and_instanced_with_each_scale() {
    let (rec, stderr) = recording(
        "viewer-dae",
        "tests/data/meshes/dae/dae_arm.toml",
        "dae_arm",
        &[],
    );
    assert!(!stderr.contains("warning"), "{stderr}");
    // One Mesh3D for the one file, though three visuals draw it.
    let found = meshes(&rec);
    assert_eq!(found.len(), 1, "{:?}", rec.shapes.keys());
    let (
        entity,
        StaticShape::Mesh {
            positions,
            triangles,
            normals,
            ..
        },
    ) = found[0]
    else {
        unreachable!()
    };
    assert_eq!(entity, "/world/meshes/cuboid_y_up");
    assert_eq!(triangles.len(), 12);
    assert_eq!(*normals, positions.len());
    // The file's cuboid is 1 x 2 x 3 decimetres from its origin, Y up: in metres with z up
    // (a +90 deg turn about x: y -> z, z -> -y) it spans x 0..0.1, y -0.3..0, z 0..0.2.
    let span = |k: usize| {
        positions.iter().fold((f32::MAX, f32::MIN), |(lo, hi), p| {
            (lo.min(p[k]), hi.max(p[k]))
        })
    };
    for (k, (lo, hi)) in [(0, (0.0, 0.1)), (1, (-0.3, 0.0)), (2, (0.0, 0.2))] {
        let (l, h) = span(k);
        assert!(
            (l - lo).abs() < 1e-6 && (h - hi).abs() < 1e-6,
            "axis {k}: {l}..{h}"
        );
    }
    // Every position is a corner of that box (no vertex invented or lost on the way).
    for p in positions {
        for (k, (lo, hi)) in [(0.0, 0.1), (-0.3, 0.0), (0.0, 0.2)]
            .into_iter()
            .enumerate()
        {
            assert!(
                (p[k] - lo).abs() < 1e-6 || (p[k] - hi).abs() < 1e-6,
                "{p:?}"
            );
        }
    }
    // Three instances: the URDF scale of each, and (the arm moves) a pose per row.
    let rows = &rec.instances[entity];
    assert_eq!(rows[0].t_s, None, "the scales are static");
    assert_eq!(rows[0].scales, [[2.0, 3.0, 4.0], [1.0; 3], [1.0; 3]]);
    let moving: Vec<_> = rows.iter().filter(|r| r.t_s.is_some()).collect();
    assert!(moving.len() > 10, "{} rows", moving.len());
    // The logged joint angle at each row: the arm's instance must sit where it puts it.
    let theta = &rec.scalars["/joints/hinge/theta2_rad"];
    for r in &moving {
        assert_eq!(r.translations.len(), 3);
        // The base's two instances stay where the URDF puts them, unturned.
        assert_eq!(r.translations[0], [0.0, 0.0, 0.0]);
        assert_eq!(r.translations[1], [0.5, 0.0, 0.0]);
        assert_eq!(r.quaternions[0], [0.0, 0.0, 0.0, 1.0]);
        // The arm's is 0.05 m out along the link, the link turned by θ2 about the hinge
        // (z, at z = 0.5): (0.05 cos θ2, 0.05 sin θ2, 0.5), turned by θ2 about z.
        let t = r.t_s.unwrap();
        let &(_, q) = theta
            .iter()
            .find(|(ts, _)| (ts - t).abs() < 1e-9)
            .expect("θ2 logged at every row");
        let want = [0.05 * q.cos(), 0.05 * q.sin(), 0.5];
        let got = r.translations[2].map(f64::from);
        for k in 0..3 {
            assert!(
                (got[k] - want[k]).abs() < 1e-6,
                "t {t}: {got:?} vs {want:?}"
            );
        }
        let want_q = [0.0, 0.0, (q / 2.0).sin(), (q / 2.0).cos()];
        let got_q = r.quaternions[2].map(f64::from);
        for k in 0..4 {
            assert!((got_q[k] - want_q[k]).abs() < 1e-6, "t {t}: {got_q:?}");
        }
    }
    let (_, q_end) = *theta.last().unwrap();
    assert!(q_end > 0.01, "the arm barely turned: θ2 = {q_end}");
    // No stand-in box: the file was read.
    assert!(rec.shapes.keys().all(|k| !k.ends_with("inertia_box")));
}

#[test]
fn a_mesh_that_cannot_be_read_warns_naming_the_file_and_falls_back_to_the_box() {
    let dir = scratch("viewer-bad-dae");
    for f in ["dae_arm.urdf", "dae_arm.toml"] {
        std::fs::copy(at("tests/data/meshes/dae").join(f), dir.join(f)).unwrap();
    }
    std::fs::write(dir.join("cuboid_y_up.dae"), "<COLLADA><library_geometries>").unwrap();
    let scenario = dir.join("dae_arm.toml");
    let (rec, stderr) = recording(
        "viewer-bad-dae-out",
        scenario.to_str().unwrap(),
        "dae_arm",
        &[],
    );
    let warnings: Vec<&str> = stderr
        .lines()
        .filter(|l| l.starts_with("warning: "))
        .collect();
    // One per visual that draws it; the file is named and read once.
    assert_eq!(warnings.len(), 3, "{stderr}");
    for w in &warnings {
        assert!(
            w.contains("cuboid_y_up.dae") && w.contains("cannot be read"),
            "{w}"
        );
    }
    assert!(meshes(&rec).is_empty());
    let stand_in = format!("{}/inertia_box", svasim::report::link_entity_path("arm"));
    assert!(
        rec.shapes.contains_key(&stand_in),
        "{:?}",
        rec.shapes.keys()
    );
}

/// The blueprint's panels, as a sorted list of (view class, title).
fn panel_set(rec: &RrdContents) -> Vec<(String, String)> {
    let mut v = rec.views.clone();
    v.sort();
    v
}

fn expected(panels: &[(&str, &str)]) -> Vec<(String, String)> {
    let mut v: Vec<(String, String)> = panels
        .iter()
        .map(|(c, n)| (c.to_string(), n.to_string()))
        .collect();
    v.sort();
    v
}

#[test]
fn the_blueprint_read_back_holds_only_the_panels_of_the_run() {
    // One joint, no patient: no cuff panel, no patient angles, no impedance tab. A patient
    // with two cuffs: their force panel and the patient's angles besides.
    let common = [
        ("3D", panels::ARM),
        ("TextLog", panels::EVENTS),
        ("TimeSeries", panels::TORQUE),
        ("TimeSeries", panels::SPEEDS),
        ("TimeSeries", panels::MOTOR),
        ("TimeSeries", panels::ANGLES),
    ];
    let patient = [
        ("TimeSeries", panels::CUFF_FORCE),
        ("TimeSeries", panels::PATIENT_ANGLES),
    ];
    let mut rec = RrdContents::default();
    for (name, extra) in [("thesis_step", &[][..]), ("reach_assist", &patient[..])] {
        (rec, _) = recording(
            &format!("viewer-bp-{name}"),
            &format!("scenarios/{name}.toml"),
            name,
            &[],
        );
        let want: Vec<(&str, &str)> = common.iter().chain(extra).copied().collect();
        assert_eq!(panel_set(&rec), expected(&want), "{name}");
    }
    // `rec` is reach_assist's now. Every panel that plots series finds them in the
    // recording: each joint's torque is there, and each cuff's force.
    for j in ["shoulder", "elbow"] {
        assert!(rec.scalars.contains_key(&format!("/joints/{j}/tau_nm")));
    }
    for c in ["upper_arm", "forearm"] {
        assert!(rec.scalars.contains_key(&format!("/cuffs/{c}/force_n")));
    }
    // Within limits: the verdict is information, not a warning.
    let verdict: Vec<_> = rec
        .texts
        .iter()
        .filter(|t| t.entity_path == "/safety/violations")
        .collect();
    assert_eq!(verdict.len(), 1);
    assert_eq!(
        (verdict[0].text.as_str(), verdict[0].level.as_deref()),
        ("VERDICT PASS", Some("INFO"))
    );
}

/// The pose of `entity` at the first logged row (or its static pose), composed with its
/// ancestors' ones: (translation, rotation as x, y, z, w).
fn world_pose(rec: &RrdContents, entity: &str) -> nalgebra::Isometry3<f64> {
    use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
    let parts: Vec<&str> = entity.trim_start_matches('/').split('/').collect();
    let mut pose = Isometry3::identity();
    for n in 1..=parts.len() {
        let prefix = format!("/{}", parts[..n].join("/"));
        let Some(row) = rec.transforms.get(&prefix).and_then(|rows| rows.first()) else {
            continue;
        };
        let t = row.translation.unwrap_or([0.0; 3]).map(f64::from);
        let [x, y, z, w] = row
            .quaternion
            .unwrap_or([0.0, 0.0, 0.0, 1.0])
            .map(f64::from);
        pose *= Isometry3::from_parts(
            Translation3::new(t[0], t[1], t[2]),
            UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z)),
        );
    }
    pose
}

#[test]
fn the_camera_looks_at_the_middle_of_the_scene_from_its_front_right_above() {
    let (rec, _) = recording(
        "viewer-eye",
        "scenarios/thesis_step.toml",
        "thesis_step",
        &[],
    );
    // The bounding box of every primitive at the first row, from the recording alone.
    let (mut lo, mut hi) = ([f64::MAX; 3], [f64::MIN; 3]);
    for (entity, shapes) in &rec.shapes {
        let pose = world_pose(&rec, entity);
        for s in shapes {
            let half = match *s {
                StaticShape::Box { half_size } | StaticShape::Ellipsoid { half_size } => {
                    half_size.map(f64::from)
                }
                StaticShape::Cylinder { length, radius } => {
                    [radius, radius, length / 2.0].map(f64::from)
                }
                StaticShape::Capsule { length, radius } => {
                    [radius, radius, length / 2.0 + radius].map(f64::from)
                }
                _ => continue,
            };
            for c in 0..8 {
                let local = nalgebra::Point3::from(nalgebra::Vector3::from_fn(|k, _| {
                    if c >> k & 1 == 0 {
                        -half[k]
                    } else {
                        half[k]
                    }
                }));
                let p = pose * local;
                for k in 0..3 {
                    lo[k] = lo[k].min(p[k]);
                    hi[k] = hi[k].max(p[k]);
                }
            }
        }
    }
    assert_eq!(rec.eyes.len(), 1, "one 3-D view, one camera");
    let (eye, target) = rec.eyes[0];
    let radius = 0.5 * (0..3).map(|k| (hi[k] - lo[k]).powi(2)).sum::<f64>().sqrt();
    for k in 0..3 {
        let centre = 0.5 * (lo[k] + hi[k]);
        assert!(
            (f64::from(target[k]) - centre).abs() < 1e-5,
            "axis {k}: {target:?} vs {centre}"
        );
    }
    let d: Vec<f64> = (0..3).map(|k| f64::from(eye[k] - target[k])).collect();
    assert!(d[0] > 0.0 && d[1] < 0.0 && d[2] > 0.0, "{d:?}");
    let dist = d.iter().map(|x| x * x).sum::<f64>().sqrt();
    // Far enough for the whole box to fit a 55 deg view, not so far it is a speck.
    assert!(
        dist > 2.0 * radius && dist < 3.0 * radius,
        "{dist} for radius {radius}"
    );
}

#[test]
fn the_shipped_third_party_arm_is_drawn_with_its_own_meshes_once_per_file() {
    let (rec, stderr) = recording(
        "viewer-jaco",
        "scenarios/jaco_assist.toml",
        "jaco_assist",
        &["--strict"],
    );
    assert!(!stderr.contains("warning"), "{stderr}");
    let urdf = std::fs::read_to_string(at("robots/kinova_description/urdf/j2n6s300.urdf")).unwrap();
    let mut files: Vec<&str> = urdf
        .split("filename=\"package://kinova_description/meshes/")
        .skip(1)
        .map(|rest| rest.split('"').next().unwrap())
        .collect();
    let uses = files.len();
    files.sort();
    files.dedup();
    assert!(files.len() < uses, "some file is drawn by two links");
    // One Mesh3D per file (each in one colour in this URDF), instanced once per use.
    let found = meshes(&rec);
    let mut entities: Vec<String> = found.iter().map(|(e, _)| e.to_string()).collect();
    entities.sort();
    let want: Vec<String> = files
        .iter()
        .map(|f| format!("/world/meshes/{}", f.trim_end_matches(".dae")))
        .collect();
    assert_eq!(entities, want);
    let instances: usize = entities
        .iter()
        .map(|e| rec.instances[e][0].scales.len())
        .sum();
    assert_eq!(instances, uses);
    for (_, m) in &found {
        let StaticShape::Mesh {
            positions,
            triangles,
            ..
        } = m
        else {
            unreachable!()
        };
        assert!(positions.len() > 100 && !triangles.is_empty());
    }
    // No stand-in box anywhere.
    assert!(rec.shapes.keys().all(|k| !k.ends_with("inertia_box")));
}

#[test]
fn every_plot_ends_its_time_axis_past_the_run_by_its_legend_width() {
    // The viewer draws a legend on an opaque frame over the plot: lines under it are not
    // drawn. Each plot's time axis runs past the last row, the legend top right there.
    let (rec, _) = recording(
        "viewer-legends",
        "scenarios/jaco_assist.toml",
        "jaco_assist",
        &[],
    );
    let time_series = rec.views.iter().filter(|v| v.0 == "TimeSeries").count();
    assert_eq!(rec.plots.len(), time_series, "{:?}", rec.plots);
    let t_last = rec.scalars["/joints/j2n6s300_joint_1/tau_nm"]
        .last()
        .unwrap()
        .0;
    assert!((t_last - 1.0).abs() < 1e-9);
    for p in &rec.plots {
        assert_eq!(p.legend_corner.as_deref(), Some("RightTop"), "{p:?}");
        let [t0, t1] = p.time_range_s.expect("an absolute time range");
        assert_eq!(t0, 0.0, "{p:?}");
        assert!(t1 > t_last, "{p:?}");
    }
    // The speeds of the first three joints: labels of 29 characters, whose legend measured
    // 226 px of the plot's 677 px of time axis in rrd-snapshot's 1600 x 1000 window. The
    // rows must end left of it.
    let speeds = rec
        .plots
        .iter()
        .find(|p| p.title.starts_with(panels::SPEEDS) && p.title.contains("joint_1"))
        .expect("the speeds of joints 1-3");
    let [t0, t1] = speeds.time_range_s.unwrap();
    let free = (t1 - t_last) / (t1 - t0);
    assert!(free >= 226.0 / 677.0 - 1e-3, "{free}");
    // No more room than a tenth of the axis beyond that.
    assert!(free < 226.0 / 677.0 + 0.1, "{free}");
}

#[test]
fn a_link_without_visuals_is_drawn_by_its_collision_shapes() {
    // rehab_planar2's links have collisions only: capsules of radius 0.02 m, 0.18 m and
    // 0.21 m long (the URDF), at 0.1416 m and 0.1452 m along the link, turned onto x.
    let (rec, stderr) = recording(
        "viewer-collision",
        "scenarios/reach_assist.toml",
        "reach_assist",
        &[],
    );
    assert!(!stderr.contains("warning"), "{stderr}");
    for (link, length, x) in [("upper_link", 0.18, 0.1416), ("fore_link", 0.21, 0.1452)] {
        let entity = format!("{}/visual/0", svasim::report::link_entity_path(link));
        let shapes = &rec.shapes[&format!("/{}", entity.trim_start_matches('/'))];
        let StaticShape::Capsule {
            length: l,
            radius: r,
        } = shapes[0]
        else {
            panic!("{shapes:?}")
        };
        assert!(
            (l - length).abs() < 1e-6 && (r - 0.02).abs() < 1e-6,
            "{l} {r}"
        );
        let origin = &rec.transforms[&format!("/{}", entity.trim_start_matches('/'))][0];
        let t = origin.translation.unwrap();
        assert!((t[0] - x).abs() < 1e-6 && t[1].abs() < 1e-6 && t[2].abs() < 1e-6);
    }
}

#[test]
fn the_camera_sees_every_segment_of_a_planar_arm_at_length() {
    // reach_assist's arm lies in the horizontal plane, its forearm pointing back-left at
    // the first row (shoulder 45 deg, elbow 90 deg): seen from low down in front right it
    // was foreshortened to under half its length. From the camera, every capsule (robot
    // links, patient segments) must show at least 0.6 of its length (the sine of the angle
    // between its axis and the line of sight).
    let (rec, _) = recording(
        "viewer-eye-planar",
        "scenarios/reach_assist.toml",
        "reach_assist",
        &[],
    );
    let (eye, target) = rec.eyes[0];
    let sight = nalgebra::Vector3::from_fn(|k, _| f64::from(eye[k] - target[k])).normalize();
    let mut seen = 0;
    for (entity, shapes) in &rec.shapes {
        if !shapes
            .iter()
            .any(|s| matches!(s, StaticShape::Capsule { .. }))
        {
            continue;
        }
        let axis = world_pose(&rec, entity).rotation * nalgebra::Vector3::z();
        let shown = (1.0 - axis.dot(&sight).powi(2)).max(0.0).sqrt();
        assert!(shown >= 0.6, "{entity}: {shown}");
        seen += 1;
    }
    // Two robot links and three patient segments.
    assert_eq!(seen, 5, "{:?}", rec.shapes.keys());
}

#[test]
fn a_comparison_opens_on_each_joints_quantities_with_the_variants_overlaid() {
    let out = scratch("viewer-bp-compare");
    let (ok, stdout, stderr) = svasim(&[
        "compare",
        "scenarios/runaway_strike.toml",
        "--actuators",
        "sva,stiff",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{stdout}\n{stderr}");
    let rec = record::read_rrd(&out.join("runaway_strike.rrd")).unwrap();
    let mut want = vec![("TextLog", panels::EVENTS.to_string())];
    for j in ["shoulder", "elbow"] {
        for t in [
            "Joint angle θ2 (rad)",
            panels::TORQUE,
            "Joint speed ω2 (rad/s)",
            "Motor voltage Vin (V)",
        ] {
            want.push(("TimeSeries", format!("{t} — {j}")));
        }
    }
    // Of the seven body regions the strike touches only the chest: one contact plot.
    want.push(("TimeSeries", "Contact force (N) — chest".to_string()));
    let want: Vec<(&str, &str)> = want.iter().map(|(c, t)| (*c, t.as_str())).collect();
    assert_eq!(panel_set(&rec), expected(&want));
    for a in ["sva", "stiff"] {
        for q in ["joints/elbow/theta2_rad", "contacts/chest/force_n"] {
            assert!(rec.scalars.contains_key(&format!("/{a}/{q}")), "{a}/{q}");
        }
    }
    // The stiff drive fails on the chest (an error), the SVA passes (information).
    let level = |a: &str, verdict: &str| {
        rec.texts
            .iter()
            .filter(|t| t.entity_path == format!("/{a}/safety/violations"))
            .map(|t| {
                (
                    t.text.split(':').next().unwrap().to_string(),
                    t.level.clone(),
                )
            })
            .any(|(v, l)| {
                v == verdict
                    && l.as_deref()
                        == Some(if verdict == "VERDICT PASS" {
                            "INFO"
                        } else {
                            "ERROR"
                        })
            })
    };
    assert!(level("sva", "VERDICT PASS"));
    assert!(level("stiff", "VERDICT FAIL"));
}
