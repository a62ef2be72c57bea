//! Building an [`ArticulatedModel`] from an [`ArmModel`]: the tree of moving bodies, the
//! placement of every URDF link on it, and the exact lumping of fixed links.

use super::spatial::{Inertia, Motion, Transform};
use super::{
    ArticulatedData, ArticulatedError, ArticulatedModel, Body, DofKind, LinkPlacement,
    LoneDynamics, MassProperties,
};
use crate::model::{ArmModel, JointId, JointKind, LinkId};
use nalgebra::{Isometry3, Vector3};

/// A pivot below this fraction of the largest one counts as zero: round-off in the
/// rank-one updates of the ABA leaves ~1e-16 of the parent's inertia where a joint truly
/// moves nothing (a massless link spinning about its child's own axis), while a light link
/// on a heavy arm (a 15 g finger on a 2 kg arm) stays above 1e-6.
const SINGULAR_PIVOT: f64 = 1e-12;

impl ArticulatedModel {
    /// The articulated model of `model` under `gravity_m_s2` (world frame), with viscous
    /// joint damping `damping` (N·m·s/rad or N·s/m, one per moving joint, in
    /// [`ArmModel::moving_joints`] order) and no armature.
    ///
    /// Fixed joints are merged into their moving parent body: mass, centre of mass and
    /// inertia lumped exactly ([`MassProperties::merge`]); links welded to the root do not
    /// move and take no part in the dynamics. Errors (never a panic) for a model it cannot
    /// take: wrong parameter lengths, non-finite or negative values, joints that are not a
    /// tree in topological order, or a joint that moves no inertia.
    pub fn new(
        model: &ArmModel,
        gravity_m_s2: [f64; 3],
        damping: &[f64],
    ) -> Result<Self, ArticulatedError> {
        let robot = model.source.display().to_string();
        let (links, mut bodies) = place_links(model, &robot)?;
        check_per_dof(&robot, "damping", damping, bodies.len())?;
        if gravity_m_s2.iter().any(|g| !g.is_finite()) {
            return Err(ArticulatedError::Parameter {
                robot,
                what: "gravity".into(),
                reason: format!("{gravity_m_s2:?} m/s² is not finite"),
            });
        }
        lump_masses(model, &robot, &links, &mut bodies)?;
        let gravity = Vector3::from(gravity_m_s2);
        for b in bodies.iter_mut().filter(|b| b.alone) {
            b.lone = LoneDynamics::of(b, &gravity);
        }
        let n = bodies.len();
        let m = ArticulatedModel {
            all_alone: bodies.iter().all(|b| b.alone),
            bodies,
            links,
            gravity,
            damping: damping.to_vec(),
            armature: vec![0.0; n],
            robot,
        };
        m.check_pivots(model)?;
        Ok(m)
    }

    /// The same model with armature `armature` (kg·m² or kg per DoF, ≥ 0): an inertia on
    /// the joint alone, added to the diagonal of the joint-space mass matrix (the reflected
    /// inertia of a rigidly geared rotor, MuJoCo's `armature`).
    pub fn with_armature(mut self, armature: &[f64]) -> Result<Self, ArticulatedError> {
        check_per_dof(&self.robot, "armature", armature, self.bodies.len())?;
        self.armature.copy_from_slice(armature);
        Ok(self)
    }

    /// Refuses a model whose mass matrix is singular at q = 0: every ABA pivot must be
    /// positive and not negligible against the largest.
    fn check_pivots(&self, model: &ArmModel) -> Result<(), ArticulatedError> {
        let n = self.bodies.len();
        let mut data = ArticulatedData::new(self);
        let zero = vec![0.0; n];
        let mut qdd = vec![0.0; n];
        self.forward(&mut data, &zero, &zero, &zero, &[], &mut qdd);
        let scale = data.d.iter().cloned().fold(0.0, f64::max);
        // Leaves first: a zero pivot makes every pivot above it NaN, so the first bad one
        // from the leaves is the joint to name.
        for (i, &d) in data.d.iter().enumerate().rev() {
            // NaN compares false, so it counts as singular too.
            let positive = d > SINGULAR_PIVOT * scale;
            if !positive {
                return Err(ArticulatedError::Singular {
                    robot: self.robot.clone(),
                    joint: model.joint(self.bodies[i].joint).name.clone(),
                    d,
                });
            }
        }
        Ok(())
    }
}

fn check_per_dof(
    robot: &str,
    what: &'static str,
    values: &[f64],
    n: usize,
) -> Result<(), ArticulatedError> {
    if values.len() != n {
        return Err(ArticulatedError::Length {
            robot: robot.to_string(),
            what,
            expected: n,
            got: values.len(),
        });
    }
    if let Some((i, v)) = values
        .iter()
        .enumerate()
        .find(|(_, v)| !(v.is_finite() && **v >= 0.0))
    {
        return Err(ArticulatedError::Parameter {
            robot: robot.to_string(),
            what: format!("{what}[{i}]"),
            reason: format!("{v} must be finite and ≥ 0"),
        });
    }
    Ok(())
}

fn finite_pose(p: &Isometry3<f64>) -> bool {
    p.translation.vector.iter().all(|x| x.is_finite())
        && p.rotation.coords.iter().all(|x| x.is_finite())
}

/// Walks the joints in order: every link gets a body (or the root) and a fixed offset in
/// that body's frame; every moving joint opens a body.
fn place_links(
    model: &ArmModel,
    robot: &str,
) -> Result<(Vec<LinkPlacement>, Vec<Body>), ArticulatedError> {
    let nl = model.links.len();
    let bad = |element: String, reason: &str| ArticulatedError::Structure {
        robot: robot.to_string(),
        element,
        reason: reason.to_string(),
    };
    if model.root.0 >= nl {
        return Err(bad("root".into(), "the root link does not exist"));
    }
    let mut placed: Vec<Option<LinkPlacement>> = vec![None; nl];
    placed[model.root.0] = Some(LinkPlacement::new(None, Isometry3::identity()));
    let mut bodies = Vec::new();
    for (ji, j) in model.joints.iter().enumerate() {
        let el = || format!("joint '{}'", j.name);
        if j.parent.0 >= nl || j.child.0 >= nl {
            return Err(bad(el(), "names a link that does not exist"));
        }
        let Some(parent) = placed[j.parent.0] else {
            return Err(bad(
                el(),
                "its parent link is neither the root nor the child of an earlier joint (not a tree in topological order)",
            ));
        };
        if placed[j.child.0].is_some() {
            return Err(bad(
                el(),
                "its child link is already placed (the root, the child of two joints, or a loop)",
            ));
        }
        let axis = j.axis.into_inner();
        let unit = (axis.norm() - 1.0).abs() < 1e-9;
        if !finite_pose(&j.origin) || !unit {
            return Err(bad(
                el(),
                "its origin is not finite or its axis is not a unit vector",
            ));
        }
        let tree = parent.offset * j.origin;
        let kind = match j.kind {
            JointKind::Fixed => {
                placed[j.child.0] = Some(LinkPlacement::new(parent.body, tree));
                continue;
            }
            JointKind::Revolute | JointKind::Continuous => DofKind::Revolute,
            JointKind::Prismatic => DofKind::Prismatic,
        };
        let s = match kind {
            DofKind::Revolute => Motion::new(axis, Vector3::zeros()),
            DofKind::Prismatic => Motion::new(Vector3::zeros(), axis),
        };
        placed[j.child.0] = Some(LinkPlacement::new(
            Some(bodies.len()),
            Isometry3::identity(),
        ));
        let tree = Transform::from_pose(&tree);
        bodies.push(Body {
            parent: parent.body,
            tree,
            rot_skew: super::spatial::skew(&axis) * tree.e,
            rot_axial: axis * axis.transpose() * tree.e,
            axis,
            kind,
            s,
            inertia: Inertia::zero(),
            mass: MassProperties::zero(),
            ic_axis: Vector3::zeros(),
            alone: false,
            lone: LoneDynamics::default(),
            joint: JointId(ji),
            link: j.child,
        });
    }
    let links = placed
        .into_iter()
        .enumerate()
        .map(|(l, p)| {
            p.ok_or_else(|| {
                bad(
                    format!("link '{}'", model.link(LinkId(l)).name),
                    "is not connected to the root",
                )
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok((links, bodies))
}

impl LoneDynamics {
    /// The closed form of body `b` (a root without children) under gravity `g` (world).
    ///
    /// In body coordinates (the joint on the body origin) `U = I·S` has linear part
    /// `p = m·(a × c)` for a revolute axis a and centre of mass c, `p = m·a` for a
    /// prismatic one, and `Sᵀ·U` is `a·I_c·a + m·|a × c|²` or `m·|a|²`. The root's
    /// acceleration −g acts as the generalised force `p·(E(q)·g)`, with E(q) the world to
    /// body rotation of the joint transform: for a revolute joint
    /// `E = cos q·(ᴶE − a·aᵀ·ᴶE) − sin q·[a]×·ᴶE + a·aᵀ·ᴶE` (as
    /// [`ArticulatedModel::positions`] forms it), for a prismatic one `ᴶE`.
    fn of(b: &Body, g: &Vector3<f64>) -> Self {
        let (a, m) = (&b.axis, b.mass.mass_kg);
        match b.kind {
            DofKind::Revolute => {
                let ac = a.cross(&b.mass.com_m);
                let p = ac * m;
                LoneDynamics {
                    inertia: a.dot(&b.ic_axis) + m * ac.norm_squared(),
                    gravity_cos: p.dot(&((b.tree.e - b.rot_axial) * g)),
                    gravity_sin: -p.dot(&(b.rot_skew * g)),
                    gravity_const: p.dot(&(b.rot_axial * g)),
                }
            }
            DofKind::Prismatic => {
                let p = a * m;
                LoneDynamics {
                    inertia: m * a.norm_squared(),
                    gravity_cos: 0.0,
                    gravity_sin: 0.0,
                    gravity_const: p.dot(&(b.tree.e * g)),
                }
            }
        }
    }
}

/// Lumps every link's inertial into the body it is welded to, in the body frame, and
/// forms each body's spatial inertia from the lumped properties.
fn lump_masses(
    model: &ArmModel,
    robot: &str,
    links: &[LinkPlacement],
    bodies: &mut [Body],
) -> Result<(), ArticulatedError> {
    for (l, link) in model.links.iter().enumerate() {
        let Some(inertial) = &link.inertial else {
            continue;
        };
        let finite = inertial.mass_kg.is_finite()
            && inertial.com_m.iter().all(|x| x.is_finite())
            && inertial.inertia_kgm2.iter().all(|x| x.is_finite());
        if !finite || inertial.mass_kg < 0.0 {
            return Err(ArticulatedError::Structure {
                robot: robot.to_string(),
                element: format!("link '{}'", link.name),
                reason: "its inertial is not finite or its mass is negative".into(),
            });
        }
        let Some(b) = links[l].body else {
            // Welded to the root: it never moves.
            continue;
        };
        let own = MassProperties {
            mass_kg: inertial.mass_kg,
            com_m: inertial.com_m,
            // The loader's tensor is symmetric; symmetrise anyway so that a hand-built
            // model cannot make the spatial inertia unsymmetric.
            inertia_com_kgm2: (inertial.inertia_kgm2 + inertial.inertia_kgm2.transpose()) * 0.5,
        }
        .transformed(&links[l].offset);
        bodies[b].mass = bodies[b].mass.merge(&own);
    }
    let parents: Vec<Option<usize>> = bodies.iter().map(|b| b.parent).collect();
    for (i, b) in bodies.iter_mut().enumerate() {
        b.inertia = Inertia::rigid(b.mass.mass_kg, &b.mass.com_m, &b.mass.inertia_com_kgm2);
        b.ic_axis = b.mass.inertia_com_kgm2 * b.axis;
        b.alone = b.parent.is_none() && !parents.contains(&Some(i));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Matrix3;

    #[test]
    fn merging_two_point_masses_gives_the_textbook_dumbbell() {
        // Two 1 kg points 0.2 m apart on x: com at the middle, Iyy = Izz = 2·1·0.1² = 0.02.
        let p = |x: f64| MassProperties {
            mass_kg: 1.0,
            com_m: Vector3::new(x, 0.0, 0.0),
            inertia_com_kgm2: Matrix3::zeros(),
        };
        let m = p(0.1).merge(&p(0.3));
        assert_eq!(m.mass_kg, 2.0);
        assert!((m.com_m - Vector3::new(0.2, 0.0, 0.0)).norm() < 1e-15);
        let expected = Matrix3::from_diagonal(&Vector3::new(0.0, 0.02, 0.02));
        assert!(
            (m.inertia_com_kgm2 - expected).abs().max() < 1e-15,
            "{}",
            m.inertia_com_kgm2
        );
    }

    #[test]
    fn merging_with_nothing_changes_nothing() {
        let p = MassProperties {
            mass_kg: 0.7,
            com_m: Vector3::new(0.1, -0.2, 0.05),
            inertia_com_kgm2: Matrix3::new(3e-3, 1e-4, 0.0, 1e-4, 2e-3, 0.0, 0.0, 0.0, 1e-3),
        };
        assert_eq!(p.merge(&MassProperties::zero()), p);
        assert_eq!(
            MassProperties::zero()
                .merge(&MassProperties::zero())
                .mass_kg,
            0.0
        );
    }
}
