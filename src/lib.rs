//! # svasim
//!
//! A simulator for rehabilitation arms whose joints are driven by series viscous actuators
//! (SVA): a geared DC motor whose output drives the joint through a viscous rotary damper
//! (Wiltsie, MIT 2010). A URDF arm is loaded into a rapier3d-f64 reduced-coordinate
//! multibody; each actuated joint gets an actuator model that follows the thesis's state
//! equations; declarative TOML scenarios say what to run; runs are written as rerun
//! recordings, CSV and JSON summaries.
//!
//! Layers, lowest first; a module uses only modules of lower layers (checked by the
//! `architecture` test, which builds this graph from the source and fails on a cycle):
//!
//! 1. Leaves: [`model`] (the immutable URDF model), [`actuator`] (the actuator models),
//!    [`signal`] (profiles, estimators), [`sample`] (what a run reports at one instant),
//!    [`record`] (recording formats), [`riglog`], [`prng`], [`cmd_common`].
//! 2. Built on them: [`physics`] (the rapier multibody), [`patient`], [`control`] and
//!    [`rehab_control`] (controllers), [`thesis`] (the thesis's numbers), [`reference`]
//!    (the independent dynamics), [`plot`]; then [`cuff`], [`identify`].
//! 3. [`scenario`]: the validated, immutable description of a run (its limits and
//!    integration choices included).
//! 4. The simulation: [`state`] (the mutable state and its coupled substep), [`monitor`],
//!    [`task`]; [`stepping`] (the methods over the substep); [`runner`] (the loop and its
//!    sinks); [`progress`] (bars watching a run's sink or a job's count).
//! 5. Over whole runs: [`metrics`], [`impedance`], [`workprec`], [`driver`] (hardware and
//!    its safety layer); then [`outcome`] (the verdict of every run), [`session`] (the `svasim drive` session); then
//!    [`summary`], [`compare`], [`output`] (files and the viewer); then [`sweep`],
//!    [`bench`], [`impedance_cli`].
//! 6. [`cli`]: the command line.
#![warn(missing_docs)]

pub mod actuator;
pub mod bench;
pub mod cli;
pub mod cmd_common;
pub mod compare;
pub mod control;
pub mod cuff;
pub mod driver;
pub mod identify;
pub mod impedance;
pub mod impedance_cli;
pub mod metrics;
pub mod model;
pub mod monitor;
pub mod outcome;
pub mod output;
pub mod patient;
pub mod physics;
pub mod plot;
pub mod prng;
pub mod progress;
pub mod record;
pub mod reference;
pub mod rehab_control;
pub mod riglog;
pub mod runner;
pub mod sample;
pub mod scenario;
pub mod session;
pub mod signal;
pub mod state;
pub mod stepping;
pub mod summary;
pub mod sweep;
pub mod task;
pub mod thesis;
pub mod workprec;
