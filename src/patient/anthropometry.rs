//! Segment parameters of the arm from body mass, height and sex: de Leva (1996), Table 4
//! (the Zatsiorsky–Seluyanov data adjusted to joint centres; J. Biomech. 29(9), 1223–1230).
//!
//! For a segment of length L (proximal joint centre → distal end), mass m = f_m·M (M = body
//! mass), centre of mass at f_c·L from the proximal end, inertia about the centre of mass
//! I = m·(r·L)² with r the radius of gyration (fraction of L) about each principal axis.
//!
//! Segment lengths: de Leva's mean lengths (male: upper arm 281.7 mm, forearm 268.9 mm, hand
//! to the 3rd metacarpale 86.2 mm; female 275.1 / 264.3 / 78.0 mm; de Leva, *J. Biomech.* 29(9):1223–1230, 1996) scaled by
//! height / de Leva's mean stature (1.741 m male, 1.735 m female); a scenario may give
//! the lengths instead.
//!
//! Plausibility ([`BODY_MASS_RANGE_KG`], [`HEIGHT_RANGE_M`], [`segment_length_range_m`]):
//! bounds that catch unit slips (cm for m, g for kg) and typos, not percentiles. They
//! enclose the adult stature and weight distributions of the US NHANES surveys (McDowell et
//! al., "Anthropometric reference data for children and adults: United States, 2003–2006",
//! Natl Health Stat Report 10, 2008) with a wide margin on both sides.

/// Sex, for the de Leva table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sex {
    /// Male columns.
    Male,
    /// Female columns.
    Female,
}

/// The three arm segments.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Segment {
    /// Shoulder joint centre → elbow joint centre.
    UpperArm,
    /// Elbow joint centre → wrist joint centre.
    Forearm,
    /// Wrist joint centre → 3rd metacarpale.
    Hand,
}

impl Segment {
    /// All segments, proximal first.
    pub const ALL: [Segment; 3] = [Segment::UpperArm, Segment::Forearm, Segment::Hand];

    /// The name used in scenarios and outputs.
    pub fn name(self) -> &'static str {
        match self {
            Segment::UpperArm => "upper_arm",
            Segment::Forearm => "forearm",
            Segment::Hand => "hand",
        }
    }

    /// The segment with this name.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|s| s.name() == name)
    }
}

/// One row of de Leva's Table 4 (fractions).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DeLevaRow {
    /// Segment mass / body mass.
    pub mass_fraction: f64,
    /// Centre of mass from the proximal end / segment length.
    pub com_fraction: f64,
    /// Radius of gyration about the centre of mass / length: sagittal axis (the flexion
    /// axis), transverse axis, longitudinal axis.
    pub rg_fraction: [f64; 3],
    /// de Leva's mean segment length, m.
    pub mean_length_m: f64,
}

/// de Leva's mean stature (m) of the sample the mean lengths come from.
pub fn mean_stature_m(sex: Sex) -> f64 {
    match sex {
        Sex::Male => 1.741,
        Sex::Female => 1.735,
    }
}

/// de Leva (1996) Table 4, upper arm, forearm and hand.
pub fn de_leva(sex: Sex, seg: Segment) -> DeLevaRow {
    let (m, c, rg, l) = match (sex, seg) {
        (Sex::Male, Segment::UpperArm) => (0.0271, 0.5772, [0.285, 0.269, 0.158], 0.2817),
        (Sex::Male, Segment::Forearm) => (0.0162, 0.4574, [0.276, 0.265, 0.121], 0.2689),
        (Sex::Male, Segment::Hand) => (0.0061, 0.7900, [0.628, 0.513, 0.401], 0.0862),
        (Sex::Female, Segment::UpperArm) => (0.0255, 0.5754, [0.278, 0.260, 0.148], 0.2751),
        (Sex::Female, Segment::Forearm) => (0.0138, 0.4559, [0.261, 0.257, 0.094], 0.2643),
        (Sex::Female, Segment::Hand) => (0.0056, 0.7474, [0.531, 0.454, 0.335], 0.0780),
    };
    DeLevaRow {
        mass_fraction: m,
        com_fraction: c,
        rg_fraction: rg,
        mean_length_m: l,
    }
}

/// The generated parameters of one segment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentParams {
    /// Which segment.
    pub segment: Segment,
    /// Length, m.
    pub length_m: f64,
    /// Mass, kg.
    pub mass_kg: f64,
    /// Centre of mass from the proximal joint centre, m.
    pub com_m: f64,
    /// Principal inertias about the centre of mass (sagittal/flexion axis, transverse,
    /// longitudinal), kg·m².
    pub inertia_kgm2: [f64; 3],
}

/// Segment parameters of mass `mass_kg`, height `height_m`, sex `sex`; `lengths_m`
/// replaces the scaled de Leva mean lengths when given.
pub fn segments(
    mass_kg: f64,
    height_m: f64,
    sex: Sex,
    lengths_m: Option<[f64; 3]>,
) -> [SegmentParams; 3] {
    Segment::ALL.map(|seg| {
        let row = de_leva(sex, seg);
        let idx = seg as usize;
        let length_m = lengths_m.map_or(row.mean_length_m * height_m / mean_stature_m(sex), |l| {
            l[idx]
        });
        let mass = row.mass_fraction * mass_kg;
        SegmentParams {
            segment: seg,
            length_m,
            mass_kg: mass,
            com_m: row.com_fraction * length_m,
            inertia_kgm2: row.rg_fraction.map(|r| mass * (r * length_m).powi(2)),
        }
    })
}

/// Adult body mass accepted, kg (inclusive).
pub const BODY_MASS_RANGE_KG: [f64; 2] = [25.0, 250.0];

/// Adult height accepted, m (inclusive).
pub const HEIGHT_RANGE_M: [f64; 2] = [1.2, 2.3];

/// How far a stated segment length may stray from de Leva's mean scaled to the height, as
/// a fraction (±30 %: several times the few-per-cent spread of limb proportions, so only a
/// length in the wrong unit or of the wrong segment is refused).
pub const SEGMENT_LENGTH_TOLERANCE: f64 = 0.3;

/// The accepted length of `seg` for a patient of `height_m` and `sex`, m: de Leva's mean
/// length scaled by height / mean stature, ±[`SEGMENT_LENGTH_TOLERANCE`].
pub fn segment_length_range_m(sex: Sex, seg: Segment, height_m: f64) -> [f64; 2] {
    let mean = de_leva(sex, seg).mean_length_m * height_m / mean_stature_m(sex);
    [
        mean * (1.0 - SEGMENT_LENGTH_TOLERANCE),
        mean * (1.0 + SEGMENT_LENGTH_TOLERANCE),
    ]
}
