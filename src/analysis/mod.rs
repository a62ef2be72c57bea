//! Over whole runs: safety metrics and the verdict of every run, steady-state summaries,
//! actuator comparisons, parameter sweeps, impedance measurement, identification from rig
//! logs and work–precision. Results are values; files are written by [`crate::report`] and
//! [`crate::cmd`].

pub mod compare;
pub mod design;
pub mod friction_fit;
pub mod identify;
pub mod impedance;
pub mod metrics;
pub mod outcome;
pub mod population;
pub mod summary;
pub mod sweep;
pub mod workprec;
