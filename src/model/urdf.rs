//! Loading and validating a URDF into an [`ArmModel`].
//!
//! `urdf-rs` only parses; it accepts physically meaningless input (NaN poses, zero
//! masses, non-tree graphs) and silently substitutes defaults for missing elements.
//! Everything the simulator relies on is therefore checked here, once, so that the
//! physics code can trust the model without re-validating it.

use super::{ArmModel, Geometry, Inertial, Joint, JointKind, Link, LinkId, PositionLimit, Visual};
use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, Unit, UnitQuaternion, Vector3};
use std::collections::HashMap;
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
        /// The underlying I/O error.
        io: std::io::Error,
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
    let text = std::fs::read_to_string(path).map_err(|io| ModelError::Io {
        file: path.to_path_buf(),
        io,
    })?;
    parse_urdf_str(&text, path)
}

/// Parses and validates URDF text; `source` is only used to name the file in errors and
/// is stored in [`ArmModel::source`].
pub fn parse_urdf_str(text: &str, source: &Path) -> Result<ArmModel, ModelError> {
    let bad = |element: String, reason: String| ModelError::Invalid {
        file: source.to_path_buf(),
        element,
        reason,
    };
    // urdf-rs rejects unknown joint types with a serde message that does not say which
    // joint, and it cannot tell a missing <limit> from an all-zero one, so a light scan
    // of the raw XML comes first.
    let (root_tag, scanned) = scan_joints(text);
    if let Some(tag) = root_tag.filter(|t| t != "robot") {
        return Err(ModelError::Parse {
            file: source.to_path_buf(),
            reason: format!("the root element is <{tag}>, not <robot>"),
        });
    }
    for s in &scanned {
        match s.kind.as_deref() {
            Some("revolute" | "continuous" | "prismatic" | "fixed") => {}
            Some(t) => {
                return Err(bad(
                    joint_el(&s.name),
                    format!("unsupported joint type '{t}' ({SUPPORTED})"),
                ))
            }
            None => return Err(bad(joint_el(&s.name), "no type attribute".into())),
        }
    }
    let robot = urdf_rs::read_from_string(text).map_err(|e| ModelError::Parse {
        file: source.to_path_buf(),
        reason: e.to_string(),
    })?;
    let robot_el = format!("robot '{}'", robot.name);
    if robot.links.is_empty() {
        return Err(bad(robot_el, "no <link> elements".into()));
    }

    let mut link_ids: HashMap<&str, usize> = HashMap::new();
    for (i, l) in robot.links.iter().enumerate() {
        if link_ids.insert(l.name.as_str(), i).is_some() {
            return Err(bad(link_el(&l.name), "duplicate link name".into()));
        }
    }
    let mut joint_names = std::collections::HashSet::new();
    for j in &robot.joints {
        if !joint_names.insert(j.name.as_str()) {
            return Err(bad(joint_el(&j.name), "duplicate joint name".into()));
        }
    }

    // Index-aligned with robot.joints only if the scan saw the same joints urdf-rs did;
    // otherwise the missing-<limit> check is skipped rather than guessed.
    let limit_seen = |i: usize| {
        (scanned.len() == robot.joints.len()).then(|| scanned.get(i).map(|s| s.has_limit))
    };
    let joints = robot
        .joints
        .iter()
        .enumerate()
        .map(|(i, j)| {
            convert_joint(j, limit_seen(i).flatten(), &link_ids)
                .map_err(|reason| bad(joint_el(&j.name), reason))
        })
        .collect::<Result<Vec<_>, _>>()?;

    let n = robot.links.len();
    let mut parent_joint: Vec<Option<usize>> = vec![None; n];
    for (ji, j) in joints.iter().enumerate() {
        if let Some(prev) = parent_joint[j.child.0] {
            return Err(bad(
                link_el(&robot.links[j.child.0].name),
                format!(
                    "child of two joints '{}' and '{}' (kinematic loop; svasim needs a tree)",
                    joints[prev].name, j.name
                ),
            ));
        }
        parent_joint[j.child.0] = Some(ji);
    }
    let roots: Vec<usize> = (0..n).filter(|&l| parent_joint[l].is_none()).collect();
    let root = match roots.as_slice() {
        [] => return Err(bad(robot_el, loop_reason(0, &parent_joint, &joints))),
        [r] => *r,
        _ => {
            let names: Vec<String> = roots
                .iter()
                .map(|&l| format!("'{}'", robot.links[l].name))
                .collect();
            return Err(bad(
                robot_el,
                format!(
                    "{} root links (links that are no joint's child): {}; svasim needs \
                     exactly one, connect the others with joints",
                    roots.len(),
                    names.join(", ")
                ),
            ));
        }
    };

    // Depth-first pre-order so that a serial chain stays contiguous; siblings keep URDF
    // order so the result does not depend on hashing.
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); n];
    for (ji, j) in joints.iter().enumerate() {
        children[j.parent.0].push(ji);
    }
    let mut order = Vec::with_capacity(joints.len());
    let mut reached = vec![false; n];
    let mut stack = vec![root];
    while let Some(l) = stack.pop() {
        reached[l] = true;
        for &ji in children[l].iter().rev() {
            stack.push(joints[ji].child.0);
        }
        if let Some(ji) = parent_joint[l] {
            order.push(ji);
        }
    }
    if let Some(l) = (0..n).find(|&l| !reached[l]) {
        return Err(bad(robot_el, loop_reason(l, &parent_joint, &joints)));
    }

    let mut inertials = Vec::with_capacity(n);
    for l in &robot.links {
        inertials.push(convert_inertial(l).map_err(|reason| bad(link_el(&l.name), reason))?);
    }
    // A rigid group (links welded by fixed joints) moves as one body, so only its total
    // mass has to be positive; a massless tool frame welded to a forearm is normal.
    let mut group: Vec<usize> = (0..n).collect();
    for &ji in &order {
        let j = &joints[ji];
        group[j.child.0] = match j.kind {
            JointKind::Fixed => group[j.parent.0],
            _ => j.child.0,
        };
    }
    let mut group_mass = vec![0.0; n];
    for (l, inertial) in inertials.iter().enumerate() {
        group_mass[group[l]] += inertial.as_ref().map_or(0.0, |i| i.mass_kg);
    }
    // A massless group between two joints (a "virtual link", common in exported humanoid
    // and exoskeleton models) is fine when the bodies below it carry mass: the joint-space
    // mass matrix gets its inertia from them, and a zero-mass rapier body adds nothing to
    // it. Only a moving chain with no mass anywhere below is refused.
    let mut mass_below: Vec<f64> = inertials
        .iter()
        .map(|i| i.as_ref().map_or(0.0, |i| i.mass_kg))
        .collect();
    for &ji in order.iter().rev() {
        let j = &joints[ji];
        mass_below[j.parent.0] += mass_below[j.child.0];
    }
    for &ji in &order {
        let j = &joints[ji];
        let c = j.child.0;
        if j.kind != JointKind::Fixed && group_mass[c] <= 0.0 && mass_below[c] <= 0.0 {
            let welded: Vec<String> = (0..n)
                .filter(|&l| l != c && group[l] == c)
                .map(|l| format!("'{}'", robot.links[l].name))
                .collect();
            let also = if welded.is_empty() {
                String::new()
            } else {
                format!(
                    " on it or on the links welded to it ({})",
                    welded.join(", ")
                )
            };
            return Err(bad(
                link_el(&robot.links[c].name),
                format!(
                    "no <inertial> (mass 0){also}, nor on any link below it, but it moves \
                     with joint '{}'; a moving chain needs mass (a massless link between \
                     joints is fine when the bodies below it carry mass)",
                    j.name
                ),
            ));
        }
    }

    // As in urdfdom, a material defined (with a colour) inside one visual can be named by
    // others; the robot-level definitions come first.
    let named_materials: Vec<urdf_rs::Material> = robot
        .materials
        .iter()
        .chain(
            robot
                .links
                .iter()
                .flat_map(|l| l.visual.iter().filter_map(|v| v.material.as_ref())),
        )
        .filter(|m| m.color.is_some())
        .cloned()
        .collect();
    let links = robot
        .links
        .iter()
        .zip(inertials)
        .map(|(l, inertial)| {
            Ok(Link {
                name: l.name.clone(),
                inertial,
                visuals: convert_visuals(l, &named_materials)
                    .map_err(|reason| bad(link_el(&l.name), reason))?,
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    let mut slots: Vec<Option<Joint>> = joints.into_iter().map(Some).collect();
    let joints = order.iter().filter_map(|&ji| slots[ji].take()).collect();
    Ok(ArmModel {
        name: robot.name,
        source: source.to_path_buf(),
        links,
        joints,
        root: LinkId(root),
    })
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

/// Follows parent joints from `start`, which must not reach the root, until a link
/// repeats, and names the joints on that cycle.
fn loop_reason(start: usize, parent_joint: &[Option<usize>], joints: &[Joint]) -> String {
    let mut visited_at: HashMap<usize, usize> = HashMap::new();
    let mut path: Vec<usize> = Vec::new();
    let mut l = start;
    while let Some(ji) = parent_joint.get(l).copied().flatten() {
        if let Some(&p) = visited_at.get(&l) {
            let names: Vec<String> = path[p..]
                .iter()
                .rev()
                .map(|&ji| format!("'{}'", joints[ji].name))
                .collect();
            return format!("kinematic loop through joints {}", names.join(", "));
        }
        visited_at.insert(l, path.len());
        path.push(ji);
        l = joints[ji].parent.0;
    }
    "kinematic loop (links not connected to the root)".into()
}

fn finite_vec(v: &urdf_rs::Vec3, what: &str) -> Result<Vector3<f64>, String> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(Vector3::new(v[0], v[1], v[2]))
    } else {
        Err(format!(
            "{what} has a non-finite value [{} {} {}]",
            v[0], v[1], v[2]
        ))
    }
}

/// URDF writes 0 for "not stated" and urdf-rs (URDF ≥ 1.2) writes infinity for "no
/// limit"; both mean there is no limit to enforce.
fn stated_limit(v: f64, what: &str) -> Result<Option<f64>, String> {
    if v.is_nan() || v < 0.0 {
        Err(format!("<limit> {what} must be ≥ 0, got {v}"))
    } else if v == 0.0 || v.is_infinite() {
        Ok(None)
    } else {
        Ok(Some(v))
    }
}

fn convert_joint(
    j: &urdf_rs::Joint,
    has_limit: Option<bool>,
    link_ids: &HashMap<&str, usize>,
) -> Result<Joint, String> {
    use urdf_rs::JointType as T;
    let kind = match j.joint_type {
        T::Revolute => JointKind::Revolute,
        T::Continuous => JointKind::Continuous,
        T::Prismatic => JointKind::Prismatic,
        T::Fixed => JointKind::Fixed,
        ref t => {
            let t = format!("{t:?}").to_lowercase();
            return Err(format!("unsupported joint type '{t}' ({SUPPORTED})"));
        }
    };
    let link = |name: &str, role: &str| {
        link_ids
            .get(name)
            .map(|&i| LinkId(i))
            .ok_or_else(|| format!("{role} link '{name}' does not exist"))
    };
    let parent = link(&j.parent.link, "parent")?;
    let child = link(&j.child.link, "child")?;
    let xyz = finite_vec(&j.origin.xyz, "origin xyz")?;
    let rpy = finite_vec(&j.origin.rpy, "origin rpy")?;
    let origin = Isometry3::from_parts(
        Translation3::from(xyz),
        UnitQuaternion::from_euler_angles(rpy.x, rpy.y, rpy.z),
    );
    let axis = finite_vec(&j.axis.xyz, "axis xyz")?;
    let mut joint = Joint {
        name: j.name.clone(),
        kind,
        parent,
        child,
        origin,
        axis: Unit::try_new(axis, 1e-12).unwrap_or_else(Vector3::x_axis),
        limit: None,
        effort_limit: None,
        velocity_limit: None,
        damping: 0.0,
        friction: 0.0,
    };
    if kind == JointKind::Fixed {
        // URDF ignores a fixed joint's axis, limit and dynamics, and exporters often
        // write "0 0 0" or leftovers there, so none of it is held against the file.
        return Ok(joint);
    }
    if axis.norm() <= 1e-12 {
        return Err(format!(
            "axis xyz [{} {} {}] is zero",
            axis.x, axis.y, axis.z
        ));
    }
    let lim = &j.limit;
    joint.limit = match kind {
        JointKind::Revolute | JointKind::Prismatic => {
            let k = kind.as_str();
            if has_limit == Some(false) {
                return Err(format!("a {k} joint needs a <limit> element"));
            }
            if !(lim.lower.is_finite() && lim.upper.is_finite()) {
                return Err(format!(
                    "a {k} joint needs finite lower and upper limits, got {}..{}",
                    lim.lower, lim.upper
                ));
            }
            if lim.lower > lim.upper {
                return Err(format!(
                    "<limit> lower {} is greater than upper {}",
                    lim.lower, lim.upper
                ));
            }
            Some(PositionLimit {
                lower: lim.lower,
                upper: lim.upper,
            })
        }
        _ => None,
    };
    joint.effort_limit = stated_limit(lim.effort, "effort")?;
    joint.velocity_limit = stated_limit(lim.velocity, "velocity")?;
    if let Some(d) = &j.dynamics {
        for (v, what) in [(d.damping, "damping"), (d.friction, "friction")] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("<dynamics> {what} must be ≥ 0 and finite, got {v}"));
            }
        }
        (joint.damping, joint.friction) = (d.damping, d.friction);
    }
    Ok(joint)
}

/// The `<visual>` elements of a link, checked: finite origins, positive finite sizes,
/// non-zero finite mesh scales, colours in 0…1. A `<material>` without its own colour takes
/// that of the first of `materials` (robot-level ones first) of the same name.
fn convert_visuals(
    l: &urdf_rs::Link,
    materials: &[urdf_rs::Material],
) -> Result<Vec<Visual>, String> {
    l.visual
        .iter()
        .enumerate()
        .map(|(k, v)| {
            let what = |s: &str| format!("<visual> {k} {s}");
            let xyz = finite_vec(&v.origin.xyz, &what("origin xyz"))?;
            let rpy = finite_vec(&v.origin.rpy, &what("origin rpy"))?;
            let size = |x: f64, name: &str| {
                if x.is_finite() && x > 0.0 {
                    Ok(x)
                } else {
                    Err(format!(
                        "{} must be positive and finite, got {x}",
                        what(name)
                    ))
                }
            };
            let geometry = match &v.geometry {
                urdf_rs::Geometry::Box { size: s } => Geometry::Box {
                    size_m: Vector3::new(
                        size(s[0], "box size x")?,
                        size(s[1], "box size y")?,
                        size(s[2], "box size z")?,
                    ),
                },
                urdf_rs::Geometry::Cylinder { radius, length } => Geometry::Cylinder {
                    radius_m: size(*radius, "cylinder radius")?,
                    length_m: size(*length, "cylinder length")?,
                },
                urdf_rs::Geometry::Capsule { radius, length } => Geometry::Capsule {
                    radius_m: size(*radius, "capsule radius")?,
                    length_m: size(*length, "capsule length")?,
                },
                urdf_rs::Geometry::Sphere { radius } => Geometry::Sphere {
                    radius_m: size(*radius, "sphere radius")?,
                },
                urdf_rs::Geometry::Mesh { filename, scale } => {
                    let scale = match scale {
                        Some(s) => finite_vec(s, &what("mesh scale"))?,
                        None => Vector3::repeat(1.0),
                    };
                    if filename.trim().is_empty() {
                        return Err(what("mesh has an empty filename"));
                    }
                    if scale.iter().any(|&x| x == 0.0) {
                        return Err(format!(
                            "{} must not be zero, got [{} {} {}]",
                            what("mesh scale"),
                            scale.x,
                            scale.y,
                            scale.z
                        ));
                    }
                    Geometry::Mesh {
                        uri: filename.trim().to_string(),
                        scale,
                    }
                }
            };
            let colour = v.material.as_ref().and_then(|m| {
                m.color.clone().or_else(|| {
                    materials
                        .iter()
                        .find(|g| g.name == m.name)
                        .and_then(|g| g.color.clone())
                })
            });
            let rgba = match colour {
                Some(c) => {
                    let c = c.rgba;
                    if c.iter().any(|x| !(0.0..=1.0).contains(x)) {
                        return Err(format!(
                            "{} rgba must be 4 numbers in 0…1, got [{} {} {} {}]",
                            what("material"),
                            c[0],
                            c[1],
                            c[2],
                            c[3]
                        ));
                    }
                    Some([c[0], c[1], c[2], c[3]])
                }
                None => None,
            };
            Ok(Visual {
                name: v.name.clone(),
                origin: Isometry3::from_parts(
                    Translation3::from(xyz),
                    UnitQuaternion::from_euler_angles(rpy.x, rpy.y, rpy.z),
                ),
                geometry,
                rgba,
            })
        })
        .collect()
}

/// `Ok(None)` when the link has no `<inertial>`: urdf-rs then reports mass 0 and a zero
/// tensor, which is also how many URDFs spell "massless" on their base link.
fn convert_inertial(l: &urdf_rs::Link) -> Result<Option<Inertial>, String> {
    let t = &l.inertial.inertia;
    let six = [t.ixx, t.ixy, t.ixz, t.iyy, t.iyz, t.izz];
    let mass = l.inertial.mass.value;
    if mass == 0.0 && six.iter().all(|&v| v == 0.0) {
        return Ok(None);
    }
    if !(mass.is_finite() && mass > 0.0) {
        return Err(format!("<mass> must be positive and finite, got {mass} kg"));
    }
    if six.iter().any(|v| !v.is_finite()) {
        return Err(format!("<inertia> has a non-finite value {six:?}"));
    }
    let com_m = finite_vec(&l.inertial.origin.xyz, "<inertial> origin xyz")?;
    let rpy = finite_vec(&l.inertial.origin.rpy, "<inertial> origin rpy")?;
    let tensor = Matrix3::new(
        t.ixx, t.ixy, t.ixz, t.ixy, t.iyy, t.iyz, t.ixz, t.iyz, t.izz,
    );
    let ev = tensor.symmetric_eigenvalues();
    let (lo, hi, sum) = (ev.min(), ev.max(), ev.sum());
    let mut sorted = [ev[0], ev[1], ev[2]];
    sorted.sort_by(f64::total_cmp);
    let moments = format!(
        "{} {} {} kg·m²",
        num(sorted[0]),
        num(sorted[1]),
        num(sorted[2])
    );
    // Relative threshold: the eigen solver's rounding can make a singular tensor (a
    // zero-thickness rod) look barely positive.
    if lo <= hi * 1e-12 {
        return Err(format!(
            "<inertia> is not positive definite (principal moments {moments})"
        ));
    }
    if ev.iter().any(|&m| 2.0 * m > sum * (1.0 + 1e-9)) {
        return Err(format!(
            "<inertia> violates the triangle inequality (principal moments {moments}; \
             each must be ≤ the sum of the other two for a real body)"
        ));
    }
    let r = Rotation3::from_euler_angles(rpy.x, rpy.y, rpy.z);
    Ok(Some(Inertial {
        mass_kg: mass,
        com_m,
        inertia_kgm2: r.matrix() * tensor * r.matrix().transpose(),
    }))
}

/// What the pre-scan learns about one `<joint>` directly under `<robot>`.
struct ScannedJoint {
    name: String,
    kind: Option<String>,
    has_limit: bool,
}

/// A deliberately small tag scanner: it only needs the root element's name, joint names,
/// types and whether a `<limit>` child exists. Joints nested deeper (e.g. inside `<transmission>`) are not
/// URDF joints and are skipped. Malformed text just yields fewer entries; urdf-rs then
/// reports the real parse error.
fn scan_joints(text: &str) -> (Option<String>, Vec<ScannedJoint>) {
    let mut root = None;
    let mut out: Vec<ScannedJoint> = Vec::new();
    let (mut depth, mut in_joint) = (0usize, false);
    let mut rest = text;
    while let Some(start) = rest.find('<') {
        rest = &rest[start..];
        let skip = [
            ("<!--", "-->"),
            ("<![CDATA[", "]]>"),
            ("<?", "?>"),
            ("<!", ">"),
        ]
        .into_iter()
        .find(|(open, _)| rest.starts_with(open));
        if let Some((_, close)) = skip {
            match rest.find(close) {
                Some(i) => rest = &rest[i + close.len()..],
                None => break,
            }
            continue;
        }
        let mut quote = None;
        let mut end = None;
        for (i, c) in rest.char_indices().skip(1) {
            match quote {
                Some(q) if c == q => quote = None,
                Some(_) => {}
                None if c == '"' || c == '\'' => quote = Some(c),
                None if c == '>' => {
                    end = Some(i);
                    break;
                }
                None => {}
            }
        }
        let Some(end) = end else { break };
        let tag = &rest[1..end];
        rest = &rest[end + 1..];
        if tag.starts_with('/') {
            depth = depth.saturating_sub(1);
            continue;
        }
        let self_closing = tag.ends_with('/');
        let tag = tag.trim_end_matches('/');
        let name = tag.split_whitespace().next().unwrap_or("");
        if depth == 0 && root.is_none() {
            root = Some(name.to_string());
        } else if depth == 1 {
            in_joint = name == "joint";
            if in_joint {
                let attr = |k: &str| attrs(tag).find(|(key, _)| *key == k).map(|(_, v)| v);
                out.push(ScannedJoint {
                    name: attr("name").unwrap_or("?").to_string(),
                    kind: attr("type").map(str::to_string),
                    has_limit: false,
                });
            }
        } else if depth == 2 && in_joint && name == "limit" {
            if let Some(j) = out.last_mut() {
                j.has_limit = true;
            }
        }
        if !self_closing {
            depth += 1;
        }
    }
    (root, out)
}

/// `key="value"` pairs of a start tag's text (element name first, then attributes).
fn attrs(tag: &str) -> impl Iterator<Item = (&str, &str)> {
    let mut s = tag.trim_start_matches(|c: char| !c.is_whitespace());
    std::iter::from_fn(move || {
        let eq = s.find('=')?;
        let key = s[..eq].trim();
        let v = s[eq + 1..].trim_start();
        let q = v.chars().next().filter(|c| *c == '"' || *c == '\'')?;
        let v = &v[1..];
        let end = v.find(q)?;
        s = &v[end + 1..];
        Some((key, &v[..end]))
    })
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

impl ArmModel {
    /// A human-readable summary: one line with link/joint counts and total mass, then an
    /// aligned table of every joint (fixed ones included), `-` where the URDF states
    /// nothing. Units are given as "revolute|prismatic" in the header.
    pub fn joint_table(&self) -> String {
        let total: f64 = self
            .links
            .iter()
            .filter_map(|l| l.inertial.as_ref().map(|i| i.mass_kg))
            .sum();
        let mut out = format!(
            "robot {}: {} links, {} joints ({} moving), total mass {} kg\n",
            self.name,
            self.links.len(),
            self.joints.len(),
            self.moving_joints().count(),
            num(total)
        );
        let header = "name type parent→child axis lower(rad|m) upper(rad|m) \
            damping(N·m·s/rad|N·s/m) friction(N·m|N) effort(N·m|N) velocity(rad/s|m/s)";
        let link_name = |id: LinkId| self.links.get(id.0).map_or("?", |l| l.name.as_str());
        let opt = |v: Option<f64>| v.map_or("-".to_string(), num);
        let mut rows: Vec<Vec<String>> = vec![header.split(' ').map(String::from).collect()];
        for j in &self.joints {
            let moving = j.kind != JointKind::Fixed;
            let a = j.axis;
            rows.push(vec![
                j.name.clone(),
                j.kind.as_str().to_string(),
                format!("{}→{}", link_name(j.parent), link_name(j.child)),
                if moving {
                    format!("({} {} {})", num(a.x), num(a.y), num(a.z))
                } else {
                    "-".into()
                },
                opt(j.limit.map(|l| l.lower)),
                opt(j.limit.map(|l| l.upper)),
                opt(moving.then_some(j.damping)),
                opt(moving.then_some(j.friction)),
                opt(j.effort_limit),
                opt(j.velocity_limit),
            ]);
        }
        let mut widths = [0usize; 10];
        for row in &rows {
            for (w, cell) in widths.iter_mut().zip(row) {
                *w = (*w).max(cell.chars().count());
            }
        }
        for row in &rows {
            let line: Vec<String> = row
                .iter()
                .zip(widths)
                .map(|(cell, w)| format!("{cell:<w$}"))
                .collect();
            out.push_str(line.join("  ").trim_end());
            out.push('\n');
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
    fn scanner_ignores_comments_and_transmission_joints() {
        let text = r#"<?xml version="1.0"?><!-- <joint name="c" type="bad"> -->
            <robot name="t"><joint name='j' type = 'revolute'><limit lower="0"/></joint>
            <transmission name="tr"><joint name="j"><hardwareInterface>x</hardwareInterface>
            </joint></transmission><joint name="k" type="fixed"/></robot>"#;
        let (root, s) = scan_joints(text);
        assert_eq!(root.as_deref(), Some("robot"));
        let got: Vec<_> = s
            .iter()
            .map(|j| (j.name.as_str(), j.kind.as_deref(), j.has_limit))
            .collect();
        assert_eq!(
            got,
            [("j", Some("revolute"), true), ("k", Some("fixed"), false)]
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
