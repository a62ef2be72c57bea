//! Interruption by SIGINT (Ctrl-C) or SIGTERM: the first signal asks every run loop to stop
//! at its next step (so that each temporary output is removed as its writer unwinds), a
//! second one exits at once, removing the temporaries still registered here first.
//!
//! The signals are taken by `signal-hook` on a thread of its own (not in a signal handler),
//! so removing files and exiting there is safe. Nothing is installed until the command line
//! calls [`install`]: a library user (a test) keeps the default behaviour of the signals.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

/// The exit status after an interruption: 128 + SIGINT, as shells report it.
pub const EXIT_INTERRUPTED: u8 = 130;

static REQUESTED: AtomicBool = AtomicBool::new(false);

/// Flags of other layers set with [`REQUESTED`] (the drivers' safety layer).
static ALSO: Mutex<Vec<Arc<AtomicBool>>> = Mutex::new(Vec::new());

/// Temporary files being written, removed by a second signal before it exits.
static TEMPORARIES: Mutex<BTreeSet<PathBuf>> = Mutex::new(BTreeSet::new());

/// Whether a stop was requested (a first SIGINT or SIGTERM): a loop that sees it ends with
/// [`Interrupted`], leaving nothing that claims to be complete.
pub fn requested() -> bool {
    REQUESTED.load(Ordering::Relaxed)
}

/// Asks every loop to stop, as a first signal does.
pub fn request() {
    REQUESTED.store(true, Ordering::SeqCst);
    if let Ok(also) = ALSO.lock() {
        for f in also.iter() {
            f.store(true, Ordering::SeqCst);
        }
    }
}

/// Has `flag` set too when a stop is requested (at once if one already was): for a layer
/// that keeps its own flag, such as the drivers' safety layer.
pub fn also_set(flag: Arc<AtomicBool>) {
    if requested() {
        flag.store(true, Ordering::SeqCst);
    }
    if let Ok(mut also) = ALSO.lock() {
        also.push(flag);
    }
}

/// `Err(Interrupted)` once a stop was requested.
pub fn check() -> Result<(), Interrupted> {
    if requested() {
        Err(Interrupted)
    } else {
        Ok(())
    }
}

/// A run stopped by SIGINT or SIGTERM.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("interrupted (SIGINT or SIGTERM): stopped at the next step, temporary files removed, no summary written")]
pub struct Interrupted;

/// Notes a temporary file that a second signal must remove before exiting.
pub fn register_temporary(path: &Path) {
    if let Ok(mut t) = TEMPORARIES.lock() {
        t.insert(path.to_owned());
    }
}

/// Forgets a temporary file (renamed over its target, or removed).
pub fn forget_temporary(path: &Path) {
    if let Ok(mut t) = TEMPORARIES.lock() {
        t.remove(path);
    }
}

/// Installs the handling of SIGINT and SIGTERM for the life of the process (idempotent).
/// Fails only if the signals cannot be taken over.
pub fn install() -> std::io::Result<()> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    static INSTALLED: AtomicBool = AtomicBool::new(false);
    if INSTALLED.swap(true, Ordering::SeqCst) {
        return Ok(());
    }
    let mut signals = signal_hook::iterator::Signals::new([SIGINT, SIGTERM])?;
    std::thread::Builder::new()
        .name("svasim_signals".into())
        .spawn(move || {
            for _ in signals.forever() {
                if REQUESTED.load(Ordering::SeqCst) {
                    // The second signal: the user does not want to wait for the unwinding.
                    remove_temporaries();
                    std::process::exit(i32::from(EXIT_INTERRUPTED));
                }
                request();
                eprintln!("svasim: stopping at the next step (press Ctrl-C again to exit at once)");
            }
        })?;
    Ok(())
}

/// Removes every registered temporary. The lock is held for microseconds at a time by a
/// writer that registers or forgets a file, so it is waited for, but only briefly: a
/// poisoned lock, or one held by a thread that stopped, must not keep the process alive.
fn remove_temporaries() {
    for _ in 0..100 {
        match TEMPORARIES.try_lock() {
            Ok(t) => {
                for p in t.iter() {
                    let _ = std::fs::remove_file(p);
                }
                return;
            }
            Err(std::sync::TryLockError::Poisoned(e)) => {
                for p in e.into_inner().iter() {
                    let _ = std::fs::remove_file(p);
                }
                return;
            }
            Err(std::sync::TryLockError::WouldBlock) => {
                std::thread::sleep(std::time::Duration::from_millis(2));
            }
        }
    }
}
