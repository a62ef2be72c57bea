//! The simulation of one run: what is reported at an instant ([`sample`]), the mutable
//! state and its coupled substep ([`state`]), the methods over the substep ([`stepping`]),
//! the checks watching every substep ([`monitor`], [`task`]), the control period that
//! advances the state by its method ([`period`]), and the loop ([`runner`]) with its sinks
//! ([`sink`]).

pub mod monitor;
pub mod period;
pub mod runner;
pub mod sample;
pub mod sink;
pub mod state;
pub mod stepping;
pub mod task;
