//! Small building blocks with no knowledge of arms or actuators.

pub mod jobs;
pub mod prng;
