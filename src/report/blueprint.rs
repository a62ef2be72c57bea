//! The viewer layout (blueprint) of a recording: which panels show which entities.

use super::columns::entity_path;
use super::{CONTACTS, CUFFS, EVENTS, SAFETY, WORLD};
use crate::format::record::{Layout, View, ViewKind};

/// Titles of the panels of the layout, for tests and the README.
pub mod panels {
    /// The 3-D view.
    pub const ARM: &str = "Arm (3-D)";
    /// Actuator torque on each joint.
    pub const TORQUE: &str = "Actuator torque τ (N·m)";
    /// Gearbox output and joint speeds.
    pub const SPEEDS: &str = "Speeds ω1 (gearbox), ω2 (joint) (rad/s)";
    /// Interaction force per cuff (runs with cuffs).
    pub const CUFF_FORCE: &str = "Interaction force per cuff (N)";
    /// Contact force per body region (runs with contact).
    pub const CONTACT_FORCE: &str = "Contact force per region (N)";
    /// The patient's joint angles (runs with a patient).
    pub const PATIENT_ANGLES: &str = "Patient joint angles (rad)";
    /// Motor voltage and current.
    pub const MOTOR: &str = "Motor: Vin (V), current (A)";
    /// Angles.
    pub const ANGLES: &str = "Angles θ1 (gearbox), θ2 (joint) (rad)";
    /// Events.
    pub const EVENTS: &str = "Events";
}

/// At most this many joints share one plot: a plot's legend lists every series, and with
/// six joints and two series each it covered most of the plot. Above this, a panel becomes
/// tabs of groups of joints (titled with their names).
pub const JOINTS_PER_PLOT: usize = 3;

/// The title of a panel for `group` of joints: the panel's own title when it holds every
/// joint, else the title followed by the group's joint names.
pub fn group_title(title: &str, group: &[String], all: usize) -> String {
    if group.len() == all {
        title.to_string()
    } else {
        format!("{title} — {}", group.join(", "))
    }
}

/// The layout a run's recording opens with, holding only what the run logs: the arm in 3-D
/// above the event log on the left; on the right the actuator torque and ω1/ω2 plots, the
/// contact force per body region (with contact), the interaction force |F| per cuff (with
/// cuffs), and tabs for the patient's joint angles (with a patient), motor voltage and
/// current, and angles. A joint plot holds at most [`JOINTS_PER_PLOT`] joints; more make it
/// tabs of groups. The event log shows the safety verdict where there is one (a patient or
/// contact).
pub fn layout(
    joints: &[String],
    cuffs: &[String],
    patient_joints: &[String],
    contact_regions: &[String],
) -> Layout {
    let with_patient = !cuffs.is_empty() || !patient_joints.is_empty();
    let plot = |name: &str, contents: Vec<String>| {
        Layout::View(View {
            kind: ViewKind::TimeSeries,
            name: name.into(),
            origin: "/".into(),
            contents,
        })
    };
    // One plot of `channels` per group of joints; tabs if there is more than one group.
    let per_joints = |title: &str, channels: &[&str]| -> Layout {
        let groups: Vec<Layout> = joints
            .chunks(JOINTS_PER_PLOT)
            .map(|group| {
                let contents = group
                    .iter()
                    .flat_map(|j| {
                        channels
                            .iter()
                            .map(move |c| format!("/{}", entity_path(j, c)))
                    })
                    .collect();
                plot(&group_title(title, group, joints.len()), contents)
            })
            .collect();
        match <[Layout; 1]>::try_from(groups) {
            Ok([one]) => one,
            Err(groups) => Layout::Tabs(groups),
        }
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
                contents: if with_patient || !contact_regions.is_empty() {
                    vec![format!("/{EVENTS}"), format!("/{SAFETY}")]
                } else {
                    vec![format!("/{EVENTS}")]
                },
            }),
            1.0,
        ),
    ]);
    let mut column = vec![
        (per_joints(panels::TORQUE, &["tau_nm"]), 1.0),
        (
            per_joints(panels::SPEEDS, &["omega1_rad_s", "omega2_rad_s"]),
            1.0,
        ),
    ];
    // The force |F| of each contact region and each cuff, a panel each if there are any.
    for (title, root, names) in [
        (panels::CONTACT_FORCE, CONTACTS, contact_regions),
        (panels::CUFF_FORCE, CUFFS, cuffs),
    ] {
        if !names.is_empty() {
            let forces = names
                .iter()
                .map(|n| format!("/{root}/{n}/force_n"))
                .collect();
            column.push((plot(title, forces), 1.0));
        }
    }
    let mut tabs = Vec::new();
    if !patient_joints.is_empty() {
        let angles = patient_joints
            .iter()
            .map(|j| format!("/patient/{j}/q_rad"))
            .collect();
        tabs.push(plot(panels::PATIENT_ANGLES, angles));
    }
    for (title, channels) in [
        (panels::MOTOR, ["vin_v", "current_a"]),
        (panels::ANGLES, ["theta1_rad", "theta2_rad"]),
    ] {
        match per_joints(title, &channels) {
            Layout::Tabs(groups) => tabs.extend(groups),
            one => tabs.push(one),
        }
    }
    column.push((Layout::Tabs(tabs), 1.0));
    Layout::Horizontal(vec![(left, 1.2), (Layout::Vertical(column), 1.0)])
}

/// The colour of joint `k` in every plot and panel (the Tableau 10 palette, matplotlib's
/// default cycle, so the first joints are blue, orange, green, red): ω2, θ2, τ and Vin in
/// it, ω1, θ1 and the current in a lighter shade of it, so a joint keeps its colour across
/// panels.
pub fn joint_rgba(k: usize, lighter: bool) -> [u8; 4] {
    const TABLEAU10: [[u8; 3]; 10] = [
        [31, 119, 180],
        [255, 127, 14],
        [44, 160, 44],
        [214, 39, 40],
        [148, 103, 189],
        [140, 86, 75],
        [227, 119, 194],
        [127, 127, 127],
        [188, 189, 34],
        [23, 190, 207],
    ];
    let [r, g, b] = TABLEAU10[k % TABLEAU10.len()];
    let light = |c: u8| if lighter { c + (255 - c) / 2 } else { c };
    [light(r), light(g), light(b), 255]
}

/// The layout a comparison's recording opens with: one plot per joint and quantity (θ2, τ,
/// ω2) with every variant in it, in tabs over the joints; the contact force per body region
/// and the force per cuff the same way; the event log of every variant. `actuators` are the
/// variants' prefixes, `quantities` the entity paths of one variant below its prefix
/// (`joints/<joint>/<channel>`, `contacts/<region>/force_n`, `cuffs/<cuff>/force_n`, …):
/// every variant logs the same ones; a quantity left out gets no plot (compare leaves out
/// the contact regions no variant touched).
pub fn compare_layout(actuators: &[&str], quantities: &[String]) -> Layout {
    let plot = |name: String, rest: &str| {
        Layout::View(View {
            kind: ViewKind::TimeSeries,
            name,
            origin: "/".into(),
            contents: actuators.iter().map(|a| format!("/{a}/{rest}")).collect(),
        })
    };
    // Tabs of one plot per `<root>/<name>/<leaf>` quantity, titled `<title> — <name>`.
    let tabs = |title: &str, root: &str, leaf: &str| -> Option<Layout> {
        let plots: Vec<Layout> = quantities
            .iter()
            .filter_map(|q| {
                let name = q
                    .strip_prefix(root)?
                    .strip_prefix('/')?
                    .strip_suffix(leaf)?;
                let name = name.strip_suffix('/')?;
                (!name.contains('/')).then(|| plot(format!("{title} — {name}"), q))
            })
            .collect();
        match plots.len() {
            0 => None,
            1 => plots.into_iter().next(),
            _ => Some(Layout::Tabs(plots)),
        }
    };
    let events = Layout::View(View {
        kind: ViewKind::TextLog,
        name: panels::EVENTS.into(),
        origin: "/".into(),
        contents: vec!["/".into()],
    });
    let mut left: Vec<(Layout, f32)> = [
        tabs("Joint angle θ2 (rad)", "joints", "theta2_rad"),
        tabs(panels::TORQUE, "joints", "tau_nm"),
    ]
    .into_iter()
    .flatten()
    .map(|l| (l, 1.0))
    .collect();
    left.push((events, 0.7));
    let mut right: Vec<(Layout, f32)> = [
        tabs("Joint speed ω2 (rad/s)", "joints", "omega2_rad_s"),
        tabs("Contact force (N)", CONTACTS, "force_n"),
        tabs("Interaction force (N)", CUFFS, "force_n"),
    ]
    .into_iter()
    .flatten()
    .map(|l| (l, 1.0))
    .collect();
    if right.len() < 3 {
        right.extend(tabs("Motor voltage Vin (V)", "joints", "vin_v").map(|l| (l, 1.0)));
    }
    Layout::Horizontal(vec![
        (Layout::Vertical(left), 1.0),
        (Layout::Vertical(right), 1.0),
    ])
}

/// The colour of a comparison's variant in every plot (by actuator name: `sva` blue, `stiff`
/// red, `sea` green, `ideal` grey, anything else purple), so that one actuator keeps its
/// colour across the panels and the three or four lines of a plot stay apart.
pub fn actuator_rgba(name: &str) -> [u8; 4] {
    match name {
        "sva" => joint_rgba(0, false),
        "stiff" => joint_rgba(3, false),
        "sea" => joint_rgba(2, false),
        "ideal" => joint_rgba(7, false),
        _ => joint_rgba(4, false),
    }
}
