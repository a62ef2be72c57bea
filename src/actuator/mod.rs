//! Actuator models: what drives each joint.
//!
//! Each actuator is an immutable parameter set ([`ActuatorModel`]) and a mutable state
//! ([`ActuatorState`]) that a step advances. All of them share one motor + gearbox
//! description ([`motor::MotorGearbox`]) so that a comparison changes only the series
//! element:
//!
//! | actuator | file | series element | shorted impedance Z(s) |
//! |---|---|---|---|
//! | `sva` | [`sva`] | damper B1 | B1·(s·Jd + Beff)/(s·Jd + Beff + B1) (eq. 21) |
//! | `stiff` | [`stiff`] | none (rigid) | s·Jd + Beff |
//! | `sea` | [`sea`] | spring k (+ c) | k·(s·Jd + Beff)/(s²·Jd + s·Beff + k) |
//! | `ideal` | [`ideal`] | – | 0 |
//!
//! An actuator meets the multibody through one affine law per substep, [`JointLoad`]: the
//! torque it puts on its joint is `force − damping·ω2⁺`, where ω2⁺ is the joint speed at the
//! end of the substep. The multibody solves ω2⁺ with that damping implicit, and the actuator
//! then finishes its own state from the ω2⁺ it got, so actuator and link are advanced as one
//! implicit system.

pub mod ideal;
pub mod motor;
pub mod sea;
pub mod stiff;
pub mod sva;
pub mod thesis;

use ideal::IdealParams;
use motor::{MotorGearbox, RotorInputs, RotorPending, RotorState, SeriesElement};
use nalgebra::Complex;
use sea::SeaParams;
use stiff::{StiffParams, StiffPending, StiffState};
use sva::SvaParams;

/// How the actuator–joint coupling (and the joint's own viscous damping) is integrated over
/// a substep: the θ-method on the linear coupling terms.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CouplingScheme {
    /// θ = 1/2 (Crank–Nicolson): second order, A-stable. A very stiff coupling
    /// (B1·h/J ≫ 1) is damped slowly from step to step, but stays bounded.
    #[default]
    Trapezoidal,
    /// θ = 1: first order, L-stable: stiff modes are removed in one step.
    BackwardEuler,
}

impl CouplingScheme {
    /// The scenario spelling (`[integration] coupling`).
    pub fn name(self) -> &'static str {
        match self {
            CouplingScheme::Trapezoidal => "trapezoidal",
            CouplingScheme::BackwardEuler => "backward_euler",
        }
    }

    /// The θ of the θ-method.
    pub fn theta(self) -> f64 {
        match self {
            CouplingScheme::Trapezoidal => 0.5,
            CouplingScheme::BackwardEuler => 1.0,
        }
    }

    /// The scheme's order of accuracy in h for a linear coupling.
    pub fn order(self) -> u32 {
        match self {
            CouplingScheme::Trapezoidal => 2,
            CouplingScheme::BackwardEuler => 1,
        }
    }
}

/// The torque an actuator puts on its joint over the next substep,
/// `τ = force − damping·ω2⁺` (N·m, N·m·s/rad; or N, N·s/m on a prismatic joint).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct JointLoad {
    /// Explicit part, N·m.
    pub force: f64,
    /// Implicit viscous coefficient, N·m·s/rad (≥ 0).
    pub damping: f64,
}

/// The actuator kinds, by their scenario and CLI names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum ActuatorKind {
    /// No actuator.
    None,
    /// Ideal torque source.
    Ideal,
    /// Stiff geared motor.
    Stiff,
    /// Series viscous actuator.
    Sva,
    /// Series elastic actuator.
    Sea,
}

impl ActuatorKind {
    /// Every kind, in the order tables list them.
    pub const ALL: [ActuatorKind; 5] = [
        ActuatorKind::Sva,
        ActuatorKind::Stiff,
        ActuatorKind::Sea,
        ActuatorKind::Ideal,
        ActuatorKind::None,
    ];

    /// The name used in scenarios, on the command line and in outputs.
    pub fn name(self) -> &'static str {
        match self {
            ActuatorKind::None => "none",
            ActuatorKind::Ideal => "ideal",
            ActuatorKind::Stiff => "stiff",
            ActuatorKind::Sva => "sva",
            ActuatorKind::Sea => "sea",
        }
    }

    /// The kind with this name.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.name() == name)
    }
}

/// The actuator on one joint (immutable parameters).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ActuatorModel {
    /// No actuator: the joint is passive.
    None,
    /// The ideal torque source.
    Ideal(IdealParams),
    /// The stiff geared motor.
    Stiff(StiffParams),
    /// A series viscous actuator (thesis eqs. 5–8).
    Sva(SvaParams),
    /// A series elastic actuator.
    Sea(SeaParams),
}

/// The mutable state of one actuator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ActuatorState {
    /// A passive joint or an ideal source has no state.
    None,
    /// Stiff actuator state.
    Stiff(StiffState),
    /// SVA or SEA rotor state.
    Rotor(RotorState),
}

impl ActuatorState {
    /// What holds the terminals (`Driven` for an actuator without a motor state: a passive
    /// joint or the ideal source, which has no terminals or gearbox to hold).
    pub fn terminals(&self) -> motor::Terminals {
        match self {
            ActuatorState::None => motor::Terminals::Driven,
            ActuatorState::Stiff(s) => s.terminals,
            ActuatorState::Rotor(r) => r.terminals,
        }
    }

    /// Opens, brakes or drives the terminals from the next substep on (no effect on a
    /// state without a motor).
    pub fn set_terminals(&mut self, t: motor::Terminals) {
        match self {
            ActuatorState::None => {}
            ActuatorState::Stiff(s) => s.terminals = t,
            ActuatorState::Rotor(r) => r.terminals = t,
        }
    }
}

/// What an actuator remembers between preparing a substep and finishing it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Pending {
    /// Nothing to finish.
    None,
    /// A rotor's affine response.
    Rotor(RotorPending),
    /// The stiff actuator's.
    Stiff(StiffPending),
}

/// Quantities an actuator reports, for logging and metrics.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ActuatorOutputs {
    /// Motor terminal voltage after the supply limit, V.
    pub vin_v: f64,
    /// Gearbox output speed ω1, rad/s (= ω2 for the stiff actuator).
    pub omega1_rad_s: f64,
    /// Gearbox output angle θ1, rad (= θ2 for the stiff actuator).
    pub theta1_rad: f64,
    /// Torque the actuator puts on its joint, N·m.
    pub tau_nm: f64,
    /// Motor current, A.
    pub current_a: f64,
    /// Dry friction torque at the gearbox output, N·m (rotor actuators).
    pub friction_nm: f64,
}

/// Instantaneous power flows of an actuator, W, and its stored energy, J.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PowerFlows {
    /// Electrical power in, Vin·i.
    pub electrical_w: f64,
    /// Mechanical power into the joint, τ·ω2.
    pub mechanical_w: f64,
    /// Dissipated: R·i², series damping, drive friction (dry and viscous), gearbox loss.
    pub dissipated_w: f64,
    /// Stored: ½·Jd·ω1² + ½·L·i² + spring energy.
    pub stored_j: f64,
}

impl ActuatorModel {
    /// Its kind.
    pub fn kind(&self) -> ActuatorKind {
        match self {
            ActuatorModel::None => ActuatorKind::None,
            ActuatorModel::Ideal(_) => ActuatorKind::Ideal,
            ActuatorModel::Stiff(_) => ActuatorKind::Stiff,
            ActuatorModel::Sva(_) => ActuatorKind::Sva,
            ActuatorModel::Sea(_) => ActuatorKind::Sea,
        }
    }

    /// A short name for tables and logs.
    pub fn kind_name(&self) -> &'static str {
        self.kind().name()
    }

    /// The motor and gearbox, if any.
    pub fn drive(&self) -> Option<&MotorGearbox> {
        match self {
            ActuatorModel::None => None,
            ActuatorModel::Ideal(p) => Some(&p.drive),
            ActuatorModel::Stiff(p) => Some(&p.drive),
            ActuatorModel::Sva(p) => Some(&p.drive),
            ActuatorModel::Sea(p) => Some(&p.drive),
        }
    }

    fn rotor(&self) -> Option<(&MotorGearbox, &motor::DriveFriction, SeriesElement)> {
        match self {
            ActuatorModel::Sva(p) => Some((&p.drive, &p.friction, p.series())),
            ActuatorModel::Sea(p) => Some((&p.drive, &p.friction, p.series())),
            _ => None,
        }
    }

    /// Limits a commanded voltage by the supply (0 V for a passive joint).
    pub fn saturate(&self, vin_v: f64) -> f64 {
        self.drive().map_or(0.0, |d| d.saturate(vin_v))
    }

    /// The terminal voltage (before the supply limit) that makes this actuator put
    /// `tau_d_nm` on its joint in steady state, from the actuator's own equations and what
    /// a robot measures: its encoder ω1 (in `state`) and the joint speed `omega2_rad_s`.
    ///
    /// Steady state means the actuator's own derivatives are zero (ω1' = 0, i' = 0, the
    /// spring's wind-up rate zero); the motor then puts e·g·KT·i on its output shaft, and
    /// [`MotorGearbox::voltage_for_output_torque`] gives the voltage for a shaft torque. Per
    /// kind, the shaft torque τm that makes the joint torque τ_d:
    ///
    /// - `ideal`: τ = (g·KT/R)·Vin (see [`ideal`]), so V = τ_d/(g·KT/R). No back-EMF term:
    ///   the source has none, and adding g·KT·ω would be a negative damping −Beff·ω2.
    /// - `sva`: eq. 7 with ω1' = 0 gives e·g·KT·i − bv·ω1 = B1·(ω1 − ω2) = τ (eq. 9; the
    ///   steady state of eqs. 14–16), so τm = τ_d + bv·ω1 at the encoder's ω1.
    /// - `sea`: the same rotor balance with the spring torque k·φ + c·(ω1 − ω2) = τ:
    ///   τm = τ_d + bv·ω1, ω1 the motor-side speed.
    /// - `stiff`: the gearbox output is the joint (ω1 = ω2): τ = τm − bv·ω2 − Jd·ω2', so at
    ///   constant speed τm = τ_d + bv·ω2. The reflected inertia Jd is not fed forward: it
    ///   needs the joint acceleration, which a robot only gets by differentiating its
    ///   encoder twice, and over-compensating it makes a negative inertia; it is part of
    ///   the stiff actuator's own impedance s·Jd.
    /// - `none`: 0 V.
    ///
    /// Dry friction (τc, τs) is not compensated: at rest its direction is undetermined,
    /// and a compensation by the sign of a measured speed chatters and pushes the joint
    /// when that sign is wrong. So under τ_d = 0 the joint feels what the actuator is
    /// without its motor's damping: 0 (ideal), s·Jd plus dry friction (stiff), and the
    /// rotor inertia behind the series element, ke·s·Jd/(s·Jd + ke) with ke = B1 or
    /// k/s + c (sva, sea) — each at most its shorted impedance, never a negative damping.
    pub fn voltage_for_torque(
        &self,
        state: &ActuatorState,
        tau_d_nm: f64,
        omega2_rad_s: f64,
    ) -> f64 {
        match (self, state) {
            (ActuatorModel::None, _) => 0.0,
            (ActuatorModel::Ideal(p), _) => tau_d_nm / p.drive.torque_per_volt_nm_per_v(),
            (ActuatorModel::Stiff(p), _) => p.drive.voltage_for_output_torque(
                tau_d_nm + p.friction.viscous_nms_per_rad * omega2_rad_s,
                omega2_rad_s,
            ),
            (ActuatorModel::Sva(_) | ActuatorModel::Sea(_), ActuatorState::Rotor(r)) => {
                let Some((d, f, _)) = self.rotor() else {
                    return 0.0;
                };
                let w1 = r.omega1_rad_s;
                d.voltage_for_output_torque(tau_d_nm + f.viscous_nms_per_rad * w1, w1)
            }
            _ => 0.0,
        }
    }

    /// Inertia the actuator adds to its joint, kg·m² (only the stiff actuator's Jd).
    pub fn armature_kgm2(&self) -> f64 {
        match self {
            ActuatorModel::Stiff(p) => p.armature_kgm2(),
            _ => 0.0,
        }
    }

    /// Dry friction the multibody must put on the joint this substep, N·m (the stiff
    /// actuator's drive friction; the rotor actuators handle theirs themselves).
    pub fn joint_dry_friction_nm(&self, omega2: f64) -> f64 {
        match self {
            ActuatorModel::Stiff(p) => p.dry_friction_nm(omega2),
            _ => 0.0,
        }
    }

    /// The initial state with gearbox output speed `omega1_rad_s` and angle `theta1_rad`.
    pub fn initial_state(&self, omega1_rad_s: f64, theta1_rad: f64) -> ActuatorState {
        match self {
            ActuatorModel::None | ActuatorModel::Ideal(_) => ActuatorState::None,
            ActuatorModel::Stiff(p) => ActuatorState::Stiff(StiffState {
                efficiency_factor: p.drive.gearbox_efficiency,
                ..Default::default()
            }),
            ActuatorModel::Sva(_) | ActuatorModel::Sea(_) => ActuatorState::Rotor(RotorState {
                theta1_rad,
                twist_rad: 0.0,
                omega1_rad_s,
                current_a: 0.0,
                friction_nm: 0.0,
                efficiency_factor: 1.0,
                terminals: motor::Terminals::Driven,
            }),
        }
    }

    /// Prepares a substep of length `h` from the joint speed now and the limited
    /// voltages at the start and end of the substep; returns the joint load and what
    /// [`ActuatorModel::finish`] needs.
    pub fn prepare(
        &self,
        state: &ActuatorState,
        vin_v: (f64, f64),
        omega2: f64,
        h: f64,
        scheme: CouplingScheme,
    ) -> (JointLoad, Pending) {
        let theta = scheme.theta();
        match (self, state) {
            (ActuatorModel::Ideal(p), _) => {
                let v = (1.0 - theta) * vin_v.0 + theta * vin_v.1;
                (
                    JointLoad {
                        force: p.torque_nm(v),
                        damping: 0.0,
                    },
                    Pending::None,
                )
            }
            (ActuatorModel::Stiff(p), ActuatorState::Stiff(s)) => {
                let (load, pe) = p.prepare(s, vin_v, omega2, h, theta);
                (load, Pending::Stiff(pe))
            }
            (_, ActuatorState::Rotor(s)) => {
                let Some((d, f, series)) = self.rotor() else {
                    return (JointLoad::default(), Pending::None);
                };
                let u = RotorInputs {
                    vin_v,
                    omega2,
                    h,
                    theta,
                };
                let (t, pe) = motor::prepare(d, f, &series, s, &u);
                (
                    JointLoad {
                        force: t.force,
                        damping: t.damping,
                    },
                    Pending::Rotor(pe),
                )
            }
            _ => (JointLoad::default(), Pending::None),
        }
    }

    /// Finishes the substep once the joint speed and angle at its end are known.
    pub fn finish(
        &self,
        state: &mut ActuatorState,
        pending: &Pending,
        omega2_new: f64,
        theta2_new: f64,
        vin_end_v: f64,
        h: f64,
    ) {
        match (self, state, pending) {
            (ActuatorModel::Stiff(p), ActuatorState::Stiff(s), Pending::Stiff(pe)) => {
                p.finish(s, pe, omega2_new, vin_end_v, h)
            }
            (_, ActuatorState::Rotor(s), Pending::Rotor(pe)) => {
                if let Some((d, _, series)) = self.rotor() {
                    motor::finish(d, &series, s, pe, omega2_new, theta2_new, vin_end_v);
                }
            }
            _ => {}
        }
    }

    /// Reported quantities for the state, with the joint at `omega2`, `theta2` and the
    /// command `vin_v` (before the supply limit).
    pub fn outputs(
        &self,
        state: &ActuatorState,
        vin_v: f64,
        omega2: f64,
        theta2: f64,
    ) -> ActuatorOutputs {
        let vin = self.saturate(vin_v);
        match (self, state) {
            (ActuatorModel::Ideal(p), _) => ActuatorOutputs {
                vin_v: vin,
                omega1_rad_s: omega2,
                theta1_rad: theta2,
                tau_nm: p.torque_nm(vin),
                current_a: 0.0,
                friction_nm: 0.0,
            },
            (ActuatorModel::Stiff(p), ActuatorState::Stiff(s)) => ActuatorOutputs {
                vin_v: vin,
                omega1_rad_s: omega2,
                theta1_rad: theta2,
                tau_nm: p.torque_nm(s, omega2),
                current_a: s.current_a,
                friction_nm: 0.0,
            },
            (_, ActuatorState::Rotor(s)) => {
                let tau = self.rotor().map_or(0.0, |(_, _, series)| {
                    motor::series_torque(&series, s, omega2)
                });
                ActuatorOutputs {
                    vin_v: vin,
                    omega1_rad_s: s.omega1_rad_s,
                    theta1_rad: s.theta1_rad,
                    tau_nm: tau,
                    current_a: s.current_a,
                    friction_nm: s.friction_nm,
                }
            }
            _ => ActuatorOutputs::default(),
        }
    }

    /// Power flows and stored energy at the reported state (see [`PowerFlows`]).
    pub fn power(&self, state: &ActuatorState, o: &ActuatorOutputs, omega2: f64) -> PowerFlows {
        let mech = o.tau_nm * omega2;
        match (self, state) {
            (ActuatorModel::Ideal(_), _) => PowerFlows {
                electrical_w: mech,
                mechanical_w: mech,
                dissipated_w: 0.0,
                stored_j: 0.0,
            },
            (ActuatorModel::Stiff(p), ActuatorState::Stiff(s)) => {
                let d = &p.drive;
                let i = s.current_a;
                let bv = p.friction.viscous_nms_per_rad;
                PowerFlows {
                    electrical_w: o.vin_v * i,
                    mechanical_w: mech,
                    dissipated_w: d.resistance_ohm * i * i
                        + (1.0 - s.efficiency_factor) * d.gk() * i * omega2
                        + bv * omega2 * omega2,
                    stored_j: 0.5 * d.jd_kgm2() * omega2 * omega2 + 0.5 * d.inductance_h * i * i,
                }
            }
            (_, ActuatorState::Rotor(s)) => {
                let Some((d, f, series)) = self.rotor() else {
                    return PowerFlows::default();
                };
                let (i, w1) = (s.current_a, s.omega1_rad_s);
                PowerFlows {
                    electrical_w: o.vin_v * i,
                    mechanical_w: mech,
                    dissipated_w: d.resistance_ohm * i * i
                        + (1.0 - s.efficiency_factor) * d.gk() * i * w1
                        + series.dissipation_w(w1, omega2)
                        + s.friction_nm * w1
                        + f.viscous_nms_per_rad * w1 * w1,
                    stored_j: 0.5 * d.jd_kgm2() * w1 * w1
                        + 0.5 * d.inductance_h * i * i
                        + series.stored_j(s.twist_rad),
                }
            }
            _ => PowerFlows::default(),
        }
    }

    /// Shorted-motor output impedance Z(jω) seen at the joint (N·m·s/rad), from the closed
    /// form of each actuator (lossless gearbox, no dry friction).
    pub fn impedance_shorted(&self, s: Complex<f64>) -> Complex<f64> {
        match self {
            ActuatorModel::None => Complex::new(0.0, 0.0),
            ActuatorModel::Ideal(p) => p.impedance_shorted(s),
            ActuatorModel::Stiff(p) => p.impedance_shorted(s),
            ActuatorModel::Sva(p) => motor::series_impedance(
                &p.drive,
                p.friction.viscous_nms_per_rad,
                Complex::new(p.b1_nms_per_rad, 0.0),
                s,
            ),
            ActuatorModel::Sea(p) => p.impedance_shorted(s),
        }
    }

    /// (ω2/Vin, τ/Vin) of the actuator on a bench load (Jl, B2), closed form.
    pub fn transfer(&self, jl_kgm2: f64, b2: f64, s: Complex<f64>) -> (Complex<f64>, Complex<f64>) {
        match self {
            ActuatorModel::None => (Complex::new(0.0, 0.0), Complex::new(0.0, 0.0)),
            ActuatorModel::Ideal(p) => p.transfer(jl_kgm2, b2, s),
            ActuatorModel::Stiff(p) => p.transfer(jl_kgm2, b2, s),
            ActuatorModel::Sva(p) => {
                let (_, w2, tau) = motor::series_transfer(
                    &p.drive,
                    p.friction.viscous_nms_per_rad,
                    Complex::new(p.b1_nms_per_rad, 0.0),
                    jl_kgm2,
                    b2,
                    s,
                );
                (w2, tau)
            }
            ActuatorModel::Sea(p) => p.transfer(jl_kgm2, b2, s),
        }
    }
}
