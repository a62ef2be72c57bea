//! `[contact]` and `[[environment]]`: the collision world of a scenario, resolved into a
//! [`ContactModel`] with each pair's law and the ISO/TS 15066 body region it is judged by.
//!
//! Contact is on when a scenario has a `[contact]` table or an `[[environment]]` object.
//! Shapes: the robot's URDF `<collision>` elements (one shape per element; a mesh as the
//! convex hull of its vertices, read with the same reader as the recording's meshes, its
//! `package://` found as for drawing but from `ROS_PACKAGE_PATH` and the folders above the
//! URDF only), the patient's body
//! ([`crate::patient::body`], unless `patient_body = false`) and the environment objects
//! (fixed to the world). Pairs: robot–patient (except a robot link and the patient segment
//! a cuff straps to it: the cuff is that interface), robot–environment, patient–environment,
//! the patient's arm segments against its trunk and head and against each other where
//! they are not neighbours (the hand against the upper arm: the pinch of a forearm driven
//! into full flexion), and robot self-contact between
//! links that are not parent and child when `robot_self = true`; minus `exclude`.
//!
//! Laws: a pair with a patient part (or an environment object declared as a body `region`,
//! e.g. a force-measurement fixture) takes that region's ISO/TS 15066 Table A.3 stiffness
//! (the body model's effective spring constant, which already lumps the tissue with its
//! support); robot–environment pairs take the series stiffness of the robot's
//! `robot_stiffness_n_per_m` and the object's `stiffness_n_per_m`.

use super::validate::{err, finite, non_negative, positive};
use super::ScenarioError;
use crate::model::mesh::MeshCache;
use crate::model::{resolve_mesh_uri, ArmModel, Geometry, PackagePath};
use crate::patient::body::{body_parts, BodyAnchor};
use crate::patient::cuff::{BodyRegion, CuffModel};
use crate::patient::PatientModel;
use crate::physics::contact::MeshHull;
use crate::physics::contact::{ContactModel, ContactPair, ContactShape, Owner, PairLaw, ShapeKind};
use crate::physics::ArmId;
use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use serde::Deserialize;
use std::path::Path;
use std::sync::Arc;

/// `[contact]`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactFile {
    /// Include the patient's body capsules (default true).
    pub patient_body: Option<bool>,
    /// Robot self-contact between non-adjacent links (default false).
    pub robot_self: Option<bool>,
    /// Coulomb friction coefficient μ of every pair (default 0.5).
    pub friction: Option<f64>,
    /// Hunt–Crossley damping factor d, s/m (default 0.2).
    pub damping_s_per_m: Option<f64>,
    /// Contact stiffness of the robot's surfaces, N/m (default 1e5).
    pub robot_stiffness_n_per_m: Option<f64>,
    /// Friction regularisation speed v_s, m/s (default 0.01).
    pub friction_speed_m_s: Option<f64>,
    /// Pairs that never touch, by shape name (`robot.<link>`, `patient.<part>`,
    /// `env.<name>`).
    #[serde(default)]
    pub exclude: Vec<[String; 2]>,
}

/// One `[[environment]]` object.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnvironmentFile {
    /// Name (unique), for outputs: `env.<name>`.
    pub name: String,
    /// `box`, `sphere`, `capsule`, `cylinder` (capsules and cylinders along the object's z)
    /// or `mesh` (its convex hull).
    pub shape: String,
    /// Mesh: the file (STL, OBJ or COLLADA), relative to the scenario's folder.
    pub file: Option<String>,
    /// Mesh: scale per axis (default 1 1 1).
    pub scale: Option<[f64; 3]>,
    /// Box: full side lengths, m.
    pub size_m: Option<[f64; 3]>,
    /// Sphere, capsule, cylinder: radius, m.
    pub radius_m: Option<f64>,
    /// Capsule (cylindrical part), cylinder: length, m.
    pub length_m: Option<f64>,
    /// Position of the object's centre in the world, m (default origin).
    #[serde(default)]
    pub xyz_m: [f64; 3],
    /// Orientation, URDF roll–pitch–yaw, rad (default none).
    #[serde(default)]
    pub rpy_rad: [f64; 3],
    /// Fixed to the world (default true; only fixed objects are supported).
    pub fixed: Option<bool>,
    /// An ISO/TS 15066 body region the object stands for (a body-part fixture): contacts
    /// with it take that region's stiffness and limits.
    pub region: Option<String>,
    /// Contact stiffness of its surface, N/m (default 1e5; ignored with `region`).
    pub stiffness_n_per_m: Option<f64>,
}

/// What the verdict needs to know of one pair.
#[derive(Debug, Clone, PartialEq)]
pub struct PairInfo {
    /// `<first shape>--<second shape>`.
    pub name: String,
    /// The body region the pair is judged by: the patient part's, else a region object's;
    /// `None` for a contact that touches no body (robot–table).
    pub region: Option<BodyRegion>,
    /// The shape (index into the model's shapes) that is the body part, if any.
    pub body_shape: Option<usize>,
}

/// A scenario's resolved contact.
#[derive(Debug, Clone)]
pub struct ContactSetup {
    /// The collision world.
    pub model: ContactModel,
    /// Per pair, in the model's pair order.
    pub pairs: Vec<PairInfo>,
}

impl ContactSetup {
    /// +1 or −1: the sign that turns pair `i`'s sampled force (on its second shape) into the
    /// force on its body part (on the second shape when it has none).
    pub fn body_sign(&self, i: usize) -> f64 {
        if self.pairs[i].body_shape == Some(self.model.pairs[i].a) {
            -1.0
        } else {
            1.0
        }
    }
}

/// Default Coulomb friction of skin on smooth surfaces (0.4–0.6 in Derler & Gerhardt,
/// "Tribology of skin: review and analysis of experimental results for the friction
/// coefficient of human skin", *Tribol. Lett.* 45:1–27, 2012).
const DEFAULT_FRICTION: f64 = 0.5;
/// Default Hunt–Crossley damping factor, s/m: e ≈ 1 − (2/3)·d·v ≈ 0.87 at 1 m/s. Not from
/// the standard (its body model is an undamped spring); small enough that a transient's
/// peak force stays close to the undamped v·√(m·k) the standard's limits assume.
const DEFAULT_DAMPING_S_PER_M: f64 = 0.2;
/// Default stiffness of rigid surfaces (robot, table), N/m: far stiffer than any body region
/// (10–150 N/mm), soft enough that ω·h stays below 0.5 at 1 ms on links of a kilogram.
const DEFAULT_RIGID_STIFFNESS_N_PER_M: f64 = 1e5;
/// Default friction regularisation speed, m/s.
const DEFAULT_FRICTION_SPEED_M_S: f64 = 0.01;

fn region_names() -> String {
    BodyRegion::all()
        .map(|r| r.name())
        .collect::<Vec<_>>()
        .join(", ")
}

/// One environment object as a shape, with its region and stiffness.
fn environment_shape(
    path: &Path,
    i: usize,
    e: &EnvironmentFile,
    meshes: &mut MeshCache,
) -> Result<(ContactShape, Option<BodyRegion>, f64), ScenarioError> {
    let k = |s: &str| format!("environment[{i}].{s}");
    if e.fixed == Some(false) {
        return Err(err(path, k("fixed"), "only fixed objects are supported"));
    }
    let need = |v: Option<f64>, key: &str| -> Result<f64, ScenarioError> {
        let v = v.ok_or_else(|| err(path, k(key), format!("a {} needs {key}", e.shape)))?;
        positive(path, &k(key), v)
    };
    let kind = match e.shape.as_str() {
        "box" => {
            let s = e
                .size_m
                .ok_or_else(|| err(path, k("size_m"), "a box needs size_m = [x, y, z]"))?;
            for (a, x) in s.iter().enumerate() {
                positive(path, &k(&format!("size_m[{a}]")), *x)?;
            }
            ShapeKind::Box(s)
        }
        "sphere" => ShapeKind::Sphere(need(e.radius_m, "radius_m")?),
        "capsule" => {
            ShapeKind::Capsule(need(e.radius_m, "radius_m")?, need(e.length_m, "length_m")?)
        }
        "cylinder" => {
            ShapeKind::Cylinder(need(e.radius_m, "radius_m")?, need(e.length_m, "length_m")?)
        }
        "mesh" => {
            let file = e
                .file
                .as_deref()
                .filter(|f| !f.trim().is_empty())
                .ok_or_else(|| err(path, k("file"), "a mesh needs file = \"PATH\""))?;
            let scale = e.scale.unwrap_or([1.0; 3]);
            for (a, x) in scale.iter().enumerate() {
                positive(path, &k(&format!("scale[{a}]")), *x)?;
            }
            let dir = path.parent().unwrap_or(Path::new("."));
            let full = dir.join(file);
            let mesh = meshes
                .read(&full)
                .map_err(|r| err(path, k("file"), format!("{}: {r}", full.display())))?;
            let hull = MeshHull::new(full.clone(), scale, mesh)
                .map_err(|r| err(path, k("file"), format!("{}: {r}", full.display())))?;
            ShapeKind::Hull(Arc::new(hull))
        }
        other => {
            return Err(err(
                path,
                k("shape"),
                format!("'{other}' is not one of box, sphere, capsule, cylinder, mesh"),
            ))
        }
    };
    for (a, x) in e.xyz_m.iter().enumerate() {
        finite(path, &k(&format!("xyz_m[{a}]")), *x)?;
    }
    for (a, x) in e.rpy_rad.iter().enumerate() {
        finite(path, &k(&format!("rpy_rad[{a}]")), *x)?;
    }
    let region = e
        .region
        .as_deref()
        .map(|r| {
            BodyRegion::from_name(r).ok_or_else(|| {
                err(
                    path,
                    k("region"),
                    format!(
                        "'{r}' is not an ISO/TS 15066 body region (one of {})",
                        region_names()
                    ),
                )
            })
        })
        .transpose()?;
    let stiffness = match e.stiffness_n_per_m {
        Some(s) => positive(path, &k("stiffness_n_per_m"), s)?,
        None => DEFAULT_RIGID_STIFFNESS_N_PER_M,
    };
    let [x, y, z] = e.xyz_m;
    let [r, p, yaw] = e.rpy_rad;
    let pose = Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(r, p, yaw),
    );
    Ok((
        ContactShape::new(format!("env.{}", e.name), Owner::World, None, pose, kind),
        region,
        stiffness,
    ))
}

/// The convex hull of a robot link's `<collision>` mesh; a one-line reason naming the URDF,
/// the link and the file if it cannot be found, read, or spans no volume.
fn robot_mesh_hull(
    robot: &ArmModel,
    link: &str,
    n: usize,
    uri: &str,
    scale: [f64; 3],
    meshes: &mut MeshCache,
) -> Result<ShapeKind, String> {
    let at = format!(
        "{}: link '{link}' <collision> {n}: mesh '{uri}'",
        robot.source.display()
    );
    let file = resolve_mesh_uri(uri, &robot.source, &PackagePath::from_env(&[]))
        .map_err(|p| format!("{at} {}", p.reason))?;
    let mesh = meshes
        .read(&file)
        .map_err(|r| format!("{at} at {} cannot be read: {r}", file.display()))?;
    let hull = MeshHull::new(file.clone(), scale, mesh)
        .map_err(|r| format!("{at} at {} {r}", file.display()))?;
    Ok(ShapeKind::Hull(Arc::new(hull)))
}

/// One shape with what the pairs need to know of it.
struct Entry {
    shape: ContactShape,
    side: Side,
    region: Option<BodyRegion>,
    stiffness_n_per_m: f64,
    mass_kg: f64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Side {
    Robot(usize),
    /// The patient link, and the segment's place along the arm (upper arm 0, forearm 1,
    /// hand 2).
    PatientSegment(usize, usize),
    PatientTrunk,
    Environment,
}

/// Resolves `[contact]` and `[[environment]]`; `None` when the scenario has neither.
pub fn resolve_contact(
    path: &Path,
    contact: Option<&ContactFile>,
    environment: &[EnvironmentFile],
    robot: &ArmModel,
    patient: Option<(&PatientModel, &[CuffModel])>,
) -> Result<Option<ContactSetup>, ScenarioError> {
    if contact.is_none() && environment.is_empty() {
        return Ok(None);
    }
    let c = contact.cloned().unwrap_or_default();
    let mu = non_negative(
        path,
        "contact.friction",
        c.friction.unwrap_or(DEFAULT_FRICTION),
    )?;
    let d = non_negative(
        path,
        "contact.damping_s_per_m",
        c.damping_s_per_m.unwrap_or(DEFAULT_DAMPING_S_PER_M),
    )?;
    let k_robot = positive(
        path,
        "contact.robot_stiffness_n_per_m",
        c.robot_stiffness_n_per_m
            .unwrap_or(DEFAULT_RIGID_STIFFNESS_N_PER_M),
    )?;
    let v_s = positive(
        path,
        "contact.friction_speed_m_s",
        c.friction_speed_m_s.unwrap_or(DEFAULT_FRICTION_SPEED_M_S),
    )?;
    let mut entries: Vec<Entry> = Vec::new();
    let mut meshes = MeshCache::default();
    for (l, link) in robot.links.iter().enumerate() {
        let mass = link.inertial.as_ref().map_or(f64::INFINITY, |i| i.mass_kg);
        for (n, col) in link.collisions.iter().enumerate() {
            let kind = match &col.geometry {
                Geometry::Mesh { uri, scale } => {
                    robot_mesh_hull(robot, &link.name, n, uri, (*scale).into(), &mut meshes)
                        .map_err(|r| err(path, "contact", r))?
                }
                g => ShapeKind::from_geometry(g).expect("a primitive"),
            };
            let name = if link.collisions.len() > 1 {
                format!("robot.{}#{n}", link.name)
            } else {
                format!("robot.{}", link.name)
            };
            let owner = Owner::Link {
                arm: ArmId::ROBOT,
                link: l,
            };
            entries.push(Entry {
                shape: ContactShape::new(name, owner, Some(robot), col.origin, kind),
                side: Side::Robot(l),
                region: None,
                stiffness_n_per_m: k_robot,
                mass_kg: if l == robot.root.0 {
                    f64::INFINITY
                } else {
                    mass
                },
            });
        }
    }
    if let Some((pm, _)) = patient.filter(|_| c.patient_body.unwrap_or(true)) {
        // body_parts lists the arm's segments first, from the shoulder.
        for (segment, part) in body_parts(pm).into_iter().enumerate() {
            let kind = if part.length_m > 0.0 {
                ShapeKind::Capsule(part.radius_m, part.length_m)
            } else {
                ShapeKind::Sphere(part.radius_m)
            };
            let (owner, arm, side) = match part.anchor {
                BodyAnchor::Link(l) => (
                    Owner::Link {
                        arm: ArmId(1),
                        link: l,
                    },
                    Some(&pm.arm),
                    Side::PatientSegment(l, segment),
                ),
                BodyAnchor::World => (Owner::World, None, Side::PatientTrunk),
            };
            entries.push(Entry {
                shape: ContactShape::new(
                    format!("patient.{}", part.name),
                    owner,
                    arm,
                    part.pose,
                    kind,
                ),
                side,
                region: Some(part.region),
                stiffness_n_per_m: part.region.iso_stiffness_n_per_m(),
                mass_kg: part.mass_kg,
            });
        }
    }
    for (i, e) in environment.iter().enumerate() {
        if environment[..i].iter().any(|o| o.name == e.name) {
            return Err(err(
                path,
                format!("environment[{i}].name"),
                format!("'{}' given twice", e.name),
            ));
        }
        let (shape, region, stiffness) = environment_shape(path, i, e, &mut meshes)?;
        entries.push(Entry {
            shape,
            side: Side::Environment,
            region,
            stiffness_n_per_m: stiffness,
            mass_kg: f64::INFINITY,
        });
    }
    for (i, [a, b]) in c.exclude.iter().enumerate() {
        for (j, n) in [a, b].into_iter().enumerate() {
            if !entries.iter().any(|e| &e.shape.name == n) {
                let names: Vec<&str> = entries.iter().map(|e| e.shape.name.as_str()).collect();
                return Err(err(
                    path,
                    format!("contact.exclude[{i}][{j}]"),
                    format!("no contact shape '{n}' (shapes: {})", names.join(", ")),
                ));
            }
        }
    }
    let cuffed = |robot_link: usize, patient_link: usize| {
        patient.is_some_and(|(_, cuffs)| {
            cuffs
                .iter()
                .any(|c| c.robot_link == robot_link && c.patient_link == patient_link)
        })
    };
    let adjacent = |a: usize, b: usize| {
        robot
            .joints
            .iter()
            .any(|j| (j.parent.0 == a && j.child.0 == b) || (j.parent.0 == b && j.child.0 == a))
    };
    let robot_self = c.robot_self.unwrap_or(false);
    let mut pairs = Vec::new();
    let mut infos = Vec::new();
    for ia in 0..entries.len() {
        for ib in ia + 1..entries.len() {
            let (ea, eb) = (&entries[ia], &entries[ib]);
            let candidate = match (ea.side, eb.side) {
                (Side::Robot(a), Side::Robot(b)) => robot_self && a != b && !adjacent(a, b),
                (Side::Robot(r), Side::PatientSegment(p, _)) => !cuffed(r, p),
                (Side::Robot(_), _) => true,
                (Side::PatientSegment(..), Side::PatientTrunk | Side::Environment) => true,
                (Side::PatientSegment(_, sa), Side::PatientSegment(_, sb)) => sa.abs_diff(sb) >= 2,
                (Side::PatientTrunk, Side::Environment) => true,
                _ => false,
            };
            let excluded = c.exclude.iter().any(|[x, y]| {
                (x == &ea.shape.name && y == &eb.shape.name)
                    || (y == &ea.shape.name && x == &eb.shape.name)
            });
            if !candidate || excluded {
                continue;
            }
            // Two of the patient's own segments: both are loaded by the one force, so the
            // pair is judged by the stricter region (the lower Table A.2 force limit), and
            // the two tissues are springs in series (Table A.3's constants are each region
            // against a rigid surface). Otherwise the body part's region, else a region
            // object's.
            let (body, region, stiffness) =
                if let (Side::PatientSegment(..), Side::PatientSegment(..), Some(ra), Some(rb)) =
                    (ea.side, eb.side, ea.region, eb.region)
                {
                    let (body, region) = if ra.iso_force_limit_n() <= rb.iso_force_limit_n() {
                        (ia, ra)
                    } else {
                        (ib, rb)
                    };
                    let series =
                        1.0 / (1.0 / ra.iso_stiffness_n_per_m() + 1.0 / rb.iso_stiffness_n_per_m());
                    (Some(body), Some(region), series)
                } else {
                    let body = [ia, ib]
                        .into_iter()
                        .find(|&s| {
                            matches!(
                                entries[s].side,
                                Side::PatientSegment(..) | Side::PatientTrunk
                            )
                        })
                        .or_else(|| [ia, ib].into_iter().find(|&s| entries[s].region.is_some()));
                    let region = body.and_then(|s| entries[s].region);
                    let stiffness = match region {
                        Some(r) => r.iso_stiffness_n_per_m(),
                        None => 1.0 / (1.0 / ea.stiffness_n_per_m + 1.0 / eb.stiffness_n_per_m),
                    };
                    (body, region, stiffness)
                };
            pairs.push(ContactPair {
                a: ia,
                b: ib,
                law: PairLaw {
                    stiffness_n_per_m: stiffness,
                    damping_s_per_m: d,
                    friction: mu,
                    mass_kg: ea.mass_kg.min(eb.mass_kg),
                },
            });
            infos.push(PairInfo {
                name: format!("{}--{}", ea.shape.name, eb.shape.name),
                region,
                body_shape: body,
            });
        }
    }
    Ok(Some(ContactSetup {
        model: ContactModel {
            shapes: entries.into_iter().map(|e| e.shape).collect(),
            pairs,
            friction_speed_m_s: v_s,
        },
        pairs: infos,
    }))
}
