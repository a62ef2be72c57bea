//! The checks that make the URDF's links and joints one tree svasim can simulate: unique
//! names, every link the child of at most one joint, exactly one root, no loop, and mass
//! on every moving chain; and the joints' order, depth-first from the root.

use super::{invalid, joint_el, link_el, ModelError};
use crate::model::{Inertial, Joint, JointKind};
use std::collections::{HashMap, HashSet};
use std::path::Path;

/// Each link's index by name; a duplicate name is an error.
pub(super) fn link_ids<'a>(
    robot: &'a urdf_rs::Robot,
    source: &Path,
) -> Result<HashMap<&'a str, usize>, ModelError> {
    let mut link_ids: HashMap<&str, usize> = HashMap::new();
    for (i, l) in robot.links.iter().enumerate() {
        if link_ids.insert(l.name.as_str(), i).is_some() {
            return Err(invalid(
                source,
                link_el(&l.name),
                "duplicate link name".into(),
            ));
        }
    }
    Ok(link_ids)
}

/// A duplicate joint name is an error.
pub(super) fn check_joint_names(robot: &urdf_rs::Robot, source: &Path) -> Result<(), ModelError> {
    let mut joint_names = HashSet::new();
    for j in &robot.joints {
        if !joint_names.insert(j.name.as_str()) {
            return Err(invalid(
                source,
                joint_el(&j.name),
                "duplicate joint name".into(),
            ));
        }
    }
    Ok(())
}

/// The links and joints as a tree, checked.
pub(super) struct Tree {
    /// The root link.
    pub(super) root: usize,
    /// The joints depth-first in pre-order from the root.
    pub(super) order: Vec<usize>,
}

impl Tree {
    /// The tree of `robot`'s links under `joints` (converted, in URDF order).
    pub(super) fn new(
        robot: &urdf_rs::Robot,
        joints: &[Joint],
        source: &Path,
    ) -> Result<Tree, ModelError> {
        let robot_el = || format!("robot '{}'", robot.name);
        let n = robot.links.len();
        let parent_joint = parent_joints(robot, joints, source)?;
        let roots: Vec<usize> = (0..n).filter(|&l| parent_joint[l].is_none()).collect();
        let root = match roots.as_slice() {
            [] => {
                return Err(invalid(
                    source,
                    robot_el(),
                    loop_reason(0, &parent_joint, joints),
                ))
            }
            [r] => *r,
            _ => {
                let names: Vec<String> = roots
                    .iter()
                    .map(|&l| format!("'{}'", robot.links[l].name))
                    .collect();
                return Err(invalid(
                    source,
                    robot_el(),
                    format!(
                        "{} root links (links that are no joint's child): {}; svasim needs \
                         exactly one, connect the others with joints",
                        roots.len(),
                        names.join(", ")
                    ),
                ));
            }
        };
        let (order, reached) = preorder(n, root, &parent_joint, joints);
        if let Some(l) = (0..n).find(|&l| !reached[l]) {
            return Err(invalid(
                source,
                robot_el(),
                loop_reason(l, &parent_joint, joints),
            ));
        }
        Ok(Tree { root, order })
    }
}

/// The joint each link is the child of; a link that is the child of two is an error.
fn parent_joints(
    robot: &urdf_rs::Robot,
    joints: &[Joint],
    source: &Path,
) -> Result<Vec<Option<usize>>, ModelError> {
    let mut parent_joint: Vec<Option<usize>> = vec![None; robot.links.len()];
    for (ji, j) in joints.iter().enumerate() {
        if let Some(prev) = parent_joint[j.child.0] {
            return Err(invalid(
                source,
                link_el(&robot.links[j.child.0].name),
                format!(
                    "child of two joints '{}' and '{}' (kinematic loop; svasim needs a tree)",
                    joints[prev].name, j.name
                ),
            ));
        }
        parent_joint[j.child.0] = Some(ji);
    }
    Ok(parent_joint)
}

/// The joints in depth-first pre-order from `root`, and which of the `n` links it reached.
fn preorder(
    n: usize,
    root: usize,
    parent_joint: &[Option<usize>],
    joints: &[Joint],
) -> (Vec<usize>, Vec<bool>) {
    // Pre-order so that a serial chain stays contiguous; siblings keep URDF order so the
    // result does not depend on hashing.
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
    (order, reached)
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

/// Every moving joint must move some mass: its child, the links welded to it, or the
/// links below it.
pub(super) fn check_moving_mass(
    robot: &urdf_rs::Robot,
    joints: &[Joint],
    tree: &Tree,
    inertials: &[Option<Inertial>],
    source: &Path,
) -> Result<(), ModelError> {
    let n = robot.links.len();
    let order = &tree.order;
    // A rigid group (links welded by fixed joints) moves as one body, so only its total
    // mass has to be positive; a massless tool frame welded to a forearm is normal.
    let mut group: Vec<usize> = (0..n).collect();
    for &ji in order {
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
    for &ji in order {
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
            return Err(invalid(
                source,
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
    Ok(())
}
