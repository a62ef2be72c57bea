//! The simulation of one run: what is reported at an instant ([`sample`]), the mutable
//! state and its coupled substep ([`state`]), the methods over the substep ([`stepping`]),
//! the checks watching every substep ([`monitor`], [`task`]) and the loop with its sinks
//! ([`runner`]).

pub mod monitor;
pub mod runner;
pub mod sample;
pub mod state;
pub mod stepping;
pub mod task;
