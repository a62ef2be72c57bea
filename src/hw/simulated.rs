//! The simulated arm as hardware: the scenario's multibody and actuators ([`Sim`]), read
//! through simulated sensors and driven by the commands written to it.
//!
//! Sensors: θ1 and θ2 as incremental encoders (optionally quantised to
//! `encoder_counts_per_rev`: the count is floor(θ/Δ), Δ = 2π/counts), a torque gage on the
//! damper output reading the damper torque τ = B1·(ω1 − ω2) plus optional Gaussian noise
//! (seeded, reproducible), the motor current, and the applied terminal voltage. Commands
//! are held for one control period (zero-order hold, like a drive's PWM update). A current
//! command models an ideal current amplifier: over each substep the terminal voltage is
//! R·i + g·KT·ω1, with ω1 at the start of the substep, which gives the motor torque g·KT·i
//! at the gearbox output (eq. 1 with the back-EMF of eq. 2 cancelled).
//!
//! `write` advances the simulation by one period, so a loop runs as fast as the machine can.
//!
//! The scenario's `[[faults]]` act on the simulated arm as in a run (see
//! [`crate::sim::protection`]): a runaway or a power loss overrides the written voltage, a
//! lost encoder reads its frozen angle, open or braked terminals hold the motor. When the
//! safety layer trips it engages the drive's shorting relay ([`Hardware::engage_safe_state`]),
//! which shorts every motor whatever the output stage does (a runaway included).

use super::report::{DriverReport, HardwareReport, SimFaultReport, SimReport};
use super::{DriverError, Hardware, JointCommand, JointMeasurement, Measurement};
use crate::actuator::ActuatorModel;
use crate::scenario::Scenario;
use crate::sim::protection::Protection;
use crate::sim::runner::{JointSample, Period, PeriodCommand, Sim, SimState};
use crate::util::prng::SplitMix64;
use std::f64::consts::TAU;

/// Sensor options of the simulated hardware.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimSensors {
    /// Encoder counts per revolution (`None`: exact angles).
    pub encoder_counts_per_rev: Option<u32>,
    /// Standard deviation of the torque-gage noise, N·m.
    pub gage_noise_nm: f64,
    /// Seed of the noise.
    pub noise_seed: u64,
}

impl Default for SimSensors {
    fn default() -> Self {
        SimSensors {
            encoder_counts_per_rev: None,
            gage_noise_nm: 0.0,
            noise_seed: 1,
        }
    }
}

/// The simulator behind the driver interface.
pub struct SimHardware {
    scn: Scenario,
    sensors: SimSensors,
    sim: Option<Sim>,
    commands: Vec<JointCommand>,
    noise: SplitMix64,
    steps: u64,
}

impl SimHardware {
    /// The simulated arm of `scn`, at its initial state once configured.
    pub fn new(scn: Scenario, sensors: SimSensors) -> Self {
        let n = scn.joints.len();
        SimHardware {
            noise: SplitMix64::new(sensors.noise_seed),
            scn,
            sensors,
            sim: None,
            commands: vec![JointCommand::SAFE; n],
            steps: 0,
        }
    }

    fn quantise(&self, theta: f64) -> f64 {
        match self.sensors.encoder_counts_per_rev {
            Some(n) => {
                let q = TAU / n as f64;
                (theta / q).floor() * q
            }
            None => theta,
        }
    }

    fn sim(&self) -> Result<&Sim, DriverError> {
        self.sim
            .as_ref()
            .ok_or_else(|| DriverError::hardware("sim", "not configured"))
    }
}

impl Hardware for SimHardware {
    fn name(&self) -> String {
        "sim".into()
    }

    fn joint_names(&self) -> Vec<String> {
        self.scn.joints.iter().map(|j| j.name.clone()).collect()
    }

    fn on_configure(&mut self) -> Result<(), DriverError> {
        self.sim = Some(Sim::new(&self.scn).map_err(|e| DriverError::hardware("sim", e))?);
        Ok(())
    }

    fn on_activate(&mut self) -> Result<(), DriverError> {
        Ok(())
    }

    fn read(&mut self) -> Result<Measurement, DriverError> {
        let truth = self.truth_now()?;
        let frozen: Vec<Option<(f64, f64)>> = self
            .sim()?
            .faults
            .joints
            .iter()
            .map(|f| f.encoders_rad)
            .collect();
        let mut joints = Vec::with_capacity(truth.len());
        for (j, s) in truth.iter().enumerate() {
            // A lost encoder keeps reading the angle it stopped at.
            let (theta1, theta2) = frozen[j].unwrap_or((s.theta1_rad, s.theta2_rad));
            let has_actuator = self.scn.joints[j].actuator != ActuatorModel::None;
            let noise = if self.sensors.gage_noise_nm > 0.0 {
                self.sensors.gage_noise_nm * self.noise.normal()
            } else {
                0.0
            };
            joints.push(JointMeasurement {
                theta1_rad: self.quantise(theta1),
                theta2_rad: self.quantise(theta2),
                gage_nm: has_actuator.then_some(s.tau_nm + noise),
                current_a: has_actuator.then_some(s.current_a),
                applied_vin_v: has_actuator.then_some(s.vin_v),
            });
        }
        Ok(Measurement {
            t_s: self.sim()?.t_s,
            seq: self.steps,
            fresh: true,
            joints,
        })
    }

    fn write(&mut self, commands: &[JointCommand]) -> Result<(), DriverError> {
        self.commands = commands.to_vec();
        self.sim()?;
        let (scn, commands) = (&self.scn, &self.commands);
        let sim = self.sim.as_mut().expect("configured");
        // The period after `steps` periods: the same as `runner::run`'s step steps + 1.
        let mut fill = |st: &SimState, v: &mut Vec<f64>| {
            v.clear();
            v.extend((0..scn.joints.len()).map(|j| terminal_voltage(scn, j, commands[j], st)));
        };
        sim.period(
            scn,
            Period::Step(self.steps as usize + 1),
            PeriodCommand::PerSubstep(&mut fill),
            &mut |_, _| Ok(()),
        )
        .map_err(|e| DriverError::hardware("sim", e))?;
        self.steps += 1;
        Ok(())
    }

    fn on_deactivate(&mut self) -> Result<(), DriverError> {
        Ok(())
    }

    fn truth(&self) -> Option<Vec<JointSample>> {
        self.truth_now().ok()
    }

    fn report(&self) -> HardwareReport {
        HardwareReport {
            driver: Some(DriverReport::Sim(SimReport {
                periods: self.steps,
                encoder_counts_per_rev: self.sensors.encoder_counts_per_rev,
                gage_noise_nm: self.sensors.gage_noise_nm,
                noise_seed: self.sensors.noise_seed,
                faults: {
                    let fired = self.sim.as_ref().map(|s| s.protection.report().fired_t_s);
                    self.scn
                        .faults
                        .iter()
                        .enumerate()
                        .map(|(i, f)| SimFaultReport {
                            kind: f.kind.describe(),
                            joint: f.joint_name.clone(),
                            t_s: f.t_s,
                            fired_t_s: fired.as_ref().and_then(|v| v[i]),
                        })
                        .collect()
                },
                relay_engaged: self.sim.as_ref().is_some_and(|s| s.faults.stopped),
            })),
            safety: None,
        }
    }

    fn engage_safe_state(&mut self) {
        if let Some(sim) = self.sim.as_mut() {
            Protection::engage(&mut sim.state);
        }
    }
}

impl SimHardware {
    /// The exact simulated state now (with the voltage the held command applies).
    fn truth_now(&self) -> Result<Vec<JointSample>, DriverError> {
        let sim = self.sim()?;
        Ok((0..self.scn.joints.len())
            .map(|j| {
                let v = terminal_voltage(&self.scn, j, self.commands[j], sim);
                sim.sample_with(&self.scn, j, sim.faults.vin(j, v))
            })
            .collect())
    }
}

/// The terminal voltage joint `j` gets under `cmd` with the actuator in `state`.
fn terminal_voltage(scn: &Scenario, j: usize, cmd: JointCommand, sim: &SimState) -> f64 {
    let state = &sim.actuators[j];
    let act = &scn.joints[j].actuator;
    match (cmd, act.drive()) {
        (JointCommand::Voltage(v), _) => v,
        (JointCommand::Current(i), Some(d)) => {
            let omega1 = act
                .outputs(state, 0.0, sim.physics.qd(j), sim.physics.q(j))
                .omega1_rad_s;
            d.resistance_ohm * i + d.gear_ratio * d.torque_constant_nm_per_a * omega1
        }
        (JointCommand::Current(_), None) => 0.0,
    }
}
