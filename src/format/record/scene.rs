//! What a recording shows besides its time series: rigid bodies with static geometry (a
//! [`Scene`]) and the viewer layout (a [`Layout`]). Plain data, no rerun types, so callers
//! describe a robot without knowing the recorder.

use std::path::PathBuf;

/// A rigid pose: translation in m and a unit quaternion (x, y, z, w).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Translation, m.
    pub translation_m: [f64; 3],
    /// Rotation as a unit quaternion, (x, y, z, w).
    pub rotation_xyzw: [f64; 4],
}

impl Pose {
    /// No translation, no rotation.
    pub const IDENTITY: Pose = Pose {
        translation_m: [0.0; 3],
        rotation_xyzw: [0.0, 0.0, 0.0, 1.0],
    };

    /// The point `p` of this pose's frame in the parent frame.
    pub fn apply(&self, p: [f64; 3]) -> [f64; 3] {
        let r = self.rotate(p);
        [0, 1, 2].map(|k| r[k] + self.translation_m[k])
    }

    /// The vector `v` of this pose's frame rotated into the parent frame.
    pub fn rotate(&self, v: [f64; 3]) -> [f64; 3] {
        let [x, y, z, w] = self.rotation_xyzw;
        // v + 2w(q × v) + 2q × (q × v), for the unit quaternion q = (x, y, z; w).
        let cross = |a: [f64; 3], b: [f64; 3]| {
            [
                a[1] * b[2] - a[2] * b[1],
                a[2] * b[0] - a[0] * b[2],
                a[0] * b[1] - a[1] * b[0],
            ]
        };
        let q = [x, y, z];
        let t = cross(q, v).map(|c| 2.0 * c);
        let u = cross(q, t);
        [0, 1, 2].map(|k| v[k] + w * t[k] + u[k])
    }

    /// The pose of `child` (given in this pose's frame) in the parent frame.
    pub fn then(&self, child: &Pose) -> Pose {
        let [x1, y1, z1, w1] = self.rotation_xyzw;
        let [x2, y2, z2, w2] = child.rotation_xyzw;
        Pose {
            translation_m: self.apply(child.translation_m),
            rotation_xyzw: [
                w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
                w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            ],
        }
    }
}

impl ShapeKind {
    /// The corners of the smallest box around the shape in its own frame (meshes scaled);
    /// the frame's origin alone for a mesh the viewer reads itself (glTF, GLB).
    pub fn corners(&self) -> Vec<[f64; 3]> {
        let half = match self {
            ShapeKind::Box { half_size_m } => *half_size_m,
            ShapeKind::Cylinder { radius_m, length_m } => [*radius_m, *radius_m, length_m / 2.0],
            ShapeKind::Capsule { radius_m, length_m } => {
                [*radius_m, *radius_m, length_m / 2.0 + radius_m]
            }
            ShapeKind::Sphere { radius_m } => [*radius_m; 3],
            ShapeKind::TriMesh { mesh, scale, .. } => {
                let Some((lo, hi)) = mesh.bounds() else {
                    return vec![[0.0; 3]];
                };
                return (0..8)
                    .map(|c| {
                        [0, 1, 2].map(|k| {
                            let v = if c >> k & 1 == 0 { lo[k] } else { hi[k] };
                            f64::from(v) * scale[k]
                        })
                    })
                    .collect();
            }
            ShapeKind::Mesh { .. } => return vec![[0.0; 3]],
        };
        (0..8)
            .map(|c| [0, 1, 2].map(|k| if c >> k & 1 == 0 { -half[k] } else { half[k] }))
            .collect()
    }
}

/// Where a 3-D view's camera starts: its position, the point it looks at and its up
/// direction, in the scene's frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Eye {
    /// Camera position, m.
    pub position_m: [f64; 3],
    /// The point looked at, m.
    pub target_m: [f64; 3],
    /// Up direction.
    pub up: [f64; 3],
}

/// Azimuth of the camera about the scene's centre, from +x (in front of a URDF arm, which
/// faces +x) towards its right side (−y): 42°.
const EYE_AZIMUTH_RAD: f64 = -42.0 * std::f64::consts::PI / 180.0;

/// Elevation of the camera above the scene's centre: low for a scene that stands up (a
/// vertical arm, seen from the front and a little above, so its links do not hide one
/// another), steep for a flat one (a planar arm moving in the horizontal plane, which seen
/// from low down is a line, its links foreshortened). In between, by how tall the scene's
/// box is for its width: [`EYE_ELEVATION_LOW_RAD`] from a height of half the width up.
const EYE_ELEVATION_LOW_RAD: f64 = 28.0 * std::f64::consts::PI / 180.0;
const EYE_ELEVATION_FLAT_RAD: f64 = 60.0 * std::f64::consts::PI / 180.0;

/// Half the vertical field of view of the viewer's default camera (rerun's eye: 55°).
const HALF_FOV_RAD: f64 = 27.5 * std::f64::consts::PI / 180.0;

/// The camera that frames `points` (e.g. every shape corner at the first pose): looking at
/// the centre of their bounding box from the front right (42° from +x towards −y) and above
/// (steeper the flatter the box), far enough for the sphere around the box to fit the
/// view's height with a tenth to spare, z up. `None` without points.
pub fn framing_eye(points: &[[f64; 3]]) -> Option<Eye> {
    let finite: Vec<&[f64; 3]> = points
        .iter()
        .filter(|p| p.iter().all(|x| x.is_finite()))
        .collect();
    let first = **finite.first()?;
    let (lo, hi) = finite.iter().fold((first, first), |(lo, hi), p| {
        (
            [0, 1, 2].map(|k| lo[k].min(p[k])),
            [0, 1, 2].map(|k| hi[k].max(p[k])),
        )
    });
    let centre = [0, 1, 2].map(|k| 0.5 * (lo[k] + hi[k]));
    let size = [0, 1, 2].map(|k| hi[k] - lo[k]);
    let radius = (0.5 * size.iter().map(|d| d * d).sum::<f64>().sqrt()).max(0.05);
    let width = size[0].max(size[1]);
    let tallness = if width > 0.0 {
        (2.0 * size[2] / width).min(1.0)
    } else {
        1.0
    };
    let elevation =
        EYE_ELEVATION_FLAT_RAD + (EYE_ELEVATION_LOW_RAD - EYE_ELEVATION_FLAT_RAD) * tallness;
    let direction = [
        elevation.cos() * EYE_AZIMUTH_RAD.cos(),
        elevation.cos() * EYE_AZIMUTH_RAD.sin(),
        elevation.sin(),
    ];
    let distance = 1.1 * radius / HALF_FOV_RAD.sin();
    Some(Eye {
        position_m: [0, 1, 2].map(|k| centre[k] + direction[k] * distance),
        target_m: centre,
        up: [0.0, 0.0, 1.0],
    })
}

/// A shape, centred on its frame unless said otherwise.
#[derive(Debug, Clone, PartialEq)]
pub enum ShapeKind {
    /// A box with these half side lengths, m.
    Box {
        /// Half sizes along x, y, z, m.
        half_size_m: [f64; 3],
    },
    /// A cylinder along z.
    Cylinder {
        /// Radius, m.
        radius_m: f64,
        /// Length, m.
        length_m: f64,
    },
    /// A capsule along z, centred: a cylinder of `length_m` between two hemispheres.
    Capsule {
        /// Radius, m.
        radius_m: f64,
        /// Length between the cap centres, m.
        length_m: f64,
    },
    /// A sphere.
    Sphere {
        /// Radius, m.
        radius_m: f64,
    },
    /// A mesh read into triangles (rerun's `Mesh3D`), logged once per file and colour at
    /// `world/meshes/<file>` with one instance pose per shape drawing it.
    TriMesh {
        /// The file (what shapes sharing one logged mesh have in common).
        file: PathBuf,
        /// Its triangles.
        mesh: std::sync::Arc<MeshData>,
        /// Scale per axis (the URDF `<mesh scale>`).
        scale: [f64; 3],
        /// Whether the file's vertex colours are drawn (else the shape's colour).
        vertex_colors: bool,
    },
    /// A mesh file, logged as its bytes (rerun's `Asset3D`; glTF and GLB).
    Mesh {
        /// The file.
        path: PathBuf,
        /// Its media type (`model/stl`, `model/obj`, …).
        media_type: &'static str,
        /// Scale per axis.
        scale: [f64; 3],
    },
}

/// The triangles of a mesh file, read once and shared (behind an `Arc`) by every shape
/// that draws that file: the recording logs each file once and instances it.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MeshData {
    /// Vertex positions in the file's frame, m (z up).
    pub positions: Vec<[f32; 3]>,
    /// Unit vertex normals, one per position.
    pub normals: Vec<[f32; 3]>,
    /// Triangles, as indices into `positions`.
    pub triangles: Vec<[u32; 3]>,
    /// Vertex colours from the file, one per position, if it has any.
    pub colors: Option<Vec<[u8; 4]>>,
}

impl MeshData {
    /// The smallest axis-aligned box holding every vertex, (min, max); `None` if empty.
    pub fn bounds(&self) -> Option<([f32; 3], [f32; 3])> {
        let first = *self.positions.first()?;
        Some(self.positions.iter().fold((first, first), |(lo, hi), p| {
            (
                [lo[0].min(p[0]), lo[1].min(p[1]), lo[2].min(p[2])],
                [hi[0].max(p[0]), hi[1].max(p[1]), hi[2].max(p[2])],
            )
        }))
    }
}

/// A shape attached to a body.
#[derive(Debug, Clone, PartialEq)]
pub struct Shape {
    /// Entity path below the body's, e.g. `visual/0`.
    pub name: String,
    /// Pose of the shape's frame in the body frame.
    pub pose: Pose,
    /// The shape.
    pub kind: ShapeKind,
    /// Colour, 8-bit RGBA (not premultiplied).
    pub rgba: [u8; 4],
}

/// A rigid body of the scene: an entity with a pose and static shapes below it.
#[derive(Debug, Clone, PartialEq)]
pub struct Body {
    /// Entity path of the body, e.g. `world/robot/forearm`.
    pub entity_path: String,
    /// Whether the body's pose is logged at every row (else `pose` is logged once, static).
    pub moving: bool,
    /// The static pose of a body that does not move (unused for moving ones).
    pub pose: Pose,
    /// Its shapes.
    pub shapes: Vec<Shape>,
}

/// An arrow drawn anew at every row (e.g. a force at its point of application): its entity
/// and look are fixed, its origin and vector come with each row.
#[derive(Debug, Clone, PartialEq)]
pub struct ArrowSpec {
    /// Entity path, e.g. `world/cuffs/forearm`.
    pub entity_path: String,
    /// Colour, 8-bit RGBA (not premultiplied).
    pub rgba: [u8; 4],
    /// Shaft radius, m.
    pub radius_m: f64,
}

/// One row's arrow: where it starts and what it points to, both in the scene's frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Arrow {
    /// Origin, m.
    pub origin_m: [f64; 3],
    /// The vector from the origin to the tip, m.
    pub vector_m: [f64; 3],
}

/// Everything three-dimensional a recording shows.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Scene {
    /// The space the bodies live in (e.g. `world`); logged as right-handed, z up (URDF's
    /// convention). Empty for a recording without 3-D content.
    pub root: String,
    /// The bodies.
    pub bodies: Vec<Body>,
    /// Arrows; each row gives one [`Arrow`] per spec, in this order.
    pub arrows: Vec<ArrowSpec>,
}

impl Scene {
    /// The bodies whose pose is logged at every row, in order.
    pub fn moving(&self) -> impl Iterator<Item = &Body> + '_ {
        self.bodies.iter().filter(|b| b.moving)
    }
}

/// The kinds of viewer panel svasim lays out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ViewKind {
    /// A 3-D view.
    Spatial3D,
    /// Plots over time.
    TimeSeries,
    /// A table of text log entries.
    TextLog,
}

/// One panel of the layout.
#[derive(Debug, Clone, PartialEq)]
pub struct View {
    /// Kind of panel.
    pub kind: ViewKind,
    /// Its title.
    pub name: String,
    /// Its space origin (an entity path; `/` for plots).
    pub origin: String,
    /// Entity paths it shows, each with everything below it. A path nothing was logged at
    /// leaves the panel empty, which the viewer shows as such (no error).
    pub contents: Vec<String>,
}

/// A viewer layout: containers of panels.
#[derive(Debug, Clone, PartialEq)]
pub enum Layout {
    /// Side by side, with relative widths.
    Horizontal(Vec<(Layout, f32)>),
    /// Stacked, with relative heights.
    Vertical(Vec<(Layout, f32)>),
    /// Tabs, the first one shown.
    Tabs(Vec<Layout>),
    /// One panel.
    View(View),
}
