//! The column schema: which quantity of a sample is which CSV column and which entity of
//! the recording, for runs, patients and drive sessions.

use super::{PatientChannel, CUFFS, JOINT_CHANNELS};
use crate::format::record::{self, Series, SeriesLog};
use crate::hw::session::{DriveLog, DriveSample};
use crate::sim::runner::{CuffSample, PatientSample, RunLog};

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
pub(super) const PATIENT_JOINT_CHANNELS: [PatientChannel; 3] = [
    ("q_rad", |s| s.q_rad),
    ("qd_rad_s", |s| s.qd_rad_s),
    ("interaction_nm", |s| s.interaction_nm),
];

/// What a patient series reads from a sample.
#[derive(Clone, Copy)]
pub(super) enum PatientQuantity {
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
    pub(super) fn value(
        self,
        cuffs: &[CuffSample],
        joints: &[PatientSample],
        hand: [f64; 3],
    ) -> f64 {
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
pub(super) fn patient_quantities(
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
pub(super) fn patient_series(log: &RunLog, prefix: &str) -> Vec<Series> {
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

pub(super) fn or_nan(v: Option<f64>) -> f64 {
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
pub(super) fn prefixes(prefix: &str) -> (String, String) {
    if prefix.is_empty() {
        (String::new(), String::new())
    } else {
        (format!("{prefix}/"), format!("{prefix}."))
    }
}

/// A named getter of one quantity from a sample of type `S`.
pub(super) type ChannelOf<S> = (&'static str, fn(&S) -> f64);

/// Per joint and channel, one series named `[prefix/]joints/<joint>/<channel>` and
/// `[prefix.]<joint>.<channel>`.
pub(super) fn columns<S>(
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
