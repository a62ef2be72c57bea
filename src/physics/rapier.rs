//! The rapier engine: the arms as rapier3d-f64 reduced-coordinate multibodies (the only module
//! that imports rapier).
//!
//! [`RapierWorld`] builds a rapier3d-f64 reduced-coordinate multibody from an [`ArmModel`] and
//! advances it one (sub)step at a time. Everything an actuator does to its joint reaches the
//! multibody through one affine law per degree of freedom (see [`DofLoad`]): an explicit
//! generalised force plus an implicit viscous coefficient. rapier already integrates joint
//! damping implicitly (backward Euler, `M + h·D` in its augmented mass matrix), so putting the
//! actuator's coupling into that coefficient makes the actuator–link coupling implicit and
//! stable for any B1·h/J.
//!
//! Joint frames: the URDF joint frame is the child link frame at q = 0. rapier's 1-DoF joints
//! move along or about the local X axis, so both local frames are rotated by the rotation
//! that maps X onto the URDF axis; the relative motion is then `origin · Rot(axis, q)`, exactly
//! URDF's convention, and q is rapier's own joint coordinate.

use super::{ArmId, DofLoad, Engine, LinkWrench, PhysicsError, STOP_CONTACT_BAND};
use crate::model::{ArmModel, JointId, JointKind};
use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use rapier3d_f64::glamx::{DQuat, DVec3};
use rapier3d_f64::prelude::*;

/// How one moving joint is found inside the rapier multibody (resolved once at build).
#[derive(Debug, Clone, Copy)]
struct DofMap {
    joint: JointId,
    kind: JointKind,
    child: RigidBodyHandle,
    parent: RigidBodyHandle,
    link_id: usize,
    /// Joint axis in the child link frame (unit).
    axis_child: DVec3,
    /// Joint frame origin in the child link frame (the child frame origin: zero).
    anchor_child: DVec3,
    /// The URDF limits [lower, upper] (rad or m), if rapier enforces any on this DoF.
    limits: Option<[f64; 2]>,
}

/// One articulated body inside the world: its multibody and the map from model joints to
/// its degrees of freedom.
struct ArmBody {
    multibody: Option<MultibodyIndex>,
    dofs: Vec<DofMap>,
    /// Rigid body of each model link, by `LinkId` index.
    link_bodies: Vec<RigidBodyHandle>,
    assembly_ids: Vec<usize>,
}

/// The mutable rigid-body state of the arms (one rapier world: the robot and, optionally,
/// further independent multibodies such as the patient's arm) with the map from model
/// joints to multibody degrees of freedom. The arms interact only through the
/// [`LinkWrench`]es the caller applies (the cuffs).
pub struct RapierWorld {
    world: PhysicsWorld,
    arms: Vec<ArmBody>,
    /// Per-DoF scratch of `set_arm_state`.
    scratch: Vec<f64>,
    /// Robot DoFs (bit i: DoF i) that started a substep past a limit by more than
    /// [`STOP_CONTACT_BAND`] since the last [`Engine::take_stop_penetrations`].
    stop_penetrated: u64,
}

pub(crate) fn v3(v: &Vector3<f64>) -> DVec3 {
    DVec3::new(v.x, v.y, v.z)
}

pub(crate) fn quat(q: &UnitQuaternion<f64>) -> DQuat {
    let c = q.quaternion().coords;
    DQuat::from_xyzw(c.x, c.y, c.z, c.w)
}

pub(crate) fn pose(iso: &Isometry3<f64>) -> Pose {
    Pose::from_parts(v3(&iso.translation.vector), quat(&iso.rotation))
}

/// The rotation that maps the X axis onto `axis` (unit), so that rapier's X-axis joints
/// move about or along the URDF axis.
fn x_to_axis(axis: &Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::rotation_between(&Vector3::x(), axis).unwrap_or_else(|| {
        // Antiparallel: any half turn about an axis normal to X will do.
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI)
    })
}

/// rapier's mass properties of a link, diagonalised here rather than by rapier.
///
/// rapier3d-f64 0.36's `MassProperties::with_inertia_matrix` (glamx's closed-form 3×3
/// eigensolver) returns the x axis as the first eigenvector whenever the squared cross
/// products of the columns of `I − λ₁·1` fall below an absolute 1e-20, i.e. whenever the
/// products of the principal-moment gaps fall below 1e-10 (kg·m²)²: gaps under ~1e-5 kg·m²,
/// every small link. The 15 g, diag(2.4e-6, 2.4e-6, 7.5e-7) kg·m² finger of issue 12 then
/// gets its smallest moment about the wrong axis. nalgebra's `SymmetricEigen` (iterative,
/// with a relative tolerance) is applied to the tensor divided by its trace, so the result
/// does not depend on the tensor's scale; rapier gets the principal moments and the
/// principal frame as they are.
fn principal_mass_properties(inertial: &crate::model::Inertial) -> MassProperties {
    let i = &inertial.inertia_kgm2;
    let trace = i.trace();
    if trace <= 0.0 {
        // A point mass: no rotational inertia to orient.
        return MassProperties::new(v3(&inertial.com_m), inertial.mass_kg, DVec3::ZERO);
    }
    let eig = nalgebra::SymmetricEigen::new((i + i.transpose()) * (0.5 / trace));
    let mut frame = eig.eigenvectors;
    let mut moments = eig.eigenvalues * trace;
    // A rotation needs a right-handed frame: flipping one axis keeps it an eigenbasis.
    if frame.determinant() < 0.0 {
        frame.column_mut(2).neg_mut();
    }
    let rotation = UnitQuaternion::from_matrix(&frame);
    // Round-off can leave a tiny negative moment on a valid (triangle-inequality) tensor.
    moments.apply(|m| *m = m.max(0.0));
    MassProperties::with_principal_inertia_frame(
        v3(&inertial.com_m),
        inertial.mass_kg,
        DVec3::new(moments[0], moments[1], moments[2]),
        quat(&rotation),
    )
}

/// Inserts the bodies and joints of `model` into `world` (root fixed at the world origin).
fn insert_arm(world: &mut PhysicsWorld, model: &ArmModel) -> Result<ArmBody, PhysicsError> {
    // World poses at q = 0, so bodies start where forward kinematics will put them.
    let mut link_world: Vec<Isometry3<f64>> = vec![Isometry3::identity(); model.links.len()];
    let mut link_bodies: Vec<Option<RigidBodyHandle>> = vec![None; model.links.len()];
    let root = world.insert_body(
        RigidBodyBuilder::fixed()
            .pose(Pose::IDENTITY)
            .can_sleep(false),
    );
    link_bodies[model.root.0] = Some(root);

    let mut dofs = Vec::new();
    for (ji, joint) in model.joints.iter().enumerate() {
        let parent_world = link_world[joint.parent.0];
        let child_world = parent_world * joint.origin;
        link_world[joint.child.0] = child_world;
        let mut builder = RigidBodyBuilder::dynamic()
            .pose(pose(&child_world))
            .can_sleep(false);
        if let Some(inertial) = &model.link(joint.child).inertial {
            builder = builder.additional_mass_properties(principal_mass_properties(inertial));
        }
        let child = world.insert_body(builder);
        link_bodies[joint.child.0] = Some(child);
        let parent = link_bodies[joint.parent.0].expect("topological order: parent first");

        let ra = x_to_axis(joint.axis.as_ref());
        let frame1 = pose(&(joint.origin * ra));
        let frame2 = Pose::from_rotation(quat(&ra));
        let mask = match joint.kind {
            JointKind::Revolute | JointKind::Continuous => JointAxesMask::LOCKED_REVOLUTE_AXES,
            JointKind::Prismatic => JointAxesMask::LOCKED_PRISMATIC_AXES,
            JointKind::Fixed => JointAxesMask::LOCKED_FIXED_AXES,
        };
        let mut gj = GenericJointBuilder::new(mask)
            .local_frame1(frame1)
            .local_frame2(frame2)
            .contacts_enabled(false);
        if let Some(stops) = joint.end_stops() {
            let axis = if joint.kind == JointKind::Prismatic {
                JointAxis::LinX
            } else {
                JointAxis::AngX
            };
            gj = gj.limits(axis, stops);
        }
        world
            .multibody_joints
            .insert(parent, child, gj.build(), true)
            .ok_or_else(|| PhysicsError::InsertRefused {
                robot: model.source.display().to_string(),
                joint: joint.name.clone(),
            })?;
        if joint.kind.ndofs() == 1 {
            dofs.push(DofMap {
                joint: JointId(ji),
                kind: joint.kind,
                child,
                parent,
                link_id: 0,
                axis_child: v3(joint.axis.as_ref()),
                anchor_child: DVec3::ZERO,
                limits: joint.end_stops(),
            });
        }
    }
    let link_bodies: Vec<RigidBodyHandle> =
        link_bodies.into_iter().map(|h| h.unwrap_or(root)).collect();

    let multibody = model.joints.first().and_then(|j| {
        world
            .multibody_joints
            .rigid_body_link(link_bodies[j.child.0])
            .map(|l| l.multibody)
    });
    for d in &mut dofs {
        d.link_id = world
            .multibody_joints
            .rigid_body_link(d.child)
            .map(|l| l.id)
            .unwrap_or(0);
    }
    let n = dofs.len();
    Ok(ArmBody {
        multibody,
        dofs,
        link_bodies,
        assembly_ids: vec![0; n],
    })
}

impl RapierWorld {
    /// An empty rapier world under `gravity_m_s2` (world frame); arms come from
    /// [`Engine::add_arm`].
    pub fn new(gravity_m_s2: [f64; 3]) -> Self {
        let mut world = PhysicsWorld::new();
        world.gravity = DVec3::new(gravity_m_s2[0], gravity_m_s2[1], gravity_m_s2[2]);
        world.integration_parameters.num_solver_iterations = 1;
        RapierWorld {
            world,
            arms: Vec::new(),
            scratch: Vec::new(),
            stop_penetrated: 0,
        }
    }

    fn mb(&self, arm: ArmId) -> Option<&Multibody> {
        self.arms[arm.0]
            .multibody
            .and_then(|m| self.world.multibody_joints.get_multibody(m))
    }

    fn refresh_assembly_ids(&mut self, arm: ArmId) {
        for i in 0..self.arms[arm.0].dofs.len() {
            let link_id = self.arms[arm.0].dofs[i].link_id;
            let a = self
                .mb(arm)
                .and_then(|mb| mb.link(link_id))
                .map_or(0, |l| l.assembly_id());
            self.arms[arm.0].assembly_ids[i] = a;
        }
    }

    /// Writes one value per DoF (in our DoF order) into one of the multibody's per-DoF
    /// vectors, which rapier indexes by assembly id.
    fn set_per_dof(
        &mut self,
        values: &[f64],
        field: fn(&mut Multibody) -> &mut nalgebra::DVector<f64>,
    ) {
        let arm = &self.arms[0];
        let Some(mb) = arm
            .multibody
            .and_then(|m| self.world.multibody_joints.get_multibody_mut(m))
        else {
            return;
        };
        let v = field(mb);
        for (i, &a) in arm.assembly_ids.iter().enumerate() {
            v[a] = values[i];
        }
    }

    /// Sets rapier's limits for the next substep: a DoF inside [`STOP_CONTACT_BAND`] of a
    /// limit gets that limit one ulp inside its position, so rapier's constraint is on now;
    /// every other DoF gets its URDF limits. Records penetrations for the stepper.
    fn touch_stops(&mut self) {
        for (a, arm) in self.arms.iter().enumerate() {
            let Some(mb) = arm
                .multibody
                .and_then(|m| self.world.multibody_joints.get_multibody_mut(m))
            else {
                continue;
            };
            for (i, d) in arm.dofs.iter().enumerate() {
                let Some([lo, hi]) = d.limits else {
                    continue;
                };
                let Some(link) = mb.link_mut(d.link_id) else {
                    continue;
                };
                let (axis, q) = match d.kind {
                    JointKind::Prismatic => (JointAxis::LinX, link.joint.coords()[0]),
                    _ => (JointAxis::AngX, link.joint.coords()[3]),
                };
                let lo_now = if (lo..=lo + STOP_CONTACT_BAND).contains(&q) {
                    q.next_up()
                } else {
                    lo
                };
                let hi_now = if (hi - STOP_CONTACT_BAND..=hi).contains(&q) {
                    q.next_down()
                } else {
                    hi
                };
                if a == 0 && (q < lo - STOP_CONTACT_BAND || q > hi + STOP_CONTACT_BAND) {
                    self.stop_penetrated |= 1 << i.min(63);
                }
                let l = &mut link.joint.data.limits[axis as usize];
                l.min = lo_now;
                l.max = hi_now;
            }
        }
    }
}

impl Engine for RapierWorld {
    /// Adds a further, independent articulated body (root fixed at the world origin; place
    /// it with the first joint's origin) in the same world, under the same gravity.
    fn add_arm(
        &mut self,
        model: &ArmModel,
        q0: &[f64],
        qd0: &[f64],
    ) -> Result<ArmId, PhysicsError> {
        let arm = insert_arm(&mut self.world, model)?;
        let id = ArmId(self.arms.len());
        self.arms.push(arm);
        if model.joints.is_empty() {
            return Ok(id);
        }
        // rapier counts a fixed root as a free 6-DoF root until the first step; a dt = 0 step
        // settles the DoF layout (and mass properties) before any index is read. It moves
        // nothing already in the world.
        self.world.integration_parameters.dt = 0.0;
        self.world.step();
        for a in 0..self.arms.len() {
            self.refresh_assembly_ids(ArmId(a));
        }
        self.set_arm_state(id, q0, qd0);
        Ok(id)
    }

    /// Number of articulated bodies in the world (the robot first).
    fn n_arms(&self) -> usize {
        self.arms.len()
    }

    /// Number of degrees of freedom of `arm`.
    fn arm_ndofs(&self, arm: ArmId) -> usize {
        self.arms[arm.0].dofs.len()
    }

    /// Sets the joint positions and velocities of `arm`, one per DoF. No allocation: the
    /// extrapolating stepper restores states several times per step.
    fn set_arm_state(&mut self, arm: ArmId, q: &[f64], qd: &[f64]) {
        let RapierWorld {
            world,
            arms,
            scratch,
            ..
        } = self;
        let body = &arms[arm.0];
        let Some(index) = body.multibody else {
            return;
        };
        if body.dofs.is_empty() {
            return;
        }
        let mb = world
            .multibody_joints
            .get_multibody_mut(index)
            .expect("multibody exists");
        scratch.clear();
        scratch.resize(mb.ndofs(), 0.0);
        for (i, (&a, d)) in body.assembly_ids.iter().zip(&body.dofs).enumerate() {
            let c = mb.link(d.link_id).map_or([0.0; 6], |l| l.joint.coords());
            let current = match d.kind {
                JointKind::Prismatic => c[0],
                _ => c[3],
            };
            scratch[a] = q[i] - current;
        }
        mb.apply_displacements(scratch);
        let mut v = mb.generalized_velocity_mut();
        v.fill(0.0);
        for (i, &a) in body.assembly_ids.iter().enumerate() {
            v[a] = qd[i];
        }
        mb.forward_kinematics(&world.bodies, false);
        mb.update_rigid_bodies(&mut world.bodies, true);
    }

    /// Joint coordinate of DoF `i` of `arm`.
    fn arm_q(&self, arm: ArmId, i: usize) -> f64 {
        let d = &self.arms[arm.0].dofs[i];
        let c = self
            .mb(arm)
            .and_then(|mb| mb.link(d.link_id))
            .map_or([0.0; 6], |l| l.joint.coords());
        match d.kind {
            JointKind::Prismatic => c[0],
            _ => c[3],
        }
    }

    /// Joint velocity of DoF `i` of `arm`.
    fn arm_qd(&self, arm: ArmId, i: usize) -> f64 {
        self.mb(arm).map_or(0.0, |mb| {
            mb.generalized_velocity()[self.arms[arm.0].assembly_ids[i]]
        })
    }

    /// The limits [lower, upper] rapier enforces on the robot's DoF `i` (the URDF's; rad
    /// or m), if any.
    fn limits(&self, i: usize) -> Option<[f64; 2]> {
        self.arms[0].dofs[i].limits
    }

    /// Which robot DoFs (bit i: DoF i; DoFs past 63 share bit 63) started a substep past a
    /// limit by more than [`STOP_CONTACT_BAND`] since the last call: an impact rapier
    /// resolved late. Clears the record.
    fn take_stop_penetrations(&mut self) -> u64 {
        std::mem::take(&mut self.stop_penetrated)
    }

    /// World pose of a link of `arm` (by `LinkId` index of its model).
    fn arm_link_pose(&self, arm: ArmId, link: usize) -> Isometry3<f64> {
        let p = self.world.bodies[self.arms[arm.0].link_bodies[link]].position();
        let t = p.translation;
        let r = p.rotation;
        Isometry3::from_parts(
            nalgebra::Translation3::new(t.x, t.y, t.z),
            UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(r.w, r.x, r.y, r.z)),
        )
    }

    /// Dry friction (N·m or N) on each robot DoF, solved by rapier as a bounded constraint
    /// (URDF `<dynamics friction>`, MuJoCo's `frictionloss`).
    fn set_dry_friction(&mut self, friction: &[f64]) {
        self.set_per_dof(friction, Multibody::frictions_mut);
    }

    /// Extra inertia on each robot DoF (kg·m² or kg): the reflected rotor inertia of a
    /// rigidly geared actuator (MuJoCo's `armature`).
    fn set_armature(&mut self, armature: &[f64]) -> Result<(), PhysicsError> {
        self.set_per_dof(armature, Multibody::armature_mut);
        Ok(())
    }

    /// Advances the world by `h` seconds: `loads[a][i]` acts on DoF `i` of arm `a` (arms
    /// past `loads.len()` get none), and every wrench on its link.
    fn step_arms(&mut self, h: f64, loads: &[&[DofLoad]], wrenches: &[LinkWrench]) {
        if self.arms.iter().all(|a| a.dofs.is_empty()) {
            return;
        }
        for arm in &self.arms {
            for &b in &arm.link_bodies {
                if let Some(rb) = self.world.bodies.get_mut(b) {
                    rb.reset_forces(false);
                    rb.reset_torques(false);
                }
            }
        }
        for (a, arm) in self.arms.iter().enumerate() {
            let arm_loads = loads.get(a).copied().unwrap_or(&[]);
            for (i, load) in arm_loads.iter().enumerate() {
                apply_joint_force(&mut self.world.bodies, &arm.dofs[i], load.force);
            }
            // The damping vector is rebuilt every substep because the actuators' implicit
            // coefficients change with the state; rapier folds h·damping into its mass
            // matrix.
            if let Some(mb) = arm
                .multibody
                .and_then(|m| self.world.multibody_joints.get_multibody_mut(m))
            {
                let damping = mb.damping_mut();
                damping.fill(0.0);
                for (i, &id) in arm.assembly_ids.iter().enumerate() {
                    damping[id] = arm_loads.get(i).map_or(0.0, |l| l.damping);
                }
            }
        }
        for w in wrenches {
            let b = self.arms[w.arm.0].link_bodies[w.link];
            let rb = &mut self.world.bodies[b];
            if rb.is_fixed() {
                continue;
            }
            let [px, py, pz] = w.point_m;
            let [fx, fy, fz] = w.force_n;
            let [tx, ty, tz] = w.torque_nm;
            rb.add_force_at_point(DVec3::new(fx, fy, fz), DVec3::new(px, py, pz), false);
            rb.add_torque(DVec3::new(tx, ty, tz), false);
        }
        self.touch_stops();
        self.world.integration_parameters.dt = h;
        self.world.step();
    }

    fn dof_joint(&self, arm: ArmId, i: usize) -> JointId {
        self.arms[arm.0].dofs[i].joint
    }
}

/// Puts the generalised force `f` (N·m for a revolute joint, N for a prismatic one) on one
/// joint. rapier has no generalised-force call, so the force enters as an equal and opposite
/// pair on the child and the parent body: about (or along) the joint axis in world
/// coordinates, and for a prismatic joint at one shared world point. The pair does no work on
/// any other DoF (its Jᵀ projection cancels upstream), so it is exactly `f` on this one.
fn apply_joint_force(bodies: &mut RigidBodySet, d: &DofMap, f: f64) {
    if f == 0.0 {
        return;
    }
    let child_pose = *bodies[d.child].position();
    let axis_w = child_pose.rotation * d.axis_child;
    match d.kind {
        JointKind::Prismatic => {
            let p = child_pose.transform_point(d.anchor_child);
            bodies[d.child].add_force_at_point(axis_w * f, p, false);
            bodies[d.parent].add_force_at_point(-axis_w * f, p, false);
        }
        _ => {
            bodies[d.child].add_torque(axis_w * f, false);
            bodies[d.parent].add_torque(-axis_w * f, false);
        }
    }
}
