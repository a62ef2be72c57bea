//! File formats, free of the simulation: the recording (rerun `.rrd`, CSV), rig logs, plots.
//! Nothing here imports another layer of the crate.

pub mod plot;
pub mod record;
pub mod riglog;
pub mod spool;
