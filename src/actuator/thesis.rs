//! Numbers from the thesis svasim comes from: Wiltsie, "Characterization of a Series Viscous
//! Actuator For Use in Rehabilitative Robotics", MIT 2010 (Tables 1 and 3, section 2).
//! Kept as data so that presets and checks cite one place.

use crate::actuator::sva::{MotorGearbox, SvaParams};

/// Gear ratio g of the Maxon 110483 spur gearbox, exact (Table 1).
pub const GEAR_RATIO: f64 = 837.0 / 13.0;
/// Torque constant KT of the Maxon A-max 114813 motor, N·m/A (Table 1).
pub const TORQUE_CONSTANT_NM_PER_A: f64 = 0.049;
/// Terminal resistance R as printed in Table 1, Ω. The reference sheet explains why 120 Ω
/// (not 12 Ω) fits the A-max 22 family at this KT; it stays a parameter.
pub const RESISTANCE_OHM: f64 = 120.0;
/// Rotor inertia Jm, kg·m²: not in the thesis; maxon A-max 22 datasheets give 4.1–4.4 g·cm²
/// (4.36 g·cm² for #110121).
pub const ROTOR_INERTIA_KGM2: f64 = 4.3e-7;
/// Gearbox inertia Jg at its output, kg·m²: not in the thesis; about 0.3 g·cm² at the motor
/// shaft (small maxon spur gearheads list 0.1–0.8 g·cm²) times g² ≈ 1.24e-4.
pub const GEARBOX_INERTIA_KGM2: f64 = 1.24e-4;
/// Load inertia Jl of the bench shaft, kg·m²: not in the thesis; a light shaft and coupling.
pub const LOAD_INERTIA_KGM2: f64 = 1.0e-4;

/// The damper names of Tables 2–6, in the thesis's order.
pub const DAMPER_NAMES: [&str; 6] = ["B1H", "B1M", "B1L", "B2H", "B2M", "B2L"];

/// Table 3: least-squares linear damping of each damper, N·m·s/rad.
pub const TABLE3_NMS_PER_RAD: [(&str, f64); 6] = [
    ("B1H", 4.73e-3),
    ("B1M", 3.14e-3),
    ("B1L", 1.10e-3),
    ("B2H", 5.40e-3),
    ("B2M", 3.11e-3),
    ("B2L", 1.01e-3),
];

/// Table 4: measured ω2/ω1, rows B1H, B1M, B1L; columns B2H, B2M, B2L.
pub const TABLE4_MEASURED_RATIO: [[f64; 3]; 3] = [
    [0.462, 0.619, 0.817],
    [0.271, 0.553, 0.744],
    [0.037, 0.021, 0.209],
];

/// Table 5: expected ω2/ω1 from Table 3 and eq. 17, as printed (rows B1, columns B2).
pub const TABLE5_EXPECTED_RATIO: [[f64; 3]; 3] = [
    [0.467, 0.603, 0.824],
    [0.368, 0.502, 0.757],
    [0.169, 0.261, 0.521],
];

/// Table 6: measured / expected, as printed (rows B1, columns B2).
pub const TABLE6_MEASURED_OVER_EXPECTED: [[f64; 3]; 3] = [
    [0.989, 1.027, 0.992],
    [0.736, 1.102, 0.983],
    [0.219, 0.080, 0.056],
];

/// A damper preset by its thesis name (Table 3), N·m·s/rad.
pub fn damper_preset(name: &str) -> Option<f64> {
    TABLE3_NMS_PER_RAD
        .iter()
        .find(|(n, _)| n.eq_ignore_ascii_case(name))
        .map(|&(_, b)| b)
}

/// The thesis motor and gearbox (Table 1 plus the documented inertia estimates), with
/// no inductance, no supply or current limit and a lossless gearbox (the thesis's model).
pub fn drive() -> MotorGearbox {
    MotorGearbox {
        gear_ratio: GEAR_RATIO,
        torque_constant_nm_per_a: TORQUE_CONSTANT_NM_PER_A,
        resistance_ohm: RESISTANCE_OHM,
        inductance_h: 0.0,
        rotor_inertia_kgm2: ROTOR_INERTIA_KGM2,
        gearbox_inertia_kgm2: GEARBOX_INERTIA_KGM2,
        supply_voltage_v: None,
        current_limit_a: None,
        gearbox_efficiency: 1.0,
    }
}

/// The thesis SVA with damper B1H.
pub fn sva_b1h() -> SvaParams {
    SvaParams {
        drive: drive(),
        b1_nms_per_rad: TABLE3_NMS_PER_RAD[0].1,
        friction: crate::actuator::motor::DriveFriction::NONE,
    }
}
