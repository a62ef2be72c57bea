//! A rerun recording written as the run goes: static geometry and the blueprint first, then
//! rows buffered into columns and sent as one chunk per entity every [`ROWS_PER_CHUNK`] rows,
//! so a run of any length holds at most one chunk in memory and logs at about 0.3 µs a row
//! (the 4-joint arm's 33 entities). The chunks are built directly from the column buffers
//! with rerun's public `Chunk` API rather than through `send_columns`, which copied every
//! value and sorted every chunk by time (the rows are already in order): 1.2 µs a row.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

use rerun::blueprint::{
    Blueprint, ContainerLike, Horizontal, Spatial3DView, Tabs, TextLogView, TimePanel,
    TimeSeriesView, Vertical,
};
use rerun::components::{Position3D, RotationQuat, Translation3D, Vector3D};
use rerun::external::arrow::array::{
    Array as _, FixedSizeBinaryArray, FixedSizeListArray, Float32Array, Float64Array, ListArray,
};
use rerun::external::arrow::buffer::{Buffer, OffsetBuffer};
use rerun::external::arrow::datatypes::{DataType, Field};
use rerun::external::nohash_hasher::IntMap;
use rerun::external::re_uri::RedapUri;
use rerun::log::{Chunk, ChunkComponents, ChunkId, RowId};
use rerun::sink::{GrpcSink, LogSink};
use rerun::{
    ApplicationId, Arrows3D, Asset3D, Boxes3D, Capsules3D, Color, Cylinders3D, Ellipsoids3D,
    EntityPath, FillMode, Quaternion, RecordingStream, RecordingStreamBuilder, Scalars,
    SeriesLines, TextLog, TimeColumn, TimelineName, Transform3D, ViewCoordinates,
};

use super::format::{check_footer, ROWS_PER_CHUNK, SIM_TIME, STEP, TAIL_RATIO, TAIL_ROWS};
use super::scene::{Arrow, Layout, Pose, Scene, ShapeKind, ViewKind};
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
    /// How many rows will be pushed, if known. The last chunks are then made smaller and
    /// smaller, so that finishing waits for the encoding of a few hundred rows rather than
    /// of a whole chunk.
    pub expected_rows: Option<usize>,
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

/// A list column of one fixed-size list per row (a translation, a quaternion, …) from the
/// rows' flattened `f32` components, in the arrow type rerun gives component `C`.
fn fixed_list_column<C: rerun::Loggable>(
    values: Vec<f32>,
    offsets: &OffsetBuffer<i32>,
) -> ListArray {
    let DataType::FixedSizeList(item, size) = C::arrow_datatype() else {
        unreachable!("rerun's translation and quaternion are fixed-size lists of f32")
    };
    let inner = FixedSizeListArray::new(item, size, Arc::new(Float32Array::from(values)), None);
    ListArray::new(
        Arc::new(Field::new_list_field(inner.data_type().clone(), true)),
        offsets.clone(),
        Arc::new(inner),
        None,
    )
}

/// Row ids for the chunks of one send: consecutive ids counting up from one fresh id, as
/// rerun numbers the rows of a chunk, built as the big-endian bytes rerun stores (one
/// allocation for all the chunks, each a slice of it).
struct RowIds {
    all: FixedSizeBinaryArray,
    rows: usize,
    next: usize,
}

impl RowIds {
    fn new(rows: usize, chunks: usize) -> Self {
        let first = RowId::new().as_tuid().as_u128();
        let mut bytes = Vec::with_capacity(16 * rows * chunks);
        for k in 0..(rows * chunks) as u128 {
            bytes.extend_from_slice(&(first + k).to_be_bytes());
        }
        RowIds {
            all: FixedSizeBinaryArray::new(16, Buffer::from_vec(bytes), None),
            rows,
            next: 0,
        }
    }

    fn next_chunk(&mut self) -> FixedSizeBinaryArray {
        let ids = self.all.slice(self.next * self.rows, self.rows);
        self.next += 1;
        ids
    }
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
        let arrows = layout
            .scene
            .arrows
            .iter()
            .map(|a| unique(&a.entity_path))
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
            translations: vec![Vec::with_capacity(3 * ROWS_PER_CHUNK); moving.len()],
            rotations: vec![Vec::with_capacity(4 * ROWS_PER_CHUNK); moving.len()],
            arrow_origins: vec![Vec::with_capacity(3 * ROWS_PER_CHUNK); arrows.len()],
            arrow_vectors: vec![Vec::with_capacity(3 * ROWS_PER_CHUNK); arrows.len()],
            series,
            moving,
            arrows,
            pushed: 0,
            expected_rows: layout.expected_rows,
            times: Vec::with_capacity(ROWS_PER_CHUNK),
            steps: Vec::with_capacity(ROWS_PER_CHUNK),
            sequence_timeline: layout.sequence_timeline.clone(),
        };
        stream.log_statics(layout)?;
        // The batcher would hold the static rows until its 200 ms tick, i.e. to the end of a
        // short run: the 53 static chunks of the 4-joint arm (geometry, series styles) were
        // 3 ms of encoding that finishing waited for. Sent now, they are encoded while the
        // simulation starts.
        stream
            .rec()
            .flush_async()
            .map_err(|e| stream.rerun_error(e))?;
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
        for (spec, entity) in scene.arrows.iter().zip(&self.arrows) {
            let [r, g, b, a] = spec.rgba;
            rec.log_static(
                entity.clone(),
                &Arrows3D::update_fields()
                    .with_colors([Color::from_unmultiplied_rgba(r, g, b, a)])
                    .with_radii([spec.radius_m as f32]),
            )
            .map_err(err)?;
        }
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

    /// Appends one row: its step index and time, one value per series, one pose per moving
    /// body and one arrow per arrow spec (in the layout's order). Every [`ROWS_PER_CHUNK`]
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
    fn send(&mut self) -> Result<(), RecordError> {
        let n = self.steps.len();
        if n == 0 {
            return Ok(());
        }
        let rec = self.rec().clone();
        let timelines = self.time_columns()?;
        let rows = ROWS_PER_CHUNK.max(n);
        // Every column is built straight from its buffer (no copy, no per-value conversion),
        // and all entities share the list offsets: one value per row.
        let offsets = OffsetBuffer::<i32>::from_lengths(std::iter::repeat_n(1, n));
        let mut row_ids = RowIds::new(n, self.series.len() + self.moving.len() + self.arrows.len());
        let name = self.name.clone();
        let mut chunk = |entity: &EntityPath, components: ChunkComponents| {
            Chunk::new(
                ChunkId::new(),
                entity.clone(),
                // Rows are pushed in time order and get increasing ids: sorted as built.
                Some(true),
                row_ids.next_chunk(),
                timelines.clone(),
                components,
            )
            .map(|c| rec.send_chunk(c))
            .map_err(|e| RecordError::Rerun {
                path: name.clone(),
                message: one_line(e),
            })
        };
        let scalars = Scalars::descriptor_scalars();
        for (col, entity) in self.scalars.iter_mut().zip(&self.series) {
            let values = std::mem::replace(col, Vec::with_capacity(rows));
            let list = ListArray::new(
                Arc::new(Field::new_list_field(DataType::Float64, true)),
                offsets.clone(),
                Arc::new(Float64Array::from(values)),
                None,
            );
            chunk(entity, [(scalars.clone(), list)].into_iter().collect())?;
        }
        let (translation, quaternion) = (
            Transform3D::descriptor_translation(),
            Transform3D::descriptor_quaternion(),
        );
        for k in 0..self.moving.len() {
            let t = std::mem::replace(&mut self.translations[k], Vec::with_capacity(3 * rows));
            let q = std::mem::replace(&mut self.rotations[k], Vec::with_capacity(4 * rows));
            let components = [
                (
                    translation.clone(),
                    fixed_list_column::<Translation3D>(t, &offsets),
                ),
                (
                    quaternion.clone(),
                    fixed_list_column::<RotationQuat>(q, &offsets),
                ),
            ];
            chunk(&self.moving[k], components.into_iter().collect())?;
        }
        let (origins, vectors) = (
            Arrows3D::descriptor_origins(),
            Arrows3D::descriptor_vectors(),
        );
        for k in 0..self.arrows.len() {
            let o = std::mem::replace(&mut self.arrow_origins[k], Vec::with_capacity(3 * rows));
            let v = std::mem::replace(&mut self.arrow_vectors[k], Vec::with_capacity(3 * rows));
            let components = [
                (
                    origins.clone(),
                    fixed_list_column::<Position3D>(o, &offsets),
                ),
                (vectors.clone(), fixed_list_column::<Vector3D>(v, &offsets)),
            ];
            chunk(&self.arrows[k], components.into_iter().collect())?;
        }
        Ok(())
    }

    /// The buffered rows' time columns (emptying the buffers): `sim_time` and `step`, or the
    /// layout's sequence timeline alone. They hold their data behind `Arc`s, so each
    /// entity's chunk shares them.
    fn time_columns(&mut self) -> Result<IntMap<TimelineName, TimeColumn>, RecordError> {
        let columns = match &self.sequence_timeline {
            Some(name) => {
                self.times.clear();
                let timeline = TimelineName::try_new(name).map_err(|e| self.rerun_error(e))?;
                vec![TimeColumn::new_sequence(timeline, self.steps.drain(..))]
            }
            None => vec![
                TimeColumn::new_duration_secs(SIM_TIME, self.times.drain(..)),
                TimeColumn::new_sequence(STEP, self.steps.drain(..)),
            ],
        };
        Ok(columns
            .into_iter()
            .map(|c| (*c.timeline().name(), c))
            .collect())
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

    #[test]
    fn row_ids_are_rerun_row_ids_counting_up_across_chunks() {
        let mut ids = RowIds::new(3, 2);
        let (a, b) = (ids.next_chunk(), ids.next_chunk());
        assert_eq!(a.data_type(), &<RowId as rerun::Loggable>::arrow_datatype());
        let all: Vec<RowId> = [a, b]
            .iter()
            .flat_map(|c| RowId::slice_from_arrow(c).to_vec())
            .collect();
        assert_eq!(all.len(), 6);
        for w in all.windows(2) {
            assert_eq!(w[1], w[0].next(), "{all:?}");
        }
    }
}
