//! The files of a run: [`RunWriter`], the runner's sink that streams the recording and the
//! CSV, and the writers of summaries and drive sessions.

use super::blueprint::layout;
use super::columns::{drive_series_log, entity_path, patient_quantities, PatientQuantity};
use super::scene::{cuff_arrow_entity_path, patient_bodies, pose, scene};
use super::schema;
use super::{
    CONTACTS, CONTACT_ARROW_M_PER_N, CONTACT_ARROW_RGBA, CUFF_ARROW_M_PER_N, CUFF_ARROW_RGBA,
    ENVIRONMENT_RGBA, EVENTS, JOINT_CHANNELS, PATIENT_RGBA, RECORDING_ONLY_CHANNELS,
};
use crate::analysis::metrics::SafetyReport;
use crate::format::record::{
    self, Arrow, ArrowSpec, CsvStream, Pose, RecordError, RecordingLayout, RrdStream, RrdTarget,
    SeriesLog, SeriesSpec, Viewer,
};
use crate::hw::session::DriveLog;
use crate::model::DrawnVisual;
use crate::scenario::Scenario;
use crate::sim::monitor::Event;
use crate::sim::runner::{Frame, RunLog, Sink, SinkError};
use std::path::{Path, PathBuf};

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

/// At most this many samples are kept in memory for the summary (its settling check looks a
/// tenth of the run back), so memory does not grow with the run's length.
pub(super) const SUMMARY_SAMPLES: usize = 1000;

/// At most this many events are kept for the summary.
pub(super) const SUMMARY_EVENTS: usize = 100;

/// The contact columns of a run: the body regions in output order and each pair's region.
struct ContactColumns {
    regions: Vec<String>,
    of_pair: Vec<usize>,
    /// Per region, the largest |F| of this frame (reused).
    per_region: Vec<f64>,
    /// Per pair, +1 or −1: the sign that turns its sample's force into the force on the
    /// pair's body part.
    sign: Vec<f64>,
}

/// The body regions of a run's contact pairs, in output order (the order of their first
/// pair; `no_region` for a pair without one), and each pair's index into them: the contact
/// columns `contact.<region>.force_n` of a run's and a comparison's CSV and recording.
pub fn contact_regions(c: &crate::scenario::contact::ContactSetup) -> (Vec<String>, Vec<usize>) {
    let mut regions: Vec<String> = Vec::new();
    let of_pair = c
        .pairs
        .iter()
        .map(|p| {
            let r = p.region.map_or("no_region", |r| r.name()).to_string();
            match regions.iter().position(|x| *x == r) {
                Some(i) => i,
                None => {
                    regions.push(r);
                    regions.len() - 1
                }
            }
        })
        .collect();
    (regions, of_pair)
}

/// Per region, the largest |F| of the frame's contact pairs, N, into `out` (resized).
pub fn contact_region_forces(
    of_pair: &[usize],
    n_regions: usize,
    contacts: &[crate::physics::contact::ContactSample],
    out: &mut Vec<f64>,
) {
    out.clear();
    out.resize(n_regions, 0.0);
    for (s, &r) in contacts.iter().zip(of_pair) {
        out[r] = out[r].max(s.force_n.norm());
    }
}

/// A world-fixed contact shape as a static body of the scene.
fn static_body(s: &crate::physics::contact::ContactShape) -> record::Body {
    use crate::physics::contact::ShapeKind as K;
    let kind = match s.kind {
        K::Box([x, y, z]) => record::ShapeKind::Box {
            half_size_m: [0.5 * x, 0.5 * y, 0.5 * z],
        },
        K::Sphere(r) => record::ShapeKind::Sphere { radius_m: r },
        K::Capsule(r, l) => record::ShapeKind::Capsule {
            radius_m: r,
            length_m: l,
        },
        K::Cylinder(r, l) => record::ShapeKind::Cylinder {
            radius_m: r,
            length_m: l,
        },
        // Drawn as the file the scenario names (its hull is what touches).
        K::Hull(ref h) => record::ShapeKind::TriMesh {
            file: h.file.clone(),
            mesh: super::scene::mesh_data(&h.mesh, &mut Vec::new()),
            scale: h.scale,
            vertex_colors: false,
        },
    };
    let (path, rgba) = match s.name.split_once('.') {
        Some(("patient", part)) => (
            record::entity_path_of(&["world", "patient", part]),
            PATIENT_RGBA,
        ),
        _ => (
            record::entity_path_of(&["world", "environment", s.name.trim_start_matches("env.")]),
            ENVIRONMENT_RGBA,
        ),
    };
    record::Body {
        entity_path: path,
        moving: false,
        pose: pose(&s.local_pose),
        shapes: vec![record::Shape {
            name: "shape".into(),
            pose: record::Pose::IDENTITY,
            kind,
            rgba,
        }],
    }
}

/// The runner's sink for `svasim run`: streams each frame to the recording and the CSV as it
/// comes, keeps a bounded sample of the run for the summary, and collects events.
pub struct RunWriter {
    rrd: Option<RrdStream>,
    /// Where the recording is renamed to, if it is written to a file.
    rrd_path: Option<PathBuf>,
    csv: Option<CsvStream>,
    moving: Vec<usize>,
    /// With a patient: its series, in output order, and its drawn segments' link indices.
    patient: Option<(Vec<PatientQuantity>, Vec<usize>)>,
    /// With contact: its per-region series.
    contact: Option<ContactColumns>,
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
        for (k, name) in names.iter().enumerate() {
            for (ch, _) in JOINT_CHANNELS.iter().chain(&RECORDING_ONLY_CHANNELS) {
                // The gearbox side (ω1, θ1) and the current in the lighter shade.
                let lighter = matches!(*ch, "omega1_rad_s" | "theta1_rad" | "current_a");
                series.push(SeriesSpec {
                    entity_path: entity_path(name, ch),
                    label: format!("{name}.{ch}"),
                    rgba: Some(super::blueprint::joint_rgba(k, lighter)),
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
            for (entity, column, q) in &quantities {
                // Cuff c and patient joint i in the palette's c-th and i-th colours: the
                // patient's shoulder in the robot shoulder's, and two cuffs never in the
                // near-identical shades the viewer picks from their paths.
                let rgba = match *q {
                    PatientQuantity::Force(c, _)
                    | PatientQuantity::ForceMagnitude(c)
                    | PatientQuantity::Torque(c, _) => Some(super::blueprint::joint_rgba(c, false)),
                    PatientQuantity::Joint(i, _) => Some(super::blueprint::joint_rgba(i, false)),
                    PatientQuantity::Hand(_) => None,
                };
                series.push(SeriesSpec {
                    entity_path: entity.clone(),
                    label: column.clone(),
                    rgba,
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
        // Contact: one force series per body region (the largest |F| of its pairs) and
        // one arrow per pair.
        let contact = scn.contact.as_ref().map(|c| {
            let (regions, of_pair) = contact_regions(c);
            for r in &regions {
                series.push(SeriesSpec {
                    entity_path: format!("{CONTACTS}/{r}/force_n"),
                    label: format!("contact.{r}.force_n"),
                    rgba: None,
                });
                csv_columns.push(format!("contact.{r}.force_n"));
            }
            // What stands still (the environment, the patient's trunk and head) is drawn
            // once, as its contact shape.
            scene.bodies.extend(
                c.model
                    .shapes
                    .iter()
                    .filter(|s| s.owner == crate::physics::contact::Owner::World)
                    .map(static_body),
            );
            scene.arrows.extend(c.pairs.iter().map(|p| ArrowSpec {
                entity_path: record::entity_path_of(&["world", "contacts", &p.name]),
                rgba: CONTACT_ARROW_RGBA,
                radius_m: 0.004,
            }));
            ContactColumns {
                regions,
                of_pair,
                per_region: Vec::new(),
                // The arrow shows the force on the body part (or on the second shape).
                sign: (0..c.pairs.len()).map(|i| c.body_sign(i)).collect(),
            }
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
                blueprint: Some(layout(
                    &names,
                    &log.cuff_names,
                    &log.patient_joint_names,
                    contact.as_ref().map_or(&[][..], |c| &c.regions[..]),
                )),
                sequence_timeline: None,
                expected_rows: Some(frames),
                duration_s: Some(scn.duration_s),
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
            rrd_path: files.rrd.clone(),
            csv,
            moving,
            patient,
            contact,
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

    /// Completes every file (each renamed over its target only now). Should the CSV fail
    /// once the recording is in place, the recording is removed again: a run's files are
    /// there together or not at all.
    pub fn finish(mut self) -> Result<Written, RecordError> {
        let viewer_warning = match self.rrd.take() {
            Some(r) => r.finish()?,
            None => None,
        };
        if let Some(c) = self.csv.take() {
            c.finish().inspect_err(|_| {
                if let Some(p) = &self.rrd_path {
                    let _ = std::fs::remove_file(p);
                }
            })?;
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
pub(super) fn missing_patient_data(what: &str) -> SinkError {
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
        if let Some(c) = &mut self.contact {
            contact_region_forces(
                &c.of_pair,
                c.regions.len(),
                frame.contacts,
                &mut c.per_region,
            );
            let sign = &c.sign;
            self.scalars.extend_from_slice(&c.per_region);
            self.csv_row.extend_from_slice(&c.per_region);
            if self.rrd.is_some() {
                self.arrows
                    .extend(frame.contacts.iter().zip(sign).map(|(s, sign)| {
                        let a = |v: nalgebra::Vector3<f64>| [v.x, v.y, v.z];
                        Arrow {
                            origin_m: a(s.point_m),
                            vector_m: a(s.force_n * (sign * CONTACT_ARROW_M_PER_N)),
                        }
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

pub(super) fn write_columns(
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
    use crate::sim::runner::JointSample;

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
                contacts: &[],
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
