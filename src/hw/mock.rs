//! A mock drive for controller and lifecycle tests: commands are mirrored to states, like
//! ros2_control's `mock_components/GenericSystem`.
//!
//! Each joint reports the command it was given as its applied voltage (or current), and
//! its gearbox encoder θ1 turns at `rad_s_per_unit × command` while the joint encoder θ2
//! stays still (a held output), so a damper-torque estimate reads B1·rad_s_per_unit·u.
//! Time advances by `period_s` per `write`. Faults can be injected: a failing read or
//! write at a given period, or a drive that stops producing fresh samples. Every lifecycle
//! call and command is recorded in a [`MockTrace`] shared with the test.

use super::report::{DriverReport, HardwareReport, MockReport};
use super::{DriverError, Hardware, JointCommand, JointMeasurement, Measurement};
use std::sync::{Arc, Mutex};

/// Faults to inject, by control period (0-based count of reads).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct MockFaults {
    /// `read` fails in this period.
    pub fail_read_at: Option<u64>,
    /// `write` fails in this period.
    pub fail_write_at: Option<u64>,
    /// From this period on, `read` repeats the last sample with `fresh = false`.
    pub silent_from: Option<u64>,
}

/// What the mock saw, for the test to inspect.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MockTrace {
    /// Lifecycle calls in order: "configure", "activate", "deactivate".
    pub lifecycle: Vec<&'static str>,
    /// Every command written, per write.
    pub commands: Vec<Vec<JointCommand>>,
}

/// The mock hardware.
pub struct MockHardware {
    names: Vec<String>,
    period_s: f64,
    rad_s_per_unit: f64,
    faults: MockFaults,
    trace: Arc<Mutex<MockTrace>>,
    state: Vec<JointMeasurement>,
    last: Option<Measurement>,
    t_s: f64,
    reads: u64,
    seq: u64,
}

impl MockHardware {
    /// A mock of joints `names`, with period `period_s` and θ1 speed `rad_s_per_unit` per
    /// volt (or amp) of command. Returns it with the shared trace.
    pub fn new(
        names: Vec<String>,
        period_s: f64,
        rad_s_per_unit: f64,
        faults: MockFaults,
    ) -> (Self, Arc<Mutex<MockTrace>>) {
        let trace = Arc::new(Mutex::new(MockTrace::default()));
        let n = names.len();
        (
            MockHardware {
                names,
                period_s,
                rad_s_per_unit,
                faults,
                trace: trace.clone(),
                state: vec![JointMeasurement::encoders(0.0, 0.0); n],
                last: None,
                t_s: 0.0,
                reads: 0,
                seq: 0,
            },
            trace,
        )
    }

    fn log(&self, call: &'static str) {
        if let Ok(mut t) = self.trace.lock() {
            t.lifecycle.push(call);
        }
    }
}

impl Hardware for MockHardware {
    fn name(&self) -> String {
        "mock".into()
    }

    fn joint_names(&self) -> Vec<String> {
        self.names.clone()
    }

    fn on_configure(&mut self) -> Result<(), DriverError> {
        self.log("configure");
        Ok(())
    }

    fn on_activate(&mut self) -> Result<(), DriverError> {
        self.log("activate");
        Ok(())
    }

    fn read(&mut self) -> Result<Measurement, DriverError> {
        let period = self.reads;
        self.reads += 1;
        if self.faults.fail_read_at == Some(period) {
            return Err(DriverError::hardware(
                "mock",
                format!("injected read failure in period {period}"),
            ));
        }
        if let (Some(from), Some(last)) = (self.faults.silent_from, &self.last) {
            if period >= from {
                return Ok(Measurement {
                    fresh: false,
                    ..last.clone()
                });
            }
        }
        let m = Measurement {
            t_s: self.t_s,
            seq: self.seq,
            fresh: true,
            joints: self.state.clone(),
        };
        self.seq += 1;
        self.last = Some(m.clone());
        Ok(m)
    }

    fn write(&mut self, commands: &[JointCommand]) -> Result<(), DriverError> {
        if let Ok(mut t) = self.trace.lock() {
            t.commands.push(commands.to_vec());
        }
        if self.faults.fail_write_at == Some(self.reads.saturating_sub(1)) {
            return Err(DriverError::hardware(
                "mock",
                format!("injected write failure in period {}", self.reads - 1),
            ));
        }
        for (s, c) in self.state.iter_mut().zip(commands) {
            s.theta1_rad += self.rad_s_per_unit * c.value() * self.period_s;
            s.applied_vin_v = c.voltage_v();
            s.current_a = c.current_a();
        }
        self.t_s += self.period_s;
        Ok(())
    }

    fn on_deactivate(&mut self) -> Result<(), DriverError> {
        self.log("deactivate");
        Ok(())
    }

    fn report(&self) -> HardwareReport {
        HardwareReport {
            driver: Some(DriverReport::Mock(MockReport {
                reads: self.reads,
                rad_s_per_unit: self.rad_s_per_unit,
            })),
            safety: None,
        }
    }
}
