//! Safety metrics and the verdict of a run with a patient.
//!
//! Per cuff (ISO/TS 15066:2016 Annex A, sheet §4.1): peak and RMS force, peak pressure
//! |F|/A over the stated contact area, the energy transferred into the patient (∫(F·v_p)⁺dt,
//! the positive work of the cuff force on the patient segment over the run) and the peak
//! contact energy |F|²/(2k) (the energy stored in the soft tissue of stiffness k, Annex A's
//! transferred energy of one contact). Limits: a force or pressure above twice the Table
//! A.2 quasi-static value (the transient limit) at any sample, or above the quasi-static
//! value for longer than `quasi_static_after_s`; the contact energy above the transient
//! Annex A energy (2F)²/(2k) (with the ISO k; with a cuff of the ISO stiffness this is the
//! transient force limit again, said in joules).
//!
//! Per patient joint: peak interaction torque (Jᵀ of the cuff wrenches), excursions past
//! the anatomical range by more than `rom_tolerance_rad`, peak speed against
//! `joint_speed_limit_rad_s` (default 270°/s, the fast Tardieu stretch of §4.4, since no
//! published speed cap for impaired joints exists).
//!
//! All checks read the logged samples in time order; the first violation is the earliest
//! sample at which any check fails (at the log's resolution).

use crate::runner::RunLog;
use crate::scenario::Scenario;
use serde_json::{json, Value};

/// Limits of one cuff.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CuffLimits {
    /// Quasi-static force limit, N (transient: 2×).
    pub force_limit_n: f64,
    /// Quasi-static pressure limit, N/cm² (transient: 2×).
    pub pressure_limit_n_per_cm2: f64,
    /// Transferred-energy limit, J.
    pub energy_limit_j: f64,
}

/// The safety limits of a scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct SafetyLimits {
    /// Patient joint speed limit, rad/s.
    pub joint_speed_limit_rad_s: f64,
    /// Tolerated excursion past the range of motion, rad.
    pub rom_tolerance_rad: f64,
    /// Interaction torque limit, N·m (none by default).
    pub interaction_torque_limit_nm: Option<f64>,
    /// Duration above the quasi-static limit that counts as a violation, s.
    pub quasi_static_after_s: f64,
    /// Per cuff, in scenario order.
    pub cuffs: Vec<CuffLimits>,
}

impl Default for SafetyLimits {
    fn default() -> Self {
        SafetyLimits {
            joint_speed_limit_rad_s: 270f64.to_radians(),
            rom_tolerance_rad: 5f64.to_radians(),
            interaction_torque_limit_nm: None,
            quasi_static_after_s: 0.5,
            cuffs: Vec::new(),
        }
    }
}

/// Metrics of one cuff.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CuffMetrics {
    /// max |F|, N.
    pub peak_force_n: f64,
    /// RMS |F|, N.
    pub rms_force_n: f64,
    /// max |F|/A, N/cm².
    pub peak_pressure_n_per_cm2: f64,
    /// ∫(F·v_p)⁺ dt over the run, J.
    pub energy_j: f64,
    /// max |F|²/(2k), J.
    pub peak_contact_energy_j: f64,
    /// max |T|, N·m.
    pub peak_torque_nm: f64,
}

/// Metrics of one patient joint.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PatientJointMetrics {
    /// max |interaction torque|, N·m.
    pub peak_interaction_torque_nm: f64,
    /// max |q̇|, rad/s.
    pub peak_speed_rad_s: f64,
    /// Largest excursion beyond the anatomical range, rad (0 inside).
    pub max_rom_excursion_rad: f64,
}

/// A limit exceeded.
#[derive(Debug, Clone, PartialEq)]
pub struct Violation {
    /// When, s.
    pub t_s: f64,
    /// What (e.g. `cuff forearm: force (transient)`).
    pub what: String,
    /// The value.
    pub value: f64,
    /// The limit.
    pub limit: f64,
}

/// The safety outcome of a run.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SafetyReport {
    /// Per cuff.
    pub cuffs: Vec<CuffMetrics>,
    /// Per patient joint.
    pub joints: Vec<PatientJointMetrics>,
    /// Every violation's first occurrence, per check, in time order.
    pub violations: Vec<Violation>,
}

impl SafetyReport {
    /// PASS when nothing was violated.
    pub fn pass(&self) -> bool {
        self.violations.is_empty()
    }

    /// The earliest violation.
    pub fn first(&self) -> Option<&Violation> {
        self.violations.first()
    }
}

/// Evaluates the safety metrics and limits of a run of `scn`.
pub fn evaluate(scn: &Scenario, log: &RunLog) -> SafetyReport {
    let mut report = SafetyReport::default();
    let Some(setup) = &scn.patient else {
        return report;
    };
    let t = &log.times_s;
    let lim = &scn.safety;
    let mut seen: Vec<String> = Vec::new();
    let mut flag = |report: &mut SafetyReport, t_s: f64, what: String, value: f64, limit: f64| {
        if !seen.contains(&what) {
            seen.push(what.clone());
            report.violations.push(Violation {
                t_s,
                what,
                value,
                limit,
            });
        }
    };
    report.cuffs = vec![CuffMetrics::default(); setup.cuffs.len()];
    report.joints = vec![PatientJointMetrics::default(); setup.model.joints.len()];
    let mut above_force_since: Vec<Option<f64>> = vec![None; setup.cuffs.len()];
    let mut above_pressure_since: Vec<Option<f64>> = vec![None; setup.cuffs.len()];
    let mut sq = vec![0.0; setup.cuffs.len()];
    for k in 0..log.cuffs.len() {
        let dt = if k > 0 { t[k] - t[k - 1] } else { 0.0 };
        for (c, cm) in setup.cuffs.iter().enumerate() {
            let s = &log.cuffs[k][c];
            let f = s.force_magnitude_n();
            let p = f / cm.contact_area_cm2;
            let m = &mut report.cuffs[c];
            m.peak_force_n = m.peak_force_n.max(f);
            m.peak_pressure_n_per_cm2 = m.peak_pressure_n_per_cm2.max(p);
            m.peak_torque_nm = m
                .peak_torque_nm
                .max(nalgebra::Vector3::from(s.torque_nm).norm());
            if k > 0 {
                let prev = &log.cuffs[k - 1][c];
                m.energy_j += 0.5 * (s.power_w.max(0.0) + prev.power_w.max(0.0)) * dt;
                sq[c] += 0.5 * (f * f + prev.force_magnitude_n().powi(2)) * dt;
            }
            let energy = f * f / (2.0 * cm.stiffness_n_per_m);
            m.peak_contact_energy_j = m.peak_contact_energy_j.max(energy);
            let Some(l) = lim.cuffs.get(c) else {
                continue;
            };
            let name = &cm.name;
            if f > 2.0 * l.force_limit_n {
                flag(
                    &mut report,
                    t[k],
                    format!("cuff {name}: force (transient)"),
                    f,
                    2.0 * l.force_limit_n,
                );
            }
            if p > 2.0 * l.pressure_limit_n_per_cm2 {
                flag(
                    &mut report,
                    t[k],
                    format!("cuff {name}: pressure (transient)"),
                    p,
                    2.0 * l.pressure_limit_n_per_cm2,
                );
            }
            for (value, limit, since, what) in [
                (f, l.force_limit_n, &mut above_force_since[c], "force"),
                (
                    p,
                    l.pressure_limit_n_per_cm2,
                    &mut above_pressure_since[c],
                    "pressure",
                ),
            ] {
                if value > limit {
                    let t0 = *since.get_or_insert(t[k]);
                    if t[k] - t0 > lim.quasi_static_after_s {
                        flag(
                            &mut report,
                            t[k],
                            format!("cuff {name}: {what} (quasi-static)"),
                            value,
                            limit,
                        );
                    }
                } else {
                    *since = None;
                }
            }
            if energy > l.energy_limit_j {
                flag(
                    &mut report,
                    t[k],
                    format!("cuff {name}: contact energy"),
                    energy,
                    l.energy_limit_j,
                );
            }
        }
        for (i, pj) in setup.model.joints.iter().enumerate() {
            let s = &log.patient[k][i];
            let m = &mut report.joints[i];
            let [lo, hi] = pj.passive.rom_rad;
            let exc = (lo - s.q_rad).max(s.q_rad - hi).max(0.0);
            m.max_rom_excursion_rad = m.max_rom_excursion_rad.max(exc);
            m.peak_speed_rad_s = m.peak_speed_rad_s.max(s.qd_rad_s.abs());
            m.peak_interaction_torque_nm = m.peak_interaction_torque_nm.max(s.interaction_nm.abs());
            let name = &pj.name;
            if exc > lim.rom_tolerance_rad {
                flag(
                    &mut report,
                    t[k],
                    format!("patient {name}: range of motion exceeded (rad past the limit)"),
                    exc,
                    lim.rom_tolerance_rad,
                );
            }
            if s.qd_rad_s.abs() > lim.joint_speed_limit_rad_s {
                flag(
                    &mut report,
                    t[k],
                    format!("patient {name}: speed"),
                    s.qd_rad_s.abs(),
                    lim.joint_speed_limit_rad_s,
                );
            }
            if let Some(tl) = lim.interaction_torque_limit_nm {
                if s.interaction_nm.abs() > tl {
                    flag(
                        &mut report,
                        t[k],
                        format!("patient {name}: interaction torque"),
                        s.interaction_nm.abs(),
                        tl,
                    );
                }
            }
        }
    }
    let span = t.last().copied().unwrap_or(0.0) - t.first().copied().unwrap_or(0.0);
    for (c, m) in report.cuffs.iter_mut().enumerate() {
        m.rms_force_n = if span > 0.0 {
            (sq[c] / span).sqrt()
        } else {
            0.0
        };
    }
    report
}

fn violation_json(v: &Violation) -> Value {
    json!({"t_s": v.t_s, "what": v.what, "value": v.value, "limit": v.limit})
}

/// The top-level `verdict` object.
pub fn verdict_json(r: &SafetyReport) -> Value {
    json!({
        "result": if r.pass() { "PASS" } else { "FAIL" },
        "first_violation": r.first().map(violation_json),
        "violations": r.violations.iter().map(violation_json).collect::<Vec<_>>(),
    })
}

/// Per cuff and per patient joint metrics, keyed by name.
pub fn metrics_json(scn: &Scenario, r: &SafetyReport) -> (Value, Value) {
    let mut cuffs = serde_json::Map::new();
    let mut joints = serde_json::Map::new();
    if let Some(setup) = &scn.patient {
        for (c, cm) in setup.cuffs.iter().enumerate() {
            let m = &r.cuffs[c];
            let l = scn.safety.cuffs.get(c);
            cuffs.insert(
                cm.name.clone(),
                json!({
                    "region": cm.region.name(),
                    "peak_force_n": m.peak_force_n,
                    "rms_force_n": m.rms_force_n,
                    "peak_pressure_n_per_cm2": m.peak_pressure_n_per_cm2,
                    "energy_j": m.energy_j,
                    "peak_contact_energy_j": m.peak_contact_energy_j,
                    "peak_torque_nm": m.peak_torque_nm,
                    "force_limit_n": l.map(|l| l.force_limit_n),
                    "pressure_limit_n_per_cm2": l.map(|l| l.pressure_limit_n_per_cm2),
                    "energy_limit_j": l.map(|l| l.energy_limit_j),
                }),
            );
        }
        for (i, pj) in setup.model.joints.iter().enumerate() {
            let m = &r.joints[i];
            joints.insert(
                pj.name.clone(),
                json!({
                    "peak_interaction_torque_nm": m.peak_interaction_torque_nm,
                    "peak_speed_rad_s": m.peak_speed_rad_s,
                    "max_rom_excursion_rad": m.max_rom_excursion_rad,
                }),
            );
        }
    }
    (Value::Object(cuffs), Value::Object(joints))
}

/// The printed safety table.
pub fn table(scn: &Scenario, r: &SafetyReport) -> String {
    let Some(setup) = &scn.patient else {
        return String::new();
    };
    let mut s = format!(
        "{:<12} {:>12} {:>12} {:>14} {:>12} {:>12}\n",
        "cuff", "peak F [N]", "rms F [N]", "peak p [N/cm2]", "energy [J]", "F limit [N]"
    );
    for (c, cm) in setup.cuffs.iter().enumerate() {
        let m = &r.cuffs[c];
        s.push_str(&format!(
            "{:<12} {:>12.3} {:>12.3} {:>14.4} {:>12.4e} {:>12.1}\n",
            cm.name,
            m.peak_force_n,
            m.rms_force_n,
            m.peak_pressure_n_per_cm2,
            m.energy_j,
            scn.safety
                .cuffs
                .get(c)
                .map_or(f64::NAN, |l| l.force_limit_n)
        ));
    }
    s.push_str(&format!(
        "{:<12} {:>18} {:>16} {:>18}\n",
        "patient", "peak tau_int [N.m]", "peak speed [r/s]", "ROM excursion [rad]"
    ));
    for (i, pj) in setup.model.joints.iter().enumerate() {
        let m = &r.joints[i];
        s.push_str(&format!(
            "{:<12} {:>18.4} {:>16.4} {:>18.4}\n",
            pj.name, m.peak_interaction_torque_nm, m.peak_speed_rad_s, m.max_rom_excursion_rad
        ));
    }
    match r.first() {
        None => s.push_str("verdict: PASS\n"),
        Some(v) => s.push_str(&format!(
            "verdict: FAIL: first violation at t = {:.4} s: {} = {:.4} > limit {:.4}\n",
            v.t_s, v.what, v.value, v.limit
        )),
    }
    s
}

/// How far the hand path of `log` strays from that of `reference` (the same patient
/// unstrapped) at equal times: (max, RMS) of |x_hand − x_hand,ref|, m.
pub fn path_deviation(log: &RunLog, reference: &RunLog) -> (f64, f64) {
    let n = log.hand_m.len().min(reference.hand_m.len());
    if n == 0 {
        return (0.0, 0.0);
    }
    let d: Vec<f64> = (0..n)
        .map(|k| {
            let a = nalgebra::Vector3::from(log.hand_m[k]);
            let b = nalgebra::Vector3::from(reference.hand_m[k]);
            (a - b).norm()
        })
        .collect();
    let max = d.iter().copied().fold(0.0, f64::max);
    let rms = (d.iter().map(|x| x * x).sum::<f64>() / n as f64).sqrt();
    (max, rms)
}

/// Whether the patient moves voluntarily (a reach), so that the transparency figures
/// (deviation from the unassisted path) mean something.
pub fn has_reach(scn: &Scenario) -> bool {
    scn.patient.as_ref().is_some_and(|p| {
        p.model
            .behaviours
            .iter()
            .any(|b| matches!(b, crate::patient::Behaviour::Reach(_)))
    })
}

/// The unassisted reference run (the patient unstrapped), when the patient reaches.
pub fn reference_run(scn: &Scenario) -> Result<Option<RunLog>, crate::runner::RunError> {
    if !has_reach(scn) {
        return Ok(None);
    }
    let free = scn.without_cuffs();
    crate::runner::run(
        &free,
        crate::runner::Logging::Every(scn.output.log_every_n_steps),
    )
    .map(Some)
}

/// The patient part of a summary: `verdict`, `cuffs`, `patient_joints` and, with a
/// reference run, `transparency` (`hand_path_deviation_max_m`, `_rms_m`).
pub fn patient_json(
    scn: &Scenario,
    log: &RunLog,
    report: &SafetyReport,
    reference: Option<&RunLog>,
) -> serde_json::Map<String, Value> {
    let mut m = serde_json::Map::new();
    m.insert("verdict".into(), verdict_json(report));
    let (cuffs, joints) = metrics_json(scn, report);
    m.insert("cuffs".into(), cuffs);
    m.insert("patient_joints".into(), joints);
    if let Some(r) = reference {
        let (max, rms) = path_deviation(log, r);
        m.insert(
            "transparency".into(),
            json!({"hand_path_deviation_max_m": max, "hand_path_deviation_rms_m": rms}),
        );
    }
    m
}
