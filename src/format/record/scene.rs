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
    /// A mesh file, logged as its bytes (rerun's `Asset3D`).
    Mesh {
        /// The file.
        path: PathBuf,
        /// Its media type (`model/stl`, `model/obj`, …).
        media_type: &'static str,
        /// Scale per axis.
        scale: [f64; 3],
    },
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
