//! The viewer layout (blueprint) of a recording: which panels show which entities.

use super::columns::entity_path;
use super::{CONTACTS, CUFFS, EVENTS, IMPEDANCE, SAFETY, WORLD};
use crate::format::record::{Layout, View, ViewKind};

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
    /// Contact force per body region (runs with contact).
    pub const CONTACT_FORCE: &str = "Contact force per region (N)";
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
/// With contact (`contact_regions` not empty) the contact force per body region gets a
/// panel below ω1/ω2.
pub fn layout(
    joints: &[String],
    cuffs: &[String],
    patient_joints: &[String],
    contact_regions: &[String],
) -> Layout {
    let with_patient = !cuffs.is_empty() || !patient_joints.is_empty();
    let contact_panel = (!contact_regions.is_empty()).then(|| {
        Layout::View(View {
            kind: ViewKind::TimeSeries,
            name: panels::CONTACT_FORCE.into(),
            origin: "/".into(),
            contents: contact_regions
                .iter()
                .map(|r| format!("/{CONTACTS}/{r}/force_n"))
                .collect(),
        })
    });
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
                contents: if with_patient || contact_panel.is_some() {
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
        let mut column = vec![torque, speeds];
        column.extend(contact_panel.map(|p| (p, 1.0)));
        column.extend([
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
        ]);
        Layout::Vertical(column)
    } else {
        let mut column = vec![torque, speeds];
        column.extend(contact_panel.map(|p| (p, 1.0)));
        column.push((
            Layout::Tabs(vec![
                plot(panels::CUFF_FORCE, vec![format!("/{CUFFS}")]),
                impedance,
                motor,
                angles,
            ]),
            1.0,
        ));
        Layout::Vertical(column)
    };
    Layout::Horizontal(vec![(left, 1.2), (right, 1.0)])
}
