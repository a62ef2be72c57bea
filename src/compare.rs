//! `svasim compare`: one scenario run once per actuator kind — every actuated joint's
//! actuator swapped, everything else (drive, friction, command, environment) identical —
//! and the results side by side.

use crate::actuator::ActuatorKind;
use crate::runner::{self, Logging, RunError, RunLog};
use crate::scenario::Scenario;
use serde_json::{json, Value};

/// Why a comparison cannot run.
#[derive(Debug, thiserror::Error)]
pub enum CompareError {
    /// A bad request, said before anything runs.
    #[error("{0}")]
    Invalid(String),
    /// A variant's run failed.
    #[error("actuator '{kind}': {source}")]
    Run {
        /// The variant.
        kind: &'static str,
        /// Why.
        source: RunError,
    },
}

/// Parses `--actuators sva,stiff,…`.
pub fn parse_kinds(list: &str) -> Result<Vec<ActuatorKind>, CompareError> {
    let mut kinds = Vec::new();
    for name in list.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let k = ActuatorKind::from_name(name).ok_or_else(|| {
            CompareError::Invalid(format!(
                "--actuators: unknown actuator '{name}' (known: sva, stiff, sea, ideal, none)"
            ))
        })?;
        if kinds.contains(&k) {
            return Err(CompareError::Invalid(format!(
                "--actuators: '{name}' given twice"
            )));
        }
        kinds.push(k);
    }
    if kinds.is_empty() {
        return Err(CompareError::Invalid(
            "--actuators: name at least one actuator".into(),
        ));
    }
    Ok(kinds)
}

/// The scenario with every actuated joint's actuator replaced by `kind`.
pub fn variant(scn: &Scenario, kind: ActuatorKind) -> Result<Scenario, CompareError> {
    let mut v = scn.clone();
    for js in v.joints.iter_mut() {
        if js.spec.kind == ActuatorKind::None {
            continue;
        }
        js.actuator = js.spec.model(kind).map_err(|e| {
            CompareError::Invalid(format!(
                "{}: joints.{}.actuator: cannot build '{}': {e}",
                scn.source.display(),
                js.name,
                kind.name()
            ))
        })?;
    }
    Ok(v)
}

/// The metrics of one joint in one variant (SI; see the README for definitions).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JointMetrics {
    /// max |τ| of the actuator on the joint, N·m.
    pub peak_actuator_torque_nm: f64,
    /// RMS of that torque, N·m.
    pub rms_actuator_torque_nm: f64,
    /// max |τ_env|, the torque between the joint and its environment, N·m.
    pub peak_env_torque_nm: f64,
    /// RMS of τ_env, N·m.
    pub rms_env_torque_nm: f64,
    /// max of the power flowing into the environment, −τ_env·ω2, W.
    pub peak_power_into_env_w: f64,
    /// ∫ −τ_env·ω2 dt: net energy delivered into the environment (negative when the
    /// environment drives the robot), J.
    pub energy_into_env_j: f64,
    /// ∫ electrical power in, J.
    pub electrical_energy_j: f64,
    /// ∫ power dissipated in the actuator (winding, damper, friction, gearbox), J.
    pub dissipated_energy_j: f64,
    /// max |ω1 − ω2| (the series element's slip or wind-up rate), rad/s.
    pub peak_slip_rad_s: f64,
    /// RMS of (ω_ref − ω2) under a speed backdrive, rad/s.
    pub speed_tracking_rms_rad_s: Option<f64>,
}

/// Trapezoidal integral of samples over the log's times.
fn integral(t: &[f64], f: impl Fn(usize) -> f64) -> f64 {
    (1..t.len())
        .map(|k| 0.5 * (f(k) + f(k - 1)) * (t[k] - t[k - 1]))
        .sum()
}

fn rms(t: &[f64], f: impl Fn(usize) -> f64) -> f64 {
    let span = t.last().copied().unwrap_or(0.0) - t.first().copied().unwrap_or(0.0);
    if span <= 0.0 {
        return 0.0;
    }
    (integral(t, |k| f(k).powi(2)) / span).sqrt()
}

/// Metrics of joint `j` over a run.
pub fn joint_metrics(log: &RunLog, j: usize) -> JointMetrics {
    let t = &log.times_s;
    let s = |k: usize| log.samples[k][j];
    let peak = |f: &dyn Fn(usize) -> f64| (0..t.len()).map(f).fold(0.0, f64::max);
    let has_ref = t
        .iter()
        .enumerate()
        .any(|(k, _)| s(k).env_speed_ref_rad_s.is_finite());
    JointMetrics {
        peak_actuator_torque_nm: peak(&|k| s(k).tau_nm.abs()),
        rms_actuator_torque_nm: rms(t, |k| s(k).tau_nm),
        peak_env_torque_nm: peak(&|k| s(k).env_tau_nm.abs()),
        rms_env_torque_nm: rms(t, |k| s(k).env_tau_nm),
        peak_power_into_env_w: peak(&|k| -s(k).env_tau_nm * s(k).omega2_rad_s),
        energy_into_env_j: integral(t, |k| -s(k).env_tau_nm * s(k).omega2_rad_s),
        electrical_energy_j: integral(t, |k| s(k).electrical_w),
        dissipated_energy_j: integral(t, |k| s(k).dissipated_w),
        peak_slip_rad_s: peak(&|k| (s(k).omega1_rad_s - s(k).omega2_rad_s).abs()),
        speed_tracking_rms_rad_s: has_ref
            .then(|| rms(t, |k| s(k).env_speed_ref_rad_s - s(k).omega2_rad_s)),
    }
}

impl JointMetrics {
    /// The rows of the printed table and the keys of the JSON, in order.
    pub fn fields(&self) -> Vec<(&'static str, Option<f64>)> {
        vec![
            (
                "peak_actuator_torque_nm",
                Some(self.peak_actuator_torque_nm),
            ),
            ("rms_actuator_torque_nm", Some(self.rms_actuator_torque_nm)),
            ("peak_env_torque_nm", Some(self.peak_env_torque_nm)),
            ("rms_env_torque_nm", Some(self.rms_env_torque_nm)),
            ("peak_power_into_env_w", Some(self.peak_power_into_env_w)),
            ("energy_into_env_j", Some(self.energy_into_env_j)),
            ("electrical_energy_j", Some(self.electrical_energy_j)),
            ("dissipated_energy_j", Some(self.dissipated_energy_j)),
            ("peak_slip_rad_s", Some(self.peak_slip_rad_s)),
            ("speed_tracking_rms_rad_s", self.speed_tracking_rms_rad_s),
        ]
    }
}

/// One variant's run.
#[derive(Debug, Clone)]
pub struct Variant {
    /// The actuator kind.
    pub kind: ActuatorKind,
    /// Its log.
    pub log: RunLog,
    /// Metrics per joint (in scenario joint order).
    pub metrics: Vec<JointMetrics>,
    /// The patient's safety metrics and verdict (empty without a patient).
    pub safety: crate::metrics::SafetyReport,
}

/// Runs every variant.
pub fn run(scn: &Scenario, kinds: &[ActuatorKind]) -> Result<Vec<Variant>, CompareError> {
    // Build every variant first, so a missing parameter costs no run.
    let scenarios = kinds
        .iter()
        .map(|&k| variant(scn, k).map(|v| (k, v)))
        .collect::<Result<Vec<_>, _>>()?;
    scenarios
        .into_iter()
        .map(|(kind, v)| {
            let log =
                runner::run(&v, Logging::Every(v.output.log_every_n_steps)).map_err(|source| {
                    CompareError::Run {
                        kind: kind.name(),
                        source,
                    }
                })?;
            let metrics = (0..v.joints.len())
                .map(|j| joint_metrics(&log, j))
                .collect();
            let safety = crate::metrics::evaluate(&v, &log);
            Ok(Variant {
                kind,
                log,
                metrics,
                safety,
            })
        })
        .collect()
}

/// `<name>.compare.json`: every metric keyed by actuator name, then joint; with a patient,
/// `safety` keyed by actuator name (verdict, cuffs, patient joints and, given the
/// unassisted `reference` run, transparency).
pub fn json(scn: &Scenario, variants: &[Variant], reference: Option<&RunLog>) -> Value {
    let mut safety = serde_json::Map::new();
    if scn.patient.is_some() {
        for v in variants {
            safety.insert(
                v.kind.name().into(),
                Value::Object(crate::metrics::patient_json(
                    scn,
                    &v.safety,
                    reference.map(|r| crate::metrics::path_deviation(&v.log, r)),
                )),
            );
        }
    }
    let mut by_kind = serde_json::Map::new();
    for v in variants {
        let mut joints = serde_json::Map::new();
        for (j, js) in scn.joints.iter().enumerate() {
            let mut m = serde_json::Map::new();
            for (k, val) in v.metrics[j].fields() {
                m.insert(k.into(), json!(val));
            }
            joints.insert(js.name.clone(), Value::Object(m));
        }
        by_kind.insert(v.kind.name().into(), Value::Object(joints));
    }
    json!({
        "scenario": scn.name,
        "scenario_file": scn.source.display().to_string(),
        "actuators": variants.iter().map(|v| v.kind.name()).collect::<Vec<_>>(),
        "metrics": Value::Object(by_kind),
        "safety": if scn.patient.is_some() { Value::Object(safety) } else { Value::Null },
        "complete": true,
    })
}

/// The side-by-side table.
pub fn table(scn: &Scenario, variants: &[Variant]) -> String {
    let mut s = String::new();
    for (j, js) in scn.joints.iter().enumerate() {
        if js.spec.kind == ActuatorKind::None {
            continue;
        }
        s.push_str(&format!("joint {}\n{:<26}", js.name, "metric"));
        for v in variants {
            s.push_str(&format!("{:>14}", v.kind.name()));
        }
        s.push('\n');
        let rows = variants[0].metrics[j].fields();
        for (r, (name, _)) in rows.iter().enumerate() {
            s.push_str(&format!("{name:<26}"));
            for v in variants {
                match v.metrics[j].fields()[r].1 {
                    Some(x) => s.push_str(&format!("{x:>14.4e}")),
                    None => s.push_str(&format!("{:>14}", "-")),
                }
            }
            s.push('\n');
        }
    }
    if scn.patient.is_some() {
        for v in variants {
            s.push_str(&format!("safety, actuator {}\n", v.kind.name()));
            s.push_str(&crate::metrics::table(scn, &v.safety));
        }
    }
    s
}
