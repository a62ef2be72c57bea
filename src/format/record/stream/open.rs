//! Opening a recording: the entity paths checked once, the viewer started or connected,
//! the file and viewer sinks attached to a rerun stream with the blueprint, and the static
//! data logged.

use super::{strict, RecordingLayout, RrdStream, RrdTarget, Viewer, VIEWER_INSTALL};
use crate::format::record::format::ROWS_PER_CHUNK;
use crate::format::record::sink::{ErrorSlot, RrdFileSink};
use crate::format::record::{one_line, RecordError, TempFile};
use rerun::external::re_uri::RedapUri;
use rerun::sink::{GrpcSink, LogSink};
use rerun::{ApplicationId, EntityPath, RecordingStream, RecordingStreamBuilder};
use std::path::PathBuf;

/// Turns a reason into the error of the stream being opened.
type MakeError<'a> = &'a dyn Fn(String) -> RecordError;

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
        let meshes = super::meshes::mesh_groups(&layout.scene).map_err(&invalid)?;
        let moving_meshes = meshes.iter().filter(|g| g.moves()).count();
        let Entities {
            series,
            moving,
            arrows,
        } = entity_paths(layout, &invalid)?;
        let viewer_url = viewer_url(&target.viewer, &rerun_error)?;
        let grpc = grpc_sink(viewer_url.as_deref(), &invalid)?;
        let file = target.file.as_deref().map(TempFile::new).transpose()?;
        let (rec, writer_error) = open_recording(
            app_id.clone(),
            recording_name,
            file.as_ref(),
            grpc,
            &invalid,
            &rerun_error,
        )?;
        let stream = RrdStream {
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
            mesh_translations: vec![Vec::new(); moving_meshes],
            mesh_rotations: vec![Vec::new(); moving_meshes],
            meshes,
            pending_blueprint: layout.blueprint.clone().map(|l| (app_id, l)),
            scene_points: super::meshes::ScenePoints::new(&layout.scene),
            eye: None,
            legends: layout.blueprint.as_ref().map_or_else(Vec::new, |b| {
                let labels: Vec<(String, String)> = series
                    .iter()
                    .zip(&layout.series)
                    .map(|(e, s)| (e.to_string(), s.label.clone()))
                    .collect();
                super::legend::legends(b, &labels)
            }),
            span_s: None,
            duration_s: layout.duration_s,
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
}

/// The entities a row has a value for, in row order.
struct Entities {
    series: Vec<EntityPath>,
    moving: Vec<EntityPath>,
    arrows: Vec<EntityPath>,
}

/// The entity paths of the series, the moving bodies and the arrows, each parsed strictly
/// and used once.
fn entity_paths(layout: &RecordingLayout, invalid: MakeError) -> Result<Entities, RecordError> {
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
    Ok(Entities {
        series,
        moving,
        arrows,
    })
}

/// The URL of the live viewer, if any; [`Viewer::Spawn`] starts one.
fn viewer_url(viewer: &Viewer, rerun_error: MakeError) -> Result<Option<String>, RecordError> {
    Ok(match viewer {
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
    })
}

/// The sink streaming to the viewer at `url`, which must be a rerun proxy URL.
fn grpc_sink(url: Option<&str>, invalid: MakeError) -> Result<Option<GrpcSink>, RecordError> {
    Ok(match url {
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
    })
}

/// The rerun stream writing to `file` (through [`RrdFileSink`], whose first error lands in
/// the returned slot) and to the viewer (the blueprint follows with the first row).
fn open_recording(
    app_id: ApplicationId,
    recording_name: &str,
    file: Option<&TempFile>,
    grpc: Option<GrpcSink>,
    invalid: MakeError,
    rerun_error: MakeError,
) -> Result<(RecordingStream, Option<ErrorSlot>), RecordError> {
    // `enabled(true)`: the `RERUN=off` environment variable must not turn a requested
    // recording into an empty file.
    let builder = RecordingStreamBuilder::new(app_id)
        .enabled(true)
        .recording_name(recording_name);
    let (sink, writer_error) = match file {
        Some(f) => {
            let (sink, slot) = RrdFileSink::create(&f.tmp).map_err(|e| rerun_error(one_line(e)))?;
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
    Ok((rec, writer_error))
}
