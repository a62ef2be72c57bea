//! The JSON files svasim writes, as types: a run's summary, a comparison, a sweep, an
//! identification and a drive session. Each file carries [`SCHEMA_VERSION`]; readers (the
//! tests among them) deserialize the same types, and `deny_unknown_fields` makes a field
//! that one side does not know an error instead of a silent loss. `docs/outputs.md`
//! documents every field.
//!
//! A number that is not finite (a diverged state, a ratio with a zero denominator) is
//! written as `null`, as JSON has no NaN; it is read back as NaN ([`nan_if_null`]).

use crate::actuator::thesis;
use crate::analysis::compare::Variant;
use crate::analysis::identify::{Identification, ModelFit, StepFit};
use crate::analysis::metrics::{SafetyReport, Violation};
use crate::analysis::outcome::{Divergence, RunOutcome};
use crate::analysis::summary::{rel_error, Steady, SteadyComparison};
use crate::analysis::sweep::{SweepPoint, SweepResult};
use crate::control::ControllerSpec;
use crate::hw::report::{DriverReport, HardwareReport};
use crate::hw::session::{DriveLog, DriveOptions, DriveStats, StepTarget};
use crate::hw::SafetyEvent;
use crate::scenario::patient::PatientSetup;
use crate::scenario::Scenario;
use crate::sim::stepping::{AccuracyReport, Method};
use crate::sim::task::{JointTask, TaskReport};
use serde::{Deserialize, Deserializer, Serialize};
use std::collections::BTreeMap;

/// The version of every JSON schema below; raised when a field changes meaning, is renamed
/// or removed (adding an optional field does not raise it).
pub const SCHEMA_VERSION: u32 = 1;

/// Reads a number written by svasim: `null` stands for a value that was not finite.
pub fn nan_if_null<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// Objects keyed by name (joints, cuffs): sorted by name.
pub type ByName<T> = BTreeMap<String, T>;

/// A limit crossed, or the divergence as a violation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ViolationJson {
    /// When, s.
    pub t_s: f64,
    /// What was crossed, e.g. `cuff forearm: force (transient)`.
    pub what: String,
    /// The value reached, in the limit's unit (null when not finite).
    #[serde(deserialize_with = "nan_if_null")]
    pub value: f64,
    /// The limit (null for a divergence, which has none).
    pub limit: Option<f64>,
}

impl ViolationJson {
    fn new(v: &Violation) -> Self {
        ViolationJson {
            t_s: v.t_s,
            what: v.what.clone(),
            value: v.value,
            limit: v.limit.is_finite().then_some(v.limit),
        }
    }
}

/// Where and why a run diverged.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DivergenceJson {
    /// Time of the first non-finite or runaway state, s.
    pub t_s: f64,
    /// Which quantity, e.g. `joint elbow: omega2_rad_s`.
    pub what: String,
    /// Its value (null when not finite).
    #[serde(deserialize_with = "nan_if_null")]
    pub value: f64,
}

impl DivergenceJson {
    fn new(d: &Divergence) -> Self {
        DivergenceJson {
            t_s: d.t_s,
            what: d.what.clone(),
            value: d.value,
        }
    }
}

/// The verdict of one run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VerdictJson {
    /// `PASS`, `FAIL` or `NOT_APPLICABLE` (no patient, so no safety limits; the run's own
    /// integrity was still checked).
    pub result: String,
    /// The first violation: the divergence if the run diverged, else the earliest limit.
    pub first_violation: Option<ViolationJson>,
    /// Every violation in time order, the divergence last.
    pub violations: Vec<ViolationJson>,
    /// Whether the run diverged.
    pub diverged: bool,
    /// What was checked at every state.
    pub checked: String,
    /// States checked: one per substep, plus the initial state.
    pub states_checked: usize,
}

impl VerdictJson {
    /// The verdict of `o`.
    pub fn new(o: &RunOutcome) -> Self {
        let div = o.divergence.as_ref().map(Divergence::violation);
        let earlier = o.safety.iter().flat_map(|r| r.violations.iter());
        VerdictJson {
            result: o.verdict().as_str().into(),
            first_violation: o.first_violation().as_ref().map(ViolationJson::new),
            violations: earlier
                .chain(div.as_ref())
                .map(ViolationJson::new)
                .collect(),
            diverged: o.divergence.is_some(),
            checked: o.checked.into(),
            states_checked: o.states_checked,
        }
    }
}

/// One actuated joint's task figures.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointTaskJson {
    /// max |q_ref − q| in the window, rad (null without a reference).
    pub tracking_error_max_rad: Option<f64>,
    /// RMS of q_ref − q over the window, rad (null without a reference).
    pub tracking_error_rms_rad: Option<f64>,
    /// Fraction of the window at the supply-voltage limit.
    pub supply_limit_fraction: f64,
    /// Fraction of the window at the current limit.
    pub current_limit_fraction: f64,
    /// Fraction of the window at either limit.
    pub saturated_fraction: f64,
}

/// Whether the robot did its task.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskJson {
    /// Whether every joint tracked within the limit and stayed off its limits.
    pub achieved: bool,
    /// Why not, one line per failed check.
    pub shortfalls: Vec<String>,
    /// The window judged, s.
    pub window_s: [f64; 2],
    /// The tracking-error limit applied, rad.
    pub tracking_error_limit_rad: f64,
    /// The saturation-fraction limit applied.
    pub saturation_limit_fraction: f64,
    /// Per actuated joint.
    pub joints: ByName<JointTaskJson>,
}

impl TaskJson {
    /// The task report `t`.
    pub fn new(t: &TaskReport) -> Self {
        let joints = t
            .joints
            .iter()
            .zip(&t.saturated_fraction)
            .map(|((name, jt), &sat): (&(String, JointTask), &f64)| {
                (
                    name.clone(),
                    JointTaskJson {
                        tracking_error_max_rad: jt.tracking_error_max_rad,
                        tracking_error_rms_rad: jt.tracking_error_rms_rad,
                        supply_limit_fraction: jt.supply_limit_fraction,
                        current_limit_fraction: jt.current_limit_fraction,
                        saturated_fraction: sat,
                    },
                )
            })
            .collect();
        TaskJson {
            achieved: t.achieved,
            shortfalls: t.shortfalls.clone(),
            window_s: t.window_s,
            tracking_error_limit_rad: t.tracking_error_limit_rad,
            saturation_limit_fraction: t.saturation_limit_fraction,
            joints,
        }
    }
}

/// One cuff's ISO/TS 15066 figures and the limits they were judged against.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CuffJson {
    /// The body region of its limits.
    pub region: String,
    /// Peak force, N.
    #[serde(deserialize_with = "nan_if_null")]
    pub peak_force_n: f64,
    /// RMS force over the run, N.
    #[serde(deserialize_with = "nan_if_null")]
    pub rms_force_n: f64,
    /// Peak pressure, N/cm².
    #[serde(deserialize_with = "nan_if_null")]
    pub peak_pressure_n_per_cm2: f64,
    /// Energy transferred to the patient through the cuff, J.
    #[serde(deserialize_with = "nan_if_null")]
    pub transferred_energy_j: f64,
    /// Peak energy stored in the cuff's contact, J.
    #[serde(deserialize_with = "nan_if_null")]
    pub peak_contact_energy_j: f64,
    /// Peak torque the cuff applies, N·m.
    #[serde(deserialize_with = "nan_if_null")]
    pub peak_torque_nm: f64,
    /// Force limit, N.
    pub force_limit_n: Option<f64>,
    /// Pressure limit, N/cm².
    pub pressure_limit_n_per_cm2: Option<f64>,
    /// Contact-energy limit, J.
    pub contact_energy_limit_j: Option<f64>,
}

/// One contact pair's figures (a pair that touched at least once).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactJson {
    /// The ISO/TS 15066 body region it is judged by (null: no body, e.g. robot–table).
    pub region: Option<String>,
    /// `transient` or `quasi_static` (clamped, or longer than `quasi_static_after_s`).
    pub class: String,
    /// Whether the body part was clamped between two surfaces.
    pub clamped: bool,
    /// First touch, s.
    pub first_t_s: f64,
    /// Time in contact, s.
    pub duration_s: f64,
    /// Longest single contact, s.
    pub longest_s: f64,
    /// Peak force, N, and when.
    #[serde(deserialize_with = "nan_if_null")]
    pub peak_force_n: f64,
    /// When the peak force was reached, s.
    pub peak_force_t_s: f64,
    /// The force limit of the peak's class, N.
    pub force_limit_n: Option<f64>,
    /// Peak pressure F_n / patch area, N/cm².
    #[serde(deserialize_with = "nan_if_null")]
    pub peak_pressure_n_per_cm2: f64,
    /// Its limit, N/cm².
    pub pressure_limit_n_per_cm2: Option<f64>,
    /// Peak energy in the region F_n²/(2k), J.
    #[serde(deserialize_with = "nan_if_null")]
    pub peak_energy_j: f64,
    /// Its limit, J.
    pub energy_limit_j: Option<f64>,
    /// Deepest penetration, m.
    pub peak_depth_m: f64,
}

impl ContactJson {
    /// The pairs of `scn` that touched, from their metrics (in pair order), by pair name.
    pub fn all(
        scn: &Scenario,
        metrics: &[crate::analysis::metrics::ContactMetrics],
    ) -> Option<ByName<ContactJson>> {
        let setup = scn.contact.as_ref()?;
        Some(
            setup
                .pairs
                .iter()
                .zip(metrics)
                .filter_map(|(info, m)| {
                    let first_t_s = m.first_t_s?;
                    Some((
                        info.name.clone(),
                        ContactJson {
                            region: info.region.map(|r| r.name().to_string()),
                            class: if m.quasi_static {
                                "quasi_static"
                            } else {
                                "transient"
                            }
                            .into(),
                            clamped: m.clamped,
                            first_t_s,
                            duration_s: m.duration_s,
                            longest_s: m.longest_s,
                            peak_force_n: m.peak_force_n,
                            peak_force_t_s: m.peak_force_t_s,
                            force_limit_n: m.force_limit_n,
                            peak_pressure_n_per_cm2: m.peak_pressure_n_per_cm2,
                            pressure_limit_n_per_cm2: m.pressure_limit_n_per_cm2,
                            peak_energy_j: m.peak_energy_j,
                            energy_limit_j: m.energy_limit_j,
                            peak_depth_m: m.peak_depth_m,
                        },
                    ))
                })
                .collect(),
        )
    }
}

/// One patient joint's figures.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PatientJointJson {
    /// Peak torque the robot applies about it, N·m.
    #[serde(deserialize_with = "nan_if_null")]
    pub peak_interaction_torque_nm: f64,
    /// Peak speed, rad/s.
    #[serde(deserialize_with = "nan_if_null")]
    pub peak_speed_rad_s: f64,
    /// Largest excursion past its range of motion, rad.
    #[serde(deserialize_with = "nan_if_null")]
    pub max_rom_excursion_rad: f64,
}

/// The hand path's deviation from the unassisted reach, m.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TransparencyJson {
    /// Largest distance, m.
    pub hand_path_deviation_max_m: f64,
    /// RMS distance, m.
    pub hand_path_deviation_rms_m: f64,
}

/// The patient part of a run: cuffs, patient joints and transparency.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PatientJson {
    /// Per cuff.
    pub cuffs: ByName<CuffJson>,
    /// Per patient joint.
    pub patient_joints: ByName<PatientJointJson>,
    /// With a reaching patient.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub transparency: Option<TransparencyJson>,
}

impl PatientJson {
    /// The safety report `r` of a run of `scn`, with the hand path deviation (max, RMS).
    pub fn new(scn: &Scenario, r: &SafetyReport, transparency: Option<(f64, f64)>) -> Self {
        let mut cuffs = ByName::new();
        let mut patient_joints = ByName::new();
        if let Some(setup) = &scn.patient {
            for (c, cm) in setup.cuffs.iter().enumerate() {
                let m = &r.cuffs[c];
                let l = scn.safety.cuffs.get(c);
                cuffs.insert(
                    cm.name.clone(),
                    CuffJson {
                        region: cm.region.name().into(),
                        peak_force_n: m.peak_force_n,
                        rms_force_n: m.rms_force_n,
                        peak_pressure_n_per_cm2: m.peak_pressure_n_per_cm2,
                        transferred_energy_j: m.transferred_energy_j,
                        peak_contact_energy_j: m.peak_contact_energy_j,
                        peak_torque_nm: m.peak_torque_nm,
                        force_limit_n: l.map(|l| l.force_limit_n),
                        pressure_limit_n_per_cm2: l.map(|l| l.pressure_limit_n_per_cm2),
                        contact_energy_limit_j: l.map(|l| l.contact_energy_limit_j),
                    },
                );
            }
            for (i, pj) in setup.model.joints.iter().enumerate() {
                let m = &r.joints[i];
                patient_joints.insert(
                    pj.name.clone(),
                    PatientJointJson {
                        peak_interaction_torque_nm: m.peak_interaction_torque_nm,
                        peak_speed_rad_s: m.peak_speed_rad_s,
                        max_rom_excursion_rad: m.max_rom_excursion_rad,
                    },
                );
            }
        }
        PatientJson {
            cuffs,
            patient_joints,
            transparency: transparency.map(|(max, rms)| TransparencyJson {
                hand_path_deviation_max_m: max,
                hand_path_deviation_rms_m: rms,
            }),
        }
    }
}

/// What the stepping method estimated of its own error.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ErrorEstimateJson {
    /// The accumulated estimate of the joint-angle error, rad (null if not estimated).
    pub accumulated_rad: Option<f64>,
    /// The largest local estimate, rad.
    pub local_max_rad: f64,
    /// Steps that had an estimate.
    pub estimated_steps: u64,
    /// Steps.
    pub steps: u64,
    /// Base substeps taken in all.
    pub base_substeps: u64,
    /// Steps split by the adaptive method.
    pub splits: u64,
    /// Pieces accepted above the tolerance at the smallest split.
    pub unresolved_steps: u64,
    /// End-stop impacts located.
    pub stop_contacts: u64,
    /// `dopri5`: steps taken by the extrapolated method because a robot joint was at an
    /// end stop (absent in files from before them: 0).
    #[serde(default)]
    pub stop_steps: u64,
    /// The base substeps of those steps, included in `base_substeps`.
    #[serde(default)]
    pub stop_step_substeps: u64,
    /// `dopri5`: steps taken by the extrapolated method because the motion was too stiff
    /// for the explicit step (absent in files from before them: 0).
    #[serde(default)]
    pub stiff_steps: u64,
    /// The base substeps of those steps and of the explicit attempts they replaced,
    /// included in `base_substeps`.
    #[serde(default)]
    pub stiff_step_substeps: u64,
    /// `dopri5`: when the first step too stiff for it began, s (absent if none was).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stiff_from_s: Option<f64>,
    /// `dopri5`: the checks of the dominant eigenvalue made during the run, where its
    /// stiffness screen read high (0 in files from before them).
    #[serde(default)]
    pub stiffness_checks: u64,
    /// Pieces of steps ended where a patient behaviour switched (absent in files from
    /// before them: 0).
    #[serde(default)]
    pub behaviour_switches: u64,
    /// Whether the run warned about its accuracy.
    pub warning: bool,
}

/// The stepping method of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SteppingJson {
    /// `euler`, `extrapolated`, `adaptive` or `dopri5`.
    pub method: String,
    /// Its order in the rigid-body motion.
    pub order: u32,
    /// The accumulated estimate above which the run warns, rad.
    pub warn_error_rad: f64,
    /// The adaptive method's tolerance, rad.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tolerance_rad: Option<f64>,
    /// Absent for a run that diverged.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error_estimate: Option<ErrorEstimateJson>,
}

impl SteppingJson {
    /// The stepping of `scn` and what `accuracy` reports of it.
    pub fn new(scn: &Scenario, accuracy: Option<&AccuracyReport>) -> Self {
        let st = &scn.stepping;
        SteppingJson {
            method: st.method.name().into(),
            order: st.method.order(),
            warn_error_rad: st.warn_error_rad,
            tolerance_rad: match st.method {
                Method::Adaptive { tolerance_rad, .. } => Some(tolerance_rad),
                _ => None,
            },
            error_estimate: accuracy.map(|a| ErrorEstimateJson {
                accumulated_rad: a.accumulated_rad(),
                local_max_rad: a.local_max_rad,
                estimated_steps: a.estimated_steps,
                steps: a.steps,
                base_substeps: a.base_substeps,
                splits: a.splits,
                unresolved_steps: a.unresolved,
                stop_contacts: a.stop_contacts,
                stop_steps: a.stop_steps,
                stop_step_substeps: a.stop_step_substeps,
                stiff_steps: a.stiff_steps,
                stiff_step_substeps: a.stiff_step_substeps,
                stiff_from_s: a.stiff_from_s,
                stiffness_checks: a.stiffness_checks,
                behaviour_switches: a.behaviour_switches,
                warning: a.warns(st.warn_error_rad),
            }),
        }
    }
}

/// One cuff's misalignment at t = 0.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CuffRegistrationJson {
    /// Robot cuff point to the patient segment, m.
    pub distance_m: f64,
    /// Robot cuff point to the stated patient point, m.
    pub point_distance_m: f64,
    /// The tolerance it was checked against, m.
    pub tolerance_m: f64,
}

/// How the patient was placed against the robot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RegistrationJson {
    /// `as_given` or `fit`.
    pub place_patient: String,
    /// Per cuff.
    pub cuffs: ByName<CuffRegistrationJson>,
}

impl RegistrationJson {
    /// The registration of `p`.
    pub fn new(p: &PatientSetup) -> Self {
        RegistrationJson {
            place_patient: p.place_patient.name().into(),
            cuffs: p
                .registration
                .iter()
                .map(|r| {
                    (
                        r.name.clone(),
                        CuffRegistrationJson {
                            distance_m: r.distance_m,
                            point_distance_m: r.point_distance_m,
                            tolerance_m: r.tolerance_m,
                        },
                    )
                })
                .collect(),
        }
    }
}

/// ω1, ω2, τ at the end of a bench run or from the closed form.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SteadyJson {
    /// ω1, rad/s.
    #[serde(deserialize_with = "nan_if_null")]
    pub omega1_rad_s: f64,
    /// ω2, rad/s.
    #[serde(deserialize_with = "nan_if_null")]
    pub omega2_rad_s: f64,
    /// τ, N·m.
    #[serde(deserialize_with = "nan_if_null")]
    pub tau_nm: f64,
    /// ω2/ω1 (eq. 17).
    #[serde(deserialize_with = "nan_if_null")]
    pub omega2_over_omega1: f64,
}

impl SteadyJson {
    fn new(s: &Steady) -> Self {
        SteadyJson {
            omega1_rad_s: s.omega1_rad_s,
            omega2_rad_s: s.omega2_rad_s,
            tau_nm: s.tau_nm,
            omega2_over_omega1: s.ratio(),
        }
    }
}

/// Relative errors of the simulated steady state against eqs. 14–17.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RelErrorJson {
    /// Of ω1.
    #[serde(deserialize_with = "nan_if_null")]
    pub omega1: f64,
    /// Of ω2.
    #[serde(deserialize_with = "nan_if_null")]
    pub omega2: f64,
    /// Of τ.
    #[serde(deserialize_with = "nan_if_null")]
    pub tau: f64,
    /// Of ω2/ω1.
    #[serde(deserialize_with = "nan_if_null")]
    pub omega2_over_omega1: f64,
}

/// A bench joint's end state beside the thesis's closed form.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SteadyStateJson {
    /// B1, N·m·s/rad.
    pub b1_nms_per_rad: f64,
    /// B2 (the joint damping), N·m·s/rad.
    pub b2_nms_per_rad: f64,
    /// The command's final value, V.
    pub final_vin_v: Option<f64>,
    /// Whether the run had settled.
    pub settled: bool,
    /// The last simulated sample.
    pub simulated: SteadyJson,
    /// Eqs. 14–17, where they apply.
    pub analytic_eqs_14_17: Option<SteadyJson>,
    /// Under a speed backdrive, −τ/ω2 at the end, N·m·s/rad.
    pub backdrive_impedance_nms_per_rad: Option<f64>,
    /// Eq. 21 at s = 0, N·m·s/rad.
    #[serde(deserialize_with = "nan_if_null")]
    pub z_eq21_dc_nms_per_rad: f64,
    /// With the closed form.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rel_error: Option<RelErrorJson>,
}

impl SteadyStateJson {
    /// The comparison `c`.
    pub fn new(c: &SteadyComparison) -> Self {
        SteadyStateJson {
            b1_nms_per_rad: c.b1_nms_per_rad,
            b2_nms_per_rad: c.b2_nms_per_rad,
            final_vin_v: c.vin_v,
            settled: c.settled,
            simulated: SteadyJson::new(&c.simulated),
            analytic_eqs_14_17: c.analytic.as_ref().map(SteadyJson::new),
            backdrive_impedance_nms_per_rad: c.backdrive_impedance_nms_per_rad,
            z_eq21_dc_nms_per_rad: c.z_eq21_dc_nms_per_rad,
            rel_error: c.analytic.as_ref().map(|a| {
                let s = &c.simulated;
                RelErrorJson {
                    omega1: rel_error(s.omega1_rad_s, a.omega1_rad_s),
                    omega2: rel_error(s.omega2_rad_s, a.omega2_rad_s),
                    tau: rel_error(s.tau_nm, a.tau_nm),
                    omega2_over_omega1: rel_error(s.ratio(), a.ratio()),
                }
            }),
        }
    }
}

/// A joint's state at the end of the simulation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FinalJson {
    /// Drive voltage applied, V.
    #[serde(deserialize_with = "nan_if_null")]
    pub vin_v: f64,
    /// Drive voltage commanded, V.
    #[serde(deserialize_with = "nan_if_null")]
    pub vin_cmd_v: f64,
    /// Motor-side speed, rad/s.
    #[serde(deserialize_with = "nan_if_null")]
    pub omega1_rad_s: f64,
    /// Joint speed, rad/s.
    #[serde(deserialize_with = "nan_if_null")]
    pub omega2_rad_s: f64,
    /// Torque on the joint, N·m.
    #[serde(deserialize_with = "nan_if_null")]
    pub tau_nm: f64,
    /// Motor-side angle, rad.
    #[serde(deserialize_with = "nan_if_null")]
    pub theta1_rad: f64,
    /// Joint angle, rad.
    #[serde(deserialize_with = "nan_if_null")]
    pub theta2_rad: f64,
    /// Motor current, A.
    #[serde(deserialize_with = "nan_if_null")]
    pub current_a: f64,
}

/// One joint of a run summary.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointSummaryJson {
    /// Its actuator kind.
    pub actuator: String,
    /// Its joint damping, N·m·s/rad.
    pub damping_nms_per_rad: f64,
    /// Its state at `final_t_s`.
    #[serde(rename = "final")]
    pub final_state: FinalJson,
    /// For a bench scenario's SVA joint.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub steady_state: Option<SteadyStateJson>,
}

/// A text event of the run (a verdict, a limit crossed).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EventJson {
    /// When, s.
    pub t_s: f64,
    /// `INFO`, `WARN` or `ERROR`.
    pub level: String,
    /// What happened.
    pub text: String,
}

/// `<name>.summary.json`: what `svasim run` says of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunSummary {
    /// [`SCHEMA_VERSION`].
    pub schema_version: u32,
    /// The scenario's name.
    pub scenario: String,
    /// Its file.
    pub scenario_file: String,
    /// Its URDF.
    pub robot_file: String,
    /// Simulated time, s.
    pub duration_s: f64,
    /// Control period, s.
    pub dt_s: f64,
    /// Base substeps per period.
    pub substeps: u32,
    /// The actuator–link coupling of the base substep: `trapezoidal` or `backward_euler`.
    pub coupling: String,
    /// The multibody engine: `articulated` or `rapier`.
    pub engine: String,
    /// The stepping method and its error estimate.
    pub stepping: SteppingJson,
    /// Control periods.
    pub steps: usize,
    /// Rows logged.
    pub samples: usize,
    /// Steps between logged rows.
    pub log_every_n_steps: usize,
    /// Wall time of the simulation, s (the one field that differs between identical runs).
    pub wall_time_s: f64,
    /// False for a run that diverged (its files end at the divergence).
    pub complete: bool,
    /// Where and why it diverged.
    pub divergence: Option<DivergenceJson>,
    /// Time of the last state checked, s.
    pub final_t_s: f64,
    /// The verdict, checked at every substep.
    pub verdict: VerdictJson,
    /// Whether the robot did its task.
    pub task: TaskJson,
    /// Per scenario joint.
    pub joints: ByName<JointSummaryJson>,
    /// With a patient: per cuff.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cuffs: Option<ByName<CuffJson>>,
    /// With a patient: per patient joint.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub patient_joints: Option<ByName<PatientJointJson>>,
    /// With a reaching patient: the hand path's deviation from the unassisted reach.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub transparency: Option<TransparencyJson>,
    /// With a patient: how it was placed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub registration: Option<RegistrationJson>,
    /// With contact: every pair that touched, by `<shape>--<shape>`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub contacts: Option<ByName<ContactJson>>,
    /// Events in all (the recording holds every one).
    pub events_total: usize,
    /// The first events.
    pub events: Vec<EventJson>,
    /// With `[[faults]]`: each fault and when it fired.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub faults: Option<Vec<FaultJson>>,
    /// With `[[faults]]`: the run loop's protective stop.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub protective_stop: Option<ProtectiveStopJson>,
}

/// What a run's files say besides its outcome: rows and events written, logging interval.
#[derive(Debug, Clone, Default)]
pub struct Logged {
    /// Rows logged.
    pub samples: usize,
    /// Steps between rows.
    pub every: usize,
    /// Events in all.
    pub events_total: usize,
    /// The events kept for the summary.
    pub events: Vec<EventJson>,
}

impl RunSummary {
    /// The summary of a run of `scn` that ended with `outcome`; `cmp` the bench
    /// comparisons (empty otherwise); `wall_time_s` the simulation's wall time.
    pub fn new(
        scn: &Scenario,
        outcome: &RunOutcome,
        logged: Logged,
        cmp: &[SteadyComparison],
        wall_time_s: f64,
    ) -> Self {
        let joints = scn
            .joints
            .iter()
            .enumerate()
            .map(|(j, js)| {
                let last = outcome.final_joints.get(j).copied().unwrap_or_default();
                let entry = JointSummaryJson {
                    actuator: js.actuator.kind_name().into(),
                    damping_nms_per_rad: js.damping_nms_per_rad,
                    final_state: FinalJson {
                        vin_v: last.vin_v,
                        vin_cmd_v: last.vin_cmd_v,
                        omega1_rad_s: last.omega1_rad_s,
                        omega2_rad_s: last.omega2_rad_s,
                        tau_nm: last.tau_nm,
                        theta1_rad: last.theta1_rad,
                        theta2_rad: last.theta2_rad,
                        current_a: last.current_a,
                    },
                    steady_state: cmp
                        .iter()
                        .find(|c| c.joint == js.name)
                        .map(SteadyStateJson::new),
                };
                (js.name.clone(), entry)
            })
            .collect();
        let patient = outcome
            .safety
            .as_ref()
            .filter(|_| scn.patient.is_some())
            .map(|r| PatientJson::new(scn, r, outcome.transparency));
        let contacts = ContactJson::all(
            scn,
            outcome
                .safety
                .as_ref()
                .map_or(&outcome.unjudged_contacts[..], |r| &r.contacts[..]),
        );
        let (cuffs, patient_joints, transparency) = match patient {
            Some(p) => (Some(p.cuffs), Some(p.patient_joints), p.transparency),
            None => (None, None, None),
        };
        RunSummary {
            schema_version: SCHEMA_VERSION,
            scenario: scn.name.clone(),
            scenario_file: scn.source.display().to_string(),
            robot_file: scn.robot.source.display().to_string(),
            duration_s: scn.duration_s,
            dt_s: scn.dt_s,
            substeps: scn.substeps,
            coupling: scn.base_coupling().name().into(),
            engine: scn.engine.name().into(),
            stepping: SteppingJson::new(scn, outcome.accuracy.as_ref()),
            steps: scn.n_steps(),
            samples: logged.samples,
            log_every_n_steps: logged.every,
            wall_time_s,
            complete: outcome.complete(),
            divergence: outcome.divergence.as_ref().map(DivergenceJson::new),
            final_t_s: outcome.t_end_s,
            verdict: VerdictJson::new(outcome),
            task: TaskJson::new(&outcome.task),
            joints,
            cuffs,
            patient_joints,
            transparency,
            registration: scn.patient.as_ref().map(RegistrationJson::new),
            contacts,
            events_total: logged.events_total,
            events: logged.events,
            faults: outcome.protection.as_ref().map(|p| FaultJson::all(scn, p)),
            protective_stop: outcome.protection.as_ref().map(ProtectiveStopJson::new),
        }
    }
}

/// One variant of a comparison: how it ended.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VariantOutcomeJson {
    /// False if it diverged.
    pub complete: bool,
    /// Where and why.
    pub divergence: Option<DivergenceJson>,
    /// Its verdict.
    pub verdict: VerdictJson,
    /// Its task.
    pub task: TaskJson,
    /// Whether its figures count: complete and task achieved.
    pub counts: bool,
    /// With `[[faults]]`: its protective stop.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub protective_stop: Option<ProtectiveStopJson>,
}

/// `<name>.compare.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CompareReport {
    /// [`SCHEMA_VERSION`].
    pub schema_version: u32,
    /// The scenario's name.
    pub scenario: String,
    /// Its file.
    pub scenario_file: String,
    /// The actuator kinds, in the order run.
    pub actuators: Vec<String>,
    /// Per kind.
    pub outcomes: ByName<VariantOutcomeJson>,
    /// Per kind, per joint: the actuator metrics over every substep (null where a metric
    /// does not apply to the run).
    pub metrics: ByName<ByName<ByName<Option<f64>>>>,
    /// With a patient, per kind.
    pub safety: Option<ByName<PatientJson>>,
    /// With contact, per kind: the pairs that touched, as in a run's summary.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub contacts: Option<ByName<ByName<ContactJson>>>,
    /// Every variant ran to its end.
    pub complete: bool,
}

impl CompareReport {
    /// The comparison of `variants` of `scn`.
    pub fn new<L>(scn: &Scenario, variants: &[Variant<L>]) -> Self {
        let name = |v: &Variant<L>| v.kind.name().to_string();
        let outcomes = variants
            .iter()
            .map(|v| {
                let o = &v.outcome;
                let entry = VariantOutcomeJson {
                    complete: o.complete(),
                    divergence: o.divergence.as_ref().map(DivergenceJson::new),
                    verdict: VerdictJson::new(o),
                    task: TaskJson::new(&o.task),
                    counts: v.counts(),
                    protective_stop: o.protection.as_ref().map(ProtectiveStopJson::new),
                };
                (name(v), entry)
            })
            .collect();
        let metrics = variants
            .iter()
            .map(|v| {
                let joints = scn
                    .joints
                    .iter()
                    .enumerate()
                    .map(|(j, js)| {
                        let fields = v.metrics[j]
                            .fields()
                            .into_iter()
                            .map(|(k, x)| (k.to_string(), x))
                            .collect();
                        (js.name.clone(), fields)
                    })
                    .collect();
                (name(v), joints)
            })
            .collect();
        let safety = scn.patient.as_ref().map(|_| {
            variants
                .iter()
                .filter_map(|v| {
                    let r = v.outcome.safety.as_ref()?;
                    Some((name(v), PatientJson::new(scn, r, v.outcome.transparency)))
                })
                .collect()
        });
        let contacts = scn.contact.as_ref().map(|_| {
            variants
                .iter()
                .filter_map(|v| {
                    let o = &v.outcome;
                    let m = o
                        .safety
                        .as_ref()
                        .map_or(&o.unjudged_contacts[..], |r| &r.contacts[..]);
                    Some((name(v), ContactJson::all(scn, m)?))
                })
                .collect()
        });
        CompareReport {
            schema_version: SCHEMA_VERSION,
            scenario: scn.name.clone(),
            scenario_file: scn.source.display().to_string(),
            actuators: variants.iter().map(name).collect(),
            outcomes,
            metrics,
            safety,
            contacts,
            complete: variants.iter().all(|v| v.outcome.complete()),
        }
    }
}

/// A sweep point's cuff figures.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepCuffJson {
    /// Peak force, N.
    #[serde(deserialize_with = "nan_if_null")]
    pub peak_force_n: f64,
    /// RMS force, N.
    #[serde(deserialize_with = "nan_if_null")]
    pub rms_force_n: f64,
    /// Peak pressure, N/cm².
    #[serde(deserialize_with = "nan_if_null")]
    pub peak_pressure_n_per_cm2: f64,
    /// Peak contact energy, J.
    #[serde(deserialize_with = "nan_if_null")]
    pub peak_contact_energy_j: f64,
    /// Energy transferred, J.
    #[serde(deserialize_with = "nan_if_null")]
    pub transferred_energy_j: f64,
}

/// One grid point of a sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepPointJson {
    /// The value of each axis key, as written in the grid.
    pub settings: ByName<String>,
    /// A bench point's steady state per SVA joint.
    pub joints: ByName<SteadyStateJson>,
    /// False if it diverged.
    pub complete: bool,
    /// Where and why.
    pub divergence: Option<DivergenceJson>,
    /// Its verdict.
    pub verdict: VerdictJson,
    /// Its task.
    pub task: TaskJson,
    /// With a patient.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cuffs: Option<ByName<SweepCuffJson>>,
    /// With `[[faults]]`: the point's protective stop.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub protective_stop: Option<ProtectiveStopJson>,
}

impl SweepPointJson {
    fn new(p: &SweepPoint) -> Self {
        let o = &p.outcome;
        SweepPointJson {
            settings: p.settings.iter().cloned().collect(),
            joints: p
                .steady
                .iter()
                .map(|c| (c.joint.clone(), SteadyStateJson::new(c)))
                .collect(),
            complete: o.complete(),
            divergence: o.divergence.as_ref().map(DivergenceJson::new),
            verdict: VerdictJson::new(o),
            task: TaskJson::new(&o.task),
            cuffs: o.safety.as_ref().map(|r| {
                p.cuff_names
                    .iter()
                    .zip(&r.cuffs)
                    .map(|(name, m)| {
                        let cuff = SweepCuffJson {
                            peak_force_n: m.peak_force_n,
                            rms_force_n: m.rms_force_n,
                            peak_pressure_n_per_cm2: m.peak_pressure_n_per_cm2,
                            peak_contact_energy_j: m.peak_contact_energy_j,
                            transferred_energy_j: m.transferred_energy_j,
                        };
                        (name.clone(), cuff)
                    })
                    .collect()
            }),
            protective_stop: o.protection.as_ref().map(ProtectiveStopJson::new),
        }
    }
}

/// The simulated ω2/ω1 beside the thesis's Tables 4–6.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ThesisComparisonJson {
    /// Row labels (B1 presets).
    pub rows: Vec<String>,
    /// Column labels (B2 presets).
    pub columns: Vec<String>,
    /// Simulated ω2/ω1 (null where the grid lacks the point or it diverged).
    pub simulated_ratio: [[Option<f64>; 3]; 3],
    /// Table 5.
    pub table5_expected: [[f64; 3]; 3],
    /// Table 4.
    pub table4_measured: [[f64; 3]; 3],
    /// Table 4 over the simulated ratio.
    pub measured_over_simulated: [[Option<f64>; 3]; 3],
    /// Table 6.
    pub table6_measured_over_expected: [[f64; 3]; 3],
}

fn finite(t: [[f64; 3]; 3]) -> [[Option<f64>; 3]; 3] {
    t.map(|row| row.map(|x| x.is_finite().then_some(x)))
}

/// `<name>.sweep.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepReport {
    /// [`SCHEMA_VERSION`].
    pub schema_version: u32,
    /// The base scenario's name.
    pub sweep: String,
    /// The axis keys.
    pub keys: Vec<String>,
    /// Every point, first axis slowest.
    pub points: Vec<SweepPointJson>,
    /// Every point ran to its end.
    pub complete: bool,
    /// With `reference = "thesis_table4"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub thesis_comparison: Option<ThesisComparisonJson>,
    /// A shard's place (`sweep --shard K/N`; absent for a whole sweep).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shard: Option<ShardJson>,
    /// A shard's: the points of the whole grid.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub grid_points: Option<usize>,
}

impl SweepReport {
    /// The report of `r`.
    pub fn new(r: &SweepResult) -> Self {
        let labels = |v: [&str; 3]| v.iter().map(|s| s.to_string()).collect();
        SweepReport {
            schema_version: SCHEMA_VERSION,
            sweep: r.name.clone(),
            keys: r.keys.clone(),
            points: r.points.iter().map(SweepPointJson::new).collect(),
            complete: r.points.iter().all(|p| p.outcome.complete()),
            thesis_comparison: r.thesis_tables().map(|t| ThesisComparisonJson {
                rows: labels(["B1H", "B1M", "B1L"]),
                columns: labels(["B2H", "B2M", "B2L"]),
                simulated_ratio: finite(t.simulated),
                table5_expected: thesis::TABLE5_EXPECTED_RATIO,
                table4_measured: thesis::TABLE4_MEASURED_RATIO,
                measured_over_simulated: finite(t.measured_over_simulated()),
                table6_measured_over_expected: thesis::TABLE6_MEASURED_OVER_EXPECTED,
            }),
            shard: None,
            grid_points: None,
        }
    }
}

/// One fitted model of an identification: its parameters and fit quality. (No
/// `deny_unknown_fields`: serde cannot combine it with the flattened parameters, which
/// take every other key anyway.)
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitJson {
    /// Parameter name (with its unit) → value.
    #[serde(flatten)]
    pub params: BTreeMap<String, f64>,
    /// Coefficient of determination.
    pub r2: f64,
    /// RMS residual, N·m.
    pub rmse_nm: f64,
}

impl FitJson {
    fn new(m: &ModelFit) -> Self {
        FitJson {
            params: m.params.iter().map(|(k, v)| (k.to_string(), *v)).collect(),
            r2: m.r2,
            rmse_nm: m.rmse_nm,
        }
    }
}

/// `<log>.identify.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IdentifyReport {
    /// [`SCHEMA_VERSION`].
    pub schema_version: u32,
    /// The rig log.
    pub log: String,
    /// The calibration table used, if any.
    pub calibration: Option<String>,
    /// The joint identified.
    pub joint: String,
    /// The log's sample period, s.
    pub sample_period_s: f64,
    /// `theta1 - theta2` or `theta1`.
    pub speed_from: String,
    /// Samples on the steady parts of the steps.
    pub steady_samples: usize,
    /// The voltage steps found (thesis Table 2's rows).
    pub steps: Vec<StepFit>,
    /// Thesis Table 3: a line through the step means.
    pub table3_line_through_steps: FitJson,
    /// A line through every steady sample.
    pub line_through_samples: FitJson,
    /// Coulomb + viscous.
    pub coulomb_viscous: FitJson,
    /// Power law.
    pub power_law: FitJson,
    /// Always true: an identification is written whole or not at all.
    pub complete: bool,
}

impl IdentifyReport {
    /// The report of `id`, read with the calibration table `calibration`.
    pub fn new(id: &Identification, calibration: Option<String>) -> Self {
        IdentifyReport {
            schema_version: SCHEMA_VERSION,
            log: id.log.clone(),
            calibration,
            joint: id.joint.clone(),
            sample_period_s: id.sample_period_s,
            speed_from: if id.slip_of_both_encoders {
                "theta1 - theta2"
            } else {
                "theta1"
            }
            .into(),
            steady_samples: id.samples.len(),
            steps: id.steps.clone(),
            table3_line_through_steps: FitJson::new(&id.table3),
            line_through_samples: FitJson::new(&id.linear),
            coulomb_viscous: FitJson::new(&id.coulomb_viscous),
            power_law: FitJson::new(&id.power_law),
            complete: true,
        }
    }
}

/// The torque step response of a joint under a torque controller with a step target.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TorqueStepJson {
    /// Step size, N·m.
    #[serde(deserialize_with = "nan_if_null")]
    pub step: f64,
    /// 10 % → 90 % rise time, s (null if it never got there).
    #[serde(deserialize_with = "nan_if_null")]
    pub rise_time_s: f64,
    /// Peak beyond the target, % of the step.
    #[serde(deserialize_with = "nan_if_null")]
    pub overshoot_percent: f64,
    /// Mean error over the last 10 % of the run, N·m.
    #[serde(deserialize_with = "nan_if_null")]
    pub steady_error: f64,
    /// `simulated truth` or `the controller's estimate`.
    pub measured_by: String,
}

/// |τ̂ − τ| of a joint's torque estimate against the simulated truth, N·m.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EstimateErrorJson {
    /// Largest, N·m.
    pub max: f64,
    /// RMS, N·m.
    pub rms: f64,
}

/// One joint of a drive session.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DriveJointJson {
    /// Its controller kind.
    pub controller: String,
    /// Under a torque controller with a step target.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub torque_step: Option<TorqueStepJson>,
    /// With simulated truth.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub estimate_error_nm: Option<EstimateErrorJson>,
}

/// `<name>.drive-<driver>.summary.json`: what `svasim drive` says of a session.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DriveSummary {
    /// [`SCHEMA_VERSION`].
    pub schema_version: u32,
    /// The scenario file.
    pub scenario: String,
    /// The scenario's name.
    pub name: String,
    /// `sim`, `mock`, `replay` or `udp`.
    pub driver: String,
    /// Control period, s.
    pub dt_s: f64,
    /// Periods run.
    pub periods: usize,
    /// Whether SIGINT (Ctrl-C) or SIGTERM ended it early.
    pub interrupted: bool,
    /// Wall time, s.
    pub wall_time_s: f64,
    /// Per scenario joint.
    pub joints: ByName<DriveJointJson>,
    /// The hardware's report.
    pub report: HardwareReport,
    /// The safety layer's events in order.
    pub safety_events: Vec<SafetyEvent>,
    /// Always true: a session is written whole or not at all.
    pub complete: bool,
}

impl DriveSummary {
    /// The summary of a session `log` of `scn` run with `opts` in `wall_s`, from the
    /// statistics gathered over its periods.
    pub fn new(
        scn: &Scenario,
        opts: &DriveOptions,
        log: &DriveLog,
        stats: &DriveStats,
        wall_s: f64,
    ) -> Self {
        let joints = scn
            .joints
            .iter()
            .enumerate()
            .map(|(j, js)| {
                let entry = DriveJointJson {
                    controller: js.controller.kind_name().into(),
                    torque_step: torque_step(j, stats),
                    estimate_error_nm: stats
                        .estimate_error(j)
                        .map(|(max, rms)| EstimateErrorJson { max, rms }),
                };
                (js.name.clone(), entry)
            })
            .collect();
        DriveSummary {
            schema_version: SCHEMA_VERSION,
            scenario: scn.source.display().to_string(),
            name: scn.name.clone(),
            driver: opts.spec.tag().into(),
            dt_s: scn.dt_s,
            periods: log.periods,
            interrupted: log.interrupted,
            wall_time_s: wall_s,
            joints,
            report: log.report.clone(),
            safety_events: log.events.clone(),
            // An interrupted session ran fewer periods than the scenario asked for.
            complete: !log.interrupted,
        }
    }

    /// A few lines for the terminal.
    pub fn text(&self) -> String {
        let mut s = format!(
            "{}: {} periods on driver '{}' in {:.3} s wall{}\n",
            self.name,
            self.periods,
            self.driver,
            self.wall_time_s,
            if self.interrupted {
                " (interrupted)"
            } else {
                ""
            }
        );
        for (name, j) in &self.joints {
            s.push_str(&format!("  {name:<16} {}", j.controller));
            if let Some(m) = &j.torque_step {
                s.push_str(&format!(
                    "  torque step {:.4e} N·m: rise {:.4} s, overshoot {:.2} %, steady error {:.3e} N·m",
                    m.step, m.rise_time_s, m.overshoot_percent, m.steady_error
                ));
            }
            if let Some(e) = &j.estimate_error_nm {
                s.push_str(&format!(
                    "  |τ̂ − τ| max {:.3e} rms {:.3e} N·m",
                    e.max, e.rms
                ));
            }
            s.push('\n');
        }
        match &self.report.driver {
            Some(DriverReport::Udp(u)) => s.push_str(&format!(
                "  udp: {} accepted at {:.1} Hz; dropped {} malformed, {} duplicate, {} out of order, {} stale, {} foreign; {} missed reads\n",
                u.accepted, u.fresh_sample_rate_hz, u.malformed_total, u.duplicate,
                u.out_of_order, u.stale, u.foreign, u.missed_reads
            )),
            Some(DriverReport::Replay(r)) => {
                for (name, j) in &r.sim_minus_log {
                    s.push_str(&format!(
                        "  replay {name}: sim − log θ1 max {:.3e} rad, θ2 max {:.3e} rad, τ − gage max {:.3e} N·m; controller − logged Vin max {:.3e} V\n",
                        j.theta1_rad.max_abs,
                        j.theta2_rad.max_abs,
                        j.tau_vs_gage_nm.max_abs,
                        j.controller_minus_logged_vin_v.max_abs,
                    ));
                }
            }
            Some(DriverReport::Sim(r)) => {
                for (i, f) in r.faults.iter().enumerate() {
                    s.push_str(&format!(
                        "  fault {i}: {} on '{}' (t_s = {} s): {}\n",
                        f.kind,
                        f.joint,
                        f.t_s,
                        f.fired_t_s
                            .map_or("not reached".into(), |t| format!("fired at {t:.4} s"))
                    ));
                }
                if r.relay_engaged {
                    s.push_str("  the safety layer's trip engaged the drive's shorting relay\n");
                }
            }
            _ => {}
        }
        for e in &self.safety_events {
            s.push_str(&format!(
                "  safety: period {} t = {:.4} s {}{}: {}{}\n",
                e.period,
                e.t_s,
                e.kind,
                e.joint
                    .as_ref()
                    .map(|j| format!(" [{j}]"))
                    .unwrap_or_default(),
                e.reason,
                if e.safe_state {
                    " → safe state (0 V)"
                } else {
                    ""
                }
            ));
        }
        s
    }
}

/// The step target (at_s, before, after) of joint `js`'s controller, when it tracks a torque
/// step.
fn step_target(js: &crate::scenario::JointSetup) -> Option<StepTarget> {
    let ControllerSpec::Torque { target_nm, .. } = &js.controller else {
        return None;
    };
    match target_nm.file() {
        crate::signal::profile::ProfileFile::Step {
            before,
            after,
            at_s,
        } => Some((*at_s, *before, *after)),
        _ => None,
    }
}

impl DriveSummary {
    /// Per joint of `scn`, its torque step target when the summary measures its step
    /// response (and so the statistics must gather it).
    pub fn step_targets(scn: &Scenario) -> Vec<Option<StepTarget>> {
        scn.joints.iter().map(step_target).collect()
    }
}

/// The torque step response of joint `j`, when its controller tracks a step target.
fn torque_step(j: usize, stats: &DriveStats) -> Option<TorqueStepJson> {
    let m = stats.step_metrics(j)?;
    Some(TorqueStepJson {
        step: m.step,
        rise_time_s: m.rise_time_s,
        overshoot_percent: m.overshoot_percent,
        steady_error: m.steady_error,
        measured_by: if stats.measured_by_truth(j) {
            "simulated truth"
        } else {
            "the controller's estimate"
        }
        .into(),
    })
}

/// One point of an impedance curve: measured and closed-form |Z| and phase.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImpedancePointJson {
    /// |Z| measured in simulation, N·m·s/rad.
    #[serde(deserialize_with = "nan_if_null")]
    pub mag_measured_nms_per_rad: f64,
    /// Its phase, degrees.
    #[serde(deserialize_with = "nan_if_null")]
    pub phase_measured_deg: f64,
    /// |Z| of the closed form (shorted, lossless, frictionless), N·m·s/rad.
    #[serde(deserialize_with = "nan_if_null")]
    pub mag_analytic_nms_per_rad: f64,
    /// Its phase, degrees.
    #[serde(deserialize_with = "nan_if_null")]
    pub phase_analytic_deg: f64,
}

impl ImpedancePointJson {
    /// A point from the measured and closed-form complex impedances.
    pub fn new(measured: nalgebra::Complex<f64>, analytic: nalgebra::Complex<f64>) -> Self {
        ImpedancePointJson {
            mag_measured_nms_per_rad: measured.norm(),
            phase_measured_deg: measured.arg().to_degrees(),
            mag_analytic_nms_per_rad: analytic.norm(),
            phase_analytic_deg: analytic.arg().to_degrees(),
        }
    }
}

/// `<name>.impedance.json` (or `.impedance_speed.json`): what `svasim impedance` measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImpedanceReport {
    /// [`SCHEMA_VERSION`].
    pub schema_version: u32,
    /// The scenario's name.
    pub scenario: String,
    /// Its file.
    pub scenario_file: String,
    /// The joint back-driven.
    pub joint: String,
    /// `frequency` (sinusoids) or `speed` (constant speeds).
    pub mode: String,
    /// Whether the motor was shorted (else the scenario's command ran).
    pub shorted: bool,
    /// Back-driving speed amplitude, rad/s (frequency mode).
    pub amplitude_rad_s: f64,
    /// The frequencies, Hz, or the speeds, rad/s.
    pub points: Vec<f64>,
    /// Per actuator kind, one entry per point.
    pub curves: ByName<Vec<ImpedancePointJson>>,
    /// Always true: a measurement is written whole or not at all.
    pub complete: bool,
}

/// `svasim bench --json FILE`: the timed cases, one object each.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BenchReportJson {
    /// [`SCHEMA_VERSION`].
    pub schema_version: u32,
    /// Repetitions per case (the medians are over them).
    pub repeat: usize,
    /// The cases, in the order timed.
    pub cases: Vec<BenchCaseJson>,
}

/// One scenario on one engine in one recording mode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BenchCaseJson {
    /// The scenario's name.
    pub scenario: String,
    /// The multibody engine: `articulated` or `rapier`.
    pub engine: String,
    /// The stepping method it ran (`extrapolated-5`, `dopri5`, …; absent in files from
    /// before it was written: empty).
    #[serde(default)]
    pub method: String,
    /// Moving joints of the robot.
    pub joints: usize,
    /// `off`, `rrd full`, `rrd 100 Hz` or `rrd+csv full`.
    pub recording: String,
    /// Control periods per run.
    pub steps: usize,
    /// Rows logged per run.
    pub samples: usize,
    /// Simulated time per run, s.
    pub duration_s: f64,
    /// Median wall time per run, s.
    pub median_s: f64,
    /// Median wall time per step, µs.
    pub us_per_step: f64,
    /// Simulated time over the median wall time.
    pub real_time_factor: f64,
    /// Median CPU time of the simulating thread per run, s (`CLOCK_THREAD_CPUTIME_ID`, ns
    /// resolution; null where the platform does not tell): what the run cost the core it ran on, whatever else
    /// the machine was doing.
    #[serde(deserialize_with = "nan_if_null")]
    pub thread_cpu_s: f64,
    /// Median wall time of the same scenario and engine with recording off, s (null when
    /// off was not timed).
    #[serde(deserialize_with = "nan_if_null")]
    pub off_median_s: f64,
}

/// One `[[faults]]` entry of a run and when it fired.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultJson {
    /// `runaway`, `encoder_loss`, `gain`, `power_loss` or `brake`.
    pub kind: String,
    /// The joint.
    pub joint: String,
    /// When it was declared to fire, s.
    pub t_s: f64,
    /// When it fired (the end of the control period that reached `t_s`), s; null if the run
    /// ended (diverged) first.
    pub fired_t_s: Option<f64>,
    /// Runaway: the sign of the voltage.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub direction: Option<f64>,
    /// Runaway: the terminal voltage it drives, V (the supply limit).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vin_v: Option<f64>,
    /// Gain: the factor on the controller's gains.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub factor: Option<f64>,
    /// Power loss: `open` or `shorted`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub terminals: Option<String>,
    /// Brake: `shorted` or `mechanical`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub brake: Option<String>,
}

impl FaultJson {
    /// Every fault of `scn` with its firing time from `p`.
    pub fn all(scn: &Scenario, p: &crate::sim::protection::ProtectionReport) -> Vec<FaultJson> {
        use crate::scenario::faults::{BrakeKind, FaultKind, PowerLossTerminals};
        scn.faults
            .iter()
            .enumerate()
            .map(|(i, f)| {
                let mut j = FaultJson {
                    kind: f.kind.name().into(),
                    joint: f.joint_name.clone(),
                    t_s: f.t_s,
                    fired_t_s: p.fired_t_s.get(i).copied().flatten(),
                    direction: None,
                    vin_v: None,
                    factor: None,
                    terminals: None,
                    brake: None,
                };
                match f.kind {
                    FaultKind::Runaway { direction } => {
                        j.direction = Some(direction);
                        j.vin_v = scn.joints[f.joint]
                            .actuator
                            .drive()
                            .and_then(|d| d.supply_voltage_v)
                            .map(|v| direction * v);
                    }
                    FaultKind::EncoderLoss => {}
                    FaultKind::Gain { factor } => j.factor = Some(factor),
                    FaultKind::PowerLoss { terminals } => {
                        j.terminals = Some(
                            match terminals {
                                PowerLossTerminals::Open => "open",
                                PowerLossTerminals::Shorted => "shorted",
                            }
                            .into(),
                        )
                    }
                    FaultKind::Brake { brake } => {
                        j.brake = Some(
                            match brake {
                                BrakeKind::Shorted => "shorted",
                                BrakeKind::Mechanical => "mechanical",
                            }
                            .into(),
                        )
                    }
                }
                j
            })
            .collect()
    }
}

/// The run loop's protective stop: the drivers' safety-layer checks on what the drive
/// measures, once per control period; its trip shorts every motor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProtectiveStopJson {
    /// Whether it watched the run.
    pub active: bool,
    /// What it checks, per control period.
    pub checked: String,
    /// Control periods checked.
    pub periods_checked: u64,
    /// Whether it tripped.
    pub tripped: bool,
    /// When: the measurement that tripped it; the motors are shorted from here, s.
    pub t_s: Option<f64>,
    /// The joint whose limit was crossed.
    pub joint: Option<String>,
    /// The check: `position`, `speed`, `damper_torque`, `current` or `encoder`.
    pub check: Option<String>,
    /// The measured or estimated value that crossed it (rad, rad/s, N·m, A).
    pub value: Option<f64>,
    /// The limit crossed.
    pub limit: Option<f64>,
    /// The earliest fault fired before the trip (index into `faults`).
    pub fault: Option<usize>,
    /// The delay from that fault firing to the motors shorted: `t_s − faults[fault].fired_t_s`,
    /// s; null if it never tripped (or tripped before any fault).
    pub delay_s: Option<f64>,
    /// The safety layer's events (the trip).
    pub events: Vec<EventJson>,
}

impl ProtectiveStopJson {
    /// The protective stop of a run from `p`.
    pub fn new(p: &crate::sim::protection::ProtectionReport) -> Self {
        let t = p.trip.as_ref();
        let finite = |v: f64| v.is_finite().then_some(v);
        ProtectiveStopJson {
            active: p.layer_active,
            checked: "at the start of every control period, on the measured encoders (frozen under an encoder loss) and motor current: joint position, estimated joint speed, estimated damper torque B1·(ω̂1 − ω̂2), measured current, each against [joints.NAME.limits]".into(),
            periods_checked: p.checks,
            tripped: t.is_some(),
            t_s: t.map(|t| t.t_s),
            joint: t.map(|t| t.joint_name.clone()),
            check: t.map(|t| t.violation.check.to_string()),
            value: t.and_then(|t| finite(t.violation.value)),
            limit: t.and_then(|t| finite(t.violation.limit)),
            fault: t.and_then(|t| t.after_fault),
            delay_s: t.and_then(|t| t.delay_s),
            events: t
                .map(|t| EventJson {
                    t_s: t.t_s,
                    level: "ERROR".into(),
                    text: t.text.clone(),
                })
                .into_iter()
                .collect(),
        }
    }
}

/// `<name>.population.json` (and a shard's `<name>.population.shard-K-of-N.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PopulationReport {
    /// [`SCHEMA_VERSION`].
    pub schema_version: u32,
    /// The scenario's name.
    pub population: String,
    /// `population.seed`.
    pub seed: u64,
    /// `population.size`: patients.
    pub size: usize,
    /// Runs of the whole study: size × cells.
    pub runs: usize,
    /// The sampled keys, in file order.
    pub parameters: Vec<String>,
    /// The grid keys, in file order.
    pub grid: Vec<String>,
    /// A shard's place (absent for the whole study, run at once or merged).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shard: Option<ShardJson>,
    /// Runs in this table: `runs`, or a shard's share.
    pub rows: usize,
    /// Every run in the table ran to its end.
    pub complete: bool,
    /// Per grid cell.
    pub cells: Vec<PopulationCellJson>,
    /// The worst runs, worst first (diverged, FAIL, then the cuff force ratio).
    pub worst: Vec<WorstCaseJson>,
}

/// A shard: runs `r` with `r % count == index - 1`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShardJson {
    /// 1 to `count`.
    pub index: usize,
    /// Shards in all.
    pub count: usize,
}

/// The pass rate of one grid cell.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PopulationCellJson {
    /// The actuator, then `key=value` of each grid axis.
    pub cell: String,
    /// Runs in the cell.
    pub cell_runs: usize,
    /// PASS verdicts.
    pub passes: usize,
    /// passes / cell_runs.
    pub pass_rate: f64,
    /// The 95 % Wilson score interval of the pass rate, [low, high].
    pub wilson_95: [f64; 2],
    /// Runs that diverged (FAIL).
    pub diverged: usize,
    /// Runs that did their task (`task_achieved`).
    pub task_achieved: usize,
    /// The first violation's check of each FAIL, counted.
    pub failed_checks: BTreeMap<String, usize>,
}

/// One of the worst runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WorstCaseJson {
    /// Its run index (its row's `run`).
    pub run: usize,
    /// Its cell.
    pub worst_cell: String,
    /// Each sampled key's value, as in the table.
    pub sample: BTreeMap<String, String>,
    /// PASS or FAIL.
    pub worst_verdict: String,
    /// The first violation's check ("" when none).
    pub first_violation: String,
    /// Its time, s, as in the table ("" when none).
    pub first_violation_t_s: String,
    /// The worst cuff's peak force over its transient limit, as in the table.
    pub cuff_force_over_transient_limit: String,
}

impl PopulationReport {
    /// The report of a summarised table.
    pub fn new(
        plan: &crate::analysis::population::Plan,
        shard: Option<ShardJson>,
        rows: usize,
        s: &crate::analysis::population::Summary,
    ) -> Self {
        PopulationReport {
            schema_version: SCHEMA_VERSION,
            population: plan.base.name.clone(),
            seed: plan.spec.seed,
            size: plan.spec.size,
            runs: plan.runs(),
            parameters: plan.spec.parameters.iter().map(|p| p.key.clone()).collect(),
            grid: plan.spec.grid.iter().map(|a| a.key.clone()).collect(),
            shard,
            rows,
            complete: s.complete,
            cells: s.cells.iter().map(PopulationCellJson::new).collect(),
            worst: s.worst.iter().map(WorstCaseJson::new).collect(),
        }
    }
}

impl PopulationCellJson {
    /// One cell's JSON.
    pub fn new(c: &crate::analysis::population::CellSummary) -> Self {
        PopulationCellJson {
            cell: c.label.clone(),
            cell_runs: c.runs,
            passes: c.passes,
            pass_rate: c.passes as f64 / c.runs.max(1) as f64,
            wilson_95: [c.wilson_95.0, c.wilson_95.1],
            diverged: c.diverged,
            task_achieved: c.task_achieved,
            failed_checks: c.failed_checks.clone(),
        }
    }
}

impl WorstCaseJson {
    /// One worst case's JSON.
    pub fn new(w: &crate::analysis::population::WorstCase) -> Self {
        WorstCaseJson {
            run: w.run,
            worst_cell: w.cell.clone(),
            sample: w.sample.iter().cloned().collect(),
            worst_verdict: w.verdict.clone(),
            first_violation: w.first_violation.clone(),
            first_violation_t_s: w.first_violation_t_s.clone(),
            cuff_force_over_transient_limit: w.cuff_force_over_transient_limit.clone(),
        }
    }
}
