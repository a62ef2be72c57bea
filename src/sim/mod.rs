//! The simulation of one run: what is reported at an instant ([`sample`]), the mutable
//! state and its coupled substep ([`state`]), the methods over the substep ([`stepping`])
//! and the explicit one beside them ([`dopri5`]),
//! the checks watching every substep ([`monitor`], [`task`]), the control period that
//! advances the state by its method ([`period`]), and the loop ([`runner`]) with its sinks
//! ([`sink`]); the faults' effects on the command path ([`faults`]), their schedule and the
//! run loop's protective stop ([`protection`]) with the safety layer's checks ([`safety`]).

pub mod dopri5;
pub mod faults;
pub mod monitor;
pub mod period;
pub mod protection;
pub mod runner;
pub mod safety;
pub mod sample;
pub mod sink;
pub mod state;
pub mod stepping;
pub mod task;
