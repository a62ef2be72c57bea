//! How a long job reports how far it has got, without knowing who watches: the analysis
//! layer calls back, the command line draws the bar ([`crate::cmd::progress`]).

/// What a job reports as it goes: `(done, total)` items, from any thread.
pub type OnDone<'a> = &'a (dyn Fn(usize, usize) + Sync);

/// A callback for jobs run without a bar.
pub fn silent(_done: usize, _total: usize) {}
