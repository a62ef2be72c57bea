//! Patient registration and plausibility: cuffs must sit on their patient segments at
//! t = 0 (or the patient is fitted to them), anthropometry must be adult human, and the
//! patient can be placed (base position and orientation, left or right arm).

use crate::common::{scenario_copy, scratch, svasim};
use nalgebra::{Isometry3, Matrix3, Vector3};
use svasim::patient::anthropometry::{segments, Sex};
use svasim::patient::{arm_model, ArmLayout, Placement, Side};
use svasim::scenario::{self, patient::PlacePatient};

/// The one-line error of loading a copy of spasm_elbow with `edits`, also printed by
/// `svasim check` with a non-zero exit.
fn refused(name: &str, edits: &[(&str, &str)]) -> String {
    let dir = scratch(name);
    let p = scenario_copy(&dir, "scenarios/spasm_elbow.toml", edits);
    let e = scenario::load(&p).unwrap_err().to_string();
    assert!(
        !e.contains('\n') && e.starts_with(&p.display().to_string()),
        "{e}"
    );
    let (ok, _, stderr) = svasim(&["check", &p.display().to_string()]);
    assert!(!ok, "check passed: {stderr}");
    assert!(
        stderr.contains(&e),
        "check printed {stderr:?}, load said {e:?}"
    );
    e
}

#[test]
fn a_cuff_10_cm_off_its_segment_is_refused_with_its_name_and_distance() {
    // 10 cm along the forearm link's y axis, normal to the forearm (its x axis): 0.100 m
    // from the segment whatever the small length mismatch along it.
    let e = refused(
        "reg-off",
        &[(
            "robot_point_m = [0.1352, 0.0, 0.0]",
            "robot_point_m = [0.1352, 0.1, 0.0]",
        )],
    );
    for part in [
        "cuffs[1] 'forearm': the robot point is 0.100 m from the patient's forearm at t = 0",
        "tolerance 0.02 m, patient.registration_tolerance_m",
        "place_patient = \"fit\"",
    ] {
        assert!(e.contains(part), "{e:?} lacks {part:?}");
    }
    // A per-cuff tolerance is named as such; a wide enough one lets the cuff through, and
    // the misalignment is reported.
    let e = refused(
        "reg-off-cuff-tol",
        &[(
            "robot_point_m = [0.1352, 0.0, 0.0]",
            "robot_point_m = [0.1352, 0.1, 0.0]\nregistration_tolerance_m = 0.05",
        )],
    );
    assert!(
        e.contains("tolerance 0.05 m, cuffs[1].registration_tolerance_m"),
        "{e}"
    );
    let dir = scratch("reg-off-ok");
    let p = scenario_copy(
        &dir,
        "scenarios/spasm_elbow.toml",
        &[(
            "robot_point_m = [0.1352, 0.0, 0.0]",
            "robot_point_m = [0.1352, 0.1, 0.0]\nregistration_tolerance_m = 0.15",
        )],
    );
    let s = scenario::load(&p).unwrap();
    let r = &s.patient.unwrap().registration[1];
    assert_eq!(r.name, "forearm");
    assert!((r.distance_m - 0.1).abs() < 1e-3, "{r:?}");
}

#[test]
fn implausible_anthropometry_is_refused_with_the_range() {
    for (from, to, parts) in [
        (
            "height_m = 1.75",
            "height_m = 175",
            &["patient.height_m", "175 m is outside 1.2–2.3 m"][..],
        ),
        (
            "mass_kg = 75.0",
            "mass_kg = 75000",
            &["patient.mass_kg", "75000 kg is outside 25–250 kg"][..],
        ),
        ("mas = 2.0", "mas = 5", &["patient.mas", "[0, 4]"][..]),
        (
            "mas = 2.0",
            "mas = 2.0\nsegment_lengths_m = [28.3, 27.0, 8.7]",
            &[
                "patient.segment_lengths_m[0]",
                "28.3 m is outside 0.198–0.368 m",
                "de Leva",
            ][..],
        ),
    ] {
        let e = refused("reg-anthro", &[(from, to)]);
        for part in parts {
            assert!(e.contains(part), "{e:?} lacks {part:?}");
        }
    }
}

#[test]
fn every_shipped_patient_scenario_is_registered_within_a_millimetre() {
    for name in [
        "reach_assist",
        "spasm_elbow",
        "transparency",
        "tremor",
        "passive_rom",
        "exo4_hold",
    ] {
        let s = scenario::load(&crate::common::at(&format!("scenarios/{name}.toml"))).unwrap();
        let p = s.patient.unwrap();
        assert_eq!(p.place_patient, PlacePatient::AsGiven);
        assert_eq!(p.registration.len(), p.cuffs.len());
        for r in &p.registration {
            println!(
                "{name}: cuff {}: {:.2e} m from its segment, {:.2e} m from its stated point",
                r.name, r.distance_m, r.point_distance_m
            );
            assert!(r.distance_m <= r.point_distance_m + 1e-12, "{r:?}");
            assert!(
                r.point_distance_m < 1e-3 && r.tolerance_m == 0.02,
                "{name}: {r:?}"
            );
        }
    }
}

#[test]
fn fit_recovers_a_displaced_patient_base_and_its_joint_angles() {
    // Segment lengths equal to the robot's links (0.2832 m upper arm, forearm cuff at the
    // forearm's middle 0.1352 m), so the truth is known independently of the fitter: the
    // shoulder on the robot's base at the origin, the joints at the robot's q0.
    let lengths = (
        "mas = 2.0",
        "mas = 2.0\nsegment_lengths_m = [0.2832, 0.2704, 0.0867]",
    );
    let displaced = "mas = 2.0\nsegment_lengths_m = [0.2832, 0.2704, 0.0867]\n\
                     shoulder_position_m = [0.03, -0.025, 0.01]";
    // As given, the 3–4 cm displacement is refused, naming the first cuff.
    let e = refused("reg-displaced", &[("mas = 2.0", displaced)]);
    assert!(
        e.contains("cuffs[0] 'upper_arm': the robot point is 0.0"),
        "{e}"
    );
    let dir = scratch("reg-fit");
    let p = scenario_copy(
        &dir,
        "scenarios/spasm_elbow.toml",
        &[(
            "mas = 2.0",
            format!("{displaced}\nplace_patient = \"fit\"").as_str(),
        )],
    );
    let s = scenario::load(&p).unwrap();
    let pat = s.patient.as_ref().unwrap();
    assert_eq!(pat.place_patient, PlacePatient::Fit);
    let base = Vector3::from(pat.model.shoulder_position_m);
    println!(
        "fitted shoulder {base:?}, q0 {:?}",
        pat.model
            .joints
            .iter()
            .map(|j| j.q0_rad)
            .collect::<Vec<_>>()
    );
    assert!(base.norm() < 1e-3, "fitted base {base}");
    // The truth: the robot's own q0 (0.7854, 1.5708 rad in the file).
    let truth: Vec<f64> = s.joints.iter().map(|j| j.q0).collect();
    assert_eq!(truth.len(), 2);
    for (j, truth) in pat.model.joints.iter().zip(truth) {
        assert!((j.q0_rad - truth).abs() < 1e-3, "{}: {}", j.name, j.q0_rad);
        // The passive rest follows the fitted q0 (the arm is relaxed where strapped).
        assert_eq!(j.passive.rest_rad, j.q0_rad);
    }
    for r in &pat.registration {
        println!(
            "fit residual, cuff {}: {:.2e} m",
            r.name, r.point_distance_m
        );
        assert!(r.point_distance_m < 1e-3, "{r:?}");
    }
    // With no displacement the fit stays at the truth.
    let p = scenario_copy(&dir, "scenarios/spasm_elbow.toml", &[lengths]);
    let as_given = scenario::load(&p).unwrap();
    assert!(as_given
        .patient
        .unwrap()
        .registration
        .iter()
        .all(|r| r.point_distance_m < 1e-9));
    // An unreachable cuff (the forearm point 10 cm beyond the elbow–wrist distance the
    // upper-arm cuff allows) stays refused after the fit, naming the residual.
    let e = refused(
        "reg-fit-unreachable",
        &[
            ("mas = 2.0", "mas = 2.0\nplace_patient = \"fit\""),
            (
                "robot_point_m = [0.1352, 0.0, 0.0]",
                "robot_point_m = [0.6, 0.0, 0.0]",
            ),
        ],
    );
    assert!(
        e.contains("after place_patient = \"fit\" the robot point is still"),
        "{e}"
    );
}

/// S = diag(1, −1, 1): the reflection through the thorax's sagittal (x–z) plane.
fn reflect(p: &Isometry3<f64>) -> (Vector3<f64>, Matrix3<f64>) {
    let s = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, 1.0));
    (
        s * p.translation.vector,
        s * p.rotation.to_rotation_matrix().matrix() * s,
    )
}

#[test]
fn a_left_arm_is_the_mirror_image_of_the_right() {
    let segs = segments(75.0, 1.75, Sex::Male, None);
    for (layout, q) in [
        (ArmLayout::Planar, vec![0.6, 1.1]),
        (ArmLayout::Spatial, vec![0.4, 0.7, -0.3, 1.2]),
    ] {
        let right = arm_model(&segs, &Placement::right_at([0.0; 3]), layout);
        let left = arm_model(
            &segs,
            &Placement {
                side: Side::Left,
                ..Placement::right_at([0.0; 3])
            },
            layout,
        );
        let (pr, pl) = (right.link_poses(&q), left.link_poses(&q));
        for (r, l) in pr.iter().zip(&pl) {
            let (t, m) = reflect(r);
            assert!((l.translation.vector - t).norm() < 1e-12, "{layout:?}");
            assert!((l.rotation.to_rotation_matrix().matrix() - m).norm() < 1e-12);
        }
        // Mass properties mirror too: the same total mass, centres of mass reflected.
        for (a, b) in right.links.iter().zip(&left.links) {
            if let (Some(a), Some(b)) = (&a.inertial, &b.inertial) {
                assert_eq!(a.mass_kg, b.mass_kg);
                assert!((b.com_m - Vector3::new(a.com_m.x, -a.com_m.y, a.com_m.z)).norm() < 1e-15);
            }
        }
    }
    // Closed form, planar: a left arm flexes its shoulder towards −y, the right towards +y.
    let left = arm_model(
        &segs,
        &Placement {
            side: Side::Left,
            ..Placement::right_at([0.0; 3])
        },
        ArmLayout::Planar,
    );
    let l1 = segs[0].length_m;
    let elbow = left.link_poses(&[0.5, 0.0])[2].translation.vector;
    assert!((elbow - Vector3::new(l1 * 0.5f64.cos(), -l1 * 0.5f64.sin(), 0.0)).norm() < 1e-12);
    // Closed form, spatial: a left arm abducts towards +y (left), the right towards −y.
    let left = arm_model(
        &segs,
        &Placement {
            side: Side::Left,
            ..Placement::right_at([0.0; 3])
        },
        ArmLayout::Spatial,
    );
    let elbow = left.link_poses(&[0.5, 0.0, 0.0, 0.0])[4].translation.vector;
    assert!((elbow - Vector3::new(0.0, l1 * 0.5f64.sin(), -l1 * 0.5f64.cos())).norm() < 1e-12);
}

#[test]
fn the_patient_base_is_placed_by_position_and_roll_pitch_yaw() {
    let segs = segments(75.0, 1.75, Sex::Male, None);
    let l1 = segs[0].length_m;
    let placed = arm_model(
        &segs,
        &Placement {
            shoulder_position_m: [0.1, 0.2, 0.3],
            shoulder_rpy_rad: [0.0, 0.0, 0.3],
            side: Side::Right,
        },
        ArmLayout::Planar,
    );
    let elbow = placed.link_poses(&[0.0, 0.0])[2].translation.vector;
    let expect = Vector3::new(0.1 + l1 * 0.3f64.cos(), 0.2 + l1 * 0.3f64.sin(), 0.3);
    assert!((elbow - expect).norm() < 1e-12, "{elbow}");
    // Pitch −π/2 turns the thorax's x axis up: the straight planar arm points along +z.
    let up = arm_model(
        &segs,
        &Placement {
            shoulder_position_m: [0.0; 3],
            shoulder_rpy_rad: [0.0, -std::f64::consts::FRAC_PI_2, 0.0],
            side: Side::Right,
        },
        ArmLayout::Planar,
    );
    let elbow = up.link_poses(&[0.0, 0.0])[2].translation.vector;
    assert!(
        (elbow - Vector3::new(0.0, 0.0, l1)).norm() < 1e-12,
        "{elbow}"
    );
    // Bad spellings are one-line errors naming the key.
    for (to, key) in [
        ("side = \"middle\"", "patient.side"),
        ("place_patient = \"guess\"", "patient.place_patient"),
        (
            "registration_tolerance_m = -1",
            "patient.registration_tolerance_m",
        ),
        (
            "shoulder_rpy_rad = [0.0, nan, 0.0]",
            "patient.shoulder_rpy_rad[1]",
        ),
    ] {
        let e = refused(
            "reg-keys",
            &[("mas = 2.0", format!("mas = 2.0\n{to}").as_str())],
        );
        assert!(e.contains(key), "{e}");
    }
}
