//! Reading recordings back with rerun's own decoder: scalars, transforms, static geometry,
//! text entries and the blueprint's views. Used by the tests and by anyone checking a file.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufReader;
use std::path::Path;

use rerun::external::re_log_encoding::DecoderApp;
use rerun::external::re_sdk_types::blueprint::archetypes::ViewBlueprint;
use rerun::log::{Chunk, LogMsg};
use rerun::{
    Arrows3D, Asset3D, Boxes3D, Capsules3D, ComponentIdentifier, Cylinders3D, Ellipsoids3D,
    Scalars, TextLog, TimelineName, Transform3D,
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
    /// `Asset3D`: the embedded file and its media type.
    Asset {
        /// The file's bytes.
        bytes: Vec<u8>,
        /// Media type, if logged.
        media_type: Option<String>,
    },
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
    /// Text log entries, in recorded order.
    pub texts: Vec<TextEntry>,
    /// The blueprint's views, as (view class, display name), in recorded order; empty if
    /// the file has no blueprint.
    pub views: Vec<(String, String)>,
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
    for_each_chunk(path, |is_recording, chunk| {
        let entity = chunk.entity_path().to_string();
        let has = |c: ComponentIdentifier| chunk.components().contains_component(c);
        if !is_recording {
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
                    out.views
                        .push((c, names.get(k).cloned().unwrap_or_default()));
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
