//! Turning a run into files and pictures: the recording (geometry, poses, time series,
//! events and the viewer layout), the CSV and the summary. The edge between the pure
//! simulation and the file system: [`RunWriter`] is the runner's [`Sink`] for `svasim run`.

use crate::drive::{DriveLog, DriveSample};
use crate::model::{ArmModel, DrawnShape, DrawnVisual, Geometry};
use crate::monitor::Event;
use crate::record::{
    self, Body, CsvStream, Layout, Pose, RecordError, RecordingLayout, RrdStream, RrdTarget, Scene,
    Series, SeriesLog, SeriesSpec, Shape, ShapeKind, View, ViewKind, Viewer,
};
use crate::runner::{self, Frame, JointSample, Logging, RunLog, Sink, SinkError};
use crate::scenario::Scenario;
use nalgebra::Isometry3;
use std::path::{Path, PathBuf};

/// A logged quantity: its name suffix and how to read it from a sample.
pub type Channel = (&'static str, fn(&JointSample) -> f64);

/// A logged patient-joint quantity: its name suffix and how to read it.
type PatientChannel = (&'static str, fn(&crate::runner::PatientSample) -> f64);

/// The per-joint quantities written to every output, as (name suffix, getter). The suffix
/// is both the CSV column `<joint>.<suffix>` and the entity `joints/<joint>/<suffix>`.
pub const JOINT_CHANNELS: [Channel; 6] = [
    ("vin_v", |s| s.vin_v),
    ("omega1_rad_s", |s| s.omega1_rad_s),
    ("omega2_rad_s", |s| s.omega2_rad_s),
    ("tau_nm", |s| s.tau_nm),
    ("theta1_rad", |s| s.theta1_rad),
    ("theta2_rad", |s| s.theta2_rad),
];

/// Per-joint quantities in the recording only (the CSV keeps its documented columns).
pub const RECORDING_ONLY_CHANNELS: [Channel; 1] = [("current_a", |s| s.current_a)];

/// Entity path of the 3-D space.
pub const WORLD: &str = "world";
/// Entity path under which each robot link is a body: `world/robot/<link>`.
pub const ROBOT: &str = "world/robot";
/// Entity path under which events are text log entries: `events/<source>`, e.g.
/// `events/limits`.
pub const EVENTS: &str = "events";
/// Reserved for the patient issue: interaction force series per cuff, `cuffs/<cuff>/…`.
pub const CUFFS: &str = "cuffs";
/// Reserved: impedance estimates per joint, `impedance/<joint>/…`.
pub const IMPEDANCE: &str = "impedance";

/// The entity path of a joint channel in the recording.
pub fn entity_path(joint: &str, channel: &str) -> String {
    format!("joints/{joint}/{channel}")
}

/// The entity path of a link's body: `world/robot/<link>` (the link name escaped as one
/// path part).
pub fn link_entity_path(link: &str) -> String {
    record::entity_path_of(&["world", "robot", link])
}

/// The run's samples as columns for the recorder.
pub fn series_log(log: &RunLog) -> SeriesLog {
    series_log_prefixed(log, "")
}

/// The same, with every entity path under `prefix/` (one variant of a comparison); the
/// CSV column names carry the prefix too, so columns of variants never clash.
pub fn series_log_prefixed(log: &RunLog, prefix: &str) -> SeriesLog {
    let mut cols = columns(
        prefix,
        &log.joint_names,
        &log.times_s,
        &log.samples,
        &JOINT_CHANNELS,
    );
    cols.series.extend(patient_series(log, prefix));
    cols
}

/// The patient's series: per cuff the force on the patient (world x, y, z and magnitude)
/// and the couple (world x, y, z); per patient joint its angle, speed and interaction
/// torque; the hand position. Empty without a patient.
fn patient_series(log: &RunLog, prefix: &str) -> Vec<Series> {
    let (pp, cp) = prefixes(prefix);
    let mut series = Vec::new();
    let mut push = |entity: String, column: String, values: Vec<f64>| {
        series.push(Series {
            entity_path: format!("{pp}{entity}"),
            csv_column: format!("{cp}{column}"),
            values,
        })
    };
    for (c, name) in log.cuff_names.iter().enumerate() {
        for (a, axis) in ["x", "y", "z"].iter().enumerate() {
            push(
                format!("cuffs/{name}/force_{axis}_n"),
                format!("cuff.{name}.force_{axis}_n"),
                log.cuffs.iter().map(|s| s[c].force_n[a]).collect(),
            );
        }
        push(
            format!("cuffs/{name}/force_n"),
            format!("cuff.{name}.force_n"),
            log.cuffs.iter().map(|s| s[c].force_magnitude_n()).collect(),
        );
        for (a, axis) in ["x", "y", "z"].iter().enumerate() {
            push(
                format!("cuffs/{name}/torque_{axis}_nm"),
                format!("cuff.{name}.torque_{axis}_nm"),
                log.cuffs.iter().map(|s| s[c].torque_nm[a]).collect(),
            );
        }
    }
    for (i, name) in log.patient_joint_names.iter().enumerate() {
        let channels: [PatientChannel; 3] = [
            ("q_rad", |s| s.q_rad),
            ("qd_rad_s", |s| s.qd_rad_s),
            ("interaction_nm", |s| s.interaction_nm),
        ];
        for (ch, get) in channels {
            push(
                format!("patient/{name}/{ch}"),
                format!("patient.{name}.{ch}"),
                log.patient.iter().map(|s| get(&s[i])).collect(),
            );
        }
    }
    if !log.hand_m.is_empty() {
        for (a, axis) in ["x", "y", "z"].iter().enumerate() {
            push(
                format!("patient/hand/{axis}_m"),
                format!("patient.hand.{axis}_m"),
                log.hand_m.iter().map(|h| h[a]).collect(),
            );
        }
    }
    series
}

/// A logged quantity of `svasim drive`: its name suffix and how to read it.
pub type DriveChannel = (&'static str, fn(&DriveSample) -> f64);

fn or_nan(v: Option<f64>) -> f64 {
    v.unwrap_or(f64::NAN)
}

/// The per-joint quantities `svasim drive` writes (NaN where the driver has no such
/// reading): what was sent, what was measured, what the controller estimated and, on the
/// simulator, the truth.
pub const DRIVE_CHANNELS: [DriveChannel; 13] = [
    ("vin_v", |s| or_nan(s.written.voltage_v())),
    ("current_cmd_a", |s| or_nan(s.written.current_a())),
    ("controller_vin_v", |s| or_nan(s.command.voltage_v())),
    ("theta1_rad", |s| s.measured.theta1_rad),
    ("theta2_rad", |s| s.measured.theta2_rad),
    ("gage_nm", |s| or_nan(s.measured.gage_nm)),
    ("current_a", |s| or_nan(s.measured.current_a)),
    ("omega1_rad_s", |s| s.control.omega1_rad_s),
    ("omega2_rad_s", |s| s.control.omega2_rad_s),
    ("tau_nm", |s| s.control.tau_nm),
    ("tau_ref_nm", |s| s.control.tau_ref_nm),
    ("true_omega2_rad_s", |s| {
        or_nan(s.truth.map(|t| t.omega2_rad_s))
    }),
    ("true_tau_nm", |s| or_nan(s.truth.map(|t| t.tau_nm))),
];

/// A drive run's samples as columns for the recorder.
pub fn drive_series_log(log: &DriveLog) -> SeriesLog {
    columns(
        "",
        &log.joint_names,
        &log.times_s,
        &log.samples,
        &DRIVE_CHANNELS,
    )
}

/// The entity-path and CSV-column prefixes of a comparison variant (`""` for none).
fn prefixes(prefix: &str) -> (String, String) {
    if prefix.is_empty() {
        (String::new(), String::new())
    } else {
        (format!("{prefix}/"), format!("{prefix}."))
    }
}

/// A named getter of one quantity from a sample of type `S`.
type ChannelOf<S> = (&'static str, fn(&S) -> f64);

/// Per joint and channel, one series named `[prefix/]joints/<joint>/<channel>` and
/// `[prefix.]<joint>.<channel>`.
fn columns<S>(
    prefix: &str,
    names: &[String],
    times_s: &[f64],
    samples: &[Vec<S>],
    channels: &[ChannelOf<S>],
) -> SeriesLog {
    let (pp, cp) = prefixes(prefix);
    let mut series = Vec::new();
    for (j, name) in names.iter().enumerate() {
        for (ch, get) in channels {
            series.push(Series {
                entity_path: format!("{pp}{}", entity_path(name, ch)),
                csv_column: format!("{cp}{name}.{ch}"),
                values: samples.iter().map(|s| get(&s[j])).collect(),
            });
        }
    }
    SeriesLog {
        times_s: times_s.to_vec(),
        series,
        events: Vec::new(),
    }
}

/// The safety violations of a run as recording events under `<prefix>/safety/violations`:
/// "VERDICT FAIL: <what> = <value> > limit <limit>" at each violation's time (the first
/// occurrence of each check), or one "VERDICT PASS" at the end.
pub fn safety_events(
    report: &crate::metrics::SafetyReport,
    t_end_s: f64,
    prefix: &str,
) -> Vec<crate::record::Event> {
    let entity = if prefix.is_empty() {
        "safety/violations".to_string()
    } else {
        format!("{prefix}/safety/violations")
    };
    if report.pass() {
        return vec![crate::record::Event {
            t_s: t_end_s,
            entity_path: entity,
            text: "VERDICT PASS".into(),
        }];
    }
    report
        .violations
        .iter()
        .map(|v| crate::record::Event {
            t_s: v.t_s,
            entity_path: entity.clone(),
            text: format!(
                "VERDICT FAIL: {} = {:.6} > limit {:.6}",
                v.what, v.value, v.limit
            ),
        })
        .collect()
}

/// The files a run writes.
#[derive(Debug, Clone)]
pub struct RunFiles {
    /// `<name>.rrd`, if enabled.
    pub rrd: Option<PathBuf>,
    /// `<name>.csv`, if enabled.
    pub csv: Option<PathBuf>,
    /// `<name>.summary.json`.
    pub summary: PathBuf,
}

impl RunFiles {
    /// The paths for run `name` in `dir`.
    pub fn new(dir: &Path, name: &str, rrd: bool, csv: bool) -> Self {
        RunFiles {
            rrd: rrd.then(|| dir.join(format!("{name}.rrd"))),
            csv: csv.then(|| dir.join(format!("{name}.csv"))),
            summary: dir.join(format!("{name}.summary.json")),
        }
    }
}

fn pose(iso: &Isometry3<f64>) -> Pose {
    let t = iso.translation.vector;
    let q = iso.rotation.quaternion().coords;
    Pose {
        translation_m: [t.x, t.y, t.z],
        rotation_xyzw: [q.x, q.y, q.z, q.w],
    }
}

/// Colour of a visual the URDF gives none: a neutral light grey-blue.
const DEFAULT_RGBA: [u8; 4] = [160, 170, 185, 255];
/// Colour of an equivalent-inertia box standing in for a missing mesh: translucent orange,
/// so it is not mistaken for the real part.
const STAND_IN_RGBA: [u8; 4] = [235, 140, 40, 150];

fn rgba8(c: [f64; 4]) -> [u8; 4] {
    c.map(|x| (x.clamp(0.0, 1.0) * 255.0).round() as u8)
}

/// The 3-D scene of `model`: one body per link at `world/robot/<link>`, with its visuals
/// (resolved by [`ArmModel::resolve_visuals`]) as `visual/<k>` (or `inertia_box` for a
/// stand-in). Links that move get a pose per logged row; the others one static pose, their
/// world pose at q = 0.
pub fn scene(model: &ArmModel, drawn: &[Vec<DrawnVisual>]) -> Scene {
    let moving = model.moving_links();
    // World poses at q = 0, for the links that never move.
    let mut at_zero = vec![Isometry3::identity(); model.links.len()];
    for j in &model.joints {
        at_zero[j.child.0] = at_zero[j.parent.0] * j.origin;
    }
    let bodies = model
        .links
        .iter()
        .enumerate()
        .map(|(l, link)| {
            let mut k = 0;
            let shapes = drawn[l]
                .iter()
                .filter_map(|v| {
                    let name = if v.stand_in {
                        "inertia_box".to_string()
                    } else {
                        k += 1;
                        format!("visual/{}", k - 1)
                    };
                    let kind = match &v.shape {
                        DrawnShape::Mesh {
                            path,
                            format,
                            scale,
                        } => ShapeKind::Mesh {
                            path: path.clone(),
                            media_type: format.media_type(),
                            scale: [scale.x, scale.y, scale.z],
                        },
                        DrawnShape::Primitive(g) => primitive(g)?,
                    };
                    let rgba = match (v.stand_in, v.rgba) {
                        (true, _) => STAND_IN_RGBA,
                        (false, Some(c)) => rgba8(c),
                        (false, None) => DEFAULT_RGBA,
                    };
                    Some(Shape {
                        name,
                        pose: pose(&v.origin),
                        kind,
                        rgba,
                    })
                })
                .collect();
            Body {
                entity_path: link_entity_path(&link.name),
                moving: moving[l],
                pose: pose(&at_zero[l]),
                shapes,
            }
        })
        .collect();
    Scene {
        root: WORLD.into(),
        bodies,
        arrows: Vec::new(),
    }
}

/// The recorder's form of a primitive; `None` for a mesh URI, which
/// [`ArmModel::resolve_visuals`] never leaves in a `DrawnShape::Primitive`.
fn primitive(g: &Geometry) -> Option<ShapeKind> {
    Some(match *g {
        Geometry::Box { size_m } => ShapeKind::Box {
            half_size_m: [size_m.x / 2.0, size_m.y / 2.0, size_m.z / 2.0],
        },
        Geometry::Cylinder { radius_m, length_m } => ShapeKind::Cylinder { radius_m, length_m },
        Geometry::Capsule { radius_m, length_m } => ShapeKind::Capsule { radius_m, length_m },
        Geometry::Sphere { radius_m } => ShapeKind::Sphere { radius_m },
        Geometry::Mesh { .. } => return None,
    })
}

/// Titles of the panels of the layout, for tests and the README.
pub mod panels {
    /// The 3-D view.
    pub const ARM: &str = "Arm (3-D)";
    /// Actuator torque on each joint.
    pub const TORQUE: &str = "Actuator torque τ (N·m)";
    /// Gearbox output and joint speeds.
    pub const SPEEDS: &str = "Speeds ω1 (gearbox), ω2 (joint) (rad/s)";
    /// Interaction force per cuff (empty until a run has cuffs).
    pub const CUFF_FORCE: &str = "Interaction force per cuff (N)";
    /// Impedance where a run measures it (empty otherwise).
    pub const IMPEDANCE: &str = "Impedance";
    /// Motor voltage and current.
    pub const MOTOR: &str = "Motor: Vin (V), current (A)";
    /// Angles.
    pub const ANGLES: &str = "Angles θ1 (gearbox), θ2 (joint) (rad)";
    /// Events.
    pub const EVENTS: &str = "Events";
}

/// The layout a run's recording opens with: the arm in 3-D above the event log on the left;
/// on the right actuator torque and ω1/ω2 plots, and tabs for the cuff forces, impedance,
/// motor voltage and current, and angles.
pub fn layout(joints: &[String]) -> Layout {
    let series = |channels: &[&str]| -> Vec<String> {
        joints
            .iter()
            .flat_map(|j| {
                channels
                    .iter()
                    .map(move |c| format!("/{}", entity_path(j, c)))
            })
            .collect()
    };
    let plot = |name: &str, contents: Vec<String>| {
        Layout::View(View {
            kind: ViewKind::TimeSeries,
            name: name.into(),
            origin: "/".into(),
            contents,
        })
    };
    let left = Layout::Vertical(vec![
        (
            Layout::View(View {
                kind: ViewKind::Spatial3D,
                name: panels::ARM.into(),
                origin: format!("/{WORLD}"),
                contents: vec![format!("/{WORLD}")],
            }),
            3.0,
        ),
        (
            Layout::View(View {
                kind: ViewKind::TextLog,
                name: panels::EVENTS.into(),
                origin: format!("/{EVENTS}"),
                contents: vec![format!("/{EVENTS}")],
            }),
            1.0,
        ),
    ]);
    let right = Layout::Vertical(vec![
        (plot(panels::TORQUE, series(&["tau_nm"])), 1.0),
        (
            plot(panels::SPEEDS, series(&["omega1_rad_s", "omega2_rad_s"])),
            1.0,
        ),
        (
            Layout::Tabs(vec![
                plot(panels::CUFF_FORCE, vec![format!("/{CUFFS}")]),
                plot(panels::IMPEDANCE, vec![format!("/{IMPEDANCE}")]),
                plot(panels::MOTOR, series(&["vin_v", "current_a"])),
                plot(panels::ANGLES, series(&["theta1_rad", "theta2_rad"])),
            ]),
            1.0,
        ),
    ]);
    Layout::Horizontal(vec![(left, 1.2), (right, 1.0)])
}

/// At most this many samples are kept in memory for the summary (its settling check looks a
/// tenth of the run back), so memory does not grow with the run's length.
const SUMMARY_SAMPLES: usize = 1000;

/// At most this many events are kept for the summary.
const SUMMARY_EVENTS: usize = 100;

/// The runner's sink for `svasim run`: streams each frame to the recording and the CSV as it
/// comes, keeps a bounded sample of the run for the summary, and collects events.
pub struct RunWriter {
    rrd: Option<RrdStream>,
    csv: Option<CsvStream>,
    moving: Vec<usize>,
    scalars: Vec<f64>,
    csv_row: Vec<f64>,
    poses: Vec<Pose>,
    summary_every: usize,
    summary: RunLog,
    /// Whether the last sample kept for the summary is off the summary grid (the latest
    /// frame, kept until the next one replaces it).
    trailing: bool,
    samples: usize,
    events: Vec<Event>,
    events_total: usize,
}

/// What a finished [`RunWriter`] hands back.
#[derive(Debug)]
pub struct Written {
    /// A bounded sample of the run (the last frame included) for the summary.
    pub summary_log: RunLog,
    /// Frames written.
    pub samples: usize,
    /// The first events (up to 100).
    pub events: Vec<Event>,
    /// All events.
    pub events_total: usize,
    /// A warning from the live viewer, if it did not take all the data.
    pub viewer_warning: Option<String>,
}

impl RunWriter {
    /// Opens the outputs of a run of `scn` logged every `every` steps: the recording (to
    /// `files.rrd` and/or `viewer`), with the robot drawn from `drawn`, and the CSV.
    pub fn create(
        files: &RunFiles,
        scn: &Scenario,
        drawn: &[Vec<DrawnVisual>],
        viewer: Viewer,
        every: usize,
    ) -> Result<Self, RecordError> {
        let names: Vec<String> = scn.joints.iter().map(|j| j.name.clone()).collect();
        let mut series = Vec::new();
        for name in &names {
            for (ch, _) in JOINT_CHANNELS.iter().chain(&RECORDING_ONLY_CHANNELS) {
                series.push(SeriesSpec {
                    entity_path: entity_path(name, ch),
                    label: format!("{name}.{ch}"),
                });
            }
        }
        let scene = scene(&scn.robot, drawn);
        let moving: Vec<usize> = scene
            .bodies
            .iter()
            .enumerate()
            .filter(|(_, b)| b.moving)
            .map(|(l, _)| l)
            .collect();
        let target = RrdTarget {
            file: files.rrd.clone(),
            viewer,
        };
        let rrd = if target.file.is_some() || target.viewer != Viewer::None {
            let layout = RecordingLayout {
                series,
                scene,
                blueprint: Some(layout(&names)),
                sequence_timeline: None,
                expected_rows: Some(scn.n_steps() / every.max(1) + 1),
            };
            Some(RrdStream::create(&target, "svasim", &scn.name, &layout)?)
        } else {
            None
        };
        let csv = match &files.csv {
            Some(p) => {
                let columns: Vec<String> = names
                    .iter()
                    .flat_map(|n| JOINT_CHANNELS.iter().map(move |(c, _)| format!("{n}.{c}")))
                    .collect();
                let refs: Vec<&str> = columns.iter().map(String::as_str).collect();
                Some(CsvStream::create(p, &refs)?)
            }
            None => None,
        };
        let frames = scn.n_steps() / every.max(1) + 1;
        Ok(RunWriter {
            rrd,
            csv,
            moving,
            scalars: Vec::new(),
            csv_row: Vec::new(),
            poses: Vec::new(),
            summary_every: every.max(1) * frames.div_ceil(SUMMARY_SAMPLES).max(1),
            summary: RunLog::for_scenario(scn),
            trailing: false,
            samples: 0,
            events: Vec::new(),
            events_total: 0,
        })
    }

    /// Completes every file (each renamed over its target only now).
    pub fn finish(mut self) -> Result<Written, RecordError> {
        let viewer_warning = match self.rrd.take() {
            Some(r) => r.finish()?,
            None => None,
        };
        if let Some(c) = self.csv.take() {
            c.finish()?;
        }
        Ok(Written {
            summary_log: self.summary,
            samples: self.samples,
            events: self.events,
            events_total: self.events_total,
            viewer_warning,
        })
    }
}

impl Sink for RunWriter {
    fn wants_link_poses(&self) -> bool {
        self.rrd.is_some() && !self.moving.is_empty()
    }

    fn frame(&mut self, frame: &Frame) -> Result<(), SinkError> {
        self.samples += 1;
        if let Some(rrd) = &mut self.rrd {
            self.scalars.clear();
            for s in frame.joints {
                for (_, get) in JOINT_CHANNELS.iter().chain(&RECORDING_ONLY_CHANNELS) {
                    self.scalars.push(get(s));
                }
            }
            self.poses.clear();
            self.poses
                .extend(self.moving.iter().map(|&l| pose(&frame.link_poses[l])));
            rrd.push(
                frame.step as i64,
                frame.t_s,
                &self.scalars,
                &self.poses,
                &[],
            )?;
        }
        if let Some(csv) = &mut self.csv {
            self.csv_row.clear();
            for s in frame.joints {
                self.csv_row
                    .extend(JOINT_CHANNELS.iter().map(|(_, get)| get(s)));
            }
            csv.row(frame.t_s, &self.csv_row)?;
        }
        // The latest frame replaces a trailing (off-grid) one in place: no allocation per
        // frame, and the summary always ends with the last frame.
        match (self.trailing, self.summary.samples.last_mut()) {
            (true, Some(last)) => {
                last.copy_from_slice(frame.joints);
                *self.summary.times_s.last_mut().expect("same length") = frame.t_s;
            }
            _ => {
                self.summary.times_s.push(frame.t_s);
                self.summary.samples.push(frame.joints.to_vec());
            }
        }
        self.trailing = !frame.step.is_multiple_of(self.summary_every);
        Ok(())
    }

    fn event(&mut self, event: &Event) -> Result<(), SinkError> {
        self.events_total += 1;
        if self.events.len() < SUMMARY_EVENTS {
            self.events.push(event.clone());
        }
        if let Some(rrd) = &mut self.rrd {
            rrd.event(
                &format!("{EVENTS}/{}", event.source),
                event.step as i64,
                event.t_s,
                event.level.as_str(),
                &event.text,
            )?;
        }
        Ok(())
    }
}

/// Writes the summary JSON atomically (last, so a summary on disk means the other files of
/// the run are complete).
pub fn write_summary(files: &RunFiles, summary: &serde_json::Value) -> Result<(), RecordError> {
    record::write_json(&files.summary, summary)
}

/// Runs `scn` logged every `every` steps, streaming its recording and CSV to `files` (and
/// `viewer`) as it goes; on any error no output file is left behind.
pub fn run_to_files(
    scn: &Scenario,
    files: &RunFiles,
    drawn: &[Vec<DrawnVisual>],
    viewer: Viewer,
    every: usize,
) -> anyhow::Result<Written> {
    let every_u32 = u32::try_from(every)
        .map_err(|_| anyhow::anyhow!("the logging interval of {every} steps is too long"))?;
    let mut writer = RunWriter::create(files, scn, drawn, viewer, every)?;
    runner::run_with(scn, Logging::Every(every_u32), &mut writer)?;
    Ok(writer.finish()?)
}

/// Writes an in-memory run's recording (with `events`), CSV and summary (each atomically;
/// the summary last, so a summary on disk means the other files were written). `svasim run`
/// streams instead; this serves runs whose summary needs every sample first (the safety
/// verdicts of a patient scenario).
pub fn write_run(
    files: &RunFiles,
    app_id: &str,
    log: &RunLog,
    summary: &serde_json::Value,
    events: Vec<crate::record::Event>,
) -> Result<(), RecordError> {
    let mut columns = series_log(log);
    columns.events = events;
    write_columns(files, app_id, &columns, summary)
}

/// [`write_run`] for a drive run.
pub fn write_drive(
    files: &RunFiles,
    app_id: &str,
    log: &DriveLog,
    summary: &serde_json::Value,
) -> Result<(), RecordError> {
    write_columns(files, app_id, &drive_series_log(log), summary)
}

fn write_columns(
    files: &RunFiles,
    app_id: &str,
    columns: &SeriesLog,
    summary: &serde_json::Value,
) -> Result<(), RecordError> {
    if let Some(p) = &files.rrd {
        record::write_rrd(p, app_id, columns)?;
    }
    if let Some(p) = &files.csv {
        record::write_csv(p, columns)?;
    }
    record::write_json(&files.summary, summary)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_summary_keeps_a_bounded_sample_ending_with_the_last_frame() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/thesis_step.toml");
        let mut scn = crate::scenario::load(&path).unwrap();
        scn.duration_s = 5.0;
        let files = RunFiles::new(Path::new("unused"), "x", false, false);
        let mut w = RunWriter::create(&files, &scn, &[vec![], vec![]], Viewer::None, 1).unwrap();
        // 5001 frames, the last off the summary grid of every 6th step.
        let mut joints = [JointSample::default()];
        for k in 0..=5000 {
            joints[0].tau_nm = k as f64;
            let f = Frame {
                step: k,
                t_s: k as f64 * 1e-3,
                joints: &joints,
                link_poses: &[],
                patient: None,
            };
            w.frame(&f).unwrap();
        }
        let done = w.finish().unwrap();
        let log = done.summary_log;
        assert_eq!(done.samples, 5001);
        assert!(
            log.times_s.len() <= SUMMARY_SAMPLES + 1,
            "{}",
            log.times_s.len()
        );
        let taus: Vec<f64> = log.samples.iter().map(|s| s[0].tau_nm).collect();
        assert_eq!(taus.last(), Some(&5000.0));
        let grid: Vec<f64> = (0..=4998).step_by(6).map(|k| k as f64).collect();
        assert_eq!(taus[..taus.len() - 1], grid[..]);
    }
}
