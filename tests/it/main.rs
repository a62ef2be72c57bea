//! svasim's integration tests: one binary, a module per concern.

mod actuators;
mod architecture;
pub(crate) mod articulated;
mod bench_rig;
mod cli;
mod common;
mod controllers;
mod docs;
mod drive;
mod engines;
mod errors;
mod exo;
mod identify;
mod impact;
mod joint_torque;
mod joints;
mod multibody;
mod patient;
mod recording;
mod reference;
mod registration;
mod replay;
mod stepping;
mod table5;
mod udp;
mod verdict;
mod visuals;
