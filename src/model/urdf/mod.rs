//! Loading and validating a URDF into an [`ArmModel`].
//!
//! `urdf-rs` only parses; it accepts physically meaningless input (NaN poses, zero
//! masses, non-tree graphs) and silently substitutes defaults for missing elements.
//! Everything the simulator relies on is therefore checked here, once, so that the
//! physics code can trust the model without re-validating it.
//!
//! The phases, in the order that decides which error a file with several faults reports:
//! the pre-scan of the raw XML (`prescan`), urdf-rs's parse, the name and tree checks
//! (`tree`), the conversion of every joint, inertial and visual (`convert`); the joint
//! table of `svasim check` is in `table`.

mod convert;
mod prescan;
mod table;
mod tree;

use super::{ArmModel, Joint, LinkId};
use std::path::{Path, PathBuf};

/// Why a URDF could not be turned into an [`ArmModel`].
///
/// Every variant displays as one line, `<file>: <element>: <reason>`, so that it can be
/// shown to a user as is.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// The file could not be read.
    #[error("{}: file: cannot read ({io})", one_line(&file.display().to_string()))]
    Io {
        /// The file that was being read.
        file: PathBuf,
        /// Why (the operating system's error, or not a regular file, or too large).
        io: crate::util::files::ReadError,
    },
    /// The text is not XML, or not a URDF `urdf-rs` can parse.
    #[error("{}: xml: not a valid URDF document ({})", one_line(&file.display().to_string()), one_line(reason))]
    Parse {
        /// The file (or the name the text was given).
        file: PathBuf,
        /// The parser's message, folded onto one line.
        reason: String,
    },
    /// The URDF parsed but violates a rule svasim needs.
    #[error("{}: {}: {}", one_line(&file.display().to_string()), one_line(element), one_line(reason))]
    Invalid {
        /// The file (or the name the text was given).
        file: PathBuf,
        /// The offending element, e.g. `joint 'elbow'` or `link 'forearm'`.
        element: String,
        /// What is wrong with it.
        reason: String,
    },
}

const SUPPORTED: &str = "svasim supports revolute, continuous, prismatic, fixed";

/// Reads a URDF file and validates it into an [`ArmModel`].
pub fn load_urdf(path: &Path) -> Result<ArmModel, ModelError> {
    let text = crate::util::files::read_text_bounded(
        path,
        crate::util::files::MAX_URDF_BYTES,
        "a URDF file",
    )
    .map_err(|io| ModelError::Io {
        file: path.to_path_buf(),
        io,
    })?;
    parse_urdf_str(&text, path)
}

/// Parses and validates URDF text; `source` is only used to name the file in errors and
/// is stored in [`ArmModel::source`].
pub fn parse_urdf_str(text: &str, source: &Path) -> Result<ArmModel, ModelError> {
    // Before urdf-rs: its own messages on these faults do not say which joint.
    let scanned = prescan::prescan(text, source)?;
    let robot = urdf_rs::read_from_string(text).map_err(|e| ModelError::Parse {
        file: source.to_path_buf(),
        reason: e.to_string(),
    })?;
    check_name_lengths(&robot, source)?;
    if robot.links.is_empty() {
        return Err(invalid(
            source,
            format!("robot '{}'", robot.name),
            "no <link> elements".into(),
        ));
    }
    let link_ids = tree::link_ids(&robot, source)?;
    tree::check_joint_names(&robot, source)?;
    let joints = convert::convert_joints(&robot, &scanned, &link_ids, source)?;
    let tree = tree::Tree::new(&robot, &joints, source)?;
    let inertials = robot
        .links
        .iter()
        .map(|l| {
            convert::convert_inertial(l).map_err(|reason| invalid(source, link_el(&l.name), reason))
        })
        .collect::<Result<Vec<_>, _>>()?;
    tree::check_moving_mass(&robot, &joints, &tree, &inertials, source)?;
    let links = convert::convert_links(&robot, inertials, source)?;
    let mut slots: Vec<Option<Joint>> = joints.into_iter().map(Some).collect();
    let joints = tree
        .order
        .iter()
        .filter_map(|&ji| slots[ji].take())
        .collect();
    Ok(ArmModel {
        name: robot.name,
        source: source.to_path_buf(),
        links,
        joints,
        root: LinkId(tree.root),
    })
}

/// Every name within [`super::MAX_NAME_BYTES`] (the element is named by a prefix of it).
fn check_name_lengths(robot: &urdf_rs::Robot, source: &Path) -> Result<(), ModelError> {
    let names = std::iter::once(("robot", &robot.name))
        .chain(robot.links.iter().map(|l| ("link", &l.name)))
        .chain(robot.joints.iter().map(|j| ("joint", &j.name)));
    for (kind, name) in names {
        if name.len() > super::MAX_NAME_BYTES {
            let prefix: String = name.chars().take(32).collect();
            return Err(invalid(
                source,
                format!("{kind} '{prefix}…'"),
                format!(
                    "a name of {} bytes is over the bound of {} bytes",
                    name.len(),
                    super::MAX_NAME_BYTES
                ),
            ));
        }
    }
    Ok(())
}

/// The [`ModelError::Invalid`] of `element` in `source`.
fn invalid(source: &Path, element: String, reason: String) -> ModelError {
    ModelError::Invalid {
        file: source.to_path_buf(),
        element,
        reason,
    }
}

/// Names, types and parser messages come from the file and may contain newlines; the
/// one-line error contract must hold anyway.
fn one_line(s: &str) -> String {
    s.split(['\n', '\r'])
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join(" ")
}

fn joint_el(name: &str) -> String {
    format!("joint '{name}'")
}

fn link_el(name: &str) -> String {
    format!("link '{name}'")
}

/// Compact number for tables and messages: 4 decimals, trailing zeros dropped, and
/// scientific notation where that would lose the value.
fn num(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 {
        "0".into()
    } else if (1e-3..1e6).contains(&a) {
        let s = format!("{v:.4}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        format!("{v:.3e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Geometry, JointKind, PositionLimit};
    use nalgebra::{Matrix3, Rotation3, Unit, UnitQuaternion, Vector3};

    const LIM: &str = r#"<limit lower="-1" upper="1" effort="5" velocity="2"/>"#;
    const UNIT_I: &str = r#"ixx="1" ixy="0" ixz="0" iyy="2" iyz="0" izz="2.5""#;

    fn link(name: &str) -> String {
        format!(
            r#"<link name="{name}"><inertial><mass value="1"/><inertia {UNIT_I}/></inertial></link>"#
        )
    }

    fn joint(name: &str, kind: &str, parent: &str, child: &str, extra: &str) -> String {
        format!(
            r#"<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>{extra}</joint>"#
        )
    }

    fn parse(body: &str) -> Result<ArmModel, ModelError> {
        let text = format!(r#"<robot name="t">{body}</robot>"#);
        parse_urdf_str(&text, Path::new("t.urdf"))
    }

    /// Asserts rejection with a one-line message naming the file and containing `parts`.
    fn rejects(body: &str, parts: &[&str]) {
        let msg = parse(body).expect_err(body).to_string();
        assert!(!msg.contains('\n') && msg.starts_with("t.urdf: "), "{msg}");
        for p in parts {
            assert!(msg.contains(p), "{msg:?} lacks {p:?}");
        }
    }

    const ARM: &str = r#"<robot name="arm">
      <link name="base"/>
      <link name="upper"><inertial><origin xyz="0.1 0 0.2" rpy="0 0 1.5707963267948966"/>
        <mass value="2"/><inertia ixx="1" ixy="0" ixz="0" iyy="2" iyz="0" izz="3"/></inertial></link>
      <link name="fore"><inertial><mass value="1.5"/>
        <inertia ixx="0.5" ixy="0.1" ixz="0" iyy="0.5" iyz="0" izz="0.6"/></inertial></link>
      <link name="tool"/>
      <joint name="tool_fix" type="fixed"><parent link="fore"/><child link="tool"/>
        <axis xyz="0 0 0"/></joint>
      <joint name="elbow" type="continuous"><origin xyz="0 0 0.3"/><parent link="upper"/>
        <child link="fore"/><axis xyz="0 0 2"/><limit effort="0" velocity="3"/></joint>
      <joint name="shoulder" type="revolute"><origin xyz="0 0 0.1" rpy="0 0 0.5"/>
        <parent link="base"/><child link="upper"/><axis xyz="0 1 0"/>
        <limit lower="-1.5" upper="2" effort="40" velocity="2"/>
        <dynamics damping="0.3" friction="0.05"/></joint>
    </robot>"#;

    #[test]
    fn valid_arm_round_trips() {
        let m = parse_urdf_str(ARM, Path::new("arm.urdf")).unwrap();
        assert_eq!((m.name.as_str(), m.root), ("arm", LinkId(0)));
        let names: Vec<&str> = m.joints.iter().map(|j| j.name.as_str()).collect();
        assert_eq!(
            names,
            ["shoulder", "elbow", "tool_fix"],
            "topological order"
        );
        let s = &m.joints[0];
        assert_eq!(
            (s.kind, s.parent, s.child),
            (JointKind::Revolute, LinkId(0), LinkId(1))
        );
        let lim = PositionLimit {
            lower: -1.5,
            upper: 2.0,
        };
        assert_eq!(
            (s.limit, s.effort_limit, s.velocity_limit),
            (Some(lim), Some(40.0), Some(2.0))
        );
        assert_eq!(
            (s.damping, s.friction, s.axis.into_inner()),
            (0.3, 0.05, Vector3::y())
        );
        assert!((s.origin.translation.vector - Vector3::new(0.0, 0.0, 0.1)).norm() < 1e-15);
        assert!((s.origin.rotation.angle() - 0.5).abs() < 1e-12);
        let e = &m.joints[1];
        assert_eq!(
            (e.kind, e.limit, e.effort_limit),
            (JointKind::Continuous, None, None)
        );
        assert_eq!(
            (e.velocity_limit, e.damping, e.friction),
            (Some(3.0), 0.0, 0.0)
        );
        assert_eq!(e.axis.into_inner(), Vector3::z(), "axis normalised");
        assert_eq!(
            m.joints[2].axis.into_inner(),
            Vector3::x(),
            "fixed joint's zero axis ignored"
        );
        // Inertial yaw = π/2 maps body x onto link y, so ixx and iyy swap.
        let up = m.links[1].inertial.as_ref().unwrap();
        assert_eq!((up.mass_kg, up.com_m), (2.0, Vector3::new(0.1, 0.0, 0.2)));
        let expect = Matrix3::from_diagonal(&Vector3::new(2.0, 1.0, 3.0));
        assert!(
            (up.inertia_kgm2 - expect).norm() < 1e-12,
            "{}",
            up.inertia_kgm2
        );
        assert!(m.links[0].inertial.is_none() && m.links[3].inertial.is_none());
    }

    #[test]
    fn euler_convention_is_urdf_fixed_axis_xyz() {
        let (r, p, y) = (0.3, -0.7, 1.1);
        let rot = |axis: Unit<Vector3<f64>>, a| Rotation3::from_axis_angle(&axis, a);
        let expect =
            rot(Vector3::z_axis(), y) * rot(Vector3::y_axis(), p) * rot(Vector3::x_axis(), r);
        let got = Rotation3::from_euler_angles(r, p, y);
        assert!((got.matrix() - expect.matrix()).norm() < 1e-12);
        let q = UnitQuaternion::from_euler_angles(r, p, y).to_rotation_matrix();
        assert!((q.matrix() - expect.matrix()).norm() < 1e-12);
        // Roll = π/2 maps body y onto link z: iyy ends up in izz.
        let body = format!(
            r#"<link name="b"/><link name="c"><inertial><origin rpy="{} 0 0"/><mass value="1"/>
            <inertia {UNIT_I}/></inertial></link>{}"#,
            std::f64::consts::FRAC_PI_2,
            joint("j", "revolute", "b", "c", LIM)
        );
        let i = parse(&body).unwrap().links[1]
            .inertial
            .as_ref()
            .unwrap()
            .inertia_kgm2;
        assert!((i - Matrix3::from_diagonal(&Vector3::new(1.0, 2.5, 2.0))).norm() < 1e-12);
    }

    #[test]
    fn massless_link_welded_to_massive_moving_link_is_fine() {
        let (j, w) = (
            joint("j", "revolute", "b", "flange", LIM),
            joint("w", "fixed", "flange", "c", ""),
        );
        let m = parse(&format!(
            r#"<link name="b"/><link name="flange"/>{}{j}{w}"#,
            link("c")
        ))
        .unwrap();
        assert!(m.links[1].inertial.is_none());
        // A thin disc sits exactly on the triangle inequality and must pass.
        let disc = r#"ixx="0.25" ixy="0" ixz="0" iyy="0.25" iyz="0" izz="0.5""#;
        assert!(parse(&format!(
            r#"<link name="b"><inertial><mass value="1"/><inertia {disc}/></inertial></link>"#
        ))
        .is_ok());
    }

    #[test]
    fn massless_virtual_link_between_joints_loads_when_the_bodies_below_carry_mass() {
        let body = format!(
            r#"<link name="b"/>{}<link name="virtual"/>{}{}{}{}"#,
            link("l1"),
            link("l2"),
            joint("j1", "revolute", "b", "l1", LIM),
            joint("j2", "revolute", "l1", "virtual", LIM),
            joint("j3", "revolute", "virtual", "l2", LIM),
        );
        let m = parse(&body).unwrap();
        assert!(m.links[m.link_id("virtual").unwrap().0].inertial.is_none());
        assert_eq!(m.moving_joints().count(), 3);
        // A massless virtual link whose chain ends in another massless link is refused.
        let body = format!(
            r#"<link name="b"/>{}<link name="virtual"/><link name="tip"/>{}{}{}"#,
            link("l1"),
            joint("j1", "revolute", "b", "l1", LIM),
            joint("j2", "revolute", "l1", "virtual", LIM),
            joint("j3", "revolute", "virtual", "tip", LIM),
        );
        rejects(
            &body,
            &[
                "link 'virtual'",
                "no <inertial> (mass 0)",
                "nor on any link below it",
                "joint 'j2'",
            ],
        );
    }

    #[test]
    fn rejects_bad_graphs_and_types() {
        let (a, b, c) = (link("a"), link("b"), link("c"));
        let j = |n, p, c| joint(n, "revolute", p, c, LIM);
        for t in ["planar", "floating", "ball"] {
            let body = format!("{a}{b}{}", joint("hip", t, "a", "b", ""));
            rejects(
                &body,
                &["joint 'hip'", &format!("unsupported joint type '{t}'")],
            );
        }
        #[rustfmt::skip]
        let cases: [(String, &[&str]); 9] = [
            (format!("{a}{b}{}", j("j", "x", "b")), &["joint 'j'", "parent link 'x' does not exist"]),
            (format!("{a}{b}{}", j("j", "a", "y")), &["joint 'j'", "child link 'y' does not exist"]),
            (format!("{a}{a}"), &["link 'a'", "duplicate link name"]),
            (format!("{a}{b}{c}{}{}", j("j", "a", "b"), j("j", "b", "c")), &["joint 'j'", "duplicate joint name"]),
            (format!("{a}{b}{c}{}{}", j("j1", "a", "c"), j("j2", "b", "c")), &["link 'c'", "child of two joints 'j1' and 'j2'"]),
            (format!("{a}{b}{c}{}", j("j", "a", "b")), &["2 root links", "'a', 'c'"]),
            (format!("{a}{b}{c}{}{}", j("j1", "b", "c"), j("j2", "c", "b")), &["kinematic loop through joints 'j1', 'j2'"]),
            (format!("{a}{b}{}{}", j("j1", "a", "b"), j("j2", "b", "a")), &["robot 't'", "kinematic loop through joints"]),
            (String::new(), &["no <link> elements"]),
        ];
        for (body, parts) in cases {
            rejects(&body, parts);
        }
    }

    #[test]
    fn rejects_bad_inertials() {
        let body = |mass: &str, i: &str, origin: &str| {
            let j = joint("j", "revolute", "b", "arm", LIM);
            format!(
                r#"<link name="b"/><link name="arm"><inertial>{origin}<mass value="{mass}"/><inertia {i}/></inertial></link>{j}"#
            )
        };
        let i = |xx: &str, xy: &str, zz: &str| {
            format!(r#"ixx="{xx}" ixy="{xy}" ixz="0" iyy="1" iyz="0" izz="{zz}""#)
        };
        let ok = i("1", "0", "1");
        #[rustfmt::skip]
        let cases = [
            (body("-1", &ok, ""), "<mass> must be positive"),
            (body("NaN", &ok, ""), "<mass> must be positive"),
            (body("0", &ok, ""), "<mass> must be positive"),
            (body("1", &i("1", "2", "1"), ""), "not positive definite (principal moments -1 1 3"),
            (body("1", &i("0", "0", "1"), ""), "not positive definite"),
            (body("1", &i("1", "0", "3"), ""), "violates the triangle inequality"),
            (body("1", &i("nan", "0", "1"), ""), "<inertia> has a non-finite value"),
            (body("1", &ok, r#"<origin xyz="0 nan 0"/>"#), "<inertial> origin xyz has a non-finite"),
        ];
        for (body, reason) in cases {
            rejects(&body, &["link 'arm'", reason]);
        }
        let (e, w) = (
            joint("elbow", "revolute", "b", "arm", LIM),
            joint("w", "fixed", "arm", "tip", ""),
        );
        let body = format!(r#"<link name="b"/><link name="arm"/><link name="tip"/>{e}{w}"#);
        rejects(
            &body,
            &[
                "link 'arm'",
                "no <inertial> (mass 0)",
                "('tip')",
                "joint 'elbow'",
            ],
        );
    }

    #[test]
    fn rejects_bad_joint_values() {
        let one = |kind: &str, extra: &str| {
            format!(
                "{}{}{}",
                link("a"),
                link("b"),
                joint("knee", kind, "a", "b", extra)
            )
        };
        #[rustfmt::skip]
        let cases = [
            (one("revolute", r#"<origin xyz="0 0 nan"/>"#), "origin xyz has a non-finite"),
            (one("revolute", &format!(r#"<origin rpy="inf 0 0"/>{LIM}"#)), "origin rpy has a non-finite"),
            (one("revolute", &format!(r#"<axis xyz="0 0 0"/>{LIM}"#)), "axis xyz [0 0 0] is zero"),
            (one("revolute", ""), "a revolute joint needs a <limit> element"),
            (one("prismatic", r#"<limit lower="1" upper="0" velocity="1"/>"#), "lower 1 is greater than upper 0"),
            (one("revolute", r#"<limit lower="0" upper="1" effort="-2" velocity="1"/>"#), "effort must be ≥ 0"),
            (one("continuous", r#"<limit velocity="nan"/>"#), "velocity must be ≥ 0"),
            (one("continuous", r#"<dynamics damping="-0.1"/>"#), "damping must be ≥ 0"),
            (one("continuous", r#"<dynamics friction="nan"/>"#), "friction must be ≥ 0"),
        ];
        for (body, reason) in cases {
            rejects(&body, &["joint 'knee'", reason]);
        }
        // URDF 1.2 spells an omitted bound as infinity; a revolute joint still needs one.
        let j = joint(
            "knee",
            "revolute",
            "a",
            "b",
            r#"<limit upper="1" velocity="1"/>"#,
        );
        let v12 = format!(
            r#"<robot name="t" version="1.2">{}{}{j}</robot>"#,
            link("a"),
            link("b")
        );
        let msg = parse_urdf_str(&v12, Path::new("t.urdf"))
            .unwrap_err()
            .to_string();
        assert!(
            msg.contains("joint 'knee': a revolute joint needs finite lower and upper"),
            "{msg}"
        );
    }

    #[test]
    fn visuals_keep_geometry_origin_scale_and_colour() {
        let body = format!(
            r#"<material name="red"><color rgba="1 0 0 1"/></material>
            <link name="b"><visual><geometry><box size="0.1 0.2 0.3"/></geometry>
              <material name="red"/></visual></link>
            <link name="c"><inertial><mass value="1"/><inertia {UNIT_I}/></inertial>
              <visual name="v0"><origin xyz="0.1 0 0" rpy="0 1.5707963267948966 0"/>
                <geometry><cylinder radius="0.02" length="0.3"/></geometry>
                <material name="own"><color rgba="0 0.5 1 0.5"/></material></visual>
              <visual><geometry><sphere radius="0.05"/></geometry><material name="own"/></visual>
              <visual><geometry><capsule radius="0.01" length="0.04"/></geometry></visual>
              <visual><geometry><mesh filename=" package://p/m.stl "/></geometry></visual>
              <visual><geometry><mesh filename="m.obj" scale="2 3 4"/></geometry></visual>
            </link>{}"#,
            joint("j", "revolute", "b", "c", LIM)
        );
        let m = parse(&body).unwrap();
        let b = &m.links[0].visuals;
        assert_eq!(b.len(), 1);
        assert_eq!(
            b[0].geometry,
            Geometry::Box {
                size_m: Vector3::new(0.1, 0.2, 0.3)
            }
        );
        assert_eq!(
            b[0].rgba,
            Some([1.0, 0.0, 0.0, 1.0]),
            "robot-level material"
        );
        let c = &m.links[1].visuals;
        assert_eq!(c.len(), 5);
        assert_eq!(c[0].name.as_deref(), Some("v0"));
        assert_eq!(c[0].origin.translation.vector, Vector3::new(0.1, 0.0, 0.0));
        assert!((c[0].origin.rotation.angle() - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert_eq!(
            c[0].geometry,
            Geometry::Cylinder {
                radius_m: 0.02,
                length_m: 0.3
            }
        );
        assert_eq!(
            c[1].rgba,
            Some([0.0, 0.5, 1.0, 0.5]),
            "named by another visual"
        );
        assert_eq!(c[1].geometry, Geometry::Sphere { radius_m: 0.05 });
        assert_eq!(
            c[2].geometry,
            Geometry::Capsule {
                radius_m: 0.01,
                length_m: 0.04
            }
        );
        assert_eq!(c[2].rgba, None);
        assert_eq!(
            c[3].geometry,
            Geometry::Mesh {
                uri: "package://p/m.stl".into(),
                scale: Vector3::repeat(1.0)
            }
        );
        assert_eq!(
            c[4].geometry,
            Geometry::Mesh {
                uri: "m.obj".into(),
                scale: Vector3::new(2.0, 3.0, 4.0)
            }
        );
        assert_eq!(m.moving_links(), [false, true]);
    }

    #[test]
    fn rejects_bad_visuals() {
        let one = |v: &str| format!("<link name=\"b\"><visual>{v}</visual></link>");
        #[rustfmt::skip]
        let cases = [
            (one(r#"<geometry><box size="0.1 -1 0.1"/></geometry>"#), "<visual> 0 box size y must be positive"),
            (one(r#"<geometry><cylinder radius="0" length="1"/></geometry>"#), "cylinder radius must be positive"),
            (one(r#"<geometry><sphere radius="nan"/></geometry>"#), "sphere radius must be positive"),
            (one(r#"<geometry><mesh filename="a.stl" scale="1 0 1"/></geometry>"#), "mesh scale must not be zero"),
            (one(r#"<geometry><mesh filename=""/></geometry>"#), "mesh has an empty filename"),
            (one(r#"<origin xyz="0 nan 0"/><geometry><sphere radius="1"/></geometry>"#), "<visual> 0 origin xyz has a non-finite"),
            (one(r#"<geometry><sphere radius="1"/></geometry><material name="x"><color rgba="2 0 0 1"/></material>"#), "material rgba must be 4 numbers in 0…1"),
        ];
        for (body, reason) in cases {
            rejects(&body, &["link 'b'", reason]);
        }
    }

    #[test]
    fn reports_parse_and_io_errors_on_one_line() {
        let err = |text: &str| {
            parse_urdf_str(text, Path::new("x.urdf"))
                .unwrap_err()
                .to_string()
        };
        let msg = err("this is not xml <<");
        assert!(
            msg.starts_with("x.urdf: xml: not a valid URDF") && !msg.contains('\n'),
            "{msg}"
        );
        assert!(err("<foo><link name='a'/></foo>").contains("root element is <foo>, not <robot>"));
        rejects(
            "<link name='a\nb'/><link name='a\nb'/>",
            &["link 'a b': duplicate link name"],
        );
        let msg = load_urdf(Path::new("/nonexistent/r.urdf"))
            .unwrap_err()
            .to_string();
        assert!(
            msg.starts_with("/nonexistent/r.urdf: file: cannot read"),
            "{msg}"
        );
    }

    #[test]
    fn joint_table_lists_every_joint() {
        let t = parse_urdf_str(ARM, Path::new("arm.urdf"))
            .unwrap()
            .joint_table();
        let lines: Vec<&str> = t.lines().collect();
        assert_eq!(
            lines[0],
            "robot arm: 4 links, 3 joints (2 moving), total mass 3.5 kg"
        );
        assert_eq!(lines.len(), 5);
        assert!(lines[1].starts_with("name") && lines[1].contains("damping(N·m·s/rad"));
        assert!(lines[2].starts_with("shoulder") && lines[2].contains("base→upper"));
        for field in ["revolute", "(0 1 0)", "-1.5", "0.3", "0.05", "40"] {
            assert!(lines[2].contains(field), "{}", lines[2]);
        }
        let fixed: Vec<&str> = lines[4].split_whitespace().collect();
        assert_eq!(
            fixed,
            [
                "tool_fix",
                "fixed",
                "fore→tool",
                "-",
                "-",
                "-",
                "-",
                "-",
                "-",
                "-"
            ]
        );
        // Columns line up: the second column starts at the same character offset in every row.
        let col2 = |l: &str| {
            let c: Vec<char> = l.chars().collect();
            (1..c.len()).find(|&i| c[i - 1] == ' ' && c[i] != ' ')
        };
        assert!(lines[2..].iter().all(|l| col2(l) == col2(lines[1])), "{t}");
    }
}
