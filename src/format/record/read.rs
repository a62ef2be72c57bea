//! Reading recordings back with rerun's own decoder: scalars, transforms, static geometry,
//! text entries and the blueprint's views. Used by the tests and by anyone checking a file.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufReader;
use std::path::Path;

use rerun::blueprint::components::Corner2D;
use rerun::external::re_log_encoding::DecoderApp;
use rerun::external::re_sdk_types::blueprint::archetypes::{
    EyeControls3D, PlotLegend, TimeAxis, ViewBlueprint,
};
use rerun::external::re_sdk_types::datatypes::TimeRangeBoundary;
use rerun::log::{Chunk, LogMsg};
use rerun::{
    Arrows3D, Asset3D, Boxes3D, Capsules3D, ComponentIdentifier, Cylinders3D, Ellipsoids3D,
    InstancePoses3D, Mesh3D, Scalars, TextLog, TimelineName, Transform3D,
};

use super::format::{check_footer, SIM_TIME, STEP};
use super::{one_line, RecordError};

/// One logged transform.
#[derive(Debug, Clone, PartialEq)]
pub struct TransformRow {
    /// [`SIM_TIME`] in seconds; `None` for static data.
    pub t_s: Option<f64>,
    /// [`STEP`]; `None` for static data.
    pub step: Option<i64>,
    /// Translation, m (as stored: f32).
    pub translation: Option<[f32; 3]>,
    /// Rotation quaternion (x, y, z, w) as stored.
    pub quaternion: Option<[f32; 4]>,
    /// Scale, as stored.
    pub scale: Option<[f32; 3]>,
}

/// One logged arrow (`Arrows3D`, the first of its row).
#[derive(Debug, Clone, PartialEq)]
pub struct ArrowRow {
    /// [`SIM_TIME`] in seconds.
    pub t_s: Option<f64>,
    /// [`STEP`].
    pub step: Option<i64>,
    /// Origin, m (as stored: f32).
    pub origin: Option<[f32; 3]>,
    /// Vector, m (as stored: f32).
    pub vector: [f32; 3],
}

/// Static geometry found at an entity.
#[derive(Debug, Clone, PartialEq)]
pub enum StaticShape {
    /// `Boxes3D`: half sizes.
    Box {
        /// Half sizes, m.
        half_size: [f32; 3],
    },
    /// `Cylinders3D`.
    Cylinder {
        /// Length, m.
        length: f32,
        /// Radius, m.
        radius: f32,
    },
    /// `Capsules3D`.
    Capsule {
        /// Length between cap centres, m.
        length: f32,
        /// Radius, m.
        radius: f32,
    },
    /// `Ellipsoids3D`: half sizes (a sphere has three equal ones).
    Ellipsoid {
        /// Half sizes, m.
        half_size: [f32; 3],
    },
    /// `Mesh3D`: vertex positions, triangles, and how many normals and vertex colours.
    Mesh {
        /// Vertex positions, m.
        positions: Vec<[f32; 3]>,
        /// Triangles as vertex indices.
        triangles: Vec<[u32; 3]>,
        /// Number of vertex normals.
        normals: usize,
        /// Number of vertex colours.
        colors: usize,
    },
    /// `Asset3D`: the embedded file and its media type.
    Asset {
        /// The file's bytes.
        bytes: Vec<u8>,
        /// Media type, if logged.
        media_type: Option<String>,
    },
}

/// One row of `InstancePoses3D` (where the instances of a mesh are).
#[derive(Debug, Clone, PartialEq)]
pub struct InstancesRow {
    /// [`SIM_TIME`] in seconds; `None` for static data.
    pub t_s: Option<f64>,
    /// Translation of each instance, if the row has them.
    pub translations: Vec<[f32; 3]>,
    /// Rotation of each instance (x, y, z, w), if the row has them.
    pub quaternions: Vec<[f32; 4]>,
    /// Scale of each instance, if the row has them.
    pub scales: Vec<[f32; 3]>,
}

/// One text log entry.
#[derive(Debug, Clone, PartialEq)]
pub struct TextEntry {
    /// Entity path (canonical).
    pub entity_path: String,
    /// [`SIM_TIME`] in seconds, if logged on it.
    pub t_s: Option<f64>,
    /// Level, if logged.
    pub level: Option<String>,
    /// The text.
    pub text: String,
}

/// What a recording holds, by canonical entity path.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RrdContents {
    /// `(sim_time_s, value)` rows of every `Scalars` entity, sorted by time (stably).
    pub scalars: BTreeMap<String, Vec<(f64, f64)>>,
    /// Every `Transform3D` row, static first, then by time (stably).
    pub transforms: BTreeMap<String, Vec<TransformRow>>,
    /// Every temporal `Arrows3D` row, by time (stably).
    pub arrows: BTreeMap<String, Vec<ArrowRow>>,
    /// Static geometry.
    pub shapes: BTreeMap<String, Vec<StaticShape>>,
    /// Every `InstancePoses3D` row, static first, then by time (stably).
    pub instances: BTreeMap<String, Vec<InstancesRow>>,
    /// Text log entries, in recorded order.
    pub texts: Vec<TextEntry>,
    /// The blueprint's views, as (view class, display name), in recorded order; empty if
    /// the file has no blueprint.
    pub views: Vec<(String, String)>,
    /// The blueprint's 3-D view cameras (`EyeControls3D`), as (position, look target).
    pub eyes: Vec<([f32; 3], [f32; 3])>,
    /// The blueprint's time-series views that set their time axis or legend, in recorded
    /// order.
    pub plots: Vec<PlotLayout>,
}

/// How the blueprint lays out one plot: its time axis and legend.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PlotLayout {
    /// The view's title.
    pub title: String,
    /// The range of its time axis, s (`TimeAxis` view range with absolute bounds).
    pub time_range_s: Option<[f64; 2]>,
    /// The corner of its legend (`PlotLegend`), as rerun names it (`RightTop`, …).
    pub legend_corner: Option<String>,
}

/// Calls `f` with each chunk of the file (recording and blueprint stores alike, with a flag
/// saying which), after checking that the file is complete.
fn for_each_chunk(
    path: &Path,
    mut f: impl FnMut(bool, &Chunk) -> Result<(), String>,
) -> Result<(), RecordError> {
    let decode_error = |message: String| RecordError::Decode {
        path: path.to_owned(),
        message,
    };
    let file = File::open(path).map_err(|source| RecordError::Read {
        path: path.to_owned(),
        source,
    })?;
    // The decoder stops quietly at the end of its input even mid-message, so a truncated or
    // unfinished file would read as a shorter recording. Rerun writes the stream footer
    // last; requiring it turns such a file into an error.
    check_footer(path).map_err(|reason| decode_error(format!("incomplete file ({reason})")))?;
    for msg in DecoderApp::decode_lazy(BufReader::with_capacity(1 << 16, file)) {
        let msg = msg.map_err(one_line).map_err(decode_error)?;
        let LogMsg::ArrowMsg(store_id, arrow_msg) = msg else {
            continue;
        };
        let chunk = Chunk::from_arrow_msg(&arrow_msg)
            .map_err(one_line)
            .map_err(decode_error)?;
        f(store_id.is_recording(), &chunk).map_err(decode_error)?;
    }
    Ok(())
}

/// The time on `timeline` of each row holding `component` (`None` for static data).
fn times_of(
    chunk: &Chunk,
    timeline: &'static str,
    component: ComponentIdentifier,
) -> Vec<Option<i64>> {
    let name = TimelineName::from(timeline);
    if chunk.is_static() || !chunk.timelines().contains_key(&name) {
        return Vec::new();
    }
    chunk
        .iter_component_indices(name, component)
        .map(|(t, _)| Some(t.as_i64()))
        .collect()
}

/// Reads every `Scalars` row of a recording, with its [`SIM_TIME`] in seconds.
///
/// Decodes the file with rerun's own decoder and returns, per entity (keyed by
/// [`super::canonical_entity_path`]), the `(sim_time_s, value)` rows sorted by time
/// (stably, so rows at equal times keep their recorded order). The blueprint store, static
/// data and rows without a [`SIM_TIME`] are skipped. A file that does not end in rerun's
/// stream footer (truncated, or still being written) is an error rather than a short
/// result. Times come back as `nanoseconds / 1e9`, i.e. the written time rounded to 1 ns;
/// values come back bit for bit, NaN included. A row holding several scalars yields one
/// entry per scalar.
pub fn read_rrd_scalars(path: &Path) -> Result<BTreeMap<String, Vec<(f64, f64)>>, RecordError> {
    read_scalars_on(path, SIM_TIME, 1e9)
}

/// Reads every `Scalars` row on the sequence timeline `timeline` (see
/// [`super::write_rrd_indexed`]): per entity, `(index, value)` rows sorted by index.
pub fn read_rrd_scalars_indexed(
    path: &Path,
    timeline: &'static str,
) -> Result<BTreeMap<String, Vec<(f64, f64)>>, RecordError> {
    read_scalars_on(path, timeline, 1.0)
}

/// The rows of every `Scalars` entity on `timeline`, its integer times divided by `per_unit`
/// (1e9 for nanoseconds to seconds; a division, not a multiplication by 1e-9, so that
/// times written as k/1000 come back bit for bit).
fn read_scalars_on(
    path: &Path,
    timeline: &'static str,
    per_unit: f64,
) -> Result<BTreeMap<String, Vec<(f64, f64)>>, RecordError> {
    let scalars = Scalars::descriptor_scalars().component;
    let sim_time = TimelineName::from(timeline);
    let mut out: BTreeMap<String, Vec<(f64, f64)>> = BTreeMap::new();
    for_each_chunk(path, |is_recording, chunk| {
        if !is_recording
            || chunk.is_static()
            || !chunk.components().contains_component(scalars)
            || !chunk.timelines().contains_key(&sim_time)
        {
            return Ok(());
        }
        let rows = out.entry(chunk.entity_path().to_string()).or_default();
        // Both iterators skip the same null rows, so they stay aligned.
        let times = chunk.iter_component_indices(sim_time, scalars);
        let values = chunk.iter_slices::<f64>(scalars);
        for ((time, _row_id), batch) in times.zip(values) {
            let t = time.as_i64() as f64 / per_unit;
            rows.extend(batch.iter().map(|&v| (t, v)));
        }
        Ok(())
    })?;
    for rows in out.values_mut() {
        rows.sort_by(|a, b| a.0.total_cmp(&b.0));
    }
    Ok(out)
}

/// Reads a whole recording: scalars (as [`read_rrd_scalars`]), transforms, arrows, static
/// shapes, text entries and the blueprint's views.
pub fn read_rrd(path: &Path) -> Result<RrdContents, RecordError> {
    let mut out = RrdContents {
        scalars: read_rrd_scalars(path)?,
        ..Default::default()
    };
    let translation = Transform3D::descriptor_translation().component;
    let quaternion = Transform3D::descriptor_quaternion().component;
    let scale = Transform3D::descriptor_scale().component;
    let vectors = Arrows3D::descriptor_vectors().component;
    let origins = Arrows3D::descriptor_origins().component;
    let text = TextLog::descriptor_text().component;
    let level = TextLog::descriptor_level().component;
    let view_class = ViewBlueprint::descriptor_class_identifier().component;
    let view_name = ViewBlueprint::descriptor_display_name().component;
    // Blueprint views by entity (title), and the plot properties logged below them.
    let mut view_titles: Vec<(String, String)> = Vec::new();
    let mut plot_props: BTreeMap<String, PlotLayout> = BTreeMap::new();
    for_each_chunk(path, |is_recording, chunk| {
        let entity = chunk.entity_path().to_string();
        let has = |c: ComponentIdentifier| chunk.components().contains_component(c);
        if !is_recording {
            let (range, corner) = (
                TimeAxis::descriptor_view_range().component,
                PlotLegend::descriptor_corner().component,
            );
            if let Some(view) = entity.strip_suffix("/TimeAxis").filter(|_| has(range)) {
                let bounds = chunk
                    .iter_component::<rerun::blueprint::components::TimeRange>(range)
                    .find_map(|b| b.first().map(|r| r.0));
                if let Some(r) = bounds {
                    let at = |b: TimeRangeBoundary| match b {
                        TimeRangeBoundary::Absolute(t) => Some(t.0 as f64 / 1e9),
                        _ => None,
                    };
                    plot_props.entry(view.to_string()).or_default().time_range_s =
                        at(r.start).zip(at(r.end)).map(|(a, b)| [a, b]);
                }
            }
            if let Some(view) = entity.strip_suffix("/PlotLegend").filter(|_| has(corner)) {
                let c = chunk
                    .iter_component::<Corner2D>(corner)
                    .find_map(|b| b.first().map(|c| c.to_string()));
                plot_props
                    .entry(view.to_string())
                    .or_default()
                    .legend_corner = c;
            }
            let (eye_at, eye_target) = (
                EyeControls3D::descriptor_position().component,
                EyeControls3D::descriptor_look_target().component,
            );
            if has(eye_at) && has(eye_target) {
                let at: Vec<[f32; 3]> = column(chunk, eye_at).into_iter().flatten().collect();
                let to: Vec<[f32; 3]> = column(chunk, eye_target).into_iter().flatten().collect();
                out.eyes.extend(at.into_iter().zip(to));
            }
            if has(view_class) {
                let classes: Vec<String> = chunk
                    .iter_slices::<String>(view_class)
                    .flatten()
                    .map(|s| s.to_string())
                    .collect();
                let names: Vec<String> = chunk
                    .iter_slices::<String>(view_name)
                    .flatten()
                    .map(|s| s.to_string())
                    .collect();
                for (k, c) in classes.into_iter().enumerate() {
                    let title = names.get(k).cloned().unwrap_or_default();
                    view_titles.push((entity.clone(), title.clone()));
                    out.views.push((c, title));
                }
            }
            return Ok(());
        }
        // svasim logs translation and rotation together in every transform row, so the
        // rows that hold a translation are the transform rows of the chunk.
        if has(translation) {
            let t = times_of(chunk, SIM_TIME, translation);
            let k = times_of(chunk, STEP, translation);
            let tr: Vec<Option<[f32; 3]>> = column(chunk, translation);
            let q: Vec<Option<[f32; 4]>> = column(chunk, quaternion);
            let s: Vec<Option<[f32; 3]>> = column(chunk, scale);
            let rows = out.transforms.entry(entity.clone()).or_default();
            for (r, &translation) in tr.iter().enumerate() {
                rows.push(TransformRow {
                    t_s: t.get(r).copied().flatten().map(|ns| ns as f64 / 1e9),
                    step: k.get(r).copied().flatten(),
                    translation,
                    quaternion: q.get(r).copied().flatten(),
                    scale: s.get(r).copied().flatten(),
                });
            }
        }
        if has(vectors) && !chunk.is_static() {
            let t = times_of(chunk, SIM_TIME, vectors);
            let k = times_of(chunk, STEP, vectors);
            let o: Vec<Option<[f32; 3]>> = column(chunk, origins);
            let rows = out.arrows.entry(entity.clone()).or_default();
            for (r, v) in column::<3>(chunk, vectors).into_iter().enumerate() {
                let Some(vector) = v else { continue };
                rows.push(ArrowRow {
                    t_s: t.get(r).copied().flatten().map(|ns| ns as f64 / 1e9),
                    step: k.get(r).copied().flatten(),
                    origin: o.get(r).copied().flatten(),
                    vector,
                });
            }
        }
        let inst = [
            InstancePoses3D::descriptor_translations().component,
            InstancePoses3D::descriptor_quaternions().component,
            InstancePoses3D::descriptor_scales().component,
        ];
        if let Some(&any) = inst.iter().find(|&&c| has(c)) {
            let t = times_of(chunk, SIM_TIME, any);
            let lists3 = |c: ComponentIdentifier| -> Vec<Vec<[f32; 3]>> {
                if !has(c) {
                    return Vec::new();
                }
                chunk
                    .iter_slices::<[f32; 3]>(c)
                    .map(|b| b.to_vec())
                    .collect()
            };
            let tr = lists3(inst[0]);
            let sc = lists3(inst[2]);
            let q: Vec<Vec<[f32; 4]>> = if has(inst[1]) {
                chunk
                    .iter_slices::<[f32; 4]>(inst[1])
                    .map(|b| b.to_vec())
                    .collect()
            } else {
                Vec::new()
            };
            let n = tr.len().max(q.len()).max(sc.len());
            let rows = out.instances.entry(entity.clone()).or_default();
            for r in 0..n {
                rows.push(InstancesRow {
                    t_s: t.get(r).copied().flatten().map(|ns| ns as f64 / 1e9),
                    translations: tr.get(r).cloned().unwrap_or_default(),
                    quaternions: q.get(r).cloned().unwrap_or_default(),
                    scales: sc.get(r).cloned().unwrap_or_default(),
                });
            }
        }
        if has(text) {
            let t = times_of(chunk, SIM_TIME, text);
            let texts: Vec<String> = chunk
                .iter_slices::<String>(text)
                .flatten()
                .map(|s| s.to_string())
                .collect();
            let levels: Vec<String> = chunk
                .iter_slices::<String>(level)
                .flatten()
                .map(|s| s.to_string())
                .collect();
            for (r, s) in texts.into_iter().enumerate() {
                out.texts.push(TextEntry {
                    entity_path: entity.clone(),
                    t_s: t.get(r).copied().flatten().map(|ns| ns as f64 / 1e9),
                    level: levels.get(r).cloned(),
                    text: s,
                });
            }
        }
        if chunk.is_static() {
            let shapes = out.shapes.entry(entity.clone()).or_default();
            shapes.extend(static_shapes(chunk));
            if shapes.is_empty() {
                out.shapes.remove(&entity);
            }
        }
        Ok(())
    })?;
    for rows in out.transforms.values_mut() {
        rows.sort_by(|a, b| {
            let key = |r: &TransformRow| r.t_s.unwrap_or(f64::NEG_INFINITY);
            key(a).total_cmp(&key(b))
        });
    }
    for (view, title) in view_titles {
        if let Some(mut p) = plot_props.remove(&view) {
            p.title = title;
            out.plots.push(p);
        }
    }
    for rows in out.instances.values_mut() {
        rows.sort_by(|a, b| {
            let key = |r: &InstancesRow| r.t_s.unwrap_or(f64::NEG_INFINITY);
            key(a).total_cmp(&key(b))
        });
    }
    for rows in out.arrows.values_mut() {
        rows.sort_by(|a, b| {
            let key = |r: &ArrowRow| r.t_s.unwrap_or(f64::NEG_INFINITY);
            key(a).total_cmp(&key(b))
        });
    }
    Ok(out)
}

/// The first value of each row holding `component` (`None` for a row with an empty list).
fn column<const N: usize>(chunk: &Chunk, component: ComponentIdentifier) -> Vec<Option<[f32; N]>> {
    if !chunk.components().contains_component(component) {
        return Vec::new();
    }
    chunk
        .iter_slices::<[f32; N]>(component)
        .map(|batch| batch.first().copied())
        .collect()
}

/// The shapes a static chunk logs.
fn static_shapes(chunk: &Chunk) -> Vec<StaticShape> {
    let has = |c: ComponentIdentifier| chunk.components().contains_component(c);
    let f32s = |c: ComponentIdentifier| -> Vec<f32> {
        chunk.iter_slices::<f32>(c).flatten().copied().collect()
    };
    let vec3s = |c: ComponentIdentifier| -> Vec<[f32; 3]> {
        chunk
            .iter_slices::<[f32; 3]>(c)
            .flatten()
            .copied()
            .collect()
    };
    let mut out = Vec::new();
    let half = Boxes3D::descriptor_half_sizes().component;
    if has(half) {
        out.extend(
            vec3s(half)
                .into_iter()
                .map(|h| StaticShape::Box { half_size: h }),
        );
    }
    let (cl, cr) = (
        Cylinders3D::descriptor_lengths().component,
        Cylinders3D::descriptor_radii().component,
    );
    if has(cl) {
        for (length, radius) in f32s(cl).into_iter().zip(f32s(cr)) {
            out.push(StaticShape::Cylinder { length, radius });
        }
    }
    let (pl, pr) = (
        Capsules3D::descriptor_lengths().component,
        Capsules3D::descriptor_radii().component,
    );
    if has(pl) {
        for (length, radius) in f32s(pl).into_iter().zip(f32s(pr)) {
            out.push(StaticShape::Capsule { length, radius });
        }
    }
    let eh = Ellipsoids3D::descriptor_half_sizes().component;
    if has(eh) {
        out.extend(
            vec3s(eh)
                .into_iter()
                .map(|h| StaticShape::Ellipsoid { half_size: h }),
        );
    }
    let positions = Mesh3D::descriptor_vertex_positions().component;
    if has(positions) {
        let triangles = Mesh3D::descriptor_triangle_indices().component;
        let count = |c: ComponentIdentifier| {
            if has(c) {
                vec3s(c).len()
            } else {
                0
            }
        };
        let colors = Mesh3D::descriptor_vertex_colors().component;
        out.push(StaticShape::Mesh {
            positions: vec3s(positions),
            triangles: if has(triangles) {
                chunk
                    .iter_slices::<[u32; 3]>(triangles)
                    .flatten()
                    .copied()
                    .collect()
            } else {
                Vec::new()
            },
            normals: count(Mesh3D::descriptor_vertex_normals().component),
            colors: if has(colors) {
                chunk.iter_slices::<u32>(colors).flatten().count()
            } else {
                0
            },
        });
    }
    let (blob, media) = (
        Asset3D::descriptor_blob().component,
        Asset3D::descriptor_media_type().component,
    );
    if has(blob) {
        let media_types: Vec<String> = chunk
            .iter_slices::<String>(media)
            .flatten()
            .map(|s| s.to_string())
            .collect();
        for (k, bytes) in chunk.iter_slices::<&[u8]>(blob).flatten().enumerate() {
            out.push(StaticShape::Asset {
                bytes: bytes.to_vec(),
                media_type: media_types.get(k).cloned(),
            });
        }
    }
    out
}
