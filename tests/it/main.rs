//! svasim's integration tests: one binary, a module per concern.

mod actuators;
mod bench_rig;
mod cli;
mod common;
mod drive;
mod errors;
mod identify;
mod joint_torque;
mod joints;
mod multibody;
mod recording;
mod reference;
mod replay;
mod table5;
mod udp;
mod visuals;
