//! # svasim
//!
//! A simulator for rehabilitation arms whose joints are driven by series viscous actuators
//! (SVA): a geared DC motor whose output drives the joint through a viscous rotary damper
//! (Wiltsie, MIT 2010). A URDF arm is loaded into a rapier3d-f64 reduced-coordinate
//! multibody; each actuated joint gets an actuator model that follows the thesis's state
//! equations; declarative TOML scenarios say what to run; runs are written as rerun
//! recordings, CSV and JSON summaries.
//!
//! Layout: [`model`] (immutable URDF model) → [`scenario`] (validated run description) →
//! [`runner`] (the fixed-step loop over [`physics`] and [`actuator`]) → [`summary`],
//! [`sweep`] (results) → [`output`], [`record`] (files) and [`cli`].
#![warn(missing_docs)]

pub mod actuator;
pub mod bench;
pub mod cli;
pub mod cmd_common;
pub mod compare;
pub mod control;
pub mod cuff;
pub mod drive;
pub mod driver;
pub mod identify;
pub mod impedance;
pub mod impedance_cli;
pub mod metrics;
pub mod model;
pub mod monitor;
pub mod outcome;
pub mod output;
pub mod par;
pub mod patient;
pub mod physics;
pub mod plot;
pub mod prng;
pub mod record;
pub mod reference;
pub mod rehab_control;
pub mod riglog;
pub mod runner;
pub mod sample;
pub mod scenario;
pub mod signal;
pub mod state;
pub mod stepping;
pub mod summary;
pub mod sweep;
pub mod task;
pub mod thesis;
pub mod workprec;
