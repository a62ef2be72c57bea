//! Controllers: they see only a [`Measurement`] and produce [`JointCommand`]s, so the same
//! code drives the simulator, a mock, a replayed log and a real drive on the network.
//!
//! Per joint, one of:
//! - **open loop**: the scenario's Vin profile (what `svasim run` applies);
//! - **damper-torque feedback** ([`TorqueLoop`]): τ̂ = B1·(ω̂1 − ω̂2) from the two encoders
//!   (thesis section 5, proposed future work), and a PI loop with anti-windup on the torque
//!   error, plus a model feedforward;
//! - **joint impedance** ([`ImpedanceParams`]): τ_ref = K·(θ_ref − θ2) − D·ω̂2 on top of the
//!   torque loop.
//!
//! Time is the drive's sample clock (`Measurement::t_s`) from the first sample on, so a
//! controller runs the same against a simulated, replayed or real-time drive.

pub mod io;
pub mod pi;
pub mod rehab;

use crate::signal::estimator::{DamperTorqueEstimator, TorqueEstimate};
use crate::signal::profile::Profile as Command;
use io::{JointCommand, JointMeasurement, Measurement};
use pi::Pi;

/// The motor model the torque feedforward inverts (thesis eq. 7 at quasi-steady state).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotorModel {
    /// g·KT: gearbox-output torque per amp and back-EMF per gearbox-output speed,
    /// N·m/A = V·s/rad.
    pub gkt_nm_per_a: f64,
    /// R: terminal resistance, Ω.
    pub resistance_ohm: f64,
}

/// Parameters of the damper-torque loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TorqueLoopParams {
    /// B1 the estimate assumes, N·m·s/rad.
    pub b1_nms_per_rad: f64,
    /// Proportional gain, V per N·m of torque error.
    pub kp_v_per_nm: f64,
    /// Integral gain, V per N·m·s.
    pub ki_v_per_nm_s: f64,
    /// Output limit |Vin| (anti-windup), V.
    pub max_voltage_v: f64,
    /// Bandwidth of the encoder differentiators, Hz.
    pub estimator_bandwidth_hz: f64,
    /// Model feedforward, if enabled: Vin_ff = τ_ref·R/(g·KT) + g·KT·ω̂1 (the stall voltage
    /// for the torque plus the back-EMF at the measured gearbox speed, from eq. 7 with
    /// dω1/dt = 0), so the PI only corrects what the model misses.
    pub feedforward: Option<MotorModel>,
}

/// Parameters of the joint impedance law.
#[derive(Debug, Clone, PartialEq)]
pub struct ImpedanceParams {
    /// Virtual stiffness K, N·m/rad.
    pub stiffness_nm_per_rad: f64,
    /// Virtual damping D, N·m·s/rad.
    pub damping_nms_per_rad: f64,
    /// |τ_ref| limit, N·m, if any.
    pub max_torque_nm: Option<f64>,
    /// The equilibrium θ_ref(t), rad.
    pub target_rad: Command,
}

/// What controls one joint (resolved from the scenario).
#[derive(Debug, Clone, PartialEq)]
pub enum ControllerSpec {
    /// No actuator: 0 V.
    Passive,
    /// The Vin profile, open loop; the torque is still estimated for the log when B1 is
    /// known (`Some((B1, bandwidth_hz))`).
    OpenLoop {
        /// The Vin profile.
        vin: Command,
        /// B1 and filter bandwidth for the logged estimate.
        estimate: Option<(f64, f64)>,
    },
    /// Damper-torque feedback to a torque profile (N·m).
    Torque {
        /// τ_ref(t), N·m.
        target_nm: Command,
        /// The loop.
        params: TorqueLoopParams,
    },
    /// Joint impedance on top of the torque loop.
    Impedance {
        /// The impedance law.
        law: ImpedanceParams,
        /// The inner torque loop.
        params: TorqueLoopParams,
    },
}

impl ControllerSpec {
    /// A short name for tables and logs.
    pub fn kind_name(&self) -> &'static str {
        match self {
            ControllerSpec::Passive => "passive",
            ControllerSpec::OpenLoop { .. } => "open_loop",
            ControllerSpec::Torque { .. } => "torque",
            ControllerSpec::Impedance { .. } => "impedance",
        }
    }
}

/// The damper-torque loop: τ̂ from the encoders, PI with anti-windup on τ_ref − τ̂.
#[derive(Debug, Clone, PartialEq)]
pub struct TorqueLoop {
    params: TorqueLoopParams,
    estimator: DamperTorqueEstimator,
    pi: Pi,
}

impl TorqueLoop {
    /// A loop at rest.
    pub fn new(params: TorqueLoopParams) -> Self {
        TorqueLoop {
            estimator: DamperTorqueEstimator::new(
                params.b1_nms_per_rad,
                params.estimator_bandwidth_hz,
            ),
            pi: Pi::new(
                params.kp_v_per_nm,
                params.ki_v_per_nm_s,
                params.max_voltage_v,
            ),
            params,
        }
    }

    /// Updates the estimate from a fresh sample taken `dt_s` after the previous one.
    pub fn observe(&mut self, m: &JointMeasurement, dt_s: f64) -> TorqueEstimate {
        self.estimator.update(m.theta1_rad, m.theta2_rad, dt_s)
    }

    /// The terminal voltage for `tau_ref_nm`, from the latest estimate.
    pub fn voltage(&mut self, tau_ref_nm: f64, dt_s: f64) -> f64 {
        let est = self.estimator.last();
        let ff = self.params.feedforward.map_or(0.0, |m| {
            tau_ref_nm * m.resistance_ohm / m.gkt_nm_per_a + m.gkt_nm_per_a * est.omega1_rad_s
        });
        self.pi.update(tau_ref_nm - est.tau_nm, ff, dt_s)
    }

    /// The latest estimate.
    pub fn estimate(&self) -> TorqueEstimate {
        self.estimator.last()
    }
}

/// What a joint's controller logs each period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointControlState {
    /// ω̂1, rad/s (NaN without an estimator).
    pub omega1_rad_s: f64,
    /// ω̂2, rad/s (NaN without an estimator).
    pub omega2_rad_s: f64,
    /// τ̂, N·m (NaN without an estimator).
    pub tau_nm: f64,
    /// τ_ref, N·m (NaN in open loop).
    pub tau_ref_nm: f64,
}

enum JointLaw {
    Passive,
    OpenLoop {
        vin: Command,
        estimator: Option<DamperTorqueEstimator>,
    },
    Torque {
        target_nm: Command,
        inner: TorqueLoop,
    },
    Impedance {
        law: ImpedanceParams,
        inner: TorqueLoop,
    },
}

/// One controller per joint, stepped together once per control period.
pub struct JointControllers {
    joints: Vec<JointLaw>,
    states: Vec<JointControlState>,
    t0_s: Option<f64>,
    last_sample_s: Option<f64>,
}

impl JointControllers {
    /// The controllers of `specs`, one per joint in driver order, at rest.
    pub fn new(specs: &[ControllerSpec]) -> Self {
        let joints = specs
            .iter()
            .map(|s| match s.clone() {
                ControllerSpec::Passive => JointLaw::Passive,
                ControllerSpec::OpenLoop { vin, estimate } => JointLaw::OpenLoop {
                    vin,
                    estimator: estimate.map(|(b1, bw)| DamperTorqueEstimator::new(b1, bw)),
                },
                ControllerSpec::Torque { target_nm, params } => JointLaw::Torque {
                    target_nm,
                    inner: TorqueLoop::new(params),
                },
                ControllerSpec::Impedance { law, params } => JointLaw::Impedance {
                    law,
                    inner: TorqueLoop::new(params),
                },
            })
            .collect::<Vec<_>>();
        let nan = JointControlState {
            omega1_rad_s: f64::NAN,
            omega2_rad_s: f64::NAN,
            tau_nm: f64::NAN,
            tau_ref_nm: f64::NAN,
        };
        JointControllers {
            states: vec![nan; joints.len()],
            joints,
            t0_s: None,
            last_sample_s: None,
        }
    }

    /// The commands for measurement `m`. A stale sample (`fresh = false`) does not update
    /// the estimators: the commands follow the profile time on the latest estimate.
    pub fn update(&mut self, m: &Measurement) -> Vec<JointCommand> {
        let t0 = *self.t0_s.get_or_insert(m.t_s);
        let t = m.t_s - t0;
        let dt = match (m.fresh, self.last_sample_s) {
            (true, Some(prev)) => m.t_s - prev,
            _ => 0.0,
        };
        if m.fresh {
            self.last_sample_s = Some(m.t_s);
        }
        let mut out = Vec::with_capacity(self.joints.len());
        for ((law, jm), st) in self
            .joints
            .iter_mut()
            .zip(&m.joints)
            .zip(self.states.iter_mut())
        {
            let (vin, est, tau_ref) = match law {
                JointLaw::Passive => (0.0, None, f64::NAN),
                JointLaw::OpenLoop { vin, estimator } => {
                    let est = estimator.as_mut().map(|e| {
                        if m.fresh {
                            e.update(jm.theta1_rad, jm.theta2_rad, dt)
                        } else {
                            e.last()
                        }
                    });
                    (vin.value(t), est, f64::NAN)
                }
                JointLaw::Torque { target_nm, inner } => {
                    let est = if m.fresh {
                        inner.observe(jm, dt)
                    } else {
                        inner.estimate()
                    };
                    let tau_ref = target_nm.value(t);
                    (inner.voltage(tau_ref, dt), Some(est), tau_ref)
                }
                JointLaw::Impedance { law, inner } => {
                    let est = if m.fresh {
                        inner.observe(jm, dt)
                    } else {
                        inner.estimate()
                    };
                    let mut tau_ref = law.stiffness_nm_per_rad
                        * (law.target_rad.value(t) - jm.theta2_rad)
                        - law.damping_nms_per_rad * est.omega2_rad_s;
                    if let Some(max) = law.max_torque_nm {
                        tau_ref = tau_ref.clamp(-max, max);
                    }
                    (inner.voltage(tau_ref, dt), Some(est), tau_ref)
                }
            };
            let e = est.unwrap_or(TorqueEstimate {
                omega1_rad_s: f64::NAN,
                omega2_rad_s: f64::NAN,
                tau_nm: f64::NAN,
            });
            *st = JointControlState {
                omega1_rad_s: e.omega1_rad_s,
                omega2_rad_s: e.omega2_rad_s,
                tau_nm: e.tau_nm,
                tau_ref_nm: tau_ref,
            };
            out.push(JointCommand::Voltage(vin));
        }
        out
    }

    /// Multiplies the feedback gains of joint `j`'s controller by `factor` (a gain fault):
    /// the torque loop's kp and ki, and the impedance's K and D. Open loop and passive
    /// joints have none.
    pub fn scale_gains(&mut self, j: usize, factor: f64) {
        let scale_loop = |inner: &mut TorqueLoop| {
            inner.pi.kp *= factor;
            inner.pi.ki *= factor;
        };
        match self.joints.get_mut(j) {
            Some(JointLaw::Torque { inner, .. }) => scale_loop(inner),
            Some(JointLaw::Impedance { law, inner }) => {
                law.stiffness_nm_per_rad *= factor;
                law.damping_nms_per_rad *= factor;
                scale_loop(inner);
            }
            _ => {}
        }
    }

    /// What joint `j`'s controller estimated and targeted in the last update.
    pub fn state(&self, j: usize) -> JointControlState {
        self.states[j]
    }
}
