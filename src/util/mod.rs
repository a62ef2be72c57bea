//! Small building blocks with no knowledge of arms or actuators.

pub mod files;
pub mod interrupt;
pub mod jobs;
pub mod prng;
pub mod stats;
