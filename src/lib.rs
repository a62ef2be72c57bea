//! # svasim
//!
//! A simulator for rehabilitation arms whose joints are driven by series viscous actuators
//! (SVA): a geared DC motor whose output drives the joint through a viscous rotary damper
//! (Wiltsie, MIT 2010). A URDF arm is loaded into svasim's O(n) articulated-body engine (or,
//! by choice, a rapier3d-f64 reduced-coordinate multibody); each actuated joint gets an actuator model that follows the thesis's state
//! equations; declarative TOML scenarios say what to run; runs are written as rerun
//! recordings, CSV and JSON summaries.
//!
//! Layers, lowest first, one folder each. A module uses only its own layer and the layers
//! above it in this list, never one below (checked by the `architecture` test, which builds
//! the module graph from the source, fails on any cycle and on any edge against this order,
//! read from this list):
//!
//! - [`util`]: job progress callbacks, the seeded random numbers.
//! - [`format`](mod@format): file formats free of the simulation: recordings (`.rrd`, CSV), rig logs,
//!   plots.
//! - [`signal`]: profiles in time, estimators.
//! - [`model`]: the immutable URDF arm model and its visuals.
//! - [`actuator`]: the actuator models (SVA, stiff, SEA, ideal) and the thesis's numbers.
//! - [`physics`]: the rigid-body engine, and the independent reference dynamics.
//! - [`patient`]: the patient arm, its behaviours, and the cuffs coupling it to the robot.
//! - [`control`]: joint and rehabilitation controllers.
//! - [`scenario`]: the validated, immutable description of a run (limits, integration,
//!   controllers resolved).
//! - [`sim`]: one run: samples, the mutable state and its coupled substep, the stepping
//!   methods, the monitors, the loop and its sinks.
//! - [`hw`]: the same controllers on a drive: drivers (sim, mock, replay, UDP), the safety
//!   layer, the wire protocol, the drive session.
//! - [`analysis`]: over whole runs: safety metrics and verdicts, summaries, compare, sweep,
//!   impedance, identification, work–precision.
//! - [`report`]: what a run writes: column schema, the 3-D scene, the viewer blueprint, the
//!   writers.
//! - [`cmd`]: the command line, one file per subcommand; orchestration of runs into files.
#![warn(missing_docs)]

pub mod actuator;
pub mod analysis;
pub mod cmd;
pub mod control;
pub mod format;
pub mod hw;
pub mod model;
pub mod patient;
pub mod physics;
pub mod report;
pub mod scenario;
pub mod signal;
pub mod sim;
pub mod util;
