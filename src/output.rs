//! Turning a run into files: the recording, the CSV and the summary. The edge between the
//! pure simulation and the file system.

use crate::drive::{DriveLog, DriveSample};
use crate::record::{self, RecordError, Series, SeriesLog};
use crate::runner::{JointSample, RunLog};
use std::path::{Path, PathBuf};

/// A logged quantity: its name suffix and how to read it from a sample.
pub type Channel = (&'static str, fn(&JointSample) -> f64);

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
    columns(
        prefix,
        &log.joint_names,
        &log.times_s,
        &log.samples,
        &JOINT_CHANNELS,
    )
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
    let (pp, cp) = if prefix.is_empty() {
        (String::new(), String::new())
    } else {
        (format!("{prefix}/"), format!("{prefix}."))
    };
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
    }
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
) -> Result<(), RecordError> {
    write_columns(files, app_id, &series_log(log), summary)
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
