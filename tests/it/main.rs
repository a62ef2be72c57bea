//! svasim's integration tests: one binary, a module per concern.

mod actuators;
mod bench_rig;
mod cli;
mod common;
mod errors;
mod exo;
mod joint_torque;
mod joints;
mod multibody;
mod patient;
mod recording;
mod table5;
