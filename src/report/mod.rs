//! Turning a run into files and pictures: the recording (geometry, poses, time series,
//! events and the viewer layout), the CSV and the summary. The edge between the pure
//! simulation and the file system: [`RunWriter`] is the runner's [`Sink`] for `svasim run`.

pub mod schema;

use crate::analysis::metrics::SafetyReport;
use crate::analysis::outcome::RunOutcome;
use crate::format::record::{
    self, Arrow, ArrowSpec, Body, CsvStream, Layout, Pose, RecordError, RecordingLayout, RrdStream,
    RrdTarget, Scene, Series, SeriesLog, SeriesSpec, Shape, ShapeKind, View, ViewKind, Viewer,
};
use crate::hw::session::{DriveLog, DriveSample};
use crate::model::{ArmModel, DrawnShape, DrawnVisual, Geometry};
use crate::scenario::Scenario;
use crate::sim::monitor::Event;
use crate::sim::runner::{CuffSample, Frame, JointSample, PatientSample, RunLog, Sink, SinkError};
use nalgebra::Isometry3;
use std::path::{Path, PathBuf};

/// A logged quantity: its name suffix and how to read it from a sample.
pub type Channel = (&'static str, fn(&JointSample) -> f64);

/// A logged patient-joint quantity: its name suffix and how to read it.
type PatientChannel = (&'static str, fn(&PatientSample) -> f64);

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
/// Interaction force and couple series per cuff: `cuffs/<cuff>/…`.
pub const CUFFS: &str = "cuffs";
/// Entity path under which each patient segment is a body: `world/patient/<segment>`.
pub const PATIENT_BODIES: &str = "world/patient";
/// Entity path under which each cuff's force is an arrow: `world/cuffs/<cuff>`.
pub const CUFF_ARROWS: &str = "world/cuffs";
/// Length of a cuff force arrow per newton of force, m/N: 1 cm per N draws the 1–16 N peaks
/// of the shipped patient scenarios as 1–16 cm beside 0.3 m segments (a 150 N ISO limit
/// would be 1.5 m, which is as it should look).
pub const CUFF_ARROW_M_PER_N: f64 = 0.01;
/// Colour of the patient's segments: a skin tone, a little translucent so the exoskeleton's
/// links and cuffs around them stay visible.
pub const PATIENT_RGBA: [u8; 4] = [225, 180, 150, 215];
/// Colour of the cuff force arrows.
pub const CUFF_ARROW_RGBA: [u8; 4] = [215, 40, 40, 255];
/// Entity path under which the safety verdict is logged: `safety/violations`.
pub const SAFETY: &str = "safety";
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

/// The per-patient-joint quantities: `patient/<joint>/<suffix>`, CSV `patient.<joint>.<suffix>`.
const PATIENT_JOINT_CHANNELS: [PatientChannel; 3] = [
    ("q_rad", |s| s.q_rad),
    ("qd_rad_s", |s| s.qd_rad_s),
    ("interaction_nm", |s| s.interaction_nm),
];

/// What a patient series reads from a sample.
#[derive(Clone, Copy)]
enum PatientQuantity {
    /// Cuff c's force on the patient along world axis a, N.
    Force(usize, usize),
    /// Cuff c's |F|, N.
    ForceMagnitude(usize),
    /// Cuff c's couple on the patient about world axis a, N·m.
    Torque(usize, usize),
    /// A channel of patient joint i.
    Joint(usize, PatientChannel),
    /// The hand end point along world axis a, m.
    Hand(usize),
}

impl PatientQuantity {
    fn value(self, cuffs: &[CuffSample], joints: &[PatientSample], hand: [f64; 3]) -> f64 {
        match self {
            PatientQuantity::Force(c, a) => cuffs[c].force_n[a],
            PatientQuantity::ForceMagnitude(c) => cuffs[c].force_magnitude_n(),
            PatientQuantity::Torque(c, a) => cuffs[c].torque_nm[a],
            PatientQuantity::Joint(i, (_, get)) => get(&joints[i]),
            PatientQuantity::Hand(a) => hand[a],
        }
    }
}

/// The patient's series in output order, as (entity path, CSV column, quantity): per cuff
/// the force on the patient (world x, y, z and magnitude) and the couple (world x, y, z);
/// per patient joint its angle, speed and interaction torque; the hand position.
fn patient_quantities(
    cuffs: &[String],
    joints: &[String],
) -> Vec<(String, String, PatientQuantity)> {
    const AXES: [&str; 3] = ["x", "y", "z"];
    let mut out = Vec::new();
    for (c, name) in cuffs.iter().enumerate() {
        for (a, axis) in AXES.iter().enumerate() {
            out.push((
                format!("{CUFFS}/{name}/force_{axis}_n"),
                format!("cuff.{name}.force_{axis}_n"),
                PatientQuantity::Force(c, a),
            ));
        }
        out.push((
            format!("{CUFFS}/{name}/force_n"),
            format!("cuff.{name}.force_n"),
            PatientQuantity::ForceMagnitude(c),
        ));
        for (a, axis) in AXES.iter().enumerate() {
            out.push((
                format!("{CUFFS}/{name}/torque_{axis}_nm"),
                format!("cuff.{name}.torque_{axis}_nm"),
                PatientQuantity::Torque(c, a),
            ));
        }
    }
    for (i, name) in joints.iter().enumerate() {
        for ch in PATIENT_JOINT_CHANNELS {
            out.push((
                format!("patient/{name}/{}", ch.0),
                format!("patient.{name}.{}", ch.0),
                PatientQuantity::Joint(i, ch),
            ));
        }
    }
    for (a, axis) in AXES.iter().enumerate() {
        out.push((
            format!("patient/hand/{axis}_m"),
            format!("patient.hand.{axis}_m"),
            PatientQuantity::Hand(a),
        ));
    }
    out
}

/// The patient's series of an in-memory run (see [`patient_quantities`]); empty without a
/// patient.
fn patient_series(log: &RunLog, prefix: &str) -> Vec<Series> {
    if log.hand_m.is_empty() {
        return Vec::new();
    }
    let (pp, cp) = prefixes(prefix);
    patient_quantities(&log.cuff_names, &log.patient_joint_names)
        .into_iter()
        .map(|(entity, column, q)| Series {
            entity_path: format!("{pp}{entity}"),
            csv_column: format!("{cp}{column}"),
            values: (0..log.hand_m.len())
                .map(|k| q.value(&log.cuffs[k], &log.patient[k], log.hand_m[k]))
                .collect(),
        })
        .collect()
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
    report: &crate::analysis::metrics::SafetyReport,
    t_end_s: f64,
    prefix: &str,
) -> Vec<crate::format::record::TextEvent> {
    let entity = if prefix.is_empty() {
        "safety/violations".to_string()
    } else {
        format!("{prefix}/safety/violations")
    };
    if report.pass() {
        return vec![crate::format::record::TextEvent {
            t_s: t_end_s,
            entity_path: entity,
            text: "VERDICT PASS".into(),
            level: "INFO",
        }];
    }
    report
        .all()
        .into_iter()
        .map(|v| crate::format::record::TextEvent {
            t_s: v.t_s,
            entity_path: entity.clone(),
            text: if v.limit.is_finite() {
                format!(
                    "VERDICT FAIL: {} = {:.6} > limit {:.6}",
                    v.what, v.value, v.limit
                )
            } else {
                format!("VERDICT FAIL: {} = {:.6e}", v.what, v.value)
            },
            level: "ERROR",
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

/// The entity path of a patient segment's body: `world/patient/<link>` (the generated arm's
/// segment links are `upper_arm`, `forearm` and `hand`).
pub fn patient_entity_path(link: &str) -> String {
    record::entity_path_of(&["world", "patient", link])
}

/// The entity path of a cuff's force arrow: `world/cuffs/<cuff>`.
pub fn cuff_arrow_entity_path(cuff: &str) -> String {
    record::entity_path_of(&["world", "cuffs", cuff])
}

/// The patient's segments as bodies, each drawn as a capsule from its proximal joint centre
/// to its distal one (the hand's: to the 3rd metacarpale) with the radius of the solid
/// cylinder of the segment's mass and longitudinal inertia, r = √(2·I_long/m); and the
/// link index of each (their poses come with every frame, in this order).
pub fn patient_bodies(model: &crate::patient::PatientModel) -> (Vec<Body>, Vec<usize>) {
    use crate::patient::anthropometry::Segment;
    use crate::patient::ArmLayout;
    use nalgebra::{UnitQuaternion, Vector3};
    let mut bodies = Vec::new();
    let mut links = Vec::new();
    for seg in Segment::ALL {
        let p = &model.segments[seg as usize];
        let link = model.segment_link(seg).0;
        // Along the segment in its link frame, and the rotation taking the capsule's +z
        // onto that direction.
        let (along, rotation) = match model.layout {
            ArmLayout::Planar => (
                Vector3::x(),
                UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f64::consts::FRAC_PI_2),
            ),
            ArmLayout::Spatial => (
                -Vector3::z(),
                UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
            ),
        };
        let centre = along * (p.length_m / 2.0);
        let q = rotation.quaternion().coords;
        let radius_m = (2.0 * p.inertia_kgm2[2] / p.mass_kg).sqrt();
        bodies.push(Body {
            entity_path: patient_entity_path(&model.arm.links[link].name),
            moving: true,
            pose: Pose::IDENTITY,
            shapes: vec![Shape {
                name: "segment".into(),
                pose: Pose {
                    translation_m: [centre.x, centre.y, centre.z],
                    rotation_xyzw: [q.x, q.y, q.z, q.w],
                },
                kind: ShapeKind::Capsule {
                    radius_m,
                    length_m: p.length_m,
                },
                rgba: PATIENT_RGBA,
            }],
        });
        links.push(link);
    }
    (bodies, links)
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
    /// The patient's joint angles (runs with a patient).
    pub const PATIENT_ANGLES: &str = "Patient joint angles (rad)";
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
/// motor voltage and current, and angles. With a patient (`cuffs` and `patient_joints` not
/// empty) the interaction force |F| of every cuff gets a panel of its own below ω1/ω2, the
/// tabs gain the patient's joint angles, and the event log shows the safety verdict too.
pub fn layout(joints: &[String], cuffs: &[String], patient_joints: &[String]) -> Layout {
    let with_patient = !cuffs.is_empty() || !patient_joints.is_empty();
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
                origin: "/".into(),
                contents: if with_patient {
                    vec![format!("/{EVENTS}"), format!("/{SAFETY}")]
                } else {
                    vec![format!("/{EVENTS}")]
                },
            }),
            1.0,
        ),
    ]);
    let torque = (plot(panels::TORQUE, series(&["tau_nm"])), 1.0);
    let speeds = (
        plot(panels::SPEEDS, series(&["omega1_rad_s", "omega2_rad_s"])),
        1.0,
    );
    let impedance = plot(panels::IMPEDANCE, vec![format!("/{IMPEDANCE}")]);
    let motor = plot(panels::MOTOR, series(&["vin_v", "current_a"]));
    let angles = plot(panels::ANGLES, series(&["theta1_rad", "theta2_rad"]));
    let right = if with_patient {
        let forces = cuffs
            .iter()
            .map(|c| format!("/{CUFFS}/{c}/force_n"))
            .collect();
        let patient_angles = patient_joints
            .iter()
            .map(|j| format!("/patient/{j}/q_rad"))
            .collect();
        Layout::Vertical(vec![
            torque,
            speeds,
            (plot(panels::CUFF_FORCE, forces), 1.0),
            (
                Layout::Tabs(vec![
                    plot(panels::PATIENT_ANGLES, patient_angles),
                    motor,
                    angles,
                    impedance,
                ]),
                1.0,
            ),
        ])
    } else {
        Layout::Vertical(vec![
            torque,
            speeds,
            (
                Layout::Tabs(vec![
                    plot(panels::CUFF_FORCE, vec![format!("/{CUFFS}")]),
                    impedance,
                    motor,
                    angles,
                ]),
                1.0,
            ),
        ])
    };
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
    /// With a patient: its series, in output order, and its drawn segments' link indices.
    patient: Option<(Vec<PatientQuantity>, Vec<usize>)>,
    scalars: Vec<f64>,
    csv_row: Vec<f64>,
    poses: Vec<Pose>,
    arrows: Vec<Arrow>,
    dt_s: f64,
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
    /// With a patient, the safety report over every logged sample.
    pub safety: Option<SafetyReport>,
    /// With a patient who reaches and a reference hand path, the hand path deviation from
    /// it, (max, RMS), m.
    pub transparency: Option<(f64, f64)>,
}

impl RunWriter {
    /// Opens the outputs of a run of `scn` logged every `every` steps: the recording (to
    /// `files.rrd` and/or `viewer`), with the robot drawn from `drawn` (and the patient and
    /// the cuff forces, if any), and the CSV.
    pub fn create(
        files: &RunFiles,
        scn: &Scenario,
        drawn: &[Vec<DrawnVisual>],
        viewer: Viewer,
        every: usize,
    ) -> Result<Self, RecordError> {
        let names: Vec<String> = scn.joints.iter().map(|j| j.name.clone()).collect();
        let mut series = Vec::new();
        let mut csv_columns = Vec::new();
        for name in &names {
            for (ch, _) in JOINT_CHANNELS.iter().chain(&RECORDING_ONLY_CHANNELS) {
                series.push(SeriesSpec {
                    entity_path: entity_path(name, ch),
                    label: format!("{name}.{ch}"),
                });
            }
            csv_columns.extend(JOINT_CHANNELS.iter().map(|(c, _)| format!("{name}.{c}")));
        }
        let mut scene = scene(&scn.robot, drawn);
        let moving: Vec<usize> = scene
            .bodies
            .iter()
            .enumerate()
            .filter(|(_, b)| b.moving)
            .map(|(l, _)| l)
            .collect();
        let log = RunLog::for_scenario(scn);
        let patient = scn.patient.as_ref().map(|p| {
            let quantities = patient_quantities(&log.cuff_names, &log.patient_joint_names);
            for (entity, column, _) in &quantities {
                series.push(SeriesSpec {
                    entity_path: entity.clone(),
                    label: column.clone(),
                });
                csv_columns.push(column.clone());
            }
            // Drawn after the robot's moving links, in this order, at every row.
            let (bodies, segments) = patient_bodies(&p.model);
            scene.bodies.extend(bodies);
            scene.arrows = p
                .cuffs
                .iter()
                .map(|c| ArrowSpec {
                    entity_path: cuff_arrow_entity_path(&c.name),
                    rgba: CUFF_ARROW_RGBA,
                    radius_m: 0.004,
                })
                .collect();
            (quantities.into_iter().map(|q| q.2).collect(), segments)
        });
        let target = RrdTarget {
            file: files.rrd.clone(),
            viewer,
        };
        let frames = scn.n_steps() / every.max(1) + 1;
        let rrd = if target.file.is_some() || target.viewer != Viewer::None {
            let layout = RecordingLayout {
                series,
                scene,
                blueprint: Some(layout(&names, &log.cuff_names, &log.patient_joint_names)),
                sequence_timeline: None,
                expected_rows: Some(frames),
            };
            Some(RrdStream::create(&target, "svasim", &scn.name, &layout)?)
        } else {
            None
        };
        let csv = match &files.csv {
            Some(p) => {
                let refs: Vec<&str> = csv_columns.iter().map(String::as_str).collect();
                Some(CsvStream::create(p, &refs)?)
            }
            None => None,
        };
        Ok(RunWriter {
            rrd,
            csv,
            moving,
            patient,
            scalars: Vec::new(),
            csv_row: Vec::new(),
            poses: Vec::new(),
            arrows: Vec::new(),
            dt_s: scn.dt_s,
            summary_every: every.max(1) * frames.div_ceil(SUMMARY_SAMPLES).max(1),
            summary: log,
            trailing: false,
            samples: 0,
            events: Vec::new(),
            events_total: 0,
        })
    }

    /// Logs `events` (the safety verdict, found only once the run is over) to the recording
    /// at their times: a PASS as information, a FAIL as an error.
    pub fn log_events(&mut self, events: &[record::TextEvent]) -> Result<(), RecordError> {
        if let Some(rrd) = &mut self.rrd {
            for e in events {
                let step = (e.t_s / self.dt_s).round() as i64;
                rrd.event(&e.entity_path, step, e.t_s, e.level, &e.text)?;
            }
        }
        Ok(())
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
            safety: None,
            transparency: None,
        })
    }
}

/// A frame without the patient data the writer was opened for.
fn missing_patient_data(what: &str) -> SinkError {
    format!("a logged frame has no patient {what}").into()
}

impl Sink for RunWriter {
    fn wants_link_poses(&self) -> bool {
        self.rrd.is_some() && (!self.moving.is_empty() || self.patient.is_some())
    }

    fn frame(&mut self, frame: &Frame) -> Result<(), SinkError> {
        self.samples += 1;
        self.scalars.clear();
        self.csv_row.clear();
        for s in frame.joints {
            for (_, get) in JOINT_CHANNELS.iter().chain(&RECORDING_ONLY_CHANNELS) {
                self.scalars.push(get(s));
            }
            self.csv_row
                .extend(JOINT_CHANNELS.iter().map(|(_, get)| get(s)));
        }
        self.poses.clear();
        self.arrows.clear();
        if self.rrd.is_some() {
            self.poses
                .extend(self.moving.iter().map(|&l| pose(&frame.link_poses[l])));
        }
        if let Some((quantities, segments)) = &self.patient {
            let (cuffs, joints, hand) = frame
                .patient
                .ok_or_else(|| missing_patient_data("samples"))?;
            for q in quantities {
                let v = q.value(cuffs, joints, hand);
                self.scalars.push(v);
                self.csv_row.push(v);
            }
            if self.rrd.is_some() {
                for &l in segments {
                    let p = frame
                        .patient_link_poses
                        .get(l)
                        .ok_or_else(|| missing_patient_data("link poses"))?;
                    self.poses.push(pose(p));
                }
                self.arrows.extend(cuffs.iter().map(|c| Arrow {
                    origin_m: c.point_m,
                    vector_m: c.force_n.map(|f| f * CUFF_ARROW_M_PER_N),
                }));
            }
        }
        if let Some(rrd) = &mut self.rrd {
            rrd.push(
                frame.step as i64,
                frame.t_s,
                &self.scalars,
                &self.poses,
                &self.arrows,
            )?;
        }
        if let Some(csv) = &mut self.csv {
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

    fn accuracy(&mut self, report: &crate::sim::stepping::AccuracyReport) -> Result<(), SinkError> {
        self.summary.accuracy = Some(*report);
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
pub fn write_summary(files: &RunFiles, summary: &schema::RunSummary) -> Result<(), RecordError> {
    record::write_json(&files.summary, summary)
}

/// The verdict of a run as recording events under `<prefix>/safety/violations`: with a
/// patient, [`safety_events`]; without one, the divergence if the run diverged.
pub fn verdict_events(outcome: &RunOutcome, prefix: &str) -> Vec<crate::format::record::TextEvent> {
    match (&outcome.safety, &outcome.divergence) {
        (Some(r), _) => safety_events(r, outcome.t_end_s, prefix),
        (None, Some(d)) => {
            let r = SafetyReport {
                divergence: Some(d.violation()),
                ..Default::default()
            };
            safety_events(&r, outcome.t_end_s, prefix)
        }
        (None, None) => Vec::new(),
    }
}

/// Writes a drive run's recording, CSV and summary (each atomically; the summary last, so a
/// summary on disk means the other files were written).
pub fn write_drive(
    files: &RunFiles,
    app_id: &str,
    log: &DriveLog,
    summary: &impl serde::Serialize,
) -> Result<(), RecordError> {
    write_columns(files, app_id, &drive_series_log(log), summary)
}

fn write_columns(
    files: &RunFiles,
    app_id: &str,
    columns: &SeriesLog,
    summary: &impl serde::Serialize,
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
                patient_link_poses: &[],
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
