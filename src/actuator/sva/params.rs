//! Parameters of the SVA (immutable model data).

pub use crate::actuator::motor::{DriveFriction, MotorGearbox};

/// A series viscous actuator: a [`MotorGearbox`] whose output drives the joint through
/// the rotary damper B1 (thesis section 3.1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SvaParams {
    /// The motor and gearbox.
    pub drive: MotorGearbox,
    /// B1: the series damper, N·m·s/rad.
    pub b1_nms_per_rad: f64,
    /// Friction at the gearbox output (the damper casing side).
    pub friction: DriveFriction,
}

/// The load the thesis bench rig puts on the SVA output (eq. 5): an inertia Jl and a
/// damper B2 whose casing is fixed to ground.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BenchLoad {
    /// Jl: load inertia about the output axis, kg·m².
    pub jl_kgm2: f64,
    /// B2: load damper, N·m·s/rad.
    pub b2_nms_per_rad: f64,
}
