//! svasim's integration tests: one binary, a module per concern.

mod bench_rig;
mod cli;
mod common;
mod errors;
mod joint_torque;
mod joints;
mod multibody;
mod recording;
mod table5;
mod visuals;
