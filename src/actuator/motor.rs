//! The motor + gearbox every actuator shares, its drive friction, and the θ-method step of
//! a geared motor whose output shaft (the "rotor", state ω1, θ1 and, with inductance, the
//! current) meets the joint through a series element.
//!
//! # The rotor equations (gearbox output side, SI)
//! ```text
//! θ1' = ω1
//! L = 0:  Jd·ω1' = e·(g·KT/R·Vin − Beff·ω1) − bv·ω1 − τf + T_series     (thesis eq. 7)
//! L > 0:  L·i'  = Vin − R·i − g·KT·ω1
//!         Jd·ω1' = e·g·KT·i − bv·ω1 − τf + T_series
//! ```
//! with Jd = Jg + g²·Jm, Beff = (g·KT)²/R, e the gearbox efficiency factor (η when the motor
//! drives, 1/η when the output drives the motor: the gearbox always loses power), bv the
//! viscous drive friction, τf the dry friction and T_series the series element's torque on
//! the rotor (−B1·(ω1 − ω2) for the SVA, −k·(θ1 − θ2) − c·(ω1 − ω2) for the SEA).
//!
//! # Dry friction without chatter or creep
//! The friction torque is solved at velocity level each substep: the rotor first tries to
//! stick (ω1⁺ = 0 exactly); the friction torque that needs is compared with the breakaway
//! torque τs. If it is within, the rotor sticks — no creep, since ω1⁺ is exactly zero —
//! otherwise it slides with the Coulomb torque τc opposing the motion that would result.

use nalgebra::{Matrix3, Vector3};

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
    /// Amplifier current limit, A (with L = 0: the motor torque saturates at g·KT·this).
    /// `None`: no limit.
    pub current_limit_a: Option<f64>,
    /// Gearbox efficiency η in (0, 1]: the share of power the gearbox passes on.
    pub gearbox_efficiency: f64,
}

impl MotorGearbox {
    /// Jd = Jg + g²·Jm, the motor + gearbox inertia at the gearbox output, kg·m².
    pub fn jd_kgm2(&self) -> f64 {
        self.gearbox_inertia_kgm2 + self.gear_ratio * self.gear_ratio * self.rotor_inertia_kgm2
    }

    /// g·KT, the torque constant seen at the gearbox output, N·m/A.
    pub fn gk(&self) -> f64 {
        self.gear_ratio * self.torque_constant_nm_per_a
    }

    /// Beff = (g·KT)²/R, the back-EMF damping at the gearbox output under voltage drive,
    /// N·m·s/rad (eq. 7).
    pub fn beff_nms_per_rad(&self) -> f64 {
        self.gk() * self.gk() / self.resistance_ohm
    }

    /// g·KT/R: stall torque at the gearbox output per volt, N·m/V (eq. 7).
    pub fn torque_per_volt_nm_per_v(&self) -> f64 {
        self.gk() / self.resistance_ohm
    }

    /// The current without inductance (eq. 6 with L = 0): i = (Vin − g·KT·ω1)/R, A, at
    /// the terminal voltage `vin_v` and the gearbox output speed `omega1_rad_s`.
    pub fn quasi_static_current_a(&self, vin_v: f64, omega1_rad_s: f64) -> f64 {
        (vin_v - self.gk() * omega1_rad_s) / self.resistance_ohm
    }

    /// Which nonlinearity of the drive takes it out of eq. 7's one linear rotor ODE, if
    /// any: an inductance (a second state), a current limit (a saturation), a gearbox
    /// efficiency below 1 (a factor that switches with the power's direction).
    pub fn nonlinearity(&self) -> Option<&'static str> {
        if self.inductance_h != 0.0 {
            Some("an inductance")
        } else if self.current_limit_a.is_some() {
            Some("a current limit")
        } else if self.gearbox_efficiency != 1.0 {
            Some("a gearbox efficiency below 1")
        } else {
            None
        }
    }

    /// The commanded voltage after the supply limit.
    pub fn saturate(&self, vin_v: f64) -> f64 {
        match self.supply_voltage_v {
            Some(vmax) => vin_v.clamp(-vmax, vmax),
            None => vin_v,
        }
    }

    /// The efficiency factor on the motor torque: η when the motor delivers power to its
    /// output (`power_w` ≥ 0), 1/η when the output drives the motor.
    pub fn efficiency_factor(&self, power_w: f64) -> f64 {
        if power_w >= 0.0 {
            self.gearbox_efficiency
        } else {
            1.0 / self.gearbox_efficiency
        }
    }

    /// The terminal voltage at which the motor puts `torque_nm` on its gearbox output shaft
    /// turning at `omega1_rad_s`, in steady state (before the supply limit), V.
    ///
    /// From the motor's own equations (thesis eqs. 6–7, with the inductance and the
    /// gearbox efficiency of the rotor equations above): the output torque is e·g·KT·i and,
    /// once L·i' = 0, V = R·i + g·KT·ω1. Hence i = τ/(e·g·KT) with e the efficiency factor
    /// of the power direction τ·ω1, and V = R·τ/(e·g·KT) + g·KT·ω1: the stall voltage of τ
    /// plus the back-EMF of ω1. With e = 1 this is V = τ/(g·KT/R) + g·KT·ω1.
    pub fn voltage_for_output_torque(&self, torque_nm: f64, omega1_rad_s: f64) -> f64 {
        let e = self.efficiency_factor(torque_nm * omega1_rad_s);
        self.resistance_ohm * torque_nm / (e * self.gk()) + self.gk() * omega1_rad_s
    }
}

/// Friction at the gearbox output (where the thesis found it dominates at low speed and low
/// torque, section 5, figures 8–9).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DriveFriction {
    /// τc: Coulomb (sliding) friction torque, N·m.
    pub coulomb_nm: f64,
    /// τs: static (breakaway) friction torque, N·m (≥ τc).
    pub static_nm: f64,
    /// bv: viscous drive friction, N·m·s/rad.
    pub viscous_nms_per_rad: f64,
}

impl DriveFriction {
    /// No friction.
    pub const NONE: DriveFriction = DriveFriction {
        coulomb_nm: 0.0,
        static_nm: 0.0,
        viscous_nms_per_rad: 0.0,
    };

    /// Whether there is any dry friction.
    pub fn has_dry(&self) -> bool {
        self.static_nm > 0.0 || self.coulomb_nm > 0.0
    }
}

/// The series element between the rotor and the joint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SeriesElement {
    /// A viscous damper B1, N·m·s/rad (the SVA).
    Damper {
        /// B1.
        b1: f64,
    },
    /// A torsional spring k, N·m/rad, with parallel damping c, N·m·s/rad (the SEA).
    Spring {
        /// k.
        k: f64,
        /// c.
        c: f64,
    },
}

impl SeriesElement {
    /// Torque on the joint from the rotor state x = [angle, ω1, i] and the joint speed ω2:
    /// `τ = cx·x + cz·ω2`. The angle state is θ1 for the damper and the twist φ for the
    /// spring.
    fn output(&self) -> (Vector3<f64>, f64) {
        match *self {
            SeriesElement::Damper { b1 } => (Vector3::new(0.0, b1, 0.0), -b1),
            SeriesElement::Spring { k, c } => (Vector3::new(k, c, 0.0), -c),
        }
    }

    /// The coefficient of ω2 in the angle state's derivative (φ' = ω1 − ω2 for the spring).
    fn angle_rate_from_omega2(&self) -> f64 {
        match self {
            SeriesElement::Damper { .. } => 0.0,
            SeriesElement::Spring { .. } => -1.0,
        }
    }

    /// Power the element dissipates at rotor speed ω1 and joint speed ω2, W.
    pub fn dissipation_w(&self, omega1: f64, omega2: f64) -> f64 {
        let d = omega1 - omega2;
        match *self {
            SeriesElement::Damper { b1 } => b1 * d * d,
            SeriesElement::Spring { c, .. } => c * d * d,
        }
    }

    /// Energy the element stores at wind-up `twist`, J.
    pub fn stored_j(&self, twist: f64) -> f64 {
        match *self {
            SeriesElement::Damper { .. } => 0.0,
            SeriesElement::Spring { k, .. } => 0.5 * k * twist * twist,
        }
    }
}

/// What holds a motor's terminals and gearbox output: the drive, nothing, or a brake (the
/// faults and the protective stop of [`crate::sim`] set it; a run starts `Driven`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Terminals {
    /// The drive applies the terminal voltage (0 V: shorted).
    #[default]
    Driven,
    /// Open terminals: no current flows, so there is neither motor torque nor back-EMF
    /// braking; the rotor free-wheels on its inertia and friction.
    Open,
    /// A mechanical brake locks the gearbox output (ω1 = 0 from the substep it engages);
    /// the terminals are shorted.
    Braked,
}

/// The mutable rotor state (gearbox output side).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RotorState {
    /// θ1, gearbox output angle, rad.
    pub theta1_rad: f64,
    /// φ = θ1 − θ2, the spring's wind-up, rad (a state of its own for the SEA, integrated
    /// with the same θ-method as ω1 so that the spring sees a second-order twist; the joint
    /// angle itself comes from the multibody's first-order position update).
    pub twist_rad: f64,
    /// ω1, gearbox output speed, rad/s.
    pub omega1_rad_s: f64,
    /// Motor current, A (a state when L > 0, else its quasi-static value).
    pub current_a: f64,
    /// Dry friction torque acting on the rotor over the last substep, N·m (positive opposes
    /// positive ω1).
    pub friction_nm: f64,
    /// The efficiency factor used over the last substep.
    pub efficiency_factor: f64,
    /// What holds the terminals and the gearbox output.
    pub terminals: Terminals,
}

const TH: usize = 0;
const W: usize = 1;
const I: usize = 2;

/// A prepared substep: `x⁺ = p + q·ω2⁺`, and what finishing needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RotorPending {
    p: Vector3<f64>,
    q: Vector3<f64>,
    friction_nm: f64,
    efficiency_factor: f64,
    current_saturated: Option<f64>,
}

/// The joint load over the substep from a prepared rotor: `τ̄ = force − damping·ω2⁺`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AffineTorque {
    /// Explicit part, N·m.
    pub force: f64,
    /// Implicit coefficient, N·m·s/rad.
    pub damping: f64,
}

/// Everything the θ-step needs besides the state.
pub struct RotorInputs {
    /// Limited terminal voltage at the start and end of the substep, V.
    pub vin_v: (f64, f64),
    /// Joint speed ω2 at the start of the substep.
    pub omega2: f64,
    /// Substep, s.
    pub h: f64,
    /// θ of the θ-method.
    pub theta: f64,
}

/// Prepares one θ-method substep of a rotor coupled to its joint by `series`.
pub fn prepare(
    drive: &MotorGearbox,
    friction: &DriveFriction,
    series: &SeriesElement,
    s: &RotorState,
    u: &RotorInputs,
) -> (AffineTorque, RotorPending) {
    prepare_with(drive, friction, series, s, u, true)
}

/// [`prepare`], with the scalar damper path allowed or not (`fast`; the tests compare the
/// two).
fn prepare_with(
    drive: &MotorGearbox,
    friction: &DriveFriction,
    series: &SeriesElement,
    s: &RotorState,
    u: &RotorInputs,
    fast: bool,
) -> (AffineTorque, RotorPending) {
    let (h, th) = (u.h, u.theta);
    let jd = drive.jd_kgm2();
    let gk = drive.gk();
    // Open terminals pin the current at zero, inductance or not: the current limit's
    // branch with a limit of 0 A (no motor torque, no back-EMF term).
    let open = s.terminals == Terminals::Open;
    let braked = s.terminals == Terminals::Braked;
    let inductive = drive.inductance_h > 0.0 && !open;
    let v_theta = (1.0 - th) * u.vin_v.0 + th * u.vin_v.1;
    let angle = match series {
        SeriesElement::Damper { .. } => s.theta1_rad,
        SeriesElement::Spring { .. } => s.twist_rad,
    };
    let x = Vector3::new(angle, s.omega1_rad_s, s.current_a);

    // Motor torque regime at the start of the substep: efficiency direction and current limit.
    let i_now = if open {
        0.0
    } else if inductive {
        s.current_a
    } else {
        drive.quasi_static_current_a(u.vin_v.0, s.omega1_rad_s)
    };
    let e = drive.efficiency_factor(gk * i_now * s.omega1_rad_s);
    let saturated = match drive.current_limit_a {
        _ if open => Some(0.0),
        Some(imax) if !inductive && i_now.abs() > imax => Some(imax.copysign(i_now)),
        _ => None,
    };
    if let SeriesElement::Damper { b1 } = *series {
        if fast && !inductive && !open && !braked && saturated.is_none() && !friction.has_dry() {
            return prepare_damper(drive, friction, b1, s, u, e, v_theta);
        }
    }

    let mut a = Matrix3::zeros();
    let mut g0 = Vector3::zeros();
    a[(TH, W)] = 1.0;
    if inductive {
        let l = drive.inductance_h;
        a[(I, I)] = -drive.resistance_ohm / l;
        a[(I, W)] = -gk / l;
        g0[I] = v_theta / l;
        a[(W, I)] = e * gk / jd;
    } else if let Some(isat) = saturated {
        g0[W] = e * gk * isat / jd;
    } else {
        a[(W, W)] = -e * drive.beff_nms_per_rad() / jd;
        g0[W] = e * drive.torque_per_volt_nm_per_v() * v_theta / jd;
    }
    a[(W, W)] -= friction.viscous_nms_per_rad / jd;
    // Series element: its torque on the rotor is −(cx·x + cz·z).
    let (cx, cz) = series.output();
    for c in 0..3 {
        a[(W, c)] -= cx[c] / jd;
    }
    // How ω2 enters the rotor equations: through the series element on ω1' and, for the
    // spring, on the twist rate.
    let mut e_z = Vector3::zeros();
    e_z[W] = -cz / jd;
    e_z[TH] = series.angle_rate_from_omega2();
    let z0 = u.omega2;

    let id = Matrix3::identity();
    let mut m = id - a * (th * h);
    if !inductive {
        // The current is algebraic: pin its slot so the 3×3 solve ignores it.
        m.set_row(I, &nalgebra::RowVector3::new(0.0, 0.0, 1.0));
    }
    let mut r0 = (id + a * ((1.0 - th) * h)) * x + g0 * h + e_z * ((1.0 - th) * z0 * h);
    let mut qv = e_z * (h * th);
    if !inductive {
        r0[I] = 0.0;
        qv[I] = 0.0;
    }

    // The closed-form 3×3 inverse (nalgebra's cofactor formula): the matrix is I − θh·A with
    // one row possibly pinned, far from singular, and an LU with pivoting cost twice as much
    // in this, the hottest actuator call (once or twice per actuator per substep). Without
    // inductance the current's row is pinned to (0, 0, 1), so the matrix is block
    // triangular, [M₂ m; 0 1], and its inverse [M₂⁻¹ −M₂⁻¹·m; 0 1] needs only the 2×2
    // block's.
    let inverse = |m: &Matrix3<f64>| {
        if m[(I, TH)] == 0.0 && m[(I, W)] == 0.0 && m[(I, I)] == 1.0 {
            let (a, b, c, d) = (m[(TH, TH)], m[(TH, W)], m[(W, TH)], m[(W, W)]);
            let det = a * d - b * c;
            if det == 0.0 {
                return Matrix3::identity();
            }
            let (ia, ib, ic, id) = (d / det, -b / det, -c / det, a / det);
            let (e, f) = (m[(TH, I)], m[(W, I)]);
            let mut inv = Matrix3::identity();
            inv[(TH, TH)] = ia;
            inv[(TH, W)] = ib;
            inv[(TH, I)] = -(ia * e + ib * f);
            inv[(W, TH)] = ic;
            inv[(W, W)] = id;
            inv[(W, I)] = -(ic * e + id * f);
            inv
        } else {
            m.try_inverse().unwrap_or_else(Matrix3::identity)
        }
    };
    let solve = |m: &Matrix3<f64>, r: &Vector3<f64>| inverse(m) * r;
    let mut friction_nm = 0.0;
    if braked {
        // The brake holds the output: ω1⁺ = 0, whatever the torques (the brake torque is
        // what it takes; a brake that slips is not modelled).
        m.set_row(W, &nalgebra::RowVector3::new(0.0, 1.0, 0.0));
        r0[W] = 0.0;
        qv[W] = 0.0;
    } else if friction.has_dry() {
        // Try sticking: ω1⁺ = 0, with the joint speed predicted unchanged.
        let mut ms = m;
        ms.set_row(W, &nalgebra::RowVector3::new(0.0, 1.0, 0.0));
        let mut rs = r0 + qv * u.omega2;
        rs[W] = 0.0;
        let xs = solve(&ms, &rs);
        let x_th = x * (1.0 - th) + xs * th;
        let needed = jd * ((a * x_th + g0 + e_z * z0)[W] + s.omega1_rad_s / h);
        if needed.abs() <= friction.static_nm.max(friction.coulomb_nm) {
            m = ms;
            r0[W] = 0.0;
            qv[W] = 0.0;
            friction_nm = needed;
        } else {
            friction_nm = friction.coulomb_nm.copysign(needed);
            r0[W] -= h * friction_nm / jd;
        }
    }
    let inv = inverse(&m);
    let p = inv * r0;
    let q = inv * qv;
    // τ̄ = cx·[(1−θ)x + θx⁺] + cz·[(1−θ)ω2 + θω2⁺], with x⁺ = p + q·ω2⁺.
    let force = cx.dot(&(x * (1.0 - th) + p * th)) + cz * (1.0 - th) * z0;
    let damping = -(th * cx.dot(&q) + th * cz);
    (
        AffineTorque { force, damping },
        RotorPending {
            p,
            q,
            friction_nm,
            efficiency_factor: e,
            current_saturated: saturated,
        },
    )
}

/// [`prepare`] for the common SVA case — a damper, no inductance, driven terminals, no
/// current saturation and no dry friction — in scalars. Why: there the 3×3 system is
/// block triangular with one non-trivial entry, and the general matrix path was the
/// costliest call of the substep (about 500 instructions per actuator). Every operation
/// is the general path's, in the same order, without the products with its structural
/// zeros, so the two agree to the bit (`damper_fast_path_equals_the_general_solve`).
fn prepare_damper(
    drive: &MotorGearbox,
    friction: &DriveFriction,
    b1: f64,
    s: &RotorState,
    u: &RotorInputs,
    e: f64,
    v_theta: f64,
) -> (AffineTorque, RotorPending) {
    let (h, th) = (u.h, u.theta);
    let jd = drive.jd_kgm2();
    let mut a_ww = -e * drive.beff_nms_per_rad() / jd;
    a_ww -= friction.viscous_nms_per_rad / jd;
    a_ww -= b1 / jd;
    let g0_w = e * drive.torque_per_volt_nm_per_v() * v_theta / jd;
    let ez_w = b1 / jd;
    let z0 = u.omega2;
    let s1 = (1.0 - th) * h;
    let r0_th = s.theta1_rad + s1 * s.omega1_rad_s;
    let r0_w = (1.0 + a_ww * s1) * s.omega1_rad_s + g0_w * h + ez_w * ((1.0 - th) * z0 * h);
    let qv_w = ez_w * (h * th);
    // I − θh·A is [[1, −θh], [0, d]] on (θ1, ω1).
    let d = 1.0 - a_ww * (th * h);
    let (ib, id) = (th * h / d, 1.0 / d);
    let p = Vector3::new(r0_th + ib * r0_w, id * r0_w, 0.0);
    let q = Vector3::new(ib * qv_w, id * qv_w, 0.0);
    let force = b1 * (s.omega1_rad_s * (1.0 - th) + p[W] * th) + -b1 * (1.0 - th) * z0;
    let damping = -(th * (b1 * q[W]) + th * -b1);
    (
        AffineTorque { force, damping },
        RotorPending {
            p,
            q,
            friction_nm: 0.0,
            efficiency_factor: e,
            current_saturated: None,
        },
    )
}

/// Finishes the substep once the joint speed at its end is known; `vin_end_v` is the
/// limited voltage at the end (for the quasi-static current).
pub fn finish(
    drive: &MotorGearbox,
    series: &SeriesElement,
    s: &mut RotorState,
    pe: &RotorPending,
    omega2_new: f64,
    theta2_new: f64,
    vin_end_v: f64,
) {
    let x = pe.p + pe.q * omega2_new;
    match series {
        SeriesElement::Damper { .. } => s.theta1_rad = x[TH],
        SeriesElement::Spring { .. } => {
            s.twist_rad = x[TH];
            s.theta1_rad = theta2_new + x[TH];
        }
    }
    s.omega1_rad_s = x[W];
    s.current_a = if s.terminals == Terminals::Open {
        0.0
    } else if drive.inductance_h > 0.0 {
        x[I]
    } else if let Some(isat) = pe.current_saturated {
        isat
    } else {
        drive.quasi_static_current_a(vin_end_v, x[W])
    };
    s.friction_nm = pe.friction_nm;
    s.efficiency_factor = pe.efficiency_factor;
}

/// The torque the series element puts on the joint, N·m.
pub fn series_torque(series: &SeriesElement, s: &RotorState, omega2: f64) -> f64 {
    let (cx, cz) = series.output();
    let angle = match series {
        SeriesElement::Damper { .. } => s.theta1_rad,
        SeriesElement::Spring { .. } => s.twist_rad,
    };
    cx.dot(&Vector3::new(angle, s.omega1_rad_s, s.current_a)) + cz * omega2
}

/// Closed-form response of a rotor coupled through a linear series element of admittance
/// `ke(s)` (torque per speed difference: B1 for a damper, k/s + c for a spring) to a bench
/// load (Jl, B2), with a lossless gearbox and no dry friction:
///
/// ```text
/// (s·Jd + Beff + bv)·ω1 = (g·KT/R)·Vin − ke·(ω1 − ω2)
/// (s·Jl + B2)·ω2       = ke·(ω1 − ω2)
/// ```
///
/// Returns (ω1/Vin, ω2/Vin, τ/Vin) with τ = ke·(ω1 − ω2). With ke = B1 this is the thesis's
/// eqs. 10–12.
pub fn series_transfer(
    drive: &MotorGearbox,
    viscous_nms_per_rad: f64,
    ke: nalgebra::Complex<f64>,
    jl_kgm2: f64,
    b2_nms_per_rad: f64,
    s: nalgebra::Complex<f64>,
) -> (
    nalgebra::Complex<f64>,
    nalgebra::Complex<f64>,
    nalgebra::Complex<f64>,
) {
    let rotor = s * drive.jd_kgm2() + drive.beff_nms_per_rad() + viscous_nms_per_rad;
    let load = s * jl_kgm2 + b2_nms_per_rad;
    let d = rotor * load + ke * (rotor + load);
    let kv = drive.torque_per_volt_nm_per_v();
    let w1 = (load + ke) * kv / d;
    let w2 = ke * kv / d;
    (w1, w2, ke * (w1 - w2))
}

/// Shorted-motor (Vin = 0) output impedance of a rotor behind a series element of
/// admittance `ke(s)`: the torque the environment needs per joint speed,
/// `Z = ke·(s·Jd + Beff + bv)/(s·Jd + Beff + bv + ke)` (thesis eq. 21 with ke = B1).
pub fn series_impedance(
    drive: &MotorGearbox,
    viscous_nms_per_rad: f64,
    ke: nalgebra::Complex<f64>,
    s: nalgebra::Complex<f64>,
) -> nalgebra::Complex<f64> {
    let rotor = s * drive.jd_kgm2() + drive.beff_nms_per_rad() + viscous_nms_per_rad;
    ke * rotor / (rotor + ke)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small deterministic generator (SplitMix64), so the test needs no crate.
    fn uniform(state: &mut u64, lo: f64, hi: f64) -> f64 {
        *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = *state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        lo + (hi - lo) * (z >> 11) as f64 / (1u64 << 53) as f64
    }

    #[test]
    fn damper_fast_path_equals_the_general_solve() {
        let mut rng = 7_u64;
        let mut scalar = 0;
        for _ in 0..20_000 {
            let drive = MotorGearbox {
                gear_ratio: uniform(&mut rng, 1.0, 300.0),
                torque_constant_nm_per_a: uniform(&mut rng, 0.005, 0.2),
                resistance_ohm: uniform(&mut rng, 0.3, 150.0),
                inductance_h: 0.0,
                rotor_inertia_kgm2: uniform(&mut rng, 1e-8, 1e-4),
                gearbox_inertia_kgm2: uniform(&mut rng, 0.0, 1e-3),
                supply_voltage_v: None,
                current_limit_a: if uniform(&mut rng, 0.0, 1.0) < 0.5 {
                    None
                } else {
                    Some(uniform(&mut rng, 1.0, 100.0))
                },
                gearbox_efficiency: uniform(&mut rng, 0.5, 1.0),
            };
            let friction = DriveFriction {
                viscous_nms_per_rad: uniform(&mut rng, 0.0, 0.5),
                ..DriveFriction::NONE
            };
            let series = SeriesElement::Damper {
                b1: uniform(&mut rng, 0.01, 20.0),
            };
            let s = RotorState {
                theta1_rad: uniform(&mut rng, -3.0, 3.0),
                omega1_rad_s: uniform(&mut rng, -20.0, 20.0),
                ..RotorState::default()
            };
            let u = RotorInputs {
                vin_v: (
                    uniform(&mut rng, -48.0, 48.0),
                    uniform(&mut rng, -48.0, 48.0),
                ),
                omega2: uniform(&mut rng, -20.0, 20.0),
                h: uniform(&mut rng, 1e-5, 4e-3),
                theta: if uniform(&mut rng, 0.0, 1.0) < 0.5 {
                    0.5
                } else {
                    1.0
                },
            };
            let fast = prepare_with(&drive, &friction, &series, &s, &u, true);
            let general = prepare_with(&drive, &friction, &series, &s, &u, false);
            let bits = |v: &Vector3<f64>| v.map(|x| (x + 0.0).to_bits());
            assert_eq!(fast.0.force.to_bits(), general.0.force.to_bits());
            assert_eq!(fast.0.damping.to_bits(), general.0.damping.to_bits());
            assert_eq!(bits(&fast.1.p), bits(&general.1.p));
            assert_eq!(bits(&fast.1.q), bits(&general.1.q));
            assert_eq!(fast.1.efficiency_factor, general.1.efficiency_factor);
            assert_eq!(fast.1.current_saturated, general.1.current_saturated);
            scalar += usize::from(general.1.current_saturated.is_none());
        }
        // Most draws are below the current limit, so they took the scalar path.
        assert!(scalar > 15_000, "{scalar} of 20000 on the scalar path");
    }
}
