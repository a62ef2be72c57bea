//! The hardware boundary: one interface for the simulated arm, a mock, a replayed log and a
//! real drive on the network, modelled on ros2_control's hardware interface.
//!
//! A [`Hardware`] implementation (sim, mock, replay, udp — or the [`safety::SafetyLayer`]
//! wrapped around any of them) is driven through a [`Driver`], which enforces the lifecycle
//! once for all of them:
//!
//! ```text
//! Unconfigured --configure--> Inactive --activate--> Active --deactivate--> Inactive
//! ```
//!
//! `read` is allowed once configured (a drive reports its encoders before it is enabled);
//! `write` only while active — before that it is an error, never a silent no-op. Once per
//! control period the loop calls `read` (per joint: θ1 and θ2 from the two encoders, the
//! optional torque-gage reading and motor current, with the sample's timestamp) and then
//! `write` (per joint: a motor voltage or current command). Controllers see only the
//! [`Measurement`] and produce [`JointCommand`]s; they never touch the physics.
//!
//! Deactivation always puts the motor terminals in the safe state (shorted: 0 V) before the
//! hardware releases, and [`ActiveSession`] deactivates on every exit path, including an
//! error or a panic mid-run (its `Drop`).

pub mod fake_drive;
pub mod mock;
pub mod protocol;
pub mod replay;
pub mod report;
pub mod safety;
pub mod session;
pub mod simulated;
pub mod udp;

/// Asks the scheduler to favour the calling thread (nice −10), best effort: a 1 kHz loop
/// on a machine that is busy with other work (a build, a test suite) otherwise loses
/// whole periods to time slices of other processes. Without the privilege to raise the
/// priority (`CAP_SYS_NICE`), the loop runs at normal priority and this returns `false`;
/// the watchdog still catches what is lost.
pub fn favour_this_thread() -> bool {
    // On Linux a thread is its own scheduling entity: PRIO_PROCESS with id 0 means the
    // calling thread only, so the rest of the process keeps its priority.
    // SAFETY: setpriority only reads its integer arguments.
    unsafe { libc::setpriority(libc::PRIO_PROCESS, 0, -10) == 0 }
}

pub use crate::control::io::{JointCommand, JointMeasurement, Measurement};
use crate::sim::runner::JointSample;

/// Where a driver is in its lifecycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Lifecycle {
    /// Created; nothing opened yet.
    Unconfigured,
    /// Configured (connections open, sensors readable); the motors are not driven.
    Inactive,
    /// Commands are accepted.
    Active,
}

/// A driver failure. Messages are one line.
#[derive(Debug, thiserror::Error)]
pub enum DriverError {
    /// A lifecycle call out of order (e.g. `write` before `activate`).
    #[error("driver '{driver}': {call} is not allowed while {state:?}")]
    Lifecycle {
        /// The driver's name.
        driver: String,
        /// The call refused.
        call: &'static str,
        /// The state it was in.
        state: Lifecycle,
    },
    /// A command for the wrong number of joints.
    #[error("driver '{driver}': {got} joint commands for {expected} joints")]
    JointCount {
        /// The driver's name.
        driver: String,
        /// Joints it drives.
        expected: usize,
        /// Commands given.
        got: usize,
    },
    /// The scenario asks for something the drive loop cannot run (the message names the
    /// file and the sections).
    #[error("{0}")]
    Scenario(String),
    /// The hardware (or the simulation behind it) failed.
    #[error("driver '{driver}': {reason}")]
    Hardware {
        /// The driver's name.
        driver: String,
        /// What went wrong.
        reason: String,
    },
}

impl DriverError {
    /// A hardware error of driver `driver`.
    pub fn hardware(driver: &str, reason: impl std::fmt::Display) -> Self {
        DriverError::Hardware {
            driver: driver.to_string(),
            reason: reason
                .to_string()
                .split_whitespace()
                .collect::<Vec<_>>()
                .join(" "),
        }
    }
}

/// An event of the safety layer: why the drive was put into (or kept out of) trouble.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SafetyEvent {
    /// Control period (0-based read count) in which it happened.
    pub period: u64,
    /// Drive time of the latest measurement, s.
    pub t_s: f64,
    /// `"watchdog"`, `"limit"`, `"error"`, `"interrupt"`, `"clamp"`.
    pub kind: String,
    /// The joint concerned, if one.
    pub joint: Option<String>,
    /// What happened, with the numbers.
    pub reason: String,
    /// Whether it put the drive into the safe state (clamps do not).
    pub safe_state: bool,
}

/// The hooks one piece of hardware implements; [`Driver`] calls them in lifecycle order.
///
/// `read` returns the latest sample (repeated with `fresh = false` if nothing new arrived);
/// `write` applies one command per joint for the next control period. On the simulator a
/// `write` also advances the simulation by one period, so sim and replay run as fast as
/// possible, while the udp driver paces the loop on the drive's own clock.
pub trait Hardware {
    /// A short name for messages (`"sim"`, `"udp://127.0.0.1:9000"`, …).
    fn name(&self) -> String;
    /// Joint names, in command and measurement order.
    fn joint_names(&self) -> Vec<String>;
    /// Opens connections, checks the hardware matches (configure).
    fn on_configure(&mut self) -> Result<(), DriverError>;
    /// Enables the motors (activate).
    fn on_activate(&mut self) -> Result<(), DriverError>;
    /// The latest sample.
    fn read(&mut self) -> Result<Measurement, DriverError>;
    /// One command per joint.
    fn write(&mut self, commands: &[JointCommand]) -> Result<(), DriverError>;
    /// Releases the motors; the caller has already written the safe state.
    fn on_deactivate(&mut self) -> Result<(), DriverError>;
    /// How many control periods this hardware can run, if bounded (a replayed log).
    fn periods_available(&self) -> Option<usize> {
        None
    }
    /// The simulated truth behind the last `read`, for logging only (sim and replay).
    /// Controllers never see it.
    fn truth(&self) -> Option<Vec<JointSample>> {
        None
    }
    /// Driver-specific statistics for the run summary (packet counters, replay errors, …).
    fn report(&self) -> report::HardwareReport {
        report::HardwareReport::default()
    }
    /// The commands the last `write` actually sent on, if a wrapper changed them.
    fn last_written(&self) -> Option<Vec<JointCommand>> {
        None
    }
    /// Events of a safety layer (empty for plain hardware).
    fn safety_events(&self) -> Vec<SafetyEvent> {
        Vec::new()
    }
    /// Whether the loop should stop (a safety layer that saw Ctrl-C).
    fn stop_requested(&self) -> bool {
        false
    }
    /// The safety layer tripped: engage the hardware's own safe state, if it has one
    /// beyond the safe command (the simulated drive's shorting relay, which holds the
    /// motor terminals shorted whatever its output stage does after, a runaway included).
    /// The default does nothing: the safe command the layer writes is all there is.
    fn engage_safe_state(&mut self) {}
}

/// A [`Hardware`] behind the enforced lifecycle.
pub struct Driver {
    hw: Box<dyn Hardware>,
    state: Lifecycle,
    joints: usize,
}

impl Driver {
    /// Wraps `hw`, unconfigured.
    pub fn new(hw: Box<dyn Hardware>) -> Self {
        let joints = hw.joint_names().len();
        Driver {
            hw,
            state: Lifecycle::Unconfigured,
            joints,
        }
    }

    /// The lifecycle state.
    pub fn state(&self) -> Lifecycle {
        self.state
    }

    /// The hardware (for its report and truth).
    pub fn hardware(&self) -> &dyn Hardware {
        self.hw.as_ref()
    }

    fn refuse(&self, call: &'static str) -> DriverError {
        DriverError::Lifecycle {
            driver: self.hw.name(),
            call,
            state: self.state,
        }
    }

    /// Unconfigured → Inactive.
    pub fn configure(&mut self) -> Result<(), DriverError> {
        if self.state != Lifecycle::Unconfigured {
            return Err(self.refuse("configure"));
        }
        self.hw.on_configure()?;
        self.state = Lifecycle::Inactive;
        Ok(())
    }

    /// Inactive → Active, returning a session that deactivates when dropped.
    pub fn activate(&mut self) -> Result<ActiveSession<'_>, DriverError> {
        if self.state != Lifecycle::Inactive {
            return Err(self.refuse("activate"));
        }
        self.hw.on_activate()?;
        self.state = Lifecycle::Active;
        Ok(ActiveSession {
            driver: self,
            done: false,
        })
    }

    /// The latest sample (configured or active).
    pub fn read(&mut self) -> Result<Measurement, DriverError> {
        if self.state == Lifecycle::Unconfigured {
            return Err(self.refuse("read"));
        }
        let m = self.hw.read()?;
        if m.joints.len() != self.joints {
            return Err(DriverError::JointCount {
                driver: self.hw.name(),
                expected: self.joints,
                got: m.joints.len(),
            });
        }
        Ok(m)
    }

    /// One command per joint (active only).
    pub fn write(&mut self, commands: &[JointCommand]) -> Result<(), DriverError> {
        if self.state != Lifecycle::Active {
            return Err(self.refuse("write"));
        }
        if commands.len() != self.joints {
            return Err(DriverError::JointCount {
                driver: self.hw.name(),
                expected: self.joints,
                got: commands.len(),
            });
        }
        self.hw.write(commands)
    }

    /// Active → Inactive: writes the safe state, then releases the hardware. Both are
    /// attempted even if the first fails; the first error is returned.
    pub fn deactivate(&mut self) -> Result<(), DriverError> {
        if self.state != Lifecycle::Active {
            return Err(self.refuse("deactivate"));
        }
        let safe = vec![JointCommand::SAFE; self.joints];
        let wrote = self.hw.write(&safe);
        let released = self.hw.on_deactivate();
        self.state = Lifecycle::Inactive;
        wrote.and(released)
    }
}

/// An active driver that deactivates on every exit path: explicitly with
/// [`ActiveSession::deactivate`], or when dropped (an early return on error, a panic).
pub struct ActiveSession<'a> {
    driver: &'a mut Driver,
    done: bool,
}

impl ActiveSession<'_> {
    /// See [`Driver::read`].
    pub fn read(&mut self) -> Result<Measurement, DriverError> {
        self.driver.read()
    }

    /// See [`Driver::write`].
    pub fn write(&mut self, commands: &[JointCommand]) -> Result<(), DriverError> {
        self.driver.write(commands)
    }

    /// The hardware (for its report and truth).
    pub fn hardware(&self) -> &dyn Hardware {
        self.driver.hardware()
    }

    /// Deactivates now and reports how that went.
    pub fn deactivate(mut self) -> Result<(), DriverError> {
        self.done = true;
        self.driver.deactivate()
    }
}

impl Drop for ActiveSession<'_> {
    fn drop(&mut self) {
        if !self.done {
            // An error path: the error being propagated matters more than this one, and
            // a destructor cannot return it; the safe state was still attempted.
            let _ = self.driver.deactivate();
        }
    }
}

/// The driver named on the command line: `sim`, `mock`, `replay:LOG.csv`, `udp://HOST:PORT`.
#[derive(Debug, Clone, PartialEq)]
pub enum DriverSpec {
    /// The simulated arm.
    Sim,
    /// Commands mirrored to states.
    Mock,
    /// A recorded log.
    Replay(std::path::PathBuf),
    /// A drive on the network.
    Udp(std::net::SocketAddr),
}

impl DriverSpec {
    /// Parses the `--driver` argument.
    pub fn parse(s: &str) -> Result<Self, String> {
        if s == "sim" {
            Ok(DriverSpec::Sim)
        } else if s == "mock" {
            Ok(DriverSpec::Mock)
        } else if let Some(p) = s.strip_prefix("replay:") {
            if p.is_empty() {
                return Err("replay needs a log: replay:LOG.csv".into());
            }
            Ok(DriverSpec::Replay(p.into()))
        } else if let Some(a) = s.strip_prefix("udp://") {
            use std::net::ToSocketAddrs;
            let addr = a
                .to_socket_addrs()
                .map_err(|e| format!("'{a}' is not HOST:PORT: {e}"))?
                .next()
                .ok_or_else(|| format!("'{a}' resolves to no address"))?;
            Ok(DriverSpec::Udp(addr))
        } else {
            Err(format!(
                "unknown driver '{s}' (expected sim, mock, replay:LOG.csv or udp://HOST:PORT)"
            ))
        }
    }

    /// A short tag for output file names: `sim`, `mock`, `replay`, `udp`.
    pub fn tag(&self) -> &'static str {
        match self {
            DriverSpec::Sim => "sim",
            DriverSpec::Mock => "mock",
            DriverSpec::Replay(_) => "replay",
            DriverSpec::Udp(_) => "udp",
        }
    }
}
