//! The 3-D scene of the recording: the robot's links with their visuals, the patient's
//! segments, and their poses.

use super::columns::link_entity_path;
use super::{PATIENT_RGBA, WORLD};
use crate::format::record::{self, Body, MeshData, Pose, Scene, Shape, ShapeKind};
use crate::model::mesh::TriMesh;
use crate::model::{ArmModel, DrawnShape, DrawnVisual, Geometry};
use nalgebra::Isometry3;
use std::sync::Arc;

pub(super) fn pose(iso: &Isometry3<f64>) -> Pose {
    let t = iso.translation.vector;
    let q = iso.rotation.quaternion().coords;
    Pose {
        translation_m: [t.x, t.y, t.z],
        rotation_xyzw: [q.x, q.y, q.z, q.w],
    }
}

/// Colour of a visual the URDF gives none: a neutral light grey-blue.
pub(super) const DEFAULT_RGBA: [u8; 4] = [160, 170, 185, 255];
/// Colour of an equivalent-inertia box standing in for a missing mesh: translucent orange,
/// so it is not mistaken for the real part.
pub(super) const STAND_IN_RGBA: [u8; 4] = [235, 140, 40, 150];

pub(super) fn rgba8(c: [f64; 4]) -> [u8; 4] {
    c.map(|x| (x.clamp(0.0, 1.0) * 255.0).round() as u8)
}

/// The 3-D scene of `model`: one body per link at `world/robot/<link>`, with its visuals
/// (resolved by [`ArmModel::resolve_visuals`]) as `visual/<k>` (or `inertia_box` for a
/// stand-in). Links that move get a pose per logged row; the others one static pose, their
/// world pose at q = 0.
pub fn scene(model: &ArmModel, drawn: &[Vec<DrawnVisual>]) -> Scene {
    let moving = model.moving_links();
    // World poses at q = 0, for the links that never move.
    let mut at_zero = vec![Isometry3::identity(); model.links.len()];
    for j in &model.joints {
        at_zero[j.child.0] = at_zero[j.parent.0] * j.origin;
    }
    let mut converted = Vec::new();
    let bodies = model
        .links
        .iter()
        .enumerate()
        .map(|(l, link)| {
            let mut k = 0;
            let shapes = drawn[l]
                .iter()
                .filter_map(|v| {
                    let name = if v.stand_in {
                        "inertia_box".to_string()
                    } else {
                        k += 1;
                        format!("visual/{}", k - 1)
                    };
                    let kind = match &v.shape {
                        DrawnShape::Mesh {
                            path,
                            scale,
                            triangles: Some(mesh),
                            ..
                        } => ShapeKind::TriMesh {
                            file: path.clone(),
                            mesh: mesh_data(mesh, &mut converted),
                            scale: [scale.x, scale.y, scale.z],
                            vertex_colors: v.rgba.is_none() && mesh.colors.is_some(),
                        },
                        DrawnShape::Mesh {
                            path,
                            format,
                            scale,
                            triangles: None,
                        } => ShapeKind::Mesh {
                            path: path.clone(),
                            media_type: format.media_type(),
                            scale: [scale.x, scale.y, scale.z],
                        },
                        DrawnShape::Primitive(g) => primitive(g)?,
                    };
                    let rgba = match (v.stand_in, v.rgba, &kind) {
                        (true, _, _) => STAND_IN_RGBA,
                        (false, Some(c), _) => rgba8(c),
                        (
                            false,
                            None,
                            ShapeKind::TriMesh {
                                vertex_colors: true,
                                ..
                            },
                        ) => [255; 4],
                        (false, None, _) => DEFAULT_RGBA,
                    };
                    Some(Shape {
                        name,
                        pose: pose(&v.origin),
                        kind,
                        rgba,
                    })
                })
                .collect();
            Body {
                entity_path: link_entity_path(&link.name),
                moving: moving[l],
                pose: pose(&at_zero[l]),
                shapes,
            }
        })
        .collect();
    Scene {
        root: WORLD.into(),
        bodies,
        arrows: Vec::new(),
    }
}

/// The recorder's form of a mesh's triangles, converted once per file (`converted` holds
/// those done so far, by the model's shared mesh).
pub(super) fn mesh_data(
    mesh: &Arc<TriMesh>,
    converted: &mut Vec<(Arc<TriMesh>, Arc<MeshData>)>,
) -> Arc<MeshData> {
    if let Some((_, done)) = converted.iter().find(|(m, _)| Arc::ptr_eq(m, mesh)) {
        return done.clone();
    }
    let data = Arc::new(MeshData {
        positions: mesh.positions.clone(),
        normals: mesh.normals.clone(),
        triangles: mesh.triangles.clone(),
        colors: mesh
            .colors
            .as_ref()
            .map(|c| c.iter().map(|&x| rgba8(x.map(f64::from))).collect()),
    });
    converted.push((mesh.clone(), data.clone()));
    data
}

/// The recorder's form of a primitive; `None` for a mesh URI, which
/// [`ArmModel::resolve_visuals`] never leaves in a `DrawnShape::Primitive`.
pub(super) fn primitive(g: &Geometry) -> Option<ShapeKind> {
    Some(match *g {
        Geometry::Box { size_m } => ShapeKind::Box {
            half_size_m: [size_m.x / 2.0, size_m.y / 2.0, size_m.z / 2.0],
        },
        Geometry::Cylinder { radius_m, length_m } => ShapeKind::Cylinder { radius_m, length_m },
        Geometry::Capsule { radius_m, length_m } => ShapeKind::Capsule { radius_m, length_m },
        Geometry::Sphere { radius_m } => ShapeKind::Sphere { radius_m },
        Geometry::Mesh { .. } => return None,
    })
}

/// The entity path of a patient segment's body: `world/patient/<link>` (the generated arm's
/// segment links are `upper_arm`, `forearm` and `hand`).
pub fn patient_entity_path(link: &str) -> String {
    record::entity_path_of(&["world", "patient", link])
}

/// The entity path of a cuff's force arrow: `world/cuffs/<cuff>`.
pub fn cuff_arrow_entity_path(cuff: &str) -> String {
    record::entity_path_of(&["world", "cuffs", cuff])
}

/// The patient's segments as bodies, each drawn as a capsule from its proximal joint centre
/// to its distal one (the hand's: to the 3rd metacarpale) with the radius of the solid
/// cylinder of the segment's mass and longitudinal inertia, r = √(2·I_long/m); and the
/// link index of each (their poses come with every frame, in this order).
pub fn patient_bodies(model: &crate::patient::PatientModel) -> (Vec<Body>, Vec<usize>) {
    use crate::patient::anthropometry::Segment;
    use crate::patient::ArmLayout;
    use nalgebra::{UnitQuaternion, Vector3};
    let mut bodies = Vec::new();
    let mut links = Vec::new();
    for seg in Segment::ALL {
        let p = &model.segments[seg as usize];
        let link = model.segment_link(seg).0;
        // Along the segment in its link frame, and the rotation taking the capsule's +z
        // onto that direction.
        let (along, rotation) = match model.layout {
            ArmLayout::Planar => (
                Vector3::x(),
                UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f64::consts::FRAC_PI_2),
            ),
            ArmLayout::Spatial => (
                -Vector3::z(),
                UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
            ),
        };
        let centre = along * (p.length_m / 2.0);
        let q = rotation.quaternion().coords;
        let radius_m = (2.0 * p.inertia_kgm2[2] / p.mass_kg).sqrt();
        bodies.push(Body {
            entity_path: patient_entity_path(&model.arm.links[link].name),
            moving: true,
            pose: Pose::IDENTITY,
            shapes: vec![Shape {
                name: "segment".into(),
                pose: Pose {
                    translation_m: [centre.x, centre.y, centre.z],
                    rotation_xyzw: [q.x, q.y, q.z, q.w],
                },
                kind: ShapeKind::Capsule {
                    radius_m,
                    length_m: p.length_m,
                },
                rgba: PATIENT_RGBA,
            }],
        });
        links.push(link);
    }
    (bodies, links)
}
