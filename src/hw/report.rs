//! What hardware says of a drive session, as types: the drive summary's `report` (each
//! driver's counters and errors, the safety layer's summary) and its `safety_events`.
//! They are part of the drive summary's schema (`crate::report::schema::DriveSummary`).

use super::SafetyEvent;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The `report` of a drive summary.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HardwareReport {
    /// The driver's own report (null for hardware that keeps none).
    pub driver: Option<DriverReport>,
    /// The safety layer's summary, when the hardware ran behind one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub safety: Option<SafetySummary>,
}

/// One driver's report, tagged by `kind`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum DriverReport {
    /// The simulated arm.
    Sim(SimReport),
    /// Commands mirrored to states.
    Mock(MockReport),
    /// A recorded log.
    Replay(ReplayReport),
    /// A drive on UDP.
    Udp(UdpReport),
}

/// The simulated arm's report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimReport {
    /// Control periods simulated.
    pub periods: u64,
    /// Encoder resolution it quantised to (null: exact angles).
    pub encoder_counts_per_rev: Option<u32>,
    /// Standard deviation of the torque-gage noise, N·m.
    pub gage_noise_nm: f64,
    /// Seed of that noise.
    pub noise_seed: u64,
    /// The scenario's `[[faults]]` and when each fired on the simulated arm, s (null: not
    /// reached).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub faults: Vec<SimFaultReport>,
    /// Whether the safety layer engaged the simulated drive's shorting relay (the safe
    /// state that holds against every fault).
    #[serde(default)]
    pub relay_engaged: bool,
}

/// One fault on the simulated arm.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimFaultReport {
    /// Its kind with its parameters, e.g. `runaway (direction +1)`.
    pub kind: String,
    /// The joint.
    pub joint: String,
    /// Declared time, s.
    pub t_s: f64,
    /// When it fired, s (null: the session ended first).
    pub fired_t_s: Option<f64>,
}

/// The mock's report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MockReport {
    /// Reads served.
    pub reads: u64,
    /// Joint speed per unit of command, rad/s.
    pub rad_s_per_unit: f64,
}

/// Differences between a simulated and a logged signal.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ErrorStatsJson {
    /// Largest |difference|.
    pub max_abs: f64,
    /// RMS difference.
    pub rms: f64,
    /// Samples compared.
    pub samples: usize,
}

/// One joint of a replay: the simulation against the log.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReplayJointReport {
    /// Motor-side angle, rad.
    pub theta1_rad: ErrorStatsJson,
    /// Joint angle, rad.
    pub theta2_rad: ErrorStatsJson,
    /// Simulated torque against the gage, N·m.
    pub tau_vs_gage_nm: ErrorStatsJson,
    /// The controller's command against the logged one, V.
    pub controller_minus_logged_vin_v: ErrorStatsJson,
}

/// A replay's report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReplayReport {
    /// The log replayed.
    pub log: String,
    /// The calibration table used.
    pub calibration: Option<String>,
    /// Rows in the log.
    pub rows: usize,
    /// Rows replayed.
    pub rows_replayed: usize,
    /// Mean sample period of the log, s.
    pub mean_period_s: f64,
    /// Columns of the log no joint uses.
    pub ignored_columns: Vec<String>,
    /// Per joint.
    pub sim_minus_log: BTreeMap<String, ReplayJointReport>,
}

/// The UDP driver's counters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct UdpReport {
    /// The drive's address.
    pub peer: String,
    /// The local address bound.
    pub local: Option<String>,
    /// Datagrams received.
    pub received: u64,
    /// Accepted as fresh samples.
    pub accepted: u64,
    /// From an address other than the drive.
    pub foreign: u64,
    /// Malformed, by reason.
    pub malformed: BTreeMap<String, u64>,
    /// All malformed.
    pub malformed_total: u64,
    /// Sequence number already accepted.
    pub duplicate: u64,
    /// Older than one accepted.
    pub out_of_order: u64,
    /// Sampled too long before arrival.
    pub stale: u64,
    /// Valid but not a state packet for these joints.
    pub unexpected: u64,
    /// Reads that found nothing fresh in time.
    pub missed_reads: u64,
    /// Command packets sent.
    pub commands_sent: u64,
    /// Fresh samples per second.
    pub fresh_sample_rate_hz: f64,
    /// Whether the loop thread got a raised scheduling priority.
    pub raised_priority: bool,
}

/// The safety layer's summary.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SafetySummary {
    /// Whether it ever put the drive into the safe state.
    pub tripped: bool,
    /// The period it did.
    pub safe_state_period: Option<u64>,
    /// The last period with a fresh measurement before that.
    pub last_fresh_period_before_safe_state: Option<u64>,
    /// The watchdog's allowance.
    pub watchdog_missed_periods: u32,
    /// Every event.
    pub events: Vec<SafetyEvent>,
}
