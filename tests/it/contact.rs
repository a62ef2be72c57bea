//! Body contact (issue: body contact and faults): the Hunt–Crossley contact against closed
//! forms (rest penetration, the one-mass impact model of ISO/TS 15066 Annex A, energy in an
//! elastic bounce), region attribution and limits, the runaway strike side by side, and
//! bad input.

use crate::common::{at, scratch, svasim, write, ENGINES};
use svasim::analysis::outcome::simulate_in_memory;
use svasim::scenario::Scenario;
use svasim::sim::runner::Logging;

fn load(rel: &str) -> Scenario {
    svasim::scenario::load(&at(rel)).unwrap()
}

/// The pair of `scn` named `name` (index).
fn pair(scn: &Scenario, name: &str) -> usize {
    let c = scn.contact.as_ref().unwrap();
    c.pairs
        .iter()
        .position(|p| p.name == name)
        .unwrap_or_else(|| {
            panic!(
                "no pair {name}: {:?}",
                c.pairs.iter().map(|p| &p.name).collect::<Vec<_>>()
            )
        })
}

#[test]
fn a_dropped_sphere_rests_at_the_penetration_its_stiffness_predicts_on_both_engines() {
    for engine in ENGINES {
        let mut scn = load("tests/data/contact/sphere_drop.toml");
        scn.engine = engine;
        let (log, outcome) = simulate_in_memory(&scn, Logging::Every(1), None).unwrap();
        assert!(outcome.complete());
        let last = log.samples.last().unwrap()[0];
        // Ball radius 50 mm on a box whose top face is z = 0; k = series(1e5, 1e5) N/m.
        let k = 1.0 / (1.0 / 1e5 + 1.0 / 1e5);
        let expected = 1.0 * 9.81 / k;
        let depth = 0.05 - last.theta2_rad;
        assert!(
            (depth / expected - 1.0).abs() < 0.02,
            "{engine:?}: rest penetration {depth:.6e} m, m.g/k = {expected:.6e} m"
        );
        assert!(
            last.omega2_rad_s.abs() < 1e-3,
            "{engine:?}: still moving at {}",
            last.omega2_rad_s
        );
    }
}

/// The pendulum's peak contact force and its rebound speed, with the scenario's
/// Hunt–Crossley damping `d` (s/m).
fn strike(d: Option<f64>) -> (f64, f64, f64) {
    let path = at("tests/data/contact/pendulum_strike.toml");
    let mut table = svasim::scenario::read_table(&path).unwrap();
    if let Some(d) = d {
        svasim::scenario::set_key(
            &path,
            &mut table,
            "contact.damping_s_per_m",
            toml::Value::Float(d),
        )
        .unwrap();
    }
    let scn = svasim::scenario::resolve_table(&path, table).unwrap();
    let (log, outcome) = simulate_in_memory(&scn, Logging::Every(1), None).unwrap();
    let i = pair(&scn, "robot.arm--env.forearm_fixture");
    let m = outcome.safety.as_ref().unwrap().contacts[i];
    // The one-mass model (ISO/TS 15066 Annex A; Hunt & Crossley with d = 0): a pendulum of
    // inertia I about its pivot meeting a spring k normal to its path at angular speed w has
    // F_peak = w * sqrt(I * k), whatever the lever arm (I / r^2 and k * r^2 cancel).
    let inertia: f64 = 2.0 * 0.5 * 0.5 + 1e-3;
    let k = 40e3; // Table A.3, lower arms and wrists.
    let one_mass = 3.0 * (inertia * k).sqrt();
    let rebound = log.samples.last().unwrap()[0].omega2_rad_s;
    (m.peak_force_n, one_mass, rebound)
}

#[test]
fn a_pendulum_striking_a_forearm_fixture_reaches_the_one_mass_model_peak_force() {
    let (peak, one_mass, _) = strike(None);
    assert!(
        (peak / one_mass - 1.0).abs() < 0.10,
        "default damping: peak {peak:.2} N, one-mass model {one_mass:.2} N"
    );
    let (peak0, one_mass, _) = strike(Some(0.0));
    assert!(
        (peak0 / one_mass - 1.0).abs() < 0.01,
        "undamped: peak {peak0:.2} N, one-mass model {one_mass:.2} N"
    );
}

#[test]
fn an_elastic_bounce_creates_no_energy_and_a_damped_one_loses_some() {
    let (_, _, rebound) = strike(Some(0.0));
    // The pendulum came in at +3 rad/s; no gravity, so its kinetic energy is (I/2)·w^2.
    assert!(rebound < 0.0, "it bounced back: {rebound}");
    assert!(
        rebound.abs() <= 3.0 * (1.0 + 1e-9),
        "energy created: {rebound} rad/s out of 3"
    );
    assert!(
        rebound.abs() > 0.98 * 3.0,
        "an elastic contact lost energy: {rebound}"
    );
    let (_, _, damped) = strike(None);
    // Hunt–Crossley: e ≈ 1 − (2/3)·d·v = 1 − (2/3)·0.2·1.5 = 0.8 at the bob's 1.5 m/s.
    let e = damped.abs() / 3.0;
    assert!(e < 0.95 && e > 0.7, "restitution {e}");
}

#[test]
fn a_robot_link_on_each_patient_region_is_judged_by_that_region() {
    let scn = load("scenarios/runaway_strike.toml");
    let c = scn.contact.as_ref().unwrap();
    use svasim::patient::cuff::BodyRegion;
    for (part, region) in [
        ("upper_arm", BodyRegion::UpperArm),
        ("forearm", BodyRegion::Forearm),
        ("hand", BodyRegion::Hand),
        ("chest", BodyRegion::Chest),
        ("abdomen", BodyRegion::Abdomen),
        ("head", BodyRegion::Skull),
    ] {
        let i = pair(&scn, &format!("robot.fore_link--patient.{part}"));
        assert_eq!(c.pairs[i].region, Some(region), "{part}");
        assert_eq!(
            c.model.pairs[i].law.stiffness_n_per_m,
            region.iso_stiffness_n_per_m()
        );
    }
    // The patient's hand against its own upper arm: judged by the stricter region (Table
    // A.2 quasi-static: hand 140 N, upper arm 150 N), the two tissues in series (Table A.3:
    // 75 and 30 N/mm).
    let i = pair(&scn, "patient.upper_arm--patient.hand");
    assert_eq!(c.pairs[i].region, Some(BodyRegion::Hand));
    let k = c.model.pairs[i].law.stiffness_n_per_m;
    assert!((k - 1.0 / (1.0 / 30e3 + 1.0 / 75e3)).abs() < 1e-9, "{k}");
    assert!(c
        .pairs
        .iter()
        .all(|p| p.name != "patient.upper_arm--patient.forearm"
            && p.name != "patient.forearm--patient.hand"));
    // And in a run: the strike lands on the chest, judged against 2 × 140 N (transient).
    let (_, outcome) = simulate_in_memory(&scn, Logging::FinalOnly, None).unwrap();
    let r = outcome.safety.unwrap();
    let touched: Vec<&str> = c
        .pairs
        .iter()
        .zip(&r.contacts)
        .filter(|(_, m)| m.first_t_s.is_some())
        .map(|(p, _)| p.name.as_str())
        .collect();
    assert_eq!(touched, ["robot.fore_link--patient.chest"]);
    let m = r.contacts[pair(&scn, "robot.fore_link--patient.chest")];
    assert_eq!(m.force_limit_n, Some(2.0 * 140.0));
    assert_eq!(m.energy_limit_j, Some(280.0 * 280.0 / (2.0 * 25e3)));
}

#[test]
fn the_runaway_strike_sva_peak_is_at_most_half_the_stiff_drives_and_the_stiff_fails() {
    let scn = load("scenarios/runaway_strike.toml");
    use svasim::actuator::ActuatorKind;
    let variants = svasim::analysis::compare::run(
        &scn,
        &[ActuatorKind::Sva, ActuatorKind::Stiff, ActuatorKind::Sea],
    )
    .unwrap();
    let i = pair(&scn, "robot.fore_link--patient.chest");
    let peak = |k: usize| variants[k].outcome.safety.as_ref().unwrap().contacts[i].peak_force_n;
    let (sva, stiff) = (peak(0), peak(1));
    assert!(
        sva > 0.0 && sva <= 0.5 * stiff,
        "SVA {sva:.1} N, stiff {stiff:.1} N"
    );
    assert_eq!(variants[1].outcome.verdict().as_str(), "FAIL");
    let first = variants[1].outcome.first_violation().unwrap();
    assert!(
        first.what.contains("patient.chest (chest): force"),
        "{}",
        first.what
    );
    // Each variant's own verdict stands: every one completed its run.
    assert!(variants.iter().all(|v| v.outcome.complete()));
    // The side-by-side table shows the contact per actuator.
    let table = svasim::analysis::compare::table(&scn, &variants);
    assert!(
        table.contains("contact robot.fore_link--patient.chest (chest)"),
        "{table}"
    );
}

#[test]
fn bad_environment_and_contact_input_is_a_one_line_error_naming_file_and_key() {
    let dir = scratch("contact-errors");
    std::fs::copy(
        at("tests/data/contact/pendulum.urdf"),
        dir.join("pendulum.urdf"),
    )
    .unwrap();
    for f in ["flat_square.obj", "unit_cube.obj"] {
        std::fs::copy(at(&format!("tests/data/contact/{f}")), dir.join(f)).unwrap();
    }
    let base = "robot = \"pendulum.urdf\"\nduration_s = 0.01\n";
    let mesh = |rest: &str| format!("[[environment]]\nname = \"t\"\nshape = \"mesh\"\n{rest}");
    for (name, body, key, reason) in [
        (
            "size",
            "[[environment]]\nname = \"t\"\nshape = \"box\"\nsize_m = [0.1, -0.2, 0.1]\n",
            "environment[0].size_m[1]",
            "must be a positive finite number",
        ),
        (
            "region",
            "[[environment]]\nname = \"t\"\nshape = \"sphere\"\nradius_m = 0.1\nregion = \"elbow\"\n",
            "environment[0].region",
            "not an ISO/TS 15066 body region",
        ),
        (
            "shape",
            "[[environment]]\nname = \"t\"\nshape = \"cone\"\n",
            "environment[0].shape",
            "not one of box, sphere, capsule, cylinder, mesh",
        ),
        (
            "radius",
            "[[environment]]\nname = \"t\"\nshape = \"capsule\"\nlength_m = 0.2\n",
            "environment[0].radius_m",
            "needs radius_m",
        ),
        (
            "fixed",
            "[[environment]]\nname = \"t\"\nshape = \"sphere\"\nradius_m = 0.1\nfixed = false\n",
            "environment[0].fixed",
            "only fixed objects",
        ),
        (
            "twice",
            "[[environment]]\nname = \"t\"\nshape = \"sphere\"\nradius_m = 0.1\n[[environment]]\nname = \"t\"\nshape = \"sphere\"\nradius_m = 0.1\n",
            "environment[1].name",
            "given twice",
        ),
        (
            "exclude",
            "[contact]\nexclude = [[\"robot.arm\", \"env.nothing\"]]\n",
            "contact.exclude[0][1]",
            "no contact shape 'env.nothing'",
        ),
        (
            "friction",
            "[contact]\nfriction = -0.1\n",
            "contact.friction",
            "must be a finite number ≥ 0",
        ),
        (
            "many",
            &"[[environment]]\nname = \"o\"\nshape = \"sphere\"\nradius_m = 0.1\n".repeat(257),
            "environment",
            "257 objects, more than the 256 allowed",
        ),
        (
            "mesh_file",
            &mesh("scale = [1.0, 1.0, 1.0]\n"),
            "environment[0].file",
            "a mesh needs file",
        ),
        (
            "mesh_missing",
            &mesh("file = \"nowhere.stl\"\n"),
            "environment[0].file",
            "nowhere.stl",
        ),
        (
            "mesh_flat",
            &mesh("file = \"flat_square.obj\"\n"),
            "environment[0].file",
            "spans no volume",
        ),
        (
            "mesh_scale",
            &mesh("file = \"unit_cube.obj\"\nscale = [1.0, 0.0, 1.0]\n"),
            "environment[0].scale[1]",
            "must be a positive finite number",
        ),
    ] {
        let file = write(&dir, &format!("{name}.toml"), &format!("{base}{body}"));
        let (ok, _, err) = svasim(&["check", file.to_str().unwrap()]);
        assert!(!ok, "{name}: accepted");
        let line = err.trim();
        assert_eq!(line.lines().count(), 1, "{name}: {err}");
        assert!(line.contains(&format!("{name}.toml")), "{name}: {line}");
        assert!(line.contains(key), "{name}: {line}");
        assert!(line.contains(reason), "{name}: {line}");
    }
}

#[test]
fn meshes_touch_as_their_convex_hulls_a_mesh_cube_rests_on_a_mesh_table_as_the_ball_does() {
    let scn = load("tests/data/contact/cube_drop_mesh.toml");
    let c = scn.contact.as_ref().unwrap();
    for name in ["robot.cube", "env.table"] {
        let shape = c.model.shapes.iter().find(|s| s.name == name).unwrap();
        let svasim::physics::contact::ShapeKind::Hull(h) = &shape.kind else {
            panic!("{name} is not a hull: {:?}", shape.kind);
        };
        // The hull of a cube's 8 corners is the cube; its farthest corner is √3 half-sides
        // from the centre.
        assert_eq!(h.hull_vertices, 8, "{name}");
        let half = [0.5 * h.scale[0], 0.5 * h.scale[1], 0.5 * h.scale[2]];
        let corner = (half[0] * half[0] + half[1] * half[1] + half[2] * half[2]).sqrt();
        assert!((h.bound_radius_m - corner).abs() < 1e-9, "{name}: {h:?}");
    }
    for engine in ENGINES {
        let mut cube = scn.clone();
        cube.engine = engine;
        let mut ball = load("tests/data/contact/sphere_drop.toml");
        ball.engine = engine;
        let rest = |s: &Scenario| {
            let (log, outcome) = simulate_in_memory(s, Logging::Every(1), None).unwrap();
            assert!(outcome.complete());
            let last = log.samples.last().unwrap()[0];
            assert!(last.omega2_rad_s.abs() < 1e-3, "{engine:?}: still moving");
            last.theta2_rad
        };
        // Half-height 50 mm for both; k = series(1e5, 1e5) N/m; m = 1 kg.
        let expected = 9.81 / (1.0 / (1.0 / 1e5 + 1.0 / 1e5));
        let (zc, zb) = (rest(&cube), rest(&ball));
        let depth = 0.05 - zc;
        assert!(
            (depth / expected - 1.0).abs() < 0.02,
            "{engine:?}: mesh cube rests {depth:.6e} m deep, m.g/k = {expected:.6e} m"
        );
        // Face on face (hull against hull) and ball on box (primitives) are different
        // narrow-phase cases of one law: the same rest height.
        assert!(
            (zc - zb).abs() < 1e-9,
            "{engine:?}: mesh cube at {zc:.12} m, primitive ball at {zb:.12} m"
        );
    }
}

#[test]
fn a_robot_collision_mesh_that_cannot_be_hulled_is_a_one_line_error_naming_link_and_file() {
    let dir = scratch("contact-mesh-errors");
    std::fs::copy(
        at("tests/data/contact/flat_square.obj"),
        dir.join("flat.obj"),
    )
    .unwrap();
    let urdf = std::fs::read_to_string(at("tests/data/contact/slider_cube_mesh.urdf")).unwrap();
    for (name, uri, reason) in [
        (
            "missing",
            "package://no_such_pkg/meshes/cube.stl",
            "no package 'no_such_pkg'",
        ),
        ("flat", "flat.obj", "spans no volume"),
    ] {
        let text = urdf.replace(
            "<collision><geometry><mesh filename=\"unit_cube.obj\"",
            &format!("<collision><geometry><mesh filename=\"{uri}\""),
        );
        write(&dir, &format!("{name}.urdf"), &text);
        let file = write(
            &dir,
            &format!("{name}.toml"),
            &format!("robot = \"{name}.urdf\"\nduration_s = 0.01\n[contact]\n"),
        );
        let (ok, _, err) = svasim(&["check", file.to_str().unwrap()]);
        assert!(!ok, "{name}: accepted");
        let line = err.trim();
        assert_eq!(line.lines().count(), 1, "{name}: {err}");
        for want in [
            &format!("{name}.toml"),
            "contact",
            "link 'cube'",
            uri,
            reason,
        ] {
            assert!(line.contains(want), "{name}: no '{want}' in {line}");
        }
    }
}

#[test]
fn clamp_table_is_quasi_static_and_judged_against_the_quasi_static_limits() {
    let scn = load("scenarios/clamp_table.toml");
    let (_, outcome) = simulate_in_memory(&scn, Logging::FinalOnly, None).unwrap();
    assert!(outcome.complete());
    let r = outcome.safety.unwrap();
    let m = r.contacts[pair(&scn, "patient.forearm--env.table")];
    assert!(m.first_t_s.is_some(), "the forearm never reached the table");
    // Pressed between the forearm cuff and the table: clamped, so quasi-static.
    assert!(m.clamped && m.quasi_static, "{m:?}");
    // Lower arms and wrists, Table A.2: 160 N and 180 N/cm² quasi-static (not 2x).
    assert_eq!(m.force_limit_n, Some(160.0));
    assert_eq!(m.pressure_limit_n_per_cm2, Some(180.0));
    assert!(m.peak_force_n > 20.0, "the press is felt: {m:?}");
    // The table holds the forearm: it sinks millimetres into the tissue, it does not pass
    // through.
    assert!(m.peak_depth_m < 0.01, "{m:?}");
}

#[test]
fn the_recording_and_the_csv_hold_the_contact_force_its_arrow_and_the_table() {
    let dir = scratch("contact-recording");
    let (ok, _, err) = svasim(&[
        "run",
        "scenarios/clamp_table.toml",
        "--out",
        dir.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(ok, "{err}");
    let summary = crate::common::read_json(&dir.join("clamp_table.summary.json"));
    let peak = summary["contacts"]["patient.forearm--env.table"]["peak_force_n"]
        .as_f64()
        .unwrap();
    // The CSV's per-region column, logged every step (= every substep here), peaks where
    // the full-rate check did.
    let mut rd = csv::Reader::from_path(dir.join("clamp_table.csv")).unwrap();
    let col = rd
        .headers()
        .unwrap()
        .iter()
        .position(|h| h == "contact.forearm.force_n")
        .unwrap();
    let csv_peak = rd
        .records()
        .map(|r| r.unwrap()[col].parse::<f64>().unwrap())
        .fold(0.0, f64::max);
    assert!(
        (csv_peak - peak).abs() <= 1e-9 * peak,
        "CSV {csv_peak}, summary {peak}"
    );
    let rec = svasim::format::record::read_rrd(&dir.join("clamp_table.rrd")).unwrap();
    let series = &rec.scalars["/contacts/forearm/force_n"];
    let rec_peak = series.iter().map(|r| r.1).fold(0.0, f64::max);
    assert!(
        (rec_peak - peak).abs() <= 1e-4 * peak,
        "recording {rec_peak}, summary {peak}"
    );
    // The arrow: the force on the forearm (pushing it up, off the table), 1 mm per N.
    let arrows = &rec.arrows["/world/contacts/patient.forearm--env.table"];
    let norm = |v: &[f32; 3]| v.iter().map(|x| (*x as f64).powi(2)).sum::<f64>().sqrt();
    let longest = arrows.iter().map(|a| norm(&a.vector)).fold(0.0, f64::max);
    assert!(
        (longest / (peak * 1e-3) - 1.0).abs() < 1e-4,
        "arrow {longest} m for {peak} N"
    );
    assert!(
        arrows.iter().all(|a| a.vector[2] >= 0.0),
        "an arrow points into the table"
    );
    // The table is drawn where it stands, and the blueprint has the contact panel.
    assert!(
        rec.shapes.contains_key("/world/environment/table/shape"),
        "{:?}",
        rec.shapes.keys()
    );
    assert!(rec
        .views
        .iter()
        .any(|(_, name)| name == "Contact force per region (N)"));
}

#[test]
fn compare_writes_each_variants_contact_forces_to_its_csv_recording_and_report() {
    let out = scratch("compare_contacts");
    let o = out.to_str().unwrap();
    let (_, stdout, stderr) = svasim(&[
        "compare",
        "scenarios/runaway_strike.toml",
        "--actuators",
        "sva,stiff",
        "--out",
        o,
    ]);
    assert!(stdout.contains("runaway_strike.compare.json"), "{stderr}");
    let report: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("runaway_strike.compare.json")).unwrap(),
    )
    .unwrap();
    let scalars =
        svasim::format::record::read_rrd_scalars(&out.join("runaway_strike.rrd")).unwrap();
    for kind in ["sva", "stiff"] {
        let rows =
            svasim::format::record::read_csv(&out.join(format!("runaway_strike.{kind}.csv")))
                .unwrap();
        let header: Vec<String> = rows[0].iter().map(str::to_string).collect();
        let c = header
            .iter()
            .position(|h| h == "contact.chest.force_n")
            .unwrap_or_else(|| panic!("{kind}: no chest column in {header:?}"));
        let column: Vec<f64> = rows[1..]
            .iter()
            .map(|r| r.get(c).unwrap().parse().unwrap())
            .collect();
        // The recording holds the same numbers, bit for bit, under the variant's prefix.
        let series = &scalars[&format!("/{kind}/contacts/chest/force_n")];
        assert_eq!(series.len(), column.len(), "{kind}");
        for (&(_, v), &x) in series.iter().zip(&column) {
            assert_eq!(v.to_bits(), x.to_bits(), "{kind}");
        }
        // The report's peak is taken at every substep, the CSV at every logged step: it is
        // at least the CSV's largest sample, and the strike is seen by both.
        let pair = &report["contacts"][kind]["robot.fore_link--patient.chest"];
        let peak = pair["peak_force_n"].as_f64().unwrap();
        let logged = column.iter().copied().fold(0.0, f64::max);
        assert!(logged > 10.0, "{kind}: {logged} N logged");
        assert!(
            peak >= logged && peak <= 1.5 * logged,
            "{kind}: report {peak} N, logged {logged} N"
        );
        assert_eq!(pair["region"], "chest");
    }
}
