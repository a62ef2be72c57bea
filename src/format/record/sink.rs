//! The file end of a recording: rerun's encoder on a writer thread of our own.
//!
//! rerun's `FileSink` does the same, but leaves all of the file's pages dirty until the end,
//! so that the `fsync` that makes a finished recording durable (before it is renamed over
//! its target) had to write the whole file back at once: 35 ms for the 10 MB of a 10 s run of
//! the 4-joint arm, a quarter of that run's simulation time. This writer has the file synced
//! every [`WRITEBACK_BYTES`] as it goes, on a thread of its own, so the final `fsync` finds
//! little left to do. It also reports its errors to the stream that owns it instead of only
//! logging them.

use std::fs::File;
use std::path::Path;
use std::sync::mpsc::{sync_channel, Receiver, SyncSender};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

use rerun::external::re_log_encoding::{CrateVersion, Encoder, EncodingOptions};
use rerun::log::LogMsg;
use rerun::sink::{LogSink, SinkFlushError};

/// Bytes written between two requests to start write-back: large enough that the requests
/// cost nothing, small enough that little is left dirty at the end.
const WRITEBACK_BYTES: u64 = 1 << 20;

/// Messages the writer may hold before `send` blocks (back-pressure on the simulation).
const QUEUE: usize = 1024;

enum Command {
    Write(LogMsg),
    Flush(SyncSender<Result<(), String>>),
}

/// The first error the writer thread met, shared with the stream that reads it at the end.
pub(super) type ErrorSlot = Arc<Mutex<Option<String>>>;

/// A [`LogSink`] that encodes every message into one `.rrd` file on its own thread. Dropping
/// it writes the footer and closes the file.
pub(super) struct RrdFileSink {
    tx: Option<SyncSender<Command>>,
    thread: Option<JoinHandle<()>>,
    error: ErrorSlot,
}

impl RrdFileSink {
    /// Creates `path` (which must not exist) and starts the writer. The returned slot holds
    /// the writer's first error, if any, once the sink is dropped.
    pub(super) fn create(path: &Path) -> Result<(Self, ErrorSlot), String> {
        let file = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(path)
            .map_err(|e| e.to_string())?;
        let writeback = Writeback::of(&file);
        let encoder = Encoder::new_eager(
            CrateVersion::LOCAL,
            // Uncompressed: LZ4 was over half of the writer's time (20 ms per 10 s of the
            // 4-joint arm), for files 1.7× smaller.
            EncodingOptions::PROTOBUF_UNCOMPRESSED,
            file,
        )
        .map_err(|e| e.to_string())?;
        let (tx, rx) = sync_channel(QUEUE);
        let error = ErrorSlot::default();
        let slot = error.clone();
        let thread = std::thread::Builder::new()
            .name("svasim_rrd_writer".into())
            .spawn(move || write_all(encoder, writeback, &rx, &slot))
            .map_err(|e| e.to_string())?;
        let sink = RrdFileSink {
            tx: Some(tx),
            thread: Some(thread),
            error: error.clone(),
        };
        Ok((sink, error))
    }

    fn fail(&self, message: String) {
        let mut slot = self.error.lock().unwrap_or_else(|p| p.into_inner());
        slot.get_or_insert(message);
    }
}

/// The writer thread: encodes each message, and finishes the file (its footer) when the
/// channel closes. After an error it keeps draining the channel so senders never block.
fn write_all(
    mut encoder: Encoder<File>,
    mut writeback: Writeback,
    rx: &Receiver<Command>,
    error: &ErrorSlot,
) {
    let fail = |message: String| {
        let mut slot = error.lock().unwrap_or_else(|p| p.into_inner());
        slot.get_or_insert(message);
    };
    let mut failed = false;
    while let Ok(cmd) = rx.recv() {
        match cmd {
            Command::Write(msg) if !failed => match encoder.append(&msg) {
                Ok(n) => writeback.wrote(n),
                Err(e) => {
                    fail(e.to_string());
                    failed = true;
                }
            },
            Command::Write(_) => {}
            Command::Flush(done) => {
                let r = if failed {
                    Err("an earlier write failed".to_string())
                } else {
                    encoder.flush_blocking().map_err(|e| e.to_string())
                };
                let _ = done.send(r);
            }
        }
    }
    if !failed {
        if let Err(e) = encoder.finish() {
            fail(e.to_string());
        }
    }
    // The file closes with the encoder; the syncing thread stops with `writeback`.
    drop(encoder);
    drop(writeback);
}

impl LogSink for RrdFileSink {
    fn send(&self, msg: LogMsg) {
        let sent = self
            .tx
            .as_ref()
            .is_some_and(|tx| tx.send(Command::Write(msg)).is_ok());
        if !sent {
            self.fail("the recording's writer thread stopped".into());
        }
    }

    fn flush_blocking(&self, timeout: Duration) -> Result<(), SinkFlushError> {
        let (done, wait) = sync_channel(1);
        let tx = self
            .tx
            .as_ref()
            .ok_or_else(|| SinkFlushError::failed("the writer is closed"))?;
        tx.send(Command::Flush(done))
            .map_err(|_| SinkFlushError::failed("the recording's writer thread stopped"))?;
        match wait.recv_timeout(timeout) {
            Ok(r) => r.map_err(SinkFlushError::failed),
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => Err(SinkFlushError::Timeout),
            Err(_) => Err(SinkFlushError::failed(
                "the recording's writer thread stopped",
            )),
        }
    }

    fn defers_finalization_to_shutdown(&self) -> bool {
        // The footer is written when the sink is dropped, like rerun's own file sink.
        true
    }
}

impl Drop for RrdFileSink {
    fn drop(&mut self) {
        // Closing the channel lets the writer finish the file; wait for it.
        drop(self.tx.take());
        if let Some(t) = self.thread.take() {
            if t.join().is_err() {
                self.fail("the recording's writer thread panicked".into());
            }
        }
    }
}

/// Writes back what the encoder wrote, as it goes: every [`WRITEBACK_BYTES`] a syncing
/// thread is asked to `fdatasync` the file. Only a real sync helps here: starting the
/// write-back alone (`sync_file_range`) still left a 13 ms `fsync` at the end on ext4,
/// where periodic `fdatasync`s leave 0.1–4 ms; and on its own thread the sync never stalls
/// the encoder.
struct Writeback {
    tx: Option<SyncSender<()>>,
    thread: Option<JoinHandle<()>>,
    written: u64,
    requested: u64,
}

impl Writeback {
    /// A syncing thread for `file`, or none if the file cannot be shared or the thread not
    /// started (the final `fsync` then does all the work).
    fn of(file: &File) -> Self {
        let mut w = Writeback {
            tx: None,
            thread: None,
            written: 0,
            requested: 0,
        };
        let Ok(file) = file.try_clone() else {
            return w;
        };
        // One pending request is enough: a sync covers everything written before it.
        let (tx, rx) = sync_channel::<()>(1);
        if let Ok(t) = std::thread::Builder::new()
            .name("svasim_rrd_sync".into())
            .spawn(move || {
                while rx.recv().is_ok() {
                    // A failed sync only means the final one has more to do.
                    let _ = file.sync_data();
                }
            })
        {
            w.tx = Some(tx);
            w.thread = Some(t);
        }
        w
    }

    fn wrote(&mut self, n: u64) {
        self.written += n;
        if self.written - self.requested >= WRITEBACK_BYTES {
            if let Some(tx) = &self.tx {
                // Full: a sync is pending and will cover these bytes too.
                let _ = tx.try_send(());
            }
            self.requested = self.written;
        }
    }
}

impl Drop for Writeback {
    fn drop(&mut self) {
        drop(self.tx.take());
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}
