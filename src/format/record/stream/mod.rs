//! A rerun recording written as the run goes: static geometry and the blueprint first, then
//! rows buffered into columns and sent as one chunk per entity every [`ROWS_PER_CHUNK`] rows,
//! so a run of any length holds at most one chunk in memory and logs at about 0.3 µs a row
//! (the 4-joint arm's 33 entities). The chunks are built directly from the column buffers
//! with rerun's public `Chunk` API rather than through `send_columns`, which copied every
//! value and sorted every chunk by time (the rows are already in order): 1.2 µs a row.
//!
//! This module holds the stream and its row-level entry points ([`RrdStream::push`],
//! [`RrdStream::event`], [`RrdStream::finish`]); opening it is in `open`, the static data
//! (series names, styles, geometry) in `statics`, the chunks sent from the buffered
//! columns in `columns`, the viewer layout in `blueprint`.

mod blueprint;
mod columns;
mod legend;
mod meshes;
mod open;
mod statics;

use std::path::{Path, PathBuf};
use std::time::Duration;

use rerun::{EntityPath, Quaternion, RecordingStream, TextLog, Transform3D};

use super::format::{check_footer, ROWS_PER_CHUNK, SIM_TIME, STEP, TAIL_RATIO, TAIL_ROWS};
use super::scene::{Arrow, Layout, Pose, Scene};
use super::sink::ErrorSlot;
use super::{one_line, RecordError, TempFile};

/// How to install the viewer, for messages.
pub const VIEWER_INSTALL: &str = "pip install rerun-sdk==0.36.3";

/// Largest |time| in seconds that fits rerun's timeline, which stores signed nanoseconds.
const MAX_ABS_TIME_S: f64 = i64::MAX as f64 / 1e9;

/// How long finishing waits for a viewer to take the last data.
const VIEWER_FLUSH: Duration = Duration::from_secs(10);

/// Whether, and how, a recording is also shown live.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum Viewer {
    /// No live viewer.
    #[default]
    None,
    /// Start a local `rerun` viewer (it must be on `PATH`, see [`viewer_on_path`]).
    Spawn,
    /// Stream to a running viewer at this URL, e.g. `rerun+http://127.0.0.1:9876/proxy`.
    Connect(String),
}

/// Where a recording goes: a file, a viewer, or both.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct RrdTarget {
    /// The `.rrd` file, written atomically.
    pub file: Option<PathBuf>,
    /// The live viewer.
    pub viewer: Viewer,
}

/// One scalar time series.
#[derive(Debug, Clone, PartialEq)]
pub struct SeriesSpec {
    /// Its entity path.
    pub entity_path: String,
    /// The label the viewer shows for it.
    pub label: String,
    /// Its line colour (8-bit RGBA), if not the viewer's pick.
    pub rgba: Option<[u8; 4]>,
}

/// What a recording holds besides its rows: the series (in row order), the scene (its
/// moving bodies in row order) and the layout.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RecordingLayout {
    /// Scalar series; each row gives one value per series, in this order.
    pub series: Vec<SeriesSpec>,
    /// Bodies and their static geometry; each row gives one pose per moving body.
    pub scene: Scene,
    /// The viewer layout, attached as the recording's blueprint (and made active).
    pub blueprint: Option<Layout>,
    /// Index rows on this sequence timeline alone instead of `sim_time` and `step` (for data
    /// that is not a time series, such as impedance against frequency).
    pub sequence_timeline: Option<String>,
    /// How many rows will be pushed, if known. The last chunks are then made smaller and
    /// smaller, so that finishing waits for the encoding of a few hundred rows rather than
    /// of a whole chunk.
    pub expected_rows: Option<usize>,
    /// How long the rows will span, s, if known (a run's duration): a live viewer's plots
    /// are laid out for it (a file's for the rows it holds).
    pub duration_s: Option<f64>,
}

/// The `rerun` executable on `PATH`, if there is one.
pub fn viewer_on_path() -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|d| d.join("rerun"))
        .find(|p| is_executable(p))
}

fn is_executable(p: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt as _;
        p.metadata()
            .is_ok_and(|m| m.is_file() && m.permissions().mode() & 0o111 != 0)
    }
    #[cfg(not(unix))]
    {
        p.is_file() || p.with_extension("exe").is_file()
    }
}

/// A recording being written. Rows go in with [`RrdStream::push`], events with
/// [`RrdStream::event`]; [`RrdStream::finish`] completes the file. Dropped unfinished (an
/// error elsewhere, a diverged run), it removes its temporary file: no partial recording is
/// ever left under the target's name.
pub struct RrdStream {
    rec: Option<RecordingStream>,
    /// The file writer's first error, if any (read once the stream is closed).
    writer_error: Option<ErrorSlot>,
    /// What errors name: the target file, or the viewer.
    name: PathBuf,
    file: Option<TempFile>,
    has_viewer: bool,
    series: Vec<EntityPath>,
    moving: Vec<EntityPath>,
    arrows: Vec<EntityPath>,
    /// Rows pushed so far, and how many are expected in all.
    pushed: usize,
    expected_rows: Option<usize>,
    times: Vec<f64>,
    steps: Vec<i64>,
    sequence_timeline: Option<String>,
    scalars: Vec<Vec<f64>>,
    /// Per moving body, x, y, z of each row.
    translations: Vec<Vec<f32>>,
    /// Per moving body, x, y, z, w of each row.
    rotations: Vec<Vec<f32>>,
    /// Per arrow, x, y, z of each row's origin.
    arrow_origins: Vec<Vec<f32>>,
    /// Per arrow, x, y, z of each row's vector.
    arrow_vectors: Vec<Vec<f32>>,
    /// The meshes logged once per file, and their instances.
    meshes: Vec<meshes::MeshGroup>,
    /// Per mesh group that moves, x, y, z of each instance of each row.
    mesh_translations: Vec<Vec<f32>>,
    /// Per mesh group that moves, x, y, z, w of each instance of each row.
    mesh_rotations: Vec<Vec<f32>>,
    /// The layout and application, until the blueprint is sent with the first row (its
    /// camera framed on the scene as that row places it).
    pending_blueprint: Option<(rerun::ApplicationId, Layout)>,
    /// The scene's shape corners, for that framing.
    scene_points: meshes::ScenePoints,
    /// The 3-D views' camera, framed at the first row.
    eye: Option<super::scene::Eye>,
    /// Each plot's legend, for the room its time axis makes for it.
    legends: Vec<legend::Legend>,
    /// The times of the first and the last row pushed.
    span_s: Option<[f64; 2]>,
    /// How long the rows will span, if known (the layout's `duration_s`).
    duration_s: Option<f64>,
}

fn f32x3(v: [f64; 3]) -> [f32; 3] {
    v.map(|x| x as f32)
}

fn f32x4(v: [f64; 4]) -> [f32; 4] {
    v.map(|x| x as f32)
}

fn transform(p: &Pose) -> Transform3D {
    Transform3D::from_translation_rotation(
        f32x3(p.translation_m),
        Quaternion::from_xyzw(f32x4(p.rotation_xyzw)),
    )
}

/// Parses an entity path strictly: a forgiving parse would silently rewrite it, and the
/// reader would then not find the data under the name it was logged as.
fn strict(path: &str) -> Result<EntityPath, String> {
    EntityPath::parse_strict(path)
        .map_err(|err| format!("bad entity path {path:?}: {}", one_line(err)))
}

impl RrdStream {
    fn rec(&self) -> &RecordingStream {
        self.rec.as_ref().expect("the stream is open until finish")
    }

    fn rerun_error(&self, e: impl std::fmt::Display) -> RecordError {
        RecordError::Rerun {
            path: self.name.clone(),
            message: one_line(e),
        }
    }

    /// Appends one row: its step index and time, one value per series, one pose per moving
    /// body and one arrow per arrow spec (in the layout's order). Every `ROWS_PER_CHUNK`
    /// rows (more often towards the end when the layout says how many rows to expect) the
    /// columns are sent. Times are stored as whole nanoseconds; poses and arrows as rerun's
    /// f32.
    pub fn push(
        &mut self,
        step: i64,
        t_s: f64,
        scalars: &[f64],
        poses: &[Pose],
        arrows: &[Arrow],
    ) -> Result<(), RecordError> {
        if !(t_s.is_finite() && t_s.abs() < MAX_ABS_TIME_S) {
            return Err(RecordError::InvalidLog {
                path: self.name.clone(),
                reason: format!("sample time {t_s} s cannot be recorded"),
            });
        }
        if scalars.len() != self.scalars.len()
            || poses.len() != self.moving.len()
            || arrows.len() != self.arrows.len()
        {
            return Err(RecordError::InvalidLog {
                path: self.name.clone(),
                reason: format!(
                    "a row has {} values, {} poses and {} arrows for {} series, {} moving bodies \
                     and {} arrows",
                    scalars.len(),
                    poses.len(),
                    arrows.len(),
                    self.scalars.len(),
                    self.moving.len(),
                    self.arrows.len()
                ),
            });
        }
        self.times.push(t_s);
        self.steps.push(step);
        for (col, &v) in self.scalars.iter_mut().zip(scalars) {
            col.push(v);
        }
        for (k, p) in poses.iter().enumerate() {
            self.translations[k].extend(f32x3(p.translation_m));
            self.rotations[k].extend(f32x4(p.rotation_xyzw));
        }
        for (k, a) in arrows.iter().enumerate() {
            self.arrow_origins[k].extend(f32x3(a.origin_m));
            self.arrow_vectors[k].extend(f32x3(a.vector_m));
        }
        let moving_groups = self.meshes.iter().filter(|g| g.moves());
        for ((g, t), r) in moving_groups
            .zip(&mut self.mesh_translations)
            .zip(&mut self.mesh_rotations)
        {
            g.push_row(poses, t, r);
        }
        let t0 = self.span_s.map_or(t_s, |s| s[0]);
        self.span_s = Some([t0, t_s]);
        if self.pushed == 0 {
            self.eye = super::scene::framing_eye(&self.scene_points.placed(poses));
            // A live viewer gets the layout now, its plots laid out for the run's duration
            // if known; a file gets it at the end, laid out for the rows it holds.
            if self.has_viewer {
                let span = self.duration_s.map(|d| [t_s, t_s + d]);
                self.send_blueprint(span)?;
            }
        }
        self.pushed += 1;
        if self.chunk_is_due() {
            self.send()?;
        }
        Ok(())
    }

    /// Whether the buffered rows make a chunk: [`ROWS_PER_CHUNK`] of them, or, near the end
    /// of a run of known length, at least [`TAIL_ROWS`] and [`TAIL_RATIO`] times as many as
    /// are still to come. The writer encodes a row several times faster than the simulation
    /// makes one, so each of these shrinking chunks is about encoded by the time the next is
    /// sent, and finishing waits only for the last few hundred rows (5 ms on the 4-joint
    /// arm, where a whole last chunk took 10–20 ms).
    fn chunk_is_due(&self) -> bool {
        let buffered = self.times.len();
        if buffered >= ROWS_PER_CHUNK {
            return true;
        }
        match self.expected_rows {
            Some(n) => {
                let to_come = n.saturating_sub(self.pushed);
                buffered >= TAIL_ROWS && buffered >= TAIL_RATIO * to_come
            }
            None => false,
        }
    }

    /// Sends the buffered rows as one chunk per entity.
    /// Logs a text entry at `entity_path` (e.g. `events/limits`) at this step and time, with a
    /// level such as `INFO`, `WARN`, `ERROR`. Rows buffered so far are sent first, so the
    /// entry sits in order with them.
    pub fn event(
        &mut self,
        entity_path: &str,
        step: i64,
        t_s: f64,
        level: &str,
        text: &str,
    ) -> Result<(), RecordError> {
        let entity = strict(entity_path).map_err(|reason| RecordError::InvalidLog {
            path: self.name.clone(),
            reason,
        })?;
        let rec = self.rec().clone();
        rec.set_duration_secs(SIM_TIME, t_s);
        rec.set_time_sequence(STEP, step);
        rec.log(entity, &TextLog::new(text).with_level(level))
            .map_err(|e| self.rerun_error(e))?;
        rec.reset_time();
        Ok(())
    }

    /// Sends the buffered rows and waits until the file (and viewer) took everything sent so
    /// far. For a writer that pushes rows faster than rerun encodes them (rows read back
    /// from disk rather than simulated): without a wait they queue up in memory.
    pub fn flush(&mut self) -> Result<(), RecordError> {
        self.send()?;
        self.rec().flush_blocking().map_err(|e| self.rerun_error(e))
    }

    /// Sends the last rows, waits for the file (and viewer) to take everything, checks that
    /// the file is complete and renames it over its target. Returns a warning if a viewer
    /// did not take all the data (the file is complete all the same).
    pub fn finish(mut self) -> Result<Option<String>, RecordError> {
        if self.pushed == 0 {
            self.eye = super::scene::framing_eye(&self.scene_points.placed(&[]));
        }
        self.send_blueprint(self.span_s)?;
        self.send()?;
        let rec = self.rec.take().expect("open until finish");
        let mut warning = None;
        if self.has_viewer {
            if let Err(e) = rec.flush_with_timeout(VIEWER_FLUSH) {
                if self.file.is_none() {
                    return Err(self.rerun_error(e));
                }
                warning = Some(format!(
                    "the viewer did not take all the data ({}); the file has it",
                    one_line(e)
                ));
            }
        } else {
            rec.flush_blocking().map_err(|e| self.rerun_error(e))?;
        }
        // Dropping the last handle shuts down the batcher and the file writer thread, which
        // writes the footer; only then is the file complete.
        drop(rec);
        if let Some(e) = self
            .writer_error
            .as_ref()
            .and_then(|slot| slot.lock().unwrap_or_else(|p| p.into_inner()).take())
        {
            return Err(self.rerun_error(e));
        }
        if let Some(file) = self.file.take() {
            check_footer(&file.tmp).map_err(|reason| {
                self.rerun_error(format!(
                    "the recording was not finished properly ({reason})"
                ))
            })?;
            file.commit()?;
        }
        Ok(warning)
    }
}

impl Drop for RrdStream {
    fn drop(&mut self) {
        // Close rerun's writer before the temporary file (dropped after this) is removed.
        drop(self.rec.take());
    }
}

#[cfg(test)]
mod tests {
    use super::super::scene::ArrowSpec;
    use super::super::test_util::scratch_dir;
    use super::*;

    #[test]
    fn arrows_come_back_one_per_row_at_their_times() {
        let dir = scratch_dir("arrows");
        let path = dir.join("a.rrd");
        let layout = RecordingLayout {
            scene: Scene {
                arrows: vec![ArrowSpec {
                    entity_path: "world/cuffs/forearm".into(),
                    rgba: [255, 0, 0, 255],
                    radius_m: 0.01,
                }],
                ..Default::default()
            },
            expected_rows: Some(3),
            ..Default::default()
        };
        let target = RrdTarget {
            file: Some(path.clone()),
            ..Default::default()
        };
        let mut s = RrdStream::create(&target, "svasim-test", "t", &layout).unwrap();
        let arrow = |k: f64| Arrow {
            origin_m: [k, 0.5, -1.0],
            vector_m: [0.25 * k, -k, 2.0],
        };
        for k in 0..3 {
            s.push(2 * k, 0.5 * k as f64, &[], &[], &[arrow(k as f64)])
                .unwrap();
        }
        // A row must carry one arrow per spec.
        assert!(s.push(6, 1.5, &[], &[], &[]).is_err());
        s.finish().unwrap();
        let rec = super::super::read_rrd(&path).unwrap();
        let rows = &rec.arrows["/world/cuffs/forearm"];
        assert_eq!(rows.len(), 3);
        for (k, r) in rows.iter().enumerate() {
            let a = arrow(k as f64);
            assert_eq!(r.t_s, Some(0.5 * k as f64));
            assert_eq!(r.step, Some(2 * k as i64));
            assert_eq!(r.origin, Some(a.origin_m.map(|x| x as f32)));
            assert_eq!(r.vector, a.vector_m.map(|x| x as f32));
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
