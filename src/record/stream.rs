//! A rerun recording written as the run goes: static geometry and the blueprint first, then
//! rows buffered into columns and sent (`send_columns`) every [`ROWS_PER_CHUNK`] rows, so a
//! run of any length holds at most one chunk in memory and logs at a few hundred ns a row.

use std::path::{Path, PathBuf};
use std::time::Duration;

use rerun::blueprint::{
    Blueprint, ContainerLike, Horizontal, Spatial3DView, Tabs, TextLogView, TimePanel,
    TimeSeriesView, Vertical,
};
use rerun::external::re_uri::RedapUri;
use rerun::sink::{GrpcSink, LogSink};
use rerun::{
    ApplicationId, Asset3D, Boxes3D, Capsules3D, Color, Cylinders3D, Ellipsoids3D, EntityPath,
    FillMode, Quaternion, RecordingStream, RecordingStreamBuilder, Scalars, SeriesLines, TextLog,
    TimeColumn, Transform3D, ViewCoordinates,
};

use super::rrd::{check_footer, ROWS_PER_CHUNK, SIM_TIME, STEP};
use super::scene::{Layout, Pose, Scene, ShapeKind, ViewKind};
use super::sink::{ErrorSlot, RrdFileSink};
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
    times: Vec<f64>,
    steps: Vec<i64>,
    sequence_timeline: Option<String>,
    scalars: Vec<Vec<f64>>,
    translations: Vec<Vec<[f32; 3]>>,
    rotations: Vec<Vec<[f32; 4]>>,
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
    /// Opens the target, logs the static data (series styles, view coordinates, every
    /// body's geometry) and attaches the blueprint.
    ///
    /// Errors if `app_id` is empty, an entity path is malformed or used twice, a mesh file
    /// cannot be read, the viewer URL is not a rerun proxy URL, or the file cannot be
    /// created. With [`Viewer::Spawn`] and no viewer installed the spawn error is returned.
    pub fn create(
        target: &RrdTarget,
        app_id: &str,
        recording_name: &str,
        layout: &RecordingLayout,
    ) -> Result<Self, RecordError> {
        let name = match (&target.file, &target.viewer) {
            (Some(f), _) => f.clone(),
            (None, Viewer::Connect(url)) => PathBuf::from(url),
            (None, _) => PathBuf::from("the rerun viewer"),
        };
        let invalid = |reason: String| RecordError::InvalidLog {
            path: name.clone(),
            reason,
        };
        let rerun_error = |message: String| RecordError::Rerun {
            path: name.clone(),
            message,
        };
        let app_id = ApplicationId::try_new(app_id).map_err(|e| invalid(e.to_string()))?;
        let mut seen = std::collections::HashSet::new();
        let mut unique = |p: &str| -> Result<EntityPath, RecordError> {
            let e = strict(p).map_err(invalid)?;
            if !seen.insert(e.clone()) {
                return Err(invalid(format!("entity path {p:?} is used twice")));
            }
            Ok(e)
        };
        let series = layout
            .series
            .iter()
            .map(|s| unique(&s.entity_path))
            .collect::<Result<Vec<_>, _>>()?;
        let moving = layout
            .scene
            .moving()
            .map(|b| unique(&b.entity_path))
            .collect::<Result<Vec<_>, _>>()?;

        let viewer_url = match &target.viewer {
            Viewer::None => None,
            Viewer::Connect(url) => Some(url.clone()),
            Viewer::Spawn => {
                let info = rerun::spawn(&rerun::SpawnOptions::default()).map_err(|e| {
                    rerun_error(format!(
                        "cannot start the viewer ({}); install it with `{VIEWER_INSTALL}`",
                        one_line(e)
                    ))
                })?;
                Some(format!("rerun+http://127.0.0.1:{}/proxy", info.port))
            }
        };
        let grpc = match &viewer_url {
            None => None,
            Some(url) => match url.parse::<RedapUri>() {
                Ok(RedapUri::Proxy(uri)) => Some(GrpcSink::new(uri)),
                _ => {
                    return Err(invalid(format!(
                        "viewer URL {url:?} is not a rerun proxy URL such as \
                         rerun+http://127.0.0.1:9876/proxy"
                    )))
                }
            },
        };
        let file = target.file.as_deref().map(TempFile::new).transpose()?;

        // `enabled(true)`: the `RERUN=off` environment variable must not turn a requested
        // recording into an empty file.
        let mut builder = RecordingStreamBuilder::new(app_id)
            .enabled(true)
            .recording_name(recording_name);
        if let Some(l) = &layout.blueprint {
            builder = builder.with_blueprint(blueprint(l));
        }
        let (sink, writer_error) = match &file {
            Some(f) => {
                let (sink, slot) =
                    RrdFileSink::create(&f.tmp).map_err(|e| rerun_error(one_line(e)))?;
                (Some(sink), Some(slot))
            }
            None => (None, None),
        };
        let mut sinks: Vec<Box<dyn LogSink>> = Vec::new();
        if let Some(f) = sink {
            sinks.push(Box::new(f));
        }
        if let Some(g) = grpc {
            sinks.push(Box::new(g));
        }
        if sinks.is_empty() {
            return Err(invalid("no file and no viewer to record to".into()));
        }
        let rec = builder
            .set_sinks(sinks)
            .map_err(|e| rerun_error(one_line(e)))?;

        let mut stream = RrdStream {
            rec: Some(rec),
            writer_error,
            name,
            file,
            has_viewer: viewer_url.is_some(),
            scalars: vec![Vec::with_capacity(ROWS_PER_CHUNK); series.len()],
            translations: vec![Vec::with_capacity(ROWS_PER_CHUNK); moving.len()],
            rotations: vec![Vec::with_capacity(ROWS_PER_CHUNK); moving.len()],
            series,
            moving,
            times: Vec::with_capacity(ROWS_PER_CHUNK),
            steps: Vec::with_capacity(ROWS_PER_CHUNK),
            sequence_timeline: layout.sequence_timeline.clone(),
        };
        stream.log_statics(layout)?;
        Ok(stream)
    }

    fn rec(&self) -> &RecordingStream {
        self.rec.as_ref().expect("the stream is open until finish")
    }

    fn rerun_error(&self, e: impl std::fmt::Display) -> RecordError {
        RecordError::Rerun {
            path: self.name.clone(),
            message: one_line(e),
        }
    }

    fn log_statics(&mut self, layout: &RecordingLayout) -> Result<(), RecordError> {
        let rec = self.rec().clone();
        let err = |e: rerun::RecordingStreamError| self.rerun_error(e);
        for (s, entity) in layout.series.iter().zip(&self.series) {
            rec.log_static(
                entity.clone(),
                &SeriesLines::new().with_names([s.label.as_str()]),
            )
            .map_err(err)?;
        }
        let scene = &layout.scene;
        if !scene.root.is_empty() {
            let root = strict(&scene.root).map_err(|reason| RecordError::InvalidLog {
                path: self.name.clone(),
                reason,
            })?;
            rec.log_static(root, &ViewCoordinates::RIGHT_HAND_Z_UP())
                .map_err(err)?;
        }
        for body in &scene.bodies {
            let bad = |reason| RecordError::InvalidLog {
                path: self.name.clone(),
                reason,
            };
            let body_path = strict(&body.entity_path).map_err(bad)?;
            if !body.moving {
                rec.log_static(body_path.clone(), &transform(&body.pose))
                    .map_err(err)?;
            }
            for shape in &body.shapes {
                let path = strict(&format!("{}/{}", body.entity_path, shape.name)).map_err(bad)?;
                let [r, g, b, a] = shape.rgba;
                let colour = Color::from_unmultiplied_rgba(r, g, b, a);
                let mut t = transform(&shape.pose);
                match &shape.kind {
                    ShapeKind::Box { half_size_m } => rec.log_static(
                        path.clone(),
                        &Boxes3D::from_half_sizes([f32x3(*half_size_m)])
                            .with_colors([colour])
                            .with_fill_mode(FillMode::Solid),
                    ),
                    ShapeKind::Cylinder { radius_m, length_m } => rec.log_static(
                        path.clone(),
                        &Cylinders3D::from_lengths_and_radii(
                            [*length_m as f32],
                            [*radius_m as f32],
                        )
                        .with_colors([colour])
                        .with_fill_mode(FillMode::Solid),
                    ),
                    ShapeKind::Capsule { radius_m, length_m } => rec.log_static(
                        path.clone(),
                        // rerun's capsule runs from its origin along +z; URDF's is centred.
                        &Capsules3D::from_lengths_and_radii([*length_m as f32], [*radius_m as f32])
                            .with_translations([[0.0, 0.0, -(*length_m as f32) / 2.0]])
                            .with_colors([colour])
                            .with_fill_mode(FillMode::Solid),
                    ),
                    ShapeKind::Sphere { radius_m } => rec.log_static(
                        path.clone(),
                        &Ellipsoids3D::from_radii([*radius_m as f32])
                            .with_colors([colour])
                            .with_fill_mode(FillMode::Solid),
                    ),
                    ShapeKind::Mesh {
                        path: file,
                        media_type,
                        scale,
                    } => {
                        let bytes = std::fs::read(file).map_err(|source| RecordError::Asset {
                            path: self.name.clone(),
                            asset: file.clone(),
                            source,
                        })?;
                        t = t.with_scale(f32x3(*scale));
                        rec.log_static(
                            path.clone(),
                            &Asset3D::from_file_contents(bytes, Some(*media_type))
                                .with_albedo_factor(colour.0),
                        )
                    }
                }
                .map_err(err)?;
                rec.log_static(path, &t).map_err(err)?;
            }
        }
        Ok(())
    }

    /// Appends one row: its step index and time, one value per series and one pose per
    /// moving body (in the layout's order). Every [`ROWS_PER_CHUNK`] rows the columns are
    /// sent. Times are stored as whole nanoseconds; poses as rerun's f32.
    pub fn push(
        &mut self,
        step: i64,
        t_s: f64,
        scalars: &[f64],
        poses: &[Pose],
    ) -> Result<(), RecordError> {
        if !(t_s.is_finite() && t_s.abs() < MAX_ABS_TIME_S) {
            return Err(RecordError::InvalidLog {
                path: self.name.clone(),
                reason: format!("sample time {t_s} s cannot be recorded"),
            });
        }
        if scalars.len() != self.scalars.len() || poses.len() != self.moving.len() {
            return Err(RecordError::InvalidLog {
                path: self.name.clone(),
                reason: format!(
                    "a row has {} values and {} poses for {} series and {} moving bodies",
                    scalars.len(),
                    poses.len(),
                    self.scalars.len(),
                    self.moving.len()
                ),
            });
        }
        self.times.push(t_s);
        self.steps.push(step);
        for (col, &v) in self.scalars.iter_mut().zip(scalars) {
            col.push(v);
        }
        for (k, p) in poses.iter().enumerate() {
            self.translations[k].push(f32x3(p.translation_m));
            self.rotations[k].push(f32x4(p.rotation_xyzw));
        }
        if self.times.len() >= ROWS_PER_CHUNK {
            self.send()?;
        }
        Ok(())
    }

    /// Sends the buffered rows as one chunk per entity.
    fn send(&mut self) -> Result<(), RecordError> {
        if self.times.is_empty() {
            return Ok(());
        }
        let rec = self.rec().clone();
        // Time columns hold their data behind `Arc`s, so cloning them per entity is cheap.
        let timelines: Vec<TimeColumn> = match &self.sequence_timeline {
            Some(name) => {
                self.times.clear();
                let timeline =
                    rerun::TimelineName::try_new(name).map_err(|e| self.rerun_error(e))?;
                vec![TimeColumn::new_sequence(timeline, self.steps.drain(..))]
            }
            None => vec![
                TimeColumn::new_duration_secs(SIM_TIME, self.times.drain(..)),
                TimeColumn::new_sequence(STEP, self.steps.drain(..)),
            ],
        };
        for (col, entity) in self.scalars.iter_mut().zip(&self.series) {
            let columns = Scalars::new(col.drain(..))
                .columns_of_unit_batches()
                .map_err(|e| RecordError::Rerun {
                    path: self.name.clone(),
                    message: one_line(e),
                })?;
            rec.send_columns(entity.clone(), timelines.clone(), columns)
                .map_err(|e| RecordError::Rerun {
                    path: self.name.clone(),
                    message: one_line(e),
                })?;
        }
        for k in 0..self.moving.len() {
            let columns = Transform3D::update_fields()
                .with_many_translation(self.translations[k].drain(..))
                .with_many_quaternion(self.rotations[k].drain(..).map(Quaternion::from_xyzw))
                .columns_of_unit_batches()
                .map_err(|e| self.rerun_error(e))?;
            rec.send_columns(self.moving[k].clone(), timelines.clone(), columns)
                .map_err(|e| self.rerun_error(e))?;
        }
        Ok(())
    }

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

    /// Sends the last rows, waits for the file (and viewer) to take everything, checks that
    /// the file is complete and renames it over its target. Returns a warning if a viewer
    /// did not take all the data (the file is complete all the same).
    pub fn finish(mut self) -> Result<Option<String>, RecordError> {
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

/// The rerun blueprint of a layout, on the [`SIM_TIME`] timeline.
fn blueprint(layout: &Layout) -> Blueprint {
    fn container(l: &Layout) -> ContainerLike {
        match l {
            Layout::Horizontal(parts) => {
                let shares: Vec<f32> = parts.iter().map(|p| p.1).collect();
                Horizontal::new(parts.iter().map(|p| container(&p.0)))
                    .with_column_shares(shares)
                    .into()
            }
            Layout::Vertical(parts) => {
                let shares: Vec<f32> = parts.iter().map(|p| p.1).collect();
                Vertical::new(parts.iter().map(|p| container(&p.0)))
                    .with_row_shares(shares)
                    .into()
            }
            Layout::Tabs(parts) => Tabs::new(parts.iter().map(container)).into(),
            Layout::View(v) => {
                let contents: Vec<String> =
                    v.contents.iter().map(|c| format!("+ {c}/**")).collect();
                match v.kind {
                    ViewKind::Spatial3D => Spatial3DView::new(v.name.as_str())
                        .with_origin(v.origin.as_str())
                        .with_contents(contents)
                        .into(),
                    ViewKind::TimeSeries => TimeSeriesView::new(v.name.as_str())
                        .with_origin(v.origin.as_str())
                        .with_contents(contents)
                        .into(),
                    ViewKind::TextLog => TextLogView::new(v.name.as_str())
                        .with_origin(v.origin.as_str())
                        .with_contents(contents)
                        .into(),
                }
            }
        }
    }
    // The viewer would otherwise pick the `step` timeline; plots read better in seconds.
    Blueprint::new(container(layout))
        .with_auto_layout(false)
        .with_auto_views(false)
        .with_time_panel(TimePanel::new().with_timeline(SIM_TIME))
}
