//! Recording of run data: Rerun `.rrd` recordings, CSV tables and JSON summaries.
//!
//! This is the only module of svasim that imports `rerun`; everything else hands it a
//! [`SeriesLog`] (or a JSON value) and never sees a rerun type.
//!
//! Every writer is atomic: the data goes to a hidden temporary file in the target's
//! directory (`.<name>.tmp-<pid>-<n>`), which is synced and then renamed over the target.
//! On any error the temporary file is removed, so a failed or interrupted run never leaves
//! a file behind that looks complete, and an existing target is either fully replaced or
//! left untouched.

mod csv;
mod format;
mod parquet;
mod read;
mod rrd;
mod scene;
mod sink;
mod stream;

use std::ffi::OsString;
use std::fs;
use std::io::{self, Write as _};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

pub use self::csv::{
    read_csv, write_csv, write_table, Cell, CsvFloat, CsvReadError, CsvRecord, CsvStream, CsvTable,
    CsvWriter,
};
pub use self::parquet::{write_parquet, ColumnType, CREATED_BY};
pub use self::read::{
    read_rrd, read_rrd_scalars, read_rrd_scalars_indexed, ArrowRow, InstancesRow, PlotLayout,
    RrdContents, StaticShape, TextEntry, TransformRow,
};
pub use self::rrd::{
    canonical_entity_path, entity_path_of, write_rrd, write_rrd_indexed, SIM_TIME, STEP,
};
pub use self::scene::{
    framing_eye, Arrow, ArrowSpec, Body, Eye, Layout, MeshData, Pose, Scene, Shape, ShapeKind,
    View, ViewKind,
};
pub use self::stream::{
    viewer_on_path, RecordingLayout, RrdStream, RrdTarget, SeriesSpec, Viewer, VIEWER_INSTALL,
};

/// One logged time series.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Series {
    /// Rerun entity path, e.g. `joints/elbow/q_rad`. A leading `/` is optional; the
    /// recording stores the canonical form (see [`canonical_entity_path`]).
    pub entity_path: String,
    /// Column name in the CSV table; also the series label shown by the Rerun viewer.
    pub csv_column: String,
    /// One value per entry of [`SeriesLog::times_s`].
    pub values: Vec<f64>,
}

/// A discrete event of a run (a safety violation), logged as a text entry.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TextEvent {
    /// Simulated time, s.
    pub t_s: f64,
    /// Rerun entity path, e.g. `safety/violations`.
    pub entity_path: String,
    /// The message.
    pub text: String,
    /// Its level as rerun's text log shows it (`INFO`, `WARN`, `ERROR`).
    pub level: &'static str,
}

/// A run's logged data: sample times and series of equal length, and events.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SeriesLog {
    /// Simulated time of each sample, in seconds.
    pub times_s: Vec<f64>,
    /// The series; each has exactly `times_s.len()` values.
    pub series: Vec<Series>,
    /// Events (recording only; the CSV has none), logged at their time as warnings.
    pub events: Vec<TextEvent>,
}

impl SeriesLog {
    /// Checks that every series has one value per sample time.
    fn check_lengths(&self) -> Result<(), String> {
        let n = self.times_s.len();
        for s in &self.series {
            if s.values.len() != n {
                return Err(format!(
                    "series {:?} has {} values but there are {n} sample times",
                    s.entity_path,
                    s.values.len()
                ));
            }
        }
        Ok(())
    }
}

/// Why writing or reading a recording failed. Each message is one line that names the
/// file the caller asked for (never the temporary file) and the reason.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The target path cannot name a file (e.g. it ends in `..`).
    #[error("cannot write {}: {reason}", path.display())]
    InvalidPath {
        /// The requested target.
        path: PathBuf,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// The target's parent directory is missing and cannot be created.
    #[error("cannot write {}: cannot create directory {}: {source}", path.display(), dir.display())]
    CreateDir {
        /// The requested target.
        path: PathBuf,
        /// The directory that could not be created.
        dir: PathBuf,
        /// The underlying error.
        source: io::Error,
    },
    /// Writing, syncing or renaming the file failed.
    #[error("cannot write {}: {source}", path.display())]
    Write {
        /// The requested target.
        path: PathBuf,
        /// The underlying error.
        source: io::Error,
    },
    /// The data cannot be recorded as given (mismatched lengths, bad entity path, …).
    #[error("cannot write {}: {reason}", path.display())]
    InvalidLog {
        /// The requested target.
        path: PathBuf,
        /// What is wrong with the data.
        reason: String,
    },
    /// The rerun SDK failed while recording.
    #[error("cannot write {}: rerun: {message}", path.display())]
    Rerun {
        /// The requested target.
        path: PathBuf,
        /// The SDK's error, flattened to one line (keeps rerun types out of this API).
        message: String,
    },
    /// Serializing the JSON value failed.
    #[error("cannot write {}: {source}", path.display())]
    Json {
        /// The requested target.
        path: PathBuf,
        /// The underlying error.
        source: serde_json::Error,
    },
    /// Opening or reading a recording failed.
    #[error("cannot read {}: {source}", path.display())]
    Read {
        /// The file being read.
        path: PathBuf,
        /// The underlying error.
        source: io::Error,
    },
    /// A mesh file to embed in the recording could not be read.
    #[error("cannot write {}: cannot read mesh {}: {source}", path.display(), asset.display())]
    Asset {
        /// The requested target.
        path: PathBuf,
        /// The mesh file.
        asset: PathBuf,
        /// The underlying error.
        source: io::Error,
    },
    /// The file is not a readable rerun recording.
    #[error("cannot read {}: not a valid rerun recording: {message}", path.display())]
    Decode {
        /// The file being read.
        path: PathBuf,
        /// The decoder's error, flattened to one line.
        message: String,
    },
}

/// Writes `value` as pretty-printed JSON (with a trailing newline), atomically.
pub fn write_json(path: &Path, value: &impl serde::Serialize) -> Result<(), RecordError> {
    write_atomically(path, |tmp| {
        write_new_file(path, tmp, |w| {
            serde_json::to_writer_pretty(&mut *w, value).map_err(|source| RecordError::Json {
                path: path.to_owned(),
                source,
            })?;
            w.write_all(b"\n")
                .map_err(|source| write_error(path, source))
        })
    })
}

/// Writes `text` as it is, atomically (for tables other modules format themselves).
pub fn write_text(path: &Path, text: &str) -> Result<(), RecordError> {
    write_bytes(path, text.as_bytes())
}

/// Writes `bytes` as they are, atomically (encoded images, for example).
pub fn write_bytes(path: &Path, bytes: &[u8]) -> Result<(), RecordError> {
    write_atomically(path, |tmp| {
        write_new_file(path, tmp, |w| {
            w.write_all(bytes)
                .map_err(|source| write_error(path, source))
        })
    })
}

/// Flattens an error message to one line so every [`RecordError`] displays on one line.
fn one_line(message: impl std::fmt::Display) -> String {
    message
        .to_string()
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
}

fn write_error(path: &Path, source: io::Error) -> RecordError {
    RecordError::Write {
        path: path.to_owned(),
        source,
    }
}

/// Distinguishes temporary files of concurrent writes within one process (tests run
/// in parallel threads and may write to the same directory).
static TMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// A hidden temporary file next to a target, renamed over the target by
/// [`TempFile::commit`] and removed when dropped uncommitted (on an error, a panic or an
/// interrupted run), so the target is either fully replaced or left untouched.
#[derive(Debug)]
pub(crate) struct TempFile {
    /// The requested target (named in every error).
    pub(crate) target: PathBuf,
    /// The temporary file (does not exist yet when created).
    pub(crate) tmp: PathBuf,
    dir: PathBuf,
    committed: bool,
}

impl TempFile {
    /// Chooses a fresh temporary path next to `path`, creating the target's folder.
    pub(crate) fn new(path: &Path) -> Result<Self, RecordError> {
        let Some(file_name) = path.file_name() else {
            return Err(RecordError::InvalidPath {
                path: path.to_owned(),
                reason: "the path does not end in a file name",
            });
        };
        let dir = match path.parent() {
            Some(parent) if !parent.as_os_str().is_empty() => parent.to_owned(),
            _ => PathBuf::from("."),
        };
        fs::create_dir_all(&dir).map_err(|source| RecordError::CreateDir {
            path: path.to_owned(),
            dir: dir.clone(),
            source,
        })?;
        let mut tmp_name = OsString::from(".");
        tmp_name.push(file_name);
        tmp_name.push(format!(
            ".tmp-{}-{}",
            std::process::id(),
            TMP_COUNTER.fetch_add(1, Ordering::Relaxed)
        ));
        let tmp = dir.join(tmp_name);
        crate::util::interrupt::register_temporary(&tmp);
        Ok(TempFile {
            target: path.to_owned(),
            tmp,
            dir,
            committed: false,
        })
    }

    /// Syncs the temporary file and renames it over the target.
    pub(crate) fn commit(mut self) -> Result<(), RecordError> {
        let path = self.target.clone();
        sync_file(&self.tmp).map_err(|source| write_error(&path, source))?;
        // Replacing a file frees its blocks: 6–12 ms for the 10 MB recording of a 10 s run
        // on ext4. Holding the old file open defers that to its last close, which is done
        // on a thread of its own (once the new file is in place) so the run does not wait.
        let old = fs::File::open(&path).ok();
        fs::rename(&self.tmp, &path).map_err(|source| write_error(&path, source))?;
        self.committed = true;
        crate::util::interrupt::forget_temporary(&self.tmp);
        // Makes the rename itself durable. Best effort: not every platform or file system
        // can sync a directory, and the data is already complete on disk.
        if let Ok(d) = fs::File::open(&self.dir) {
            let _ = d.sync_all();
        }
        if let Some(old) = old {
            // Should no thread start, the old file is closed (and freed) right here.
            let _ = std::thread::Builder::new()
                .name("svasim_free_old".into())
                .spawn(move || drop(old));
        }
        Ok(())
    }
}

impl Drop for TempFile {
    fn drop(&mut self) {
        if !self.committed {
            let _ = fs::remove_file(&self.tmp);
            crate::util::interrupt::forget_temporary(&self.tmp);
        }
    }
}

/// Runs `write` on a fresh temporary path next to `path`, then syncs the result and renames
/// it over `path`. On any error the temporary file is removed. Errors name `path`.
fn write_atomically(
    path: &Path,
    write: impl FnOnce(&Path) -> Result<(), RecordError>,
) -> Result<(), RecordError> {
    let tmp = TempFile::new(path)?;
    write(&tmp.tmp)?;
    tmp.commit()
}

/// Syncs a file written by someone else (rerun's writer thread). Opened for writing
/// because some platforms refuse to sync a read-only handle.
fn sync_file(path: &Path) -> io::Result<()> {
    fs::OpenOptions::new().write(true).open(path)?.sync_all()
}

/// Creates `tmp` (which must not exist yet, so a stale or foreign file is never
/// overwritten), lets `fill` write through a buffer, and flushes it. Errors name `path`.
fn write_new_file(
    path: &Path,
    tmp: &Path,
    fill: impl FnOnce(&mut io::BufWriter<fs::File>) -> Result<(), RecordError>,
) -> Result<(), RecordError> {
    let file = fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(tmp)
        .map_err(|source| write_error(path, source))?;
    let mut w = io::BufWriter::with_capacity(1 << 16, file);
    fill(&mut w)?;
    w.flush().map_err(|source| write_error(path, source))
}

#[cfg(test)]
mod test_util {
    use std::path::PathBuf;
    use std::sync::atomic::{AtomicU64, Ordering};

    /// A fresh, empty directory under the system temp dir, unique per call.
    pub fn scratch_dir(tag: &str) -> PathBuf {
        static N: AtomicU64 = AtomicU64::new(0);
        let dir = std::env::temp_dir().join(format!(
            "svasim-record-{tag}-{}-{}",
            std::process::id(),
            N.fetch_add(1, Ordering::Relaxed)
        ));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    /// Names of all entries in `dir`, sorted.
    pub fn entries(dir: &std::path::Path) -> Vec<String> {
        let mut names: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    }
}

#[cfg(test)]
mod tests {
    use super::test_util::{entries, scratch_dir};
    use super::*;

    #[test]
    fn json_is_pretty_and_replaces_atomically() {
        let dir = scratch_dir("json");
        let path = dir.join("nested/summary.json");
        let value = serde_json::json!({"peak_torque_nm": 1.25, "ok": true});
        write_json(&path, &value).unwrap();
        let text = fs::read_to_string(&path).unwrap();
        assert!(text.contains("\n  \"ok\": true"), "{text}");
        assert_eq!(
            serde_json::from_str::<serde_json::Value>(&text).unwrap(),
            value
        );

        let value2 = serde_json::json!([1, 2, 3]);
        write_json(&path, &value2).unwrap();
        let back: serde_json::Value =
            serde_json::from_str(&fs::read_to_string(&path).unwrap()).unwrap();
        assert_eq!(back, value2);
        assert_eq!(entries(&dir.join("nested")), ["summary.json"]);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn parent_is_a_file_gives_error_naming_path_and_leaves_nothing() {
        let dir = scratch_dir("badparent");
        let blocker = dir.join("blocker");
        fs::write(&blocker, b"x").unwrap();
        let log = SeriesLog {
            events: Vec::new(),
            times_s: vec![0.0, 0.001],
            series: vec![Series {
                entity_path: "a".into(),
                csv_column: "a".into(),
                values: vec![1.0, 2.0],
            }],
        };
        let targets = [
            blocker.join("out.csv"),
            blocker.join("deeper/out.rrd"),
            blocker.join("out.json"),
        ];
        let errors = [
            write_csv(&targets[0], &log).unwrap_err(),
            write_rrd(&targets[1], "svasim-test", &log).unwrap_err(),
            write_json(&targets[2], &serde_json::json!({})).unwrap_err(),
        ];
        for (target, err) in targets.iter().zip(&errors) {
            let msg = err.to_string();
            assert!(
                msg.contains(&target.display().to_string()),
                "{msg:?} does not name {target:?}"
            );
            assert!(!msg.contains('\n'), "{msg:?}");
            assert!(matches!(err, RecordError::CreateDir { .. }), "{err:?}");
        }
        assert_eq!(entries(&dir), ["blocker"]);
        assert_eq!(fs::read(&blocker).unwrap(), b"x");
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn failed_write_removes_temp_file_and_keeps_old_target() {
        let dir = scratch_dir("failed");
        let path = dir.join("run.csv");
        fs::write(&path, b"old").unwrap();
        let bad = SeriesLog {
            events: Vec::new(),
            times_s: vec![0.0, 1.0],
            series: vec![Series {
                entity_path: "x".into(),
                csv_column: "x".into(),
                values: vec![1.0],
            }],
        };
        let err = write_csv(&path, &bad).unwrap_err();
        assert!(
            err.to_string().contains(&path.display().to_string()),
            "{err}"
        );
        let err = write_rrd(&dir.join("run.rrd"), "svasim-test", &bad).unwrap_err();
        assert!(matches!(err, RecordError::InvalidLog { .. }), "{err:?}");
        // A target that is a directory makes the final rename fail after the data was
        // written: the temporary file must still go away.
        fs::create_dir(dir.join("taken.json")).unwrap();
        let err = write_json(&dir.join("taken.json"), &serde_json::json!(1)).unwrap_err();
        assert!(matches!(err, RecordError::Write { .. }), "{err:?}");
        assert_eq!(fs::read(&path).unwrap(), b"old");
        assert_eq!(entries(&dir), ["run.csv", "taken.json"]);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn path_without_file_name_is_an_error() {
        let err = write_json(Path::new(".."), &serde_json::json!(1)).unwrap_err();
        assert!(matches!(err, RecordError::InvalidPath { .. }), "{err:?}");
        assert!(err.to_string().starts_with("cannot write ..:"), "{err}");
    }
}
