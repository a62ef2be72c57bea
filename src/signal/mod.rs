//! Signals of time: command and reference profiles (as a scenario declares them) and the
//! encoder-side estimators (filtered derivatives, the damper-torque estimate). Pure
//! functions of their inputs; the scenario, the controllers and the safety layer build on
//! them.

pub mod estimator;
pub mod profile;
