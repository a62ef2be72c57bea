//! Turning a run into files and pictures: the recording (geometry, poses, time series,
//! events and the viewer layout), the CSV and the summary. The edge between the pure
//! simulation and the file system: [`RunWriter`] is the runner's [`Sink`](crate::sim::sink::Sink) for `svasim run`.

pub mod blueprint;
pub mod columns;
pub mod events;
pub mod scene;
pub mod schema;
pub mod writer;

pub use blueprint::*;
pub use columns::*;
pub use events::*;
pub use scene::*;
pub use writer::*;

use crate::sim::runner::{JointSample, PatientSample};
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
/// Colour of the patient's segments: a skin tone, half translucent, so that an
/// exoskeleton's links, which run inside the segments, show through them (at 84 % opacity
/// the planar arms' links were hidden).
pub const PATIENT_RGBA: [u8; 4] = [225, 180, 150, 128];
/// Colour of the cuff force arrows.
pub const CUFF_ARROW_RGBA: [u8; 4] = [215, 40, 40, 255];
/// Contact force series per body region: `contacts/<region>/force_n` (the largest |F| of
/// the region's contact pairs; `no_region` for contacts on no body).
pub const CONTACTS: &str = "contacts";
/// Entity path under which each contact pair's force is an arrow at its contact point:
/// `world/contacts/<pair>`.
pub const CONTACT_ARROWS: &str = "world/contacts";
/// Length of a contact force arrow per newton, m/N: 1 mm per N draws a 280 N chest limit
/// as 0.28 m, beside the links it comes from.
pub const CONTACT_ARROW_M_PER_N: f64 = 0.001;
/// Colour of the environment's objects (a table, a fixture): grey.
pub const ENVIRONMENT_RGBA: [u8; 4] = [150, 150, 155, 255];
/// Colour of the contact force arrows (orange, apart from the cuffs' red).
pub const CONTACT_ARROW_RGBA: [u8; 4] = [245, 140, 20, 255];
/// Entity path under which the safety verdict is logged: `safety/violations`.
pub const SAFETY: &str = "safety";
/// Reserved: impedance estimates per joint, `impedance/<joint>/…`.
pub const IMPEDANCE: &str = "impedance";
