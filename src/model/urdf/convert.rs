//! The conversion of urdf-rs's types into the model's, each value checked on the way:
//! joints (type, links, origin, axis, limits, dynamics), inertials (mass, a physical
//! tensor) and visuals (geometry, origin, colour). Each function returns the reason
//! alone; the caller names the element.

use super::prescan::ScannedJoint;
use super::{invalid, joint_el, link_el, num, ModelError, SUPPORTED};
use crate::model::{Geometry, Inertial, Joint, JointKind, Link, LinkId, PositionLimit, Visual};
use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, Unit, UnitQuaternion, Vector3};
use std::collections::HashMap;
use std::path::Path;

/// Every joint of `robot`, in URDF order, with the pre-scan's word on its `<limit>`.
pub(super) fn convert_joints(
    robot: &urdf_rs::Robot,
    scanned: &[ScannedJoint],
    link_ids: &HashMap<&str, usize>,
    source: &Path,
) -> Result<Vec<Joint>, ModelError> {
    // Index-aligned with robot.joints only if the scan saw the same joints urdf-rs did;
    // otherwise the missing-<limit> check is skipped rather than guessed.
    let limit_seen = |i: usize| {
        (scanned.len() == robot.joints.len()).then(|| scanned.get(i).map(|s| s.has_limit))
    };
    robot
        .joints
        .iter()
        .enumerate()
        .map(|(i, j)| {
            convert_joint(j, limit_seen(i).flatten(), link_ids)
                .map_err(|reason| invalid(source, joint_el(&j.name), reason))
        })
        .collect()
}

/// Every link of `robot` with its inertial (converted beforehand) and its visuals.
pub(super) fn convert_links(
    robot: &urdf_rs::Robot,
    inertials: Vec<Option<Inertial>>,
    source: &Path,
) -> Result<Vec<Link>, ModelError> {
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
    robot
        .links
        .iter()
        .zip(inertials)
        .map(|(l, inertial)| {
            Ok(Link {
                name: l.name.clone(),
                inertial,
                visuals: convert_visuals(l, &named_materials)
                    .map_err(|reason| invalid(source, link_el(&l.name), reason))?,
                collisions: convert_collisions(l)
                    .map_err(|reason| invalid(source, link_el(&l.name), reason))?,
            })
        })
        .collect()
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
    let kind = joint_kind(&j.joint_type)?;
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
    joint.limit = position_limit(kind, lim, has_limit)?;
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

fn joint_kind(t: &urdf_rs::JointType) -> Result<JointKind, String> {
    use urdf_rs::JointType as T;
    Ok(match t {
        T::Revolute => JointKind::Revolute,
        T::Continuous => JointKind::Continuous,
        T::Prismatic => JointKind::Prismatic,
        T::Fixed => JointKind::Fixed,
        t => {
            let t = format!("{t:?}").to_lowercase();
            return Err(format!("unsupported joint type '{t}' ({SUPPORTED})"));
        }
    })
}

/// The position range of a revolute or prismatic joint: it must have a `<limit>` (when the
/// pre-scan could tell) with finite, ordered bounds.
fn position_limit(
    kind: JointKind,
    lim: &urdf_rs::JointLimit,
    has_limit: Option<bool>,
) -> Result<Option<PositionLimit>, String> {
    Ok(match kind {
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
    })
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
        .map(|(k, v)| convert_visual(k, v, materials))
        .collect()
}

/// The `<collision>` elements of a link, checked as visuals are (finite origins, positive
/// finite sizes, non-zero finite mesh scales).
fn convert_collisions(l: &urdf_rs::Link) -> Result<Vec<Visual>, String> {
    l.collision
        .iter()
        .enumerate()
        .map(|(k, c)| {
            let what = |s: &str| format!("<collision> {k} {s}");
            Ok(Visual {
                name: c.name.clone(),
                origin: checked_origin(&c.origin, &what)?,
                geometry: visual_geometry(&c.geometry, &what)?,
                rgba: None,
            })
        })
        .collect()
}

/// An element's `<origin>`, finite.
fn checked_origin(
    o: &urdf_rs::Pose,
    what: &dyn Fn(&str) -> String,
) -> Result<Isometry3<f64>, String> {
    let xyz = finite_vec(&o.xyz, &what("origin xyz"))?;
    let rpy = finite_vec(&o.rpy, &what("origin rpy"))?;
    Ok(Isometry3::from_parts(
        Translation3::from(xyz),
        UnitQuaternion::from_euler_angles(rpy.x, rpy.y, rpy.z),
    ))
}

/// The `k`-th `<visual>` of a link.
fn convert_visual(
    k: usize,
    v: &urdf_rs::Visual,
    materials: &[urdf_rs::Material],
) -> Result<Visual, String> {
    let what = |s: &str| format!("<visual> {k} {s}");
    let origin = checked_origin(&v.origin, &what)?;
    let geometry = visual_geometry(&v.geometry, &what)?;
    let rgba = visual_rgba(v.material.as_ref(), materials, &what)?;
    Ok(Visual {
        name: v.name.clone(),
        origin,
        geometry,
        rgba,
    })
}

/// A visual's shape: positive finite sizes, a mesh with a filename and no zero scale.
fn visual_geometry(
    g: &urdf_rs::Geometry,
    what: &dyn Fn(&str) -> String,
) -> Result<Geometry, String> {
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
    Ok(match g {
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
    })
}

/// A visual's colour: its material's own, else that of the named material it refers to.
fn visual_rgba(
    material: Option<&urdf_rs::Material>,
    materials: &[urdf_rs::Material],
    what: &dyn Fn(&str) -> String,
) -> Result<Option<[f64; 4]>, String> {
    let colour = material.and_then(|m| {
        m.color.clone().or_else(|| {
            materials
                .iter()
                .find(|g| g.name == m.name)
                .and_then(|g| g.color.clone())
        })
    });
    Ok(match colour {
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
    })
}

/// `Ok(None)` when the link has no `<inertial>`: urdf-rs then reports mass 0 and a zero
/// tensor, which is also how many URDFs spell "massless" on their base link.
pub(super) fn convert_inertial(l: &urdf_rs::Link) -> Result<Option<Inertial>, String> {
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
