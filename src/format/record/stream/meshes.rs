//! Meshes read into triangles, logged once per file (and colour) at `world/meshes/<file>`
//! as a static `Mesh3D`, and placed by `InstancePoses3D`: one instance per shape that draws
//! the file, its world pose in every row where one of those shapes' bodies moves (static
//! otherwise). Links sharing a file (a robot's two identical wrists) share its vertices.

use super::{f32x3, f32x4, strict};
use crate::format::record::scene::{Body, MeshData, Pose, Scene, ShapeKind};
use rerun::components::{RotationQuat, Translation3D};
use rerun::{Color, EntityPath, InstancePoses3D, Mesh3D, RecordingStream};
use std::path::PathBuf;
use std::sync::Arc;

/// Where one instance of a mesh is: on a moving body (by its index among the moving
/// bodies) or on a still one (at its static pose), and where in that body.
#[derive(Debug, Clone)]
pub(super) struct Instance {
    moving: Option<usize>,
    body: Pose,
    shape: Pose,
    scale: [f32; 3],
}

impl Instance {
    /// The instance's pose in the scene for this row's poses of the moving bodies.
    fn pose(&self, moving: &[Pose]) -> Pose {
        match self.moving {
            Some(k) => moving[k].then(&self.shape),
            None => self.body.then(&self.shape),
        }
    }
}

/// One logged mesh and its instances.
#[derive(Debug, Clone)]
pub(super) struct MeshGroup {
    pub(super) entity: EntityPath,
    file: PathBuf,
    mesh: Arc<MeshData>,
    rgba: [u8; 4],
    vertex_colors: bool,
    pub(super) instances: Vec<Instance>,
}

impl MeshGroup {
    /// Whether an instance sits on a moving body (its poses are then rows).
    pub(super) fn moves(&self) -> bool {
        self.instances.iter().any(|i| i.moving.is_some())
    }

    /// Appends this row's instance poses to `translations` and `rotations`.
    pub(super) fn push_row(
        &self,
        moving: &[Pose],
        translations: &mut Vec<f32>,
        rotations: &mut Vec<f32>,
    ) {
        for i in &self.instances {
            let p = i.pose(moving);
            translations.extend(f32x3(p.translation_m));
            rotations.extend(f32x4(p.rotation_xyzw));
        }
    }

    /// Logs the mesh, its instances' scales and, if none moves, their poses, all static.
    pub(super) fn log_static(&self, rec: &RecordingStream) -> rerun::RecordingStreamResult<()> {
        let m = &self.mesh;
        let mut mesh = Mesh3D::new(m.positions.iter().copied())
            .with_vertex_normals(m.normals.iter().copied())
            .with_triangle_indices(m.triangles.iter().copied());
        mesh = match (&m.colors, self.vertex_colors) {
            (Some(c), true) => mesh.with_vertex_colors(
                c.iter()
                    .map(|&[r, g, b, a]| Color::from_unmultiplied_rgba(r, g, b, a)),
            ),
            _ => {
                let [r, g, b, a] = self.rgba;
                mesh.with_albedo_factor(Color::from_unmultiplied_rgba(r, g, b, a).0)
            }
        };
        rec.log_static(self.entity.clone(), &mesh)?;
        let mut poses = InstancePoses3D::new().with_scales(self.instances.iter().map(|i| i.scale));
        if !self.moves() {
            let placed: Vec<Pose> = self.instances.iter().map(|i| i.pose(&[])).collect();
            poses = poses
                .with_translations(
                    placed
                        .iter()
                        .map(|p| Translation3D::from(f32x3(p.translation_m))),
                )
                .with_quaternions(placed.iter().map(|p| {
                    RotationQuat::from(rerun::Quaternion::from_xyzw(f32x4(p.rotation_xyzw)))
                }));
        }
        rec.log_static(self.entity.clone(), &poses)
    }
}

/// The mesh groups of a scene: its `TriMesh` shapes grouped by file, colour and colouring,
/// each at `<root>/meshes/<file stem>` (a number appended where two stems agree).
pub(super) fn mesh_groups(scene: &Scene) -> Result<Vec<MeshGroup>, String> {
    let mut groups: Vec<MeshGroup> = Vec::new();
    let mut moving_index = 0;
    for body in &scene.bodies {
        let this = body.moving.then_some(moving_index);
        if body.moving {
            moving_index += 1;
        }
        for shape in &body.shapes {
            let ShapeKind::TriMesh {
                file,
                mesh,
                scale,
                vertex_colors,
            } = &shape.kind
            else {
                continue;
            };
            let instance = Instance {
                moving: this,
                body: body.pose,
                shape: shape.pose,
                scale: f32x3(*scale),
            };
            match groups.iter_mut().find(|g| {
                g.file == *file && g.rgba == shape.rgba && g.vertex_colors == *vertex_colors
            }) {
                Some(g) => g.instances.push(instance),
                None => {
                    let stem = file
                        .file_stem()
                        .map_or("mesh".into(), |s| s.to_string_lossy().into_owned());
                    let taken = groups
                        .iter()
                        .filter(|g| g.file.file_stem() == file.file_stem())
                        .count();
                    let name = if taken == 0 {
                        stem
                    } else {
                        format!("{stem}_{taken}")
                    };
                    let root = if scene.root.is_empty() {
                        "world"
                    } else {
                        scene.root.as_str()
                    };
                    let path = crate::format::record::entity_path_of(&[root, "meshes", &name]);
                    groups.push(MeshGroup {
                        entity: strict(&path)?,
                        file: file.clone(),
                        mesh: mesh.clone(),
                        rgba: shape.rgba,
                        vertex_colors: *vertex_colors,
                        instances: vec![instance],
                    });
                }
            }
        }
    }
    Ok(groups)
}

/// The corners of every shape of the scene, each in its body's frame, with where the body
/// is (a moving body's index, or a still body's pose): what the first row's bounding box,
/// and so the camera, is fitted to.
#[derive(Debug, Clone, Default)]
pub(super) struct ScenePoints {
    bodies: Vec<(Option<usize>, Pose, Vec<[f64; 3]>)>,
}

impl ScenePoints {
    /// The shape corners of `scene`'s bodies.
    pub(super) fn new(scene: &Scene) -> Self {
        let mut moving_index = 0;
        let bodies = scene
            .bodies
            .iter()
            .map(|b: &Body| {
                let this = b.moving.then_some(moving_index);
                if b.moving {
                    moving_index += 1;
                }
                let corners = b
                    .shapes
                    .iter()
                    .flat_map(|s| {
                        let pose = s.pose;
                        s.kind.corners().into_iter().map(move |c| pose.apply(c))
                    })
                    .collect();
                (this, b.pose, corners)
            })
            .collect();
        ScenePoints { bodies }
    }

    /// Every corner in the scene's frame for these poses of the moving bodies (a body whose
    /// pose is missing, as before the first row, is left out).
    pub(super) fn placed(&self, moving: &[Pose]) -> Vec<[f64; 3]> {
        self.bodies
            .iter()
            .filter_map(|(k, still, corners)| {
                let pose = match k {
                    Some(k) => *moving.get(*k)?,
                    None => *still,
                };
                Some(corners.iter().map(move |&c| pose.apply(c)))
            })
            .flatten()
            .collect()
    }
}
