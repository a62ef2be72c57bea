//! URDF visual geometry in the recording: meshes found through package://, every visual
//! logged with its values, and what happens when a mesh is missing.

use crate::common::{at, copy_dir, scratch, svasim, svasim_env};
use std::ffi::OsStr;
use svasim::format::record::{self, RrdContents, StaticShape};
use svasim::model::{load_urdf, Geometry};
use svasim::report::link_entity_path;

const SCENARIO: &str = "tests/data/meshes/mesh_arm.toml";
const URDF: &str = "tests/data/meshes/mesh_arm.urdf";

/// Puts the test package somewhere else on disk, a few folders deep in a workspace, and
/// returns the workspace folder to search.
fn package_elsewhere(tag: &str) -> std::path::PathBuf {
    let ws = scratch(tag).keep().join("ws");
    copy_dir(
        &at("tests/data/packages/svasim_test_meshes"),
        &ws.join("src/some_group/svasim_test_meshes"),
    );
    ws
}

fn run(args: &[&str], env: &[(&str, &OsStr)]) -> (RrdContents, String) {
    let (ok, _, stderr) = svasim_env(args, env);
    assert!(ok, "{stderr}");
    let out = args[args.iter().position(|a| *a == "--out").unwrap() + 1];
    let rec = record::read_rrd(&std::path::Path::new(out).join("mesh_arm.rrd")).unwrap();
    (rec, stderr)
}

/// Asserts that every visual of the URDF is in the recording with its own values.
fn assert_every_visual_logged(rec: &RrdContents) {
    let model = load_urdf(&at(URDF)).unwrap();
    let mut checked = 0;
    for link in &model.links {
        for (k, v) in link.visuals.iter().enumerate() {
            let path = format!("{}/visual/{k}", link_entity_path(&link.name));
            if let Geometry::Mesh { uri, scale } = &v.geometry {
                assert_mesh_logged(rec, uri, [scale.x, scale.y, scale.z]);
                checked += 1;
                continue;
            }
            let shapes = rec
                .shapes
                .get(&path)
                .unwrap_or_else(|| panic!("{path} missing; have {:?}", rec.shapes.keys()));
            assert_eq!(shapes.len(), 1, "{path}");
            let f = |x: f64| x as f32;
            let expect = match &v.geometry {
                Geometry::Box { size_m } => StaticShape::Box {
                    half_size: [f(size_m.x / 2.0), f(size_m.y / 2.0), f(size_m.z / 2.0)],
                },
                Geometry::Cylinder { radius_m, length_m } => StaticShape::Cylinder {
                    length: f(*length_m),
                    radius: f(*radius_m),
                },
                Geometry::Capsule { radius_m, length_m } => StaticShape::Capsule {
                    length: f(*length_m),
                    radius: f(*radius_m),
                },
                Geometry::Sphere { radius_m } => StaticShape::Ellipsoid {
                    half_size: [f(*radius_m); 3],
                },
                Geometry::Mesh { .. } => unreachable!("checked above"),
            };
            assert_eq!(shapes[0], expect, "{path}");
            // The visual's origin (and a mesh's scale) is the shape entity's static transform.
            let t = &rec.transforms[&path];
            assert_eq!(t.len(), 1, "{path}: one static transform");
            let o = v.origin.translation.vector;
            assert_eq!(t[0].translation, Some([f(o.x), f(o.y), f(o.z)]), "{path}");
            let q = v.origin.rotation.quaternion().coords;
            assert_eq!(
                t[0].quaternion,
                Some([f(q.x), f(q.y), f(q.z), f(q.w)]),
                "{path}"
            );
            checked += 1;
        }
    }
    assert_eq!(checked, 6, "the test URDF has six visuals");
}

/// Asserts that the STL or OBJ file of `uri` (in the test package) is logged once as a
/// `Mesh3D` at `world/meshes/<file stem>` holding the file's own vertices (read here from
/// its text: `vertex x y z` in STL, `v x y z` in OBJ), with an instance of `scale`.
fn assert_mesh_logged(rec: &RrdContents, uri: &str, scale: [f64; 3]) {
    let rel = uri.strip_prefix("package://svasim_test_meshes/").unwrap();
    let text =
        std::fs::read_to_string(at("tests/data/packages/svasim_test_meshes").join(rel)).unwrap();
    let key = if rel.ends_with(".stl") { "vertex" } else { "v" };
    let mut want: Vec<[f32; 3]> = text
        .lines()
        .filter_map(|l| {
            let mut w = l.split_whitespace();
            (w.next() == Some(key)).then(|| {
                let v: Vec<f32> = w.map(|x| x.parse().unwrap()).collect();
                [v[0], v[1], v[2]]
            })
        })
        .collect();
    let stem = rel.rsplit('/').next().unwrap().split('.').next().unwrap();
    let entity = format!("/world/meshes/{stem}");
    let shapes = rec
        .shapes
        .get(&entity)
        .unwrap_or_else(|| panic!("{entity} missing; have {:?}", rec.shapes.keys()));
    let [StaticShape::Mesh { positions, .. }] = &shapes[..] else {
        panic!("{entity}: {shapes:?}")
    };
    let mut got = positions.clone();
    for v in [&mut want, &mut got] {
        v.sort_by(|a, b| a.partial_cmp(b).unwrap());
        v.dedup();
    }
    assert_eq!(got, want, "{entity}: the file's vertices");
    let scales = &rec.instances[&entity][0].scales;
    assert_eq!(scales, &[scale.map(|x| x as f32)], "{entity}");
}

#[test]
fn package_meshes_from_a_folder_elsewhere_are_found_and_every_visual_is_logged() {
    let ws = package_elsewhere("pkg-flag");
    let out = ws.parent().unwrap().join("out");
    let (rec, stderr) = run(
        &[
            "run",
            SCENARIO,
            "--package-path",
            ws.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        &[],
    );
    assert!(!stderr.contains("warning"), "{stderr}");
    assert_every_visual_logged(&rec);
    assert!(rec.shapes.keys().all(|k| !k.ends_with("inertia_box")));

    // ROS_PACKAGE_PATH works the same, as one entry of several.
    let ws = package_elsewhere("pkg-env");
    let out = ws.parent().unwrap().join("out");
    let search = std::env::join_paths(["/nonexistent", ws.to_str().unwrap()]).unwrap();
    let (rec, stderr) = run(
        &["run", SCENARIO, "--out", out.to_str().unwrap()],
        &[("ROS_PACKAGE_PATH", &search)],
    );
    assert!(!stderr.contains("warning"), "{stderr}");
    assert_every_visual_logged(&rec);
}

#[test]
fn a_missing_mesh_warns_and_draws_the_equivalent_inertia_box() {
    let out = scratch("missing-mesh");
    let (rec, stderr) = run(
        &["run", SCENARIO, "--out", out.to_str().unwrap()],
        &[("ROS_PACKAGE_PATH", OsStr::new(""))],
    );
    let warnings: Vec<&str> = stderr
        .lines()
        .filter(|l| l.starts_with("warning: "))
        .collect();
    assert_eq!(warnings.len(), 2, "{stderr}");
    for (w, (link, file)) in warnings
        .iter()
        .zip([("upper", "tetra.stl"), ("fore", "wedge.obj")])
    {
        for part in [
            URDF,
            &format!("link '{link}' visual 0"),
            &format!("package://svasim_test_meshes/meshes/{file}"),
            "no package 'svasim_test_meshes'",
            "equivalent-inertia box",
        ] {
            assert!(w.contains(part), "{w:?} lacks {part:?}");
        }
    }
    // The stand-in is the box with the link's mass and inertia, at its centre of mass.
    let model = load_urdf(&at(URDF)).unwrap();
    for name in ["upper", "fore"] {
        let link = &model.links[model.link_id(name).unwrap().0];
        let (pose, sides) = link.inertial.as_ref().unwrap().equivalent_box();
        let path = format!("{}/inertia_box", link_entity_path(name));
        let half = sides.map(|s| (s / 2.0) as f32);
        assert_eq!(
            rec.shapes[&path],
            [StaticShape::Box {
                half_size: [half.x, half.y, half.z]
            }]
        );
        let c = pose.translation.vector.map(|x| x as f32);
        assert_eq!(rec.transforms[&path][0].translation, Some([c.x, c.y, c.z]));
        // The primitives of the same link are still drawn.
        assert!(rec
            .shapes
            .contains_key(&format!("{}/visual/0", link_entity_path(name))));
    }

    // Under --strict the same mesh is a one-line error, before anything is written.
    let out = scratch("missing-mesh-strict");
    let (ok, stdout, stderr) = svasim_env(
        &["run", SCENARIO, "--strict", "--out", out.to_str().unwrap()],
        &[("ROS_PACKAGE_PATH", OsStr::new(""))],
    );
    assert!(!ok && stdout.is_empty(), "{stdout}");
    let lines: Vec<&str> = stderr.lines().collect();
    assert_eq!(lines.len(), 1, "{stderr}");
    assert!(
        lines[0].starts_with("error: ") && lines[0].contains("tetra.stl"),
        "{stderr}"
    );
    assert!(
        std::fs::read_dir(&out).unwrap().next().is_none(),
        "output left behind"
    );

    // `check --strict` reports it too, and passes with the package on the search path.
    let (ok, _, stderr) = svasim_env(
        &["check", "--strict", URDF],
        &[("ROS_PACKAGE_PATH", OsStr::new(""))],
    );
    assert!(!ok && stderr.contains("tetra.stl"), "{stderr}");
    let (ok, _, stderr) = svasim(&[
        "check",
        "--strict",
        "--package-path",
        at("tests/data/packages").to_str().unwrap(),
        URDF,
    ]);
    assert!(ok, "{stderr}");
}
