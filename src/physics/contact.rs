//! Body contact: a collision world of shapes posed from either engine's kinematics, and a
//! compliant Hunt–Crossley contact force between any pair of them.
//!
//! **Geometry.** Every shape is a parry3d-f64 shape (rapier's geometry crate) fixed to a link
//! of an arm (the robot's URDF `<collision>` shapes, the patient's body capsules) or to
//! the world (the scenario's environment). A mesh (a URDF `<collision><mesh>`, an
//! environment `mesh`) is taken as the convex hull of its scaled vertices (parry's
//! quickhull): the narrow phase below takes convex shapes only, and a link's collision
//! mesh in a ROS package is usually convex already or drawn to be hulled. A concave object
//! is declared as several convex ones. Each substep the shapes are posed from the link
//! poses the engine reports and every candidate pair that their world-aligned bounding boxes do not
//! separate is handed to parry's contact query, which returns the penetration depth δ, the
//! normal n (from the pair's first shape to its second) and a point on each surface. A
//! rehabilitation scene has a few dozen shapes, so the pairs are listed once when the model
//! is built and culled by bounding boxes — cheaper than maintaining a broad phase, and the
//! same narrow phase rapier's own pipeline uses.
//!
//! **Force** (Hunt & Crossley 1975, "Coefficient of restitution interpreted as damping in
//! vibroimpact", *J. Appl. Mech.* 42(2):440–445, with the linear spring of the ISO/TS 15066
//! Annex A body model): on the pair's second shape, at the midpoint c of the two surface
//! points,
//!
//! `F_n = max(0, k·δ·(1 + d·δ̇))·n`, δ̇ = −(v₂(c) − v₁(c))·n the approach speed,
//!
//! and −F on the first. The damping vanishes with δ, so the force is continuous at first
//! touch and never pulls; `d = 0` is a perfectly elastic contact, and for small d·v the
//! coefficient of restitution is e ≈ 1 − (2/3)·d·v at impact speed v (Hunt & Crossley's
//! eq. 17 read backwards). Friction is Coulomb's, regularised: the tangential force opposes
//! the sliding velocity v_t with magnitude min(μ·F_n, c_t·|v_t|), c_t = min(μ·F_n/v_s,
//! m/h), where v_s is the regularisation speed and m/h caps the tangential viscosity so that
//! the explicit force cannot reverse a sliding mass m within one substep h (stable for
//! c_t·h/m < 2).
//!
//! **Integration.** The contact force is explicit, like the cuffs: evaluated once per
//! substep from the poses and joint speeds at its start. Stable while ω·h < 2 with
//! ω = √(k/m_eff); at the ISO/TS 15066 stiffnesses (10–150 N/mm) on a segment or link of 0.5
//! to 5 kg that is ω·h ≤ 0.55 at h = 1 ms. The force's slope jumps at first touch, so the
//! extrapolating stepper's order drops locally at each contact onset; its error estimate
//! shows it.
//!
//! **Point velocities** come from the joint speeds through the kinematic Jacobian of the
//! link's chain (each moving ancestor joint i contributes q̇ᵢ·aᵢ × (c − oᵢ), or q̇ᵢ·aᵢ for a
//! prismatic joint, with aᵢ and oᵢ its axis and origin in the world), so contact needs no
//! more from an engine than link poses and joint speeds.

use super::rapier::pose;
use super::{ArmId, LinkWrench, Physics};
use crate::model::mesh::TriMesh;
use crate::model::{ArmModel, Geometry, JointKind};
use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use rapier3d_f64::parry::query;
use rapier3d_f64::parry::shape::SharedShape;
use std::path::PathBuf;
use std::sync::Arc;

/// What a contact shape is fixed to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Owner {
    /// A link (`LinkId` index) of an arm: [`ArmId::ROBOT`], or the patient (the second arm
    /// added to the [`Physics`]).
    Link {
        /// The arm.
        arm: ArmId,
        /// The link.
        link: usize,
    },
    /// The world (fixed).
    World,
}

/// The convex hull of a mesh file's vertices, scaled, in the shape's frame.
#[derive(Clone)]
pub struct MeshHull {
    /// The mesh file.
    pub file: PathBuf,
    /// The scale applied to its vertices per axis (the URDF `<mesh scale>`, or the
    /// environment object's `scale`).
    pub scale: [f64; 3],
    /// The file's triangles, unscaled (for drawing the object as the user gave it).
    pub mesh: Arc<TriMesh>,
    /// Vertices of the hull.
    pub hull_vertices: usize,
    /// Largest distance of a hull vertex from the frame origin, m (the culling box's
    /// half-extent).
    pub bound_radius_m: f64,
    shape: SharedShape,
}

impl std::fmt::Debug for MeshHull {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MeshHull")
            .field("file", &self.file)
            .field("scale", &self.scale)
            .field("hull_vertices", &self.hull_vertices)
            .finish()
    }
}

impl PartialEq for MeshHull {
    fn eq(&self, other: &Self) -> bool {
        self.file == other.file && self.scale == other.scale
    }
}

impl MeshHull {
    /// The hull of `mesh` (read from `file`) scaled by `scale`; a one-line reason if the
    /// scaled vertices span no volume (a flat or empty mesh), or if a vertex is not finite.
    pub fn new(file: PathBuf, scale: [f64; 3], mesh: Arc<TriMesh>) -> Result<Self, String> {
        let points: Vec<rapier3d_f64::glamx::DVec3> = mesh
            .positions
            .iter()
            .map(|p| {
                rapier3d_f64::glamx::DVec3::new(
                    f64::from(p[0]) * scale[0],
                    f64::from(p[1]) * scale[1],
                    f64::from(p[2]) * scale[2],
                )
            })
            .collect();
        if points.iter().any(|p| !p.is_finite()) {
            return Err("has a vertex that is not a finite number".into());
        }
        let flat = || {
            format!(
                "spans no volume (its {} vertices, scaled, lie in a plane or a line): a                  contact shape needs a solid",
                points.len()
            )
        };
        if points.len() < 4 {
            return Err(flat());
        }
        // Quickhull on a flat point set can still return a sliver; a hull whose volume is
        // below 1e-12 of its bounding box's is flat for contact.
        let shape = SharedShape::convex_hull(&points).ok_or_else(flat)?;
        let hull = shape.as_convex_polyhedron().ok_or_else(flat)?;
        let mp = shape.mass_properties(1.0);
        let (lo, hi) = points.iter().fold((points[0], points[0]), |(lo, hi), p| {
            (lo.min(*p), hi.max(*p))
        });
        let extent = hi - lo;
        let box_volume = extent.x * extent.y * extent.z;
        let volume = mp.mass();
        if volume.is_nan() || volume <= 1e-12 * box_volume || box_volume <= 0.0 {
            return Err(flat());
        }
        let bound_radius_m = hull.points().iter().map(|p| p.length()).fold(0.0, f64::max);
        Ok(MeshHull {
            file,
            scale,
            mesh,
            hull_vertices: hull.points().len(),
            bound_radius_m,
            shape,
        })
    }
}

/// A contact shape, centred on its frame (cylinders and capsules along its z).
#[derive(Debug, Clone, PartialEq)]
pub enum ShapeKind {
    /// Full side lengths, m.
    Box([f64; 3]),
    /// Radius, m.
    Sphere(f64),
    /// Radius and length of the cylindrical part, m.
    Capsule(f64, f64),
    /// Radius and length, m.
    Cylinder(f64, f64),
    /// A mesh, as its convex hull.
    Hull(Arc<MeshHull>),
}

impl ShapeKind {
    /// The shape of a URDF primitive; `None` for a mesh (see [`MeshHull`]).
    pub fn from_geometry(g: &Geometry) -> Option<Self> {
        Some(match g {
            Geometry::Box { size_m } => ShapeKind::Box([size_m.x, size_m.y, size_m.z]),
            Geometry::Sphere { radius_m } => ShapeKind::Sphere(*radius_m),
            Geometry::Capsule { radius_m, length_m } => ShapeKind::Capsule(*radius_m, *length_m),
            Geometry::Cylinder { radius_m, length_m } => ShapeKind::Cylinder(*radius_m, *length_m),
            Geometry::Mesh { .. } => return None,
        })
    }

    /// Radius of curvature of the surface for the contact patch, m (infinite for a box's
    /// faces, and a hull's; their edges are treated as their faces).
    pub fn curvature_radius_m(&self) -> f64 {
        match *self {
            ShapeKind::Box(_) | ShapeKind::Hull(_) => f64::INFINITY,
            ShapeKind::Sphere(r) | ShapeKind::Capsule(r, _) | ShapeKind::Cylinder(r, _) => r,
        }
    }

    /// Half-extents of the world-axis-aligned box that holds the shape posed at `pose`
    /// (about its frame origin), m: a capsule's or cylinder's is its axis segment's extent
    /// plus the radius (tight for a capsule, a little loose for a tilted cylinder).
    fn half_extents_m(&self, pose: &Isometry3<f64>) -> Vector3<f64> {
        let r = pose.rotation.to_rotation_matrix();
        let m = r.matrix();
        match *self {
            ShapeKind::Box([x, y, z]) => m.abs() * Vector3::new(0.5 * x, 0.5 * y, 0.5 * z),
            ShapeKind::Sphere(rad) => Vector3::repeat(rad),
            ShapeKind::Capsule(rad, l) | ShapeKind::Cylinder(rad, l) => {
                m.column(2).abs() * (0.5 * l) + Vector3::repeat(rad)
            }
            ShapeKind::Hull(ref h) => Vector3::repeat(h.bound_radius_m),
        }
    }

    /// The parry shape and the rotation that puts it in the frame (parry's cylinder lies
    /// along y, URDF's along z).
    fn parry(&self) -> (SharedShape, UnitQuaternion<f64>) {
        let id = UnitQuaternion::identity();
        match *self {
            ShapeKind::Box([x, y, z]) => (SharedShape::cuboid(0.5 * x, 0.5 * y, 0.5 * z), id),
            ShapeKind::Sphere(r) => (SharedShape::ball(r), id),
            ShapeKind::Capsule(r, l) => (SharedShape::capsule_z(0.5 * l, r), id),
            ShapeKind::Cylinder(r, l) => (
                SharedShape::cylinder(0.5 * l, r),
                UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2),
            ),
            ShapeKind::Hull(ref h) => (h.shape.clone(), id),
        }
    }
}

/// One moving joint on a shape's path to the root.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Ancestor {
    dof: usize,
    /// The joint's child link, whose frame holds the joint's axis and origin.
    child: usize,
    axis: Vector3<f64>,
    prismatic: bool,
}

/// A shape of the collision world (immutable).
#[derive(Clone)]
pub struct ContactShape {
    /// Name, for outputs (`robot.fore_link`, `patient.chest`, `env.table`).
    pub name: String,
    /// What it is fixed to.
    pub owner: Owner,
    /// Its frame in the owner's link frame (or in the world), m.
    pub local_pose: Isometry3<f64>,
    /// The shape.
    pub kind: ShapeKind,
    shape: SharedShape,
    /// Parry's axis convention in the shape's frame.
    parry_rot: UnitQuaternion<f64>,
    ancestors: Vec<Ancestor>,
}

impl std::fmt::Debug for ContactShape {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ContactShape")
            .field("name", &self.name)
            .field("owner", &self.owner)
            .field("kind", &self.kind)
            .finish()
    }
}

impl ContactShape {
    /// A shape fixed to `owner` at `local_pose`; `arm` is the owner's model (needed for a
    /// link owner: the joints its point velocities come from).
    pub fn new(
        name: impl Into<String>,
        owner: Owner,
        arm: Option<&ArmModel>,
        local_pose: Isometry3<f64>,
        kind: ShapeKind,
    ) -> Self {
        let (shape, rot) = kind.parry();
        let mut ancestors = Vec::new();
        if let (Owner::Link { link, .. }, Some(model)) = (owner, arm) {
            let dofs: Vec<usize> = model.moving_joints().map(|j| j.0).collect();
            let mut l = link;
            // Joints are in topological order: walk from the link to the root.
            while let Some(j) = model.joints.iter().position(|j| j.child.0 == l) {
                let joint = &model.joints[j];
                if let Some(dof) = dofs.iter().position(|&d| d == j) {
                    ancestors.push(Ancestor {
                        dof,
                        child: joint.child.0,
                        axis: joint.axis.into_inner(),
                        prismatic: joint.kind == JointKind::Prismatic,
                    });
                }
                l = joint.parent.0;
            }
        }
        ContactShape {
            name: name.into(),
            owner,
            parry_rot: rot,
            local_pose,
            kind,
            shape,
            ancestors,
        }
    }

    /// The shape's frame in the world now.
    pub fn world_pose(&self, phys: &Physics) -> Isometry3<f64> {
        match self.owner {
            Owner::Link { arm, link } => phys.arm_link_pose(arm, link) * self.local_pose,
            Owner::World => self.local_pose,
        }
    }

    /// Velocity of the point `p` (world, m) moving with the shape, m/s.
    pub fn point_velocity(&self, phys: &Physics, p: &Vector3<f64>) -> Vector3<f64> {
        let Owner::Link { arm, .. } = self.owner else {
            return Vector3::zeros();
        };
        self.ancestors.iter().fold(Vector3::zeros(), |v, a| {
            let frame = phys.arm_link_pose(arm, a.child);
            let axis = frame.rotation * a.axis;
            let qd = phys.arm_qd(arm, a.dof);
            if a.prismatic {
                v + axis * qd
            } else {
                v + axis.cross(&(p - frame.translation.vector)) * qd
            }
        })
    }
}

/// An overlap of two shapes: depth δ > 0 (m), the unit normal from the first to the
/// second, and the contact point (world, m).
type Overlap = (f64, Vector3<f64>, Vector3<f64>);

/// The contact of two shapes posed at `pa` and `pb` by parry's narrow phase (GJK/EPA for
/// two convex shapes): depth δ > 0, the unit normal from the first to the second, and the
/// midpoint of the two surface points; `None` when they do not overlap.
fn parry_contact(
    sa: &ContactShape,
    pa: &Isometry3<f64>,
    sb: &ContactShape,
    pb: &Isometry3<f64>,
) -> Option<Overlap> {
    let rot = |p: &Isometry3<f64>, r: &UnitQuaternion<f64>| {
        Isometry3::from_parts(p.translation, p.rotation * r)
    };
    let (qa, qb) = (rot(pa, &sa.parry_rot), rot(pb, &sb.parry_rot));
    let c = query::contact(&pose(&qa), &*sa.shape, &pose(&qb), &*sb.shape, 0.0).ok()??;
    let depth = -c.dist;
    let v = |d: rapier3d_f64::glamx::DVec3| Vector3::new(d.x, d.y, d.z);
    (depth > 0.0).then(|| (depth, v(c.normal1), 0.5 * (v(c.point1) + v(c.point2))))
}

/// The axis segment (end points, world) and radius of a sphere or capsule posed at `p`.
fn swept_sphere(kind: &ShapeKind, p: &Isometry3<f64>) -> Option<([Vector3<f64>; 2], f64)> {
    match *kind {
        ShapeKind::Sphere(r) => Some(([p.translation.vector; 2], r)),
        ShapeKind::Capsule(r, l) => {
            let half = p.rotation * Vector3::new(0.0, 0.0, 0.5 * l);
            let c = p.translation.vector;
            Some(([c - half, c + half], r))
        }
        _ => None,
    }
}

/// The contact of two spheres or capsules (every part of the patient's body, and most
/// robot links), from the closest points of their axis segments: δ = r₁ + r₂ − d. The
/// same result as parry's GJK/EPA (`tests`: to 1e-12 m) at a tenth of its cost, which made
/// contact detection on the flagship exoskeleton scenario 39 % of the step; `Some(None)`
/// when they do not overlap, `None` when the pair is not of this kind or the segments
/// cross (no normal there: parry decides).
fn swept_sphere_contact(
    ka: &ShapeKind,
    pa: &Isometry3<f64>,
    kb: &ShapeKind,
    pb: &Isometry3<f64>,
) -> Option<Option<Overlap>> {
    let (sa, ra) = swept_sphere(ka, pa)?;
    let (sb, rb) = swept_sphere(kb, pb)?;
    let (ca, cb) = closest_points_of_segments(sa, sb);
    let d_vec = cb - ca;
    let d = d_vec.norm();
    let depth = ra + rb - d;
    if depth <= 0.0 {
        return Some(None);
    }
    // Crossing axes: the direction of least penetration is not the closest points'.
    if d <= 1e-12 * (ra + rb) {
        return None;
    }
    let n = d_vec / d;
    let (on_a, on_b) = (ca + n * ra, cb - n * rb);
    Some(Some((depth, n, 0.5 * (on_a + on_b))))
}

/// The closest points of segments [p1, q1] and [p2, q2] (Ericson, *Real-Time Collision
/// Detection*, 2005, §5.1.9, with its clamping of both parameters to [0, 1]; a segment of
/// zero length is a point).
fn closest_points_of_segments(
    [p1, q1]: [Vector3<f64>; 2],
    [p2, q2]: [Vector3<f64>; 2],
) -> (Vector3<f64>, Vector3<f64>) {
    let (d1, d2) = (q1 - p1, q2 - p2);
    let r = p1 - p2;
    let (a, e, f) = (d1.norm_squared(), d2.norm_squared(), d2.dot(&r));
    // Below this squared length a segment is a point (a sphere's).
    const POINT: f64 = 1e-24;
    let (s, t) = if a <= POINT && e <= POINT {
        (0.0, 0.0)
    } else if a <= POINT {
        (0.0, (f / e).clamp(0.0, 1.0))
    } else {
        let c = d1.dot(&r);
        if e <= POINT {
            ((-c / a).clamp(0.0, 1.0), 0.0)
        } else {
            let b = d1.dot(&d2);
            let denom = a * e - b * b;
            // Parallel segments (denom 0): any s will do; take the first end.
            let mut s = if denom > 0.0 {
                ((b * f - c * e) / denom).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let mut t = (b * s + f) / e;
            if t < 0.0 {
                t = 0.0;
                s = (-c / a).clamp(0.0, 1.0);
            } else if t > 1.0 {
                t = 1.0;
                s = ((b - c) / a).clamp(0.0, 1.0);
            }
            (s, t)
        }
    };
    (p1 + d1 * s, p2 + d2 * t)
}

/// The contact law of one pair of shapes (immutable).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairLaw {
    /// Normal stiffness k, N/m.
    pub stiffness_n_per_m: f64,
    /// Hunt–Crossley damping factor d, s/m.
    pub damping_s_per_m: f64,
    /// Coulomb friction coefficient μ.
    pub friction: f64,
    /// The smaller of the two bodies' masses, kg (infinite for two fixed shapes): caps the
    /// regularised friction's viscosity at m/h.
    pub mass_kg: f64,
}

/// A pair of shapes that may touch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactPair {
    /// First shape (index into [`ContactModel::shapes`]); the normal points away from it.
    pub a: usize,
    /// Second shape.
    pub b: usize,
    /// Its law.
    pub law: PairLaw,
}

/// The collision world (immutable): its shapes and the pairs that may touch.
#[derive(Debug, Clone)]
pub struct ContactModel {
    /// Every shape.
    pub shapes: Vec<ContactShape>,
    /// The candidate pairs.
    pub pairs: Vec<ContactPair>,
    /// Friction regularisation speed v_s, m/s.
    pub friction_speed_m_s: f64,
}

/// Working memory of [`ContactModel::evaluate`], sized once for a model so that evaluating
/// allocates nothing.
#[derive(Debug, Clone, Default)]
pub struct ContactScratch {
    poses: Vec<Isometry3<f64>>,
    extents: Vec<Vector3<f64>>,
}

impl ContactScratch {
    /// Room for every shape of `model`.
    pub fn for_model(model: &ContactModel) -> Self {
        ContactScratch {
            poses: Vec::with_capacity(model.shapes.len()),
            extents: Vec::with_capacity(model.shapes.len()),
        }
    }
}

/// One pair's contact in one state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ContactSample {
    /// Whether the shapes overlap (δ > 0).
    pub active: bool,
    /// Penetration depth δ, m.
    pub depth_m: f64,
    /// Approach speed δ̇, m/s (positive closing).
    pub approach_m_s: f64,
    /// Contact point (midway between the two surface points), m (world).
    pub point_m: Vector3<f64>,
    /// Unit normal from the first shape to the second (world).
    pub normal: Vector3<f64>,
    /// Force on the second shape, N (world): normal plus friction; −this on the first.
    pub force_n: Vector3<f64>,
    /// Normal force F_n ≥ 0, N.
    pub normal_force_n: f64,
    /// Contact patch, cm²: the overlap of two surfaces of curvature radii R₁, R₂ pressed δ
    /// together, π·2R·δ with R = (1/R₁ + 1/R₂)⁻¹; `None` for two flat surfaces.
    pub area_cm2: Option<f64>,
    /// Relative velocity of the second shape's point to the first's, m/s (world).
    pub velocity_m_s: Vector3<f64>,
}

impl ContactSample {
    /// Whether the shapes touch and push (δ > 0 and F_n > 0).
    pub fn touching(&self) -> bool {
        self.active && self.normal_force_n > 0.0
    }

    /// Peak pressure estimate F_n / area, N/cm² (`None` without an area).
    pub fn pressure_n_per_cm2(&self) -> Option<f64> {
        self.area_cm2
            .filter(|a| *a > 0.0)
            .map(|a| self.normal_force_n / a)
    }
}

impl ContactModel {
    /// The contact of every pair in the current state of `phys`, into `out` (one sample per
    /// pair, in pair order), and the link wrenches they apply appended to `wrenches` (if
    /// given); `h` is the substep the friction's viscosity cap m/h is sized for.
    ///
    /// `scratch` is working memory (each shape's world pose and bounding box, computed once
    /// per call).
    pub fn evaluate(
        &self,
        phys: &Physics,
        h: f64,
        out: &mut Vec<ContactSample>,
        mut wrenches: Option<&mut Vec<LinkWrench>>,
        scratch: &mut ContactScratch,
    ) {
        out.clear();
        scratch.poses.clear();
        scratch.extents.clear();
        for s in &self.shapes {
            let pose = s.world_pose(phys);
            scratch.extents.push(s.kind.half_extents_m(&pose));
            scratch.poses.push(pose);
        }
        for pair in &self.pairs {
            let s = self.pair_contact(phys, pair, h, scratch);
            if let Some(wrenches) = wrenches.as_deref_mut().filter(|_| s.touching()) {
                let a = |v: Vector3<f64>| [v.x, v.y, v.z];
                for (shape, f) in [(pair.b, s.force_n), (pair.a, -s.force_n)] {
                    if let Owner::Link { arm, link } = self.shapes[shape].owner {
                        wrenches.push(LinkWrench {
                            arm,
                            link,
                            point_m: a(s.point_m),
                            force_n: a(f),
                            torque_nm: [0.0; 3],
                        });
                    }
                }
            }
            out.push(s);
        }
    }

    fn pair_contact(
        &self,
        phys: &Physics,
        pair: &ContactPair,
        h: f64,
        scratch: &ContactScratch,
    ) -> ContactSample {
        let (sa, sb) = (&self.shapes[pair.a], &self.shapes[pair.b]);
        let (pa, pb) = (&scratch.poses[pair.a], &scratch.poses[pair.b]);
        // Cull by world-axis-aligned boxes: a hanging arm beside the trunk, which bounding
        // spheres of its long capsules would hand to GJK every substep, is separated here.
        let reach = scratch.extents[pair.a] + scratch.extents[pair.b];
        let gap = (pa.translation.vector - pb.translation.vector).abs();
        if gap.x > reach.x || gap.y > reach.y || gap.z > reach.z {
            return ContactSample::default();
        }
        let Some((depth, n, point)) = swept_sphere_contact(&sa.kind, pa, &sb.kind, pb)
            .unwrap_or_else(|| parry_contact(sa, pa, sb, pb))
        else {
            return ContactSample::default();
        };
        let vel = sb.point_velocity(phys, &point) - sa.point_velocity(phys, &point);
        let approach = -vel.dot(&n);
        let law = &pair.law;
        let fn_mag =
            (law.stiffness_n_per_m * depth * (1.0 + law.damping_s_per_m * approach)).max(0.0);
        let vt = vel - n * vel.dot(&n);
        let vt_mag = vt.norm();
        let friction = if vt_mag > 0.0 && law.friction > 0.0 {
            let coulomb = law.friction * fn_mag;
            let c_t = (coulomb / self.friction_speed_m_s).min(law.mass_kg / h);
            -vt / vt_mag * coulomb.min(c_t * vt_mag)
        } else {
            Vector3::zeros()
        };
        let r = 1.0 / (1.0 / sa.kind.curvature_radius_m() + 1.0 / sb.kind.curvature_radius_m());
        ContactSample {
            active: true,
            depth_m: depth,
            approach_m_s: approach,
            point_m: point,
            normal: n,
            force_n: n * fn_mag + friction,
            normal_force_n: fn_mag,
            // m² → cm².
            area_cm2: r
                .is_finite()
                .then_some(std::f64::consts::TAU * r * depth * 1e4),
            velocity_m_s: vel,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Translation3;

    /// A reproducible pseudo-random number in [-1, 1) (SplitMix64).
    fn rand(state: &mut u64) -> f64 {
        *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = *state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }

    #[test]
    fn capsules_and_spheres_touch_as_parrys_narrow_phase_says() {
        let mut seed = 7;
        let mut compared = 0;
        let mut shallow_max: f64 = 0.0;
        for i in 0..20000 {
            let kind = |seed: &mut u64| {
                let r = 0.02 + 0.05 * (rand(seed) + 1.0);
                if i % 4 == 0 {
                    ShapeKind::Sphere(r)
                } else {
                    ShapeKind::Capsule(r, 0.3 * (rand(seed) + 1.0))
                }
            };
            let (ka, kb) = (kind(&mut seed), kind(&mut seed));
            let pose = |seed: &mut u64| {
                Isometry3::from_parts(
                    Translation3::new(0.2 * rand(seed), 0.2 * rand(seed), 0.2 * rand(seed)),
                    UnitQuaternion::from_scaled_axis(Vector3::new(
                        3.0 * rand(seed),
                        3.0 * rand(seed),
                        3.0 * rand(seed),
                    )),
                )
            };
            let (pa, pb) = (pose(&mut seed), pose(&mut seed));
            let a = ContactShape::new("a", Owner::World, None, pa, ka.clone());
            let b = ContactShape::new("b", Owner::World, None, pb, kb.clone());
            let Some(ours) = swept_sphere_contact(&ka, &pa, &kb, &pb) else {
                continue;
            };
            let theirs = parry_contact(&a, &pa, &b, &pb);
            match (ours, theirs) {
                (None, None) => {}
                (Some((d1, n1, c1)), Some((d2, n2, c2))) if d2 < 0.01 => {
                    // Where contact forces live (δ below 1 cm: 1 kN at 1e5 N/m). Deeper,
                    // parry's EPA stops within its own tolerance (0.2 % of δ seen at 16 cm, and
                    // its normal may leave the closest points' direction), while ours stays exact: two
                    // capsules' Minkowski difference is a parallelogram swept by a sphere of
                    // r₁ + r₂.
                    compared += 1;
                    assert!(
                        (d1 - d2).abs() < 1e-10 + 1e-6 * d2,
                        "{i}: depth {d1} vs parry {d2}"
                    );
                    // GJK's direction converges to about 1e-5 (its own tolerance); the
                    // force's direction, and with it the point, differ by that much.
                    assert!((n1 - n2).norm() < 1e-4, "{i}: normal {n1} vs parry {n2}");
                    assert!((c1 - c2).norm() < 1e-5, "{i}: point {c1} vs parry {c2}");
                    shallow_max = shallow_max.max((d1 - d2).abs());
                }
                // Deeper than any contact force reaches: both see the overlap.
                (Some(_), Some(_)) => {}
                (o, t) => {
                    // Grazing pairs may fall either side of zero depth.
                    let d = o.or(t).unwrap().0;
                    assert!(d < 1e-9, "{i}: ours {o:?}, parry {t:?}");
                }
            }
        }
        assert!(compared > 100, "only {compared} shallow pairs compared");
        eprintln!("{compared} pairs; shallow contacts agree to {shallow_max:e} m");
    }
}
