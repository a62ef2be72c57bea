//! The patient's body as contact shapes: a capsule per arm segment, moving with it, and the
//! trunk (chest, abdomen) and head, fixed with the thorax frame.
//!
//! Segment capsules run from joint centre to joint centre along the segment (their caps
//! reach the proximal and distal joint centres); their radii are the segments' mean
//! circumferences / 2π, rounded adult means of the ANSUR II survey (Gordon et al., "2012
//! Anthropometric Survey of U.S. Army Personnel: Methods and Summary Statistics",
//! NATICK/TR-15/007, 2014): upper arm (mid-arm circumference) 0.31 / 0.28 m (male /
//! female), forearm (mean of the flexed-forearm and wrist circumferences) 0.24 / 0.21 m,
//! hand (its breadth and thickness as one capsule) radius 0.025 / 0.022 m. Trunk: a chest
//! capsule of radius half the chest depth (0.25 / 0.24 m), 0.25 m long, above an abdomen
//! capsule of radius 0.11 / 0.105 m, 0.2 m long; the head a sphere of radius head
//! circumference / 2π (0.57 / 0.55 m). Every length scales with height / 1.75 m (male) or
//! 1.63 m (female), the surveys' mean statures rounded.
//!
//! The trunk's axis is vertical in the thorax frame (x forward, y left, z up, origin at the
//! shoulder joint centre), medial of the shoulder by the upper-arm radius + 1 cm + the
//! chest radius, so that an arm hanging at its side or lying in the horizontal plane
//! clears it; the chest capsule's top cap is level with the shoulder, the head's centre
//! 0.25 m above it. A coarse body: it places each region where a robot link would meet it,
//! it does not model the shoulder girdle or the trunk's shape. Each part carries its
//! ISO/TS 15066 body region (Table A.2 limits, Table A.3 stiffness and mass).

use super::anthropometry::Sex;
use super::cuff::BodyRegion;
use super::{PatientModel, Side};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

/// Where a body part is fixed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BodyAnchor {
    /// A link of the patient's arm (`LinkId` index): it moves with the segment.
    Link(usize),
    /// The world (the thorax does not move).
    World,
}

/// One part of the patient's body.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyPart {
    /// `upper_arm`, `forearm`, `hand`, `chest`, `abdomen`, `head`.
    pub name: &'static str,
    /// Its ISO/TS 15066 region.
    pub region: BodyRegion,
    /// What it is fixed to.
    pub anchor: BodyAnchor,
    /// The capsule's (or sphere's) frame in the anchor's frame, capsule along its z.
    pub pose: Isometry3<f64>,
    /// Radius, m.
    pub radius_m: f64,
    /// Length of the cylindrical part, m (0 for the head's sphere).
    pub length_m: f64,
    /// Mass of the part, kg: the segment's, or the Table A.3 effective mass for the trunk and
    /// head.
    pub mass_kg: f64,
}

impl BodyPart {
    /// Whether the part is an arm segment (moves with the arm).
    pub fn is_segment(&self) -> bool {
        matches!(self.anchor, BodyAnchor::Link(_))
    }
}

/// The parts of `model`'s body.
pub fn body_parts(model: &PatientModel) -> Vec<BodyPart> {
    let male = model.sex == Sex::Male;
    let pick = |m: f64, f: f64| if male { m } else { f };
    let scale = model.height_m / pick(1.75, 1.63);
    let circ = |c: f64| c / std::f64::consts::TAU * scale;
    let radii = [
        circ(pick(0.31, 0.28)),
        circ(pick(0.24, 0.21)),
        pick(0.025, 0.022) * scale,
    ];
    let regions = [BodyRegion::UpperArm, BodyRegion::Forearm, BodyRegion::Hand];
    let names = ["upper_arm", "forearm", "hand"];
    let axis = model.layout.segment_axis();
    // The capsule's z onto the segment axis.
    let along = UnitQuaternion::rotation_between(&Vector3::z(), &axis).unwrap_or_else(|| {
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
    });
    let links = model.layout.segment_links();
    let mut parts: Vec<BodyPart> = (0..3)
        .map(|i| {
            let s = &model.segments[i];
            let r = radii[i];
            BodyPart {
                name: names[i],
                region: regions[i],
                anchor: BodyAnchor::Link(links[i].0),
                pose: Isometry3::from_parts(Translation3::from(axis * (0.5 * s.length_m)), along),
                radius_m: r,
                length_m: (s.length_m - 2.0 * r).max(0.0),
                mass_kg: s.mass_kg,
            }
        })
        .collect();
    let base = model_base_pose(model);
    let medial = match model.side {
        Side::Right => 1.0,
        Side::Left => -1.0,
    };
    let chest_r = pick(0.125, 0.12) * scale;
    let y = medial * (radii[0] + 0.01 + chest_r);
    let chest_l = 0.25 * scale;
    let abdomen_r = pick(0.11, 0.105) * scale;
    let abdomen_l = 0.2 * scale;
    let head_r = circ(pick(0.57, 0.55));
    let chest_z = -0.5 * chest_l;
    let abdomen_z = chest_z - 0.5 * chest_l - chest_r - 0.5 * abdomen_l;
    let at = |z: f64| base * Isometry3::translation(0.0, y, z);
    parts.push(BodyPart {
        name: "chest",
        region: BodyRegion::Chest,
        anchor: BodyAnchor::World,
        pose: at(chest_z - chest_r),
        radius_m: chest_r,
        length_m: chest_l,
        mass_kg: BodyRegion::Chest.iso_mass_kg(),
    });
    parts.push(BodyPart {
        name: "abdomen",
        region: BodyRegion::Abdomen,
        anchor: BodyAnchor::World,
        pose: at(abdomen_z - chest_r),
        radius_m: abdomen_r,
        length_m: abdomen_l,
        mass_kg: BodyRegion::Abdomen.iso_mass_kg(),
    });
    parts.push(BodyPart {
        name: "head",
        region: BodyRegion::Skull,
        anchor: BodyAnchor::World,
        pose: at(0.25 * scale),
        radius_m: head_r,
        length_m: 0.0,
        mass_kg: BodyRegion::Skull.iso_mass_kg(),
    });
    parts
}

/// The thorax frame in the world.
fn model_base_pose(model: &PatientModel) -> Isometry3<f64> {
    super::Placement {
        shoulder_position_m: model.shoulder_position_m,
        shoulder_rpy_rad: model.shoulder_rpy_rad,
        side: model.side,
    }
    .base_pose()
}
