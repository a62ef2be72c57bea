//! Parameters of the motor, gearbox and series damper (immutable model data).

/// A brushed DC motor with a gearbox, as seen from the gearbox output shaft.
///
/// Names follow MuJoCo's `dcmotor` where they fit (resistance, motor constant,
/// inductance, saturation). Inductance zero means the electrical dynamics are
/// neglected, as in the thesis (eq. 6).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotorGearbox {
    /// g: motor speed / gearbox output speed (thesis Table 1: 837/13).
    pub gear_ratio: f64,
    /// KT: torque constant, N·m/A; in SI also the back-EMF constant, V·s/rad.
    pub torque_constant_nm_per_a: f64,
    /// R: terminal resistance, Ω.
    pub resistance_ohm: f64,
    /// L: terminal inductance, H; 0 neglects it (current then follows voltage at once).
    pub inductance_h: f64,
    /// Jm: rotor inertia at the motor shaft, kg·m².
    pub rotor_inertia_kgm2: f64,
    /// Jg: gearbox inertia referred to its output shaft, kg·m².
    pub gearbox_inertia_kgm2: f64,
    /// Supply voltage limit: the commanded Vin is clamped to ±this, V. `None`: no limit.
    pub supply_voltage_v: Option<f64>,
}

impl MotorGearbox {
    /// Jd = Jg + g²·Jm, the motor + gearbox inertia at the gearbox output, kg·m² (sva-model.md symbols).
    pub fn jd_kgm2(&self) -> f64 {
        self.gearbox_inertia_kgm2 + self.gear_ratio * self.gear_ratio * self.rotor_inertia_kgm2
    }

    /// Beff = (g·KT)²/R, the back-EMF damping at the gearbox output under voltage drive,
    /// N·m·s/rad (eq. 7).
    pub fn beff_nms_per_rad(&self) -> f64 {
        let gk = self.gear_ratio * self.torque_constant_nm_per_a;
        gk * gk / self.resistance_ohm
    }

    /// g·KT/R: stall torque at the gearbox output per volt, N·m/V (eq. 7).
    pub fn torque_per_volt_nm_per_v(&self) -> f64 {
        self.gear_ratio * self.torque_constant_nm_per_a / self.resistance_ohm
    }

    /// The commanded voltage after the supply limit.
    pub fn saturate(&self, vin_v: f64) -> f64 {
        match self.supply_voltage_v {
            Some(vmax) => vin_v.clamp(-vmax, vmax),
            None => vin_v,
        }
    }
}

/// A series viscous actuator: a [`MotorGearbox`] whose output drives the joint through
/// the rotary damper B1 (thesis section 3.1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SvaParams {
    /// The motor and gearbox.
    pub drive: MotorGearbox,
    /// B1: the series damper, N·m·s/rad.
    pub b1_nms_per_rad: f64,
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
