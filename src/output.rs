//! Turning a run into files: the recording, the CSV and the summary. The edge between the
//! pure simulation and the file system.

use crate::record::{self, RecordError, Series, SeriesLog};
use crate::runner::{JointSample, RunLog};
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

/// The entity path of a joint channel in the recording.
pub fn entity_path(joint: &str, channel: &str) -> String {
    format!("joints/{joint}/{channel}")
}

/// The run's samples as columns for the recorder.
pub fn series_log(log: &RunLog) -> SeriesLog {
    series_log_prefixed(log, "")
}

/// The same, with every entity path under `prefix/` (one variant of a comparison); the
/// CSV column names carry the prefix too, so columns of variants never clash.
pub fn series_log_prefixed(log: &RunLog, prefix: &str) -> SeriesLog {
    let mut series = Vec::new();
    let (pp, cp) = if prefix.is_empty() {
        (String::new(), String::new())
    } else {
        (format!("{prefix}/"), format!("{prefix}."))
    };
    for (j, name) in log.joint_names.iter().enumerate() {
        for (ch, get) in JOINT_CHANNELS {
            series.push(Series {
                entity_path: format!("{pp}{}", entity_path(name, ch)),
                csv_column: format!("{cp}{name}.{ch}"),
                values: log.samples.iter().map(|s| get(&s[j])).collect(),
            });
        }
    }
    // The patient: per cuff the force on the patient (world x, y, z and magnitude) and the
    // couple (world x, y, z), per
    // patient joint its angle, speed and interaction torque, and the hand position.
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
    SeriesLog {
        times_s: log.times_s.clone(),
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

/// Writes the recording, the CSV and the summary (each atomically; the summary last, so
/// a summary on disk means the other files were written).
pub fn write_run(
    files: &RunFiles,
    app_id: &str,
    log: &RunLog,
    summary: &serde_json::Value,
    events: Vec<crate::record::Event>,
) -> Result<(), RecordError> {
    let mut columns = series_log(log);
    columns.events = events;
    if let Some(p) = &files.rrd {
        record::write_rrd(p, app_id, &columns)?;
    }
    if let Some(p) = &files.csv {
        record::write_csv(p, &columns)?;
    }
    record::write_json(&files.summary, summary)
}
