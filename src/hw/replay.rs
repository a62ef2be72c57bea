//! A recorded rig log as hardware ([`crate::format::riglog`] describes the CSV).
//!
//! `read` returns the log's measurements row by row (θ1, θ2, the gage through its
//! calibration, the current), so a controller runs on recorded data exactly as it would on
//! the rig. Meanwhile the log's own commanded voltage drives the scenario's simulated arm
//! (held over each sample interval, as the rig's amplifier holds it), and the simulation's
//! angles and damper torque are compared with the log's measurements: the report gives the
//! largest and RMS differences per joint — the model's error against the rig, or, for a
//! log svasim made itself, the integration error. The controller's own command is compared
//! with the logged one too (zero when the log was recorded with the same controller).
//!
//! Angles are compared as increments from the first row, since an encoder's zero is
//! arbitrary.

use super::report::{
    DriverReport, ErrorStatsJson, HardwareReport, ReplayJointReport, ReplayReport,
};
use super::{DriverError, Hardware, JointCommand, JointMeasurement, Measurement};
use crate::format::riglog::{Calibration, RigLog};
use crate::scenario::Scenario;
use crate::sim::runner::{JointSample, Period, PeriodCommand, Sim, SimState};
use std::path::Path;

/// Largest and RMS absolute difference of one quantity.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ErrorStats {
    max_abs: f64,
    sum_sq: f64,
    n: usize,
}

impl ErrorStats {
    /// Adds one difference (non-finite ones are skipped: "not measured").
    pub fn add(&mut self, e: f64) {
        if e.is_finite() {
            self.max_abs = self.max_abs.max(e.abs());
            self.sum_sq += e * e;
            self.n += 1;
        }
    }

    /// The largest |difference|.
    pub fn max_abs(&self) -> f64 {
        self.max_abs
    }

    /// The RMS difference (0 without samples).
    pub fn rms(&self) -> f64 {
        if self.n == 0 {
            0.0
        } else {
            (self.sum_sq / self.n as f64).sqrt()
        }
    }

    fn json(&self) -> ErrorStatsJson {
        ErrorStatsJson {
            max_abs: self.max_abs,
            rms: self.rms(),
            samples: self.n,
        }
    }
}

/// Per joint: where the log's columns are and how far the simulation is from them.
#[derive(Debug, Clone)]
struct ReplayJoint {
    /// Index in the log's joints.
    log_index: usize,
    gage_nm: Option<Vec<f64>>,
    theta1: ErrorStats,
    theta2: ErrorStats,
    tau: ErrorStats,
    command: ErrorStats,
}

/// The replay hardware.
pub struct ReplayHardware {
    scn: Scenario,
    log: RigLog,
    calibration: Option<String>,
    joints: Vec<ReplayJoint>,
    sim: Option<Sim>,
    row: usize,
    sim_origin: Vec<(f64, f64)>,
}

impl ReplayHardware {
    /// Opens `log` for `scn`; every scenario joint with an actuator must be in the log.
    /// `calibration` defaults to `<LOG>.calibration.csv` beside the log, if present.
    pub fn open(
        scn: Scenario,
        log: &Path,
        calibration: Option<&Path>,
    ) -> Result<Self, DriverError> {
        let name = "replay";
        let rig = RigLog::read(log).map_err(|e| DriverError::hardware(name, e))?;
        let cal_path = calibration
            .map(Path::to_path_buf)
            .or_else(|| RigLog::sidecar_calibration(log));
        let cal = cal_path
            .as_deref()
            .map(Calibration::read)
            .transpose()
            .map_err(|e| DriverError::hardware(name, e))?;
        let mut joints = Vec::new();
        for js in &scn.joints {
            let Some(log_index) = rig.joints.iter().position(|j| j.name == js.name) else {
                return Err(DriverError::hardware(
                    name,
                    format!(
                        "{}: no columns for joint '{}' of scenario {} (the log has: {})",
                        log.display(),
                        js.name,
                        scn.source.display(),
                        rig.joints
                            .iter()
                            .map(|j| j.name.as_str())
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                ));
            };
            let gage_nm = rig
                .gage_torque_nm(&rig.joints[log_index], cal.as_ref())
                .map_err(|e| DriverError::hardware(name, e))?;
            joints.push(ReplayJoint {
                log_index,
                gage_nm,
                theta1: ErrorStats::default(),
                theta2: ErrorStats::default(),
                tau: ErrorStats::default(),
                command: ErrorStats::default(),
            });
        }
        Ok(ReplayHardware {
            scn,
            log: rig,
            calibration: cal_path.map(|p| p.display().to_string()),
            joints,
            sim: None,
            row: 0,
            sim_origin: Vec::new(),
        })
    }

    fn measurement(&self, row: usize) -> Vec<JointMeasurement> {
        self.joints
            .iter()
            .map(|rj| {
                let lj = &self.log.joints[rj.log_index];
                let opt =
                    |c: &Option<Vec<f64>>| c.as_ref().map(|v| v[row]).filter(|x| x.is_finite());
                JointMeasurement {
                    theta1_rad: lj.theta1_rad[row],
                    theta2_rad: lj.theta2_rad.as_ref().map_or(0.0, |v| v[row]),
                    gage_nm: opt(&rj.gage_nm),
                    current_a: opt(&lj.current_a),
                    applied_vin_v: Some(lj.vin_v[row]),
                }
            })
            .collect()
    }

    fn sim_samples(&self) -> Option<Vec<JointSample>> {
        let sim = self.sim.as_ref()?;
        let row = self.row.min(self.log.times_s.len() - 1);
        Some(
            self.joints
                .iter()
                .enumerate()
                .map(|(j, rj)| {
                    sim.sample_with(&self.scn, j, self.log.joints[rj.log_index].vin_v[row])
                })
                .collect(),
        )
    }

    /// Compares the simulation with log row `row`.
    fn compare(&mut self, row: usize) {
        let Some(samples) = self.sim_samples() else {
            return;
        };
        let m = self.measurement(row);
        let m0 = self.measurement(0);
        for (j, rj) in self.joints.iter_mut().enumerate() {
            let (o1, o2) = self.sim_origin[j];
            rj.theta1
                .add((samples[j].theta1_rad - o1) - (m[j].theta1_rad - m0[j].theta1_rad));
            if self.log.joints[rj.log_index].theta2_rad.is_some() {
                rj.theta2
                    .add((samples[j].theta2_rad - o2) - (m[j].theta2_rad - m0[j].theta2_rad));
            }
            if let Some(g) = m[j].gage_nm {
                rj.tau.add(samples[j].tau_nm - g);
            }
        }
    }
}

impl Hardware for ReplayHardware {
    fn name(&self) -> String {
        format!("replay:{}", self.log.path.display())
    }

    fn joint_names(&self) -> Vec<String> {
        self.scn.joints.iter().map(|j| j.name.clone()).collect()
    }

    fn on_configure(&mut self) -> Result<(), DriverError> {
        let sim = Sim::new(&self.scn).map_err(|e| DriverError::hardware("replay", e))?;
        self.sim_origin = (0..self.scn.joints.len())
            .map(|j| {
                let s = sim.sample_with(&self.scn, j, 0.0);
                (s.theta1_rad, s.theta2_rad)
            })
            .collect();
        self.sim = Some(sim);
        self.row = 0;
        Ok(())
    }

    fn on_activate(&mut self) -> Result<(), DriverError> {
        Ok(())
    }

    fn read(&mut self) -> Result<Measurement, DriverError> {
        let row = self.row.min(self.log.times_s.len() - 1);
        Ok(Measurement {
            t_s: self.log.times_s[row],
            seq: row as u64,
            fresh: self.row < self.log.times_s.len(),
            joints: self.measurement(row),
        })
    }

    fn write(&mut self, commands: &[JointCommand]) -> Result<(), DriverError> {
        let row = self.row;
        if row + 1 >= self.log.times_s.len() {
            // The end of the log: nothing left to replay (the safe state on deactivation).
            return Ok(());
        }
        for (rj, c) in self.joints.iter_mut().zip(commands) {
            if let JointCommand::Voltage(v) = c {
                rj.command.add(v - self.log.joints[rj.log_index].vin_v[row]);
            }
        }
        let (t0, t1) = (self.log.times_s[row], self.log.times_s[row + 1]);
        let vins: Vec<f64> = self
            .joints
            .iter()
            .map(|rj| self.log.joints[rj.log_index].vin_v[row])
            .collect();
        let sim = self
            .sim
            .as_mut()
            .ok_or_else(|| DriverError::hardware("replay", "not configured"))?;
        // The log's voltages held over its own sample interval.
        let mut fill = |_: &SimState, v: &mut Vec<f64>| v.clone_from(&vins);
        sim.period(
            &self.scn,
            Period::Span(t0, t1),
            PeriodCommand::PerSubstep(&mut fill),
            &mut |_, _| Ok(()),
        )
        .map_err(|e| DriverError::hardware("replay", e))?;
        self.row += 1;
        self.compare(self.row);
        Ok(())
    }

    fn on_deactivate(&mut self) -> Result<(), DriverError> {
        Ok(())
    }

    fn periods_available(&self) -> Option<usize> {
        Some(self.log.times_s.len() - 1)
    }

    fn truth(&self) -> Option<Vec<JointSample>> {
        self.sim_samples()
    }

    fn report(&self) -> HardwareReport {
        let sim_minus_log = self
            .scn
            .joints
            .iter()
            .zip(&self.joints)
            .map(|(js, rj)| {
                let r = ReplayJointReport {
                    theta1_rad: rj.theta1.json(),
                    theta2_rad: rj.theta2.json(),
                    tau_vs_gage_nm: rj.tau.json(),
                    controller_minus_logged_vin_v: rj.command.json(),
                };
                (js.name.clone(), r)
            })
            .collect();
        let dt: Vec<f64> = self.log.times_s.windows(2).map(|w| w[1] - w[0]).collect();
        HardwareReport {
            driver: Some(DriverReport::Replay(ReplayReport {
                log: self.log.path.display().to_string(),
                calibration: self.calibration.clone(),
                rows: self.log.times_s.len(),
                rows_replayed: self.row + 1,
                mean_period_s: dt.iter().sum::<f64>() / dt.len() as f64,
                ignored_columns: self.log.ignored_columns.clone(),
                sim_minus_log,
            })),
            safety: None,
        }
    }
}
