//! The thesis's design procedure for an SVA (Wiltsie 2010, section 5) as a search: from
//! targets for torque, speed and backdrive impedance at a supply voltage, the motor (from a
//! catalogue), gear ratio g and damper B1 that meet them, their Pareto front, and the best
//! few, each checked by running it as a scenario.
//!
//! The procedure the thesis proposes: B1 from the output impedance wanted (eq. 21 ≈ B1,
//! never above it), the motor power from the efficiency (eq. 17, B1/(B1 + B_load)), g and KT
//! from the steady torque or speed wanted (eqs. 15–16). Here, per candidate (lossless
//! gearbox, no friction, the thesis's model):
//!
//! ```text
//! no-load output speed  ω0 = (g·KT/R)·V/Beff = V/(g·KT)        eq. 15 with B2 = 0
//! rated output speed    ωL = B1·(g·KT/R)·V/(B1·BL + (B1 + BL)·Beff)   eq. 15, B2 = BL
//! stall torque          τs = B1·(g·KT/R)·V/(Beff + B1)         eq. 16 with the output held
//! backdrive impedance   |Z(j2πf)|, Z(s) = B1·(s·Jd + Beff)/(s·Jd + Beff + B1)   eq. 21
//! efficiency            η = B1/(B1 + B_load)                   eq. 17
//! reflected inertia     Jd = Jg + g²·Jm
//! ```
//!
//! g is "picked from the speed wanted": a candidate's no-load speed (or, if the target says
//! so, its rated speed against the load damping BL) must lie within a tolerance of the target (a gear ratio far below the one the speed asks for would spend
//! the motor's torque on speed nobody wants). The grids are geometric, 1 % apart, in g over
//! [2, 2000] and in B1 over [1e-4, 1] N·m·s/rad; Jg is the thesis's 0.3 g·cm² at the motor
//! shaft times g². The closed forms screen the grid; each listed design is then written as
//! a bench scenario and run through the scenario loader and runner (rated speed as written,
//! no-load speed, stall
//! torque with the output held by a stiff damper, impedance by back-driving it with a sine
//! with the motor shorted), and only designs whose runs meet the targets are listed.

use crate::actuator::motor::MotorGearbox;
use crate::actuator::sva::analytic;
use crate::actuator::sva::SvaParams;
use crate::actuator::ActuatorKind;
use crate::analysis::impedance::{self, ImpedanceSetup};
use crate::format::plot::{Curve, Figure, Panel, Style};
use crate::scenario;
use crate::sim::runner::{self, Logging};
use nalgebra::Complex;
use serde::{Deserialize, Serialize};
use std::f64::consts::TAU;
use std::path::Path;

/// Gearbox inertia at the motor shaft, kg·m² (small maxon spur heads list 0.1–0.8 g·cm²; the
/// thesis default's 1.24e-4 kg·m² at g = 837/13 is this times g²).
pub const GEARBOX_INERTIA_AT_MOTOR_KGM2: f64 = 3e-8;
/// Load inertia of the bench scenarios the designs are written as, kg·m².
pub const BENCH_LOAD_INERTIA_KGM2: f64 = crate::actuator::thesis::LOAD_INERTIA_KGM2;
/// Joint damping that holds the output still for the stall-torque run, N·m·s/rad: the
/// output then turns at τ/1e3, a speed error of 1e-5 of the slip for the thesis's B1.
pub const HOLDING_DAMPING_NMS_PER_RAD: f64 = 1e3;

/// One motor of a catalogue (`data/motors.toml`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Motor {
    /// Short name.
    pub name: String,
    /// What it is.
    pub description: String,
    /// KT, N·m/A.
    pub torque_constant_nm_per_a: f64,
    /// R, Ω.
    pub resistance_ohm: f64,
    /// Jm, kg·m².
    pub rotor_inertia_kgm2: f64,
    /// Where the numbers come from.
    pub source: String,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CatalogueFile {
    motor: Vec<Motor>,
}

/// Bad input or targets that cannot be met, in one line.
#[derive(Debug, thiserror::Error)]
pub enum DesignError {
    /// A catalogue or an option is malformed.
    #[error("{place}: {reason}")]
    Invalid {
        /// File and key, or the option.
        place: String,
        /// Why.
        reason: String,
    },
    /// No candidate meets the targets; says which.
    #[error("{0}")]
    Infeasible(String),
    /// A verification run failed.
    #[error("design {rank}: {reason}")]
    Run {
        /// The design's rank.
        rank: usize,
        /// Why.
        reason: String,
    },
}

fn invalid(place: impl Into<String>, reason: impl Into<String>) -> DesignError {
    DesignError::Invalid {
        place: place.into(),
        reason: reason.into(),
    }
}

/// Parses a motor catalogue (TOML: `[[motor]]` tables of [`Motor`]); `file` names it in
/// errors, which give the line and column of a syntax error or the key at fault.
pub fn parse_catalogue(file: &str, text: &str) -> Result<Vec<Motor>, DesignError> {
    let table = scenario::parse_table(Path::new(file), text)
        .map_err(|e| invalid(format!("{}: {}", e.file, e.key), e.reason))?;
    let cat: CatalogueFile =
        serde_path_to_error::deserialize(toml::Value::Table(table)).map_err(|e| {
            let key = e.path().to_string();
            invalid(
                format!("{file}: {key}"),
                e.inner().to_string().replace('\n', " "),
            )
        })?;
    for (i, m) in cat.motor.iter().enumerate() {
        for (key, v) in [
            ("torque_constant_nm_per_a", m.torque_constant_nm_per_a),
            ("resistance_ohm", m.resistance_ohm),
            ("rotor_inertia_kgm2", m.rotor_inertia_kgm2),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(invalid(
                    format!("{file}: motor[{i}] ({}).{key}", m.name),
                    format!("{v} must be a positive number"),
                ));
            }
        }
    }
    if cat.motor.is_empty() {
        return Err(invalid(file, "no [[motor]] entries"));
    }
    Ok(cat.motor)
}

/// What the design must achieve.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Targets {
    /// Least stall torque at the output (held still), N·m.
    pub peak_torque_nm: f64,
    /// Output speed wanted, rad/s: the no-load speed, or with `rated` the rated speed.
    pub speed_rad_s: f64,
    /// Whether `speed_rad_s` is the rated speed, the steady output speed against
    /// `load_damping_nms_per_rad` (eq. 15), rather than the no-load speed (eq. 15, B2 = 0).
    pub rated: bool,
    /// Allowed relative deviation of the speed from `speed_rad_s`.
    pub speed_tolerance: f64,
    /// Largest backdrive impedance |Z| at `impedance_hz`, motor shorted, N·m·s/rad.
    pub impedance_nms_per_rad: f64,
    /// The frequency of the impedance target, Hz.
    pub impedance_hz: f64,
    /// Supply voltage, V.
    pub supply_v: f64,
    /// The load's damping for the efficiency (eq. 17) and the rated speed, N·m·s/rad.
    pub load_damping_nms_per_rad: f64,
}

impl Targets {
    /// Whether an output speed (no-load or rated, as the targets say) is within tolerance.
    pub fn speed_ok(&self, omega_rad_s: f64) -> bool {
        (omega_rad_s - self.speed_rad_s).abs() <= self.speed_tolerance * self.speed_rad_s
    }

    /// Which speed the target is, for messages.
    pub fn speed_name(&self) -> String {
        if self.rated {
            format!(
                "the rated speed (against {} N·m·s/rad)",
                self.load_damping_nms_per_rad
            )
        } else {
            "the no-load speed".into()
        }
    }

    /// Checks every target is a positive finite number (the tolerance below 1).
    pub fn validate(&self) -> Result<(), DesignError> {
        for (opt, v) in [
            ("--torque-nm", self.peak_torque_nm),
            ("--speed-rad-s", self.speed_rad_s),
            ("--impedance-nms-per-rad", self.impedance_nms_per_rad),
            ("--at-hz", self.impedance_hz),
            ("--supply-v", self.supply_v),
            ("--load-damping-nms-per-rad", self.load_damping_nms_per_rad),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(invalid(opt, format!("{v} must be a positive number")));
            }
        }
        if !(self.speed_tolerance > 0.0 && self.speed_tolerance < 1.0) {
            return Err(invalid(
                "--speed-tolerance",
                format!("{} must be in (0, 1)", self.speed_tolerance),
            ));
        }
        Ok(())
    }
}

/// One candidate and its closed-form figures.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Design {
    /// The catalogue motor's name.
    pub motor: String,
    /// KT, N·m/A.
    pub torque_constant_nm_per_a: f64,
    /// R, Ω.
    pub resistance_ohm: f64,
    /// Jm, kg·m².
    pub rotor_inertia_kgm2: f64,
    /// g.
    pub gear_ratio: f64,
    /// Jg at the gearbox output, kg·m².
    pub gearbox_inertia_kgm2: f64,
    /// B1, N·m·s/rad.
    pub b1_nms_per_rad: f64,
    /// Stall torque at the output (held), N·m.
    pub stall_torque_nm: f64,
    /// No-load output speed, rad/s.
    pub no_load_speed_rad_s: f64,
    /// Rated output speed: steady, against the target load damping (eq. 15), rad/s.
    pub rated_speed_rad_s: f64,
    /// The power the geared motor delivers at the rated point, τ·ω1 = BL·ωL²/η, W: the
    /// thesis's "motor power by back-calculation from the efficiency" (eq. 17).
    pub rated_drive_power_w: f64,
    /// |Z(j2πf)| at the target frequency, motor shorted, N·m·s/rad.
    pub impedance_nms_per_rad: f64,
    /// Eq. 17 at the target load damping.
    pub efficiency: f64,
    /// Jd = Jg + g²·Jm, kg·m².
    pub reflected_inertia_kgm2: f64,
}

impl Design {
    fn new(m: &Motor, g: f64, b1: f64, t: &Targets) -> Design {
        let mut d = Design {
            motor: m.name.clone(),
            torque_constant_nm_per_a: m.torque_constant_nm_per_a,
            resistance_ohm: m.resistance_ohm,
            rotor_inertia_kgm2: m.rotor_inertia_kgm2,
            gear_ratio: g,
            gearbox_inertia_kgm2: GEARBOX_INERTIA_AT_MOTOR_KGM2 * g * g,
            b1_nms_per_rad: b1,
            stall_torque_nm: 0.0,
            no_load_speed_rad_s: 0.0,
            rated_speed_rad_s: 0.0,
            rated_drive_power_w: 0.0,
            impedance_nms_per_rad: 0.0,
            efficiency: analytic::efficiency(b1, t.load_damping_nms_per_rad),
            reflected_inertia_kgm2: 0.0,
        };
        let p = d.sva();
        let (kv, beff) = (
            p.drive.torque_per_volt_nm_per_v(),
            p.drive.beff_nms_per_rad(),
        );
        d.stall_torque_nm = b1 * kv * t.supply_v / (beff + b1);
        d.no_load_speed_rad_s = kv * t.supply_v / beff;
        let bl = t.load_damping_nms_per_rad;
        d.rated_speed_rad_s = b1 * kv * t.supply_v / (b1 * bl + (b1 + bl) * beff);
        d.rated_drive_power_w = bl * d.rated_speed_rad_s.powi(2) / d.efficiency;
        d.impedance_nms_per_rad = d.impedance_at(t.impedance_hz);
        d.reflected_inertia_kgm2 = p.drive.jd_kgm2();
        d
    }

    /// The actuator parameters (lossless, no friction, no limits).
    pub fn sva(&self) -> SvaParams {
        SvaParams {
            drive: MotorGearbox {
                gear_ratio: self.gear_ratio,
                torque_constant_nm_per_a: self.torque_constant_nm_per_a,
                resistance_ohm: self.resistance_ohm,
                inductance_h: 0.0,
                rotor_inertia_kgm2: self.rotor_inertia_kgm2,
                gearbox_inertia_kgm2: self.gearbox_inertia_kgm2,
                supply_voltage_v: None,
                current_limit_a: None,
                gearbox_efficiency: 1.0,
            },
            b1_nms_per_rad: self.b1_nms_per_rad,
            friction: crate::actuator::motor::DriveFriction::NONE,
        }
    }

    /// |Z(j2πf)| by eq. 21, N·m·s/rad.
    pub fn impedance_at(&self, f_hz: f64) -> f64 {
        analytic::impedance_shorted(&self.sva(), Complex::new(0.0, TAU * f_hz)).norm()
    }

    fn meets(&self, t: &Targets) -> bool {
        self.meets_speed(t)
            && self.stall_torque_nm >= t.peak_torque_nm
            && self.impedance_nms_per_rad <= t.impedance_nms_per_rad
    }

    fn meets_speed(&self, t: &Targets) -> bool {
        t.speed_ok(self.speed(t))
    }

    /// The speed the targets name: rated or no-load, rad/s.
    pub fn speed(&self, t: &Targets) -> f64 {
        if t.rated {
            self.rated_speed_rad_s
        } else {
            self.no_load_speed_rad_s
        }
    }

    /// Whether `self` is at least as good as `o` in every objective and better in one.
    fn dominates(&self, o: &Design) -> bool {
        let ge = [
            self.impedance_nms_per_rad <= o.impedance_nms_per_rad,
            self.stall_torque_nm >= o.stall_torque_nm,
            self.efficiency >= o.efficiency,
            self.reflected_inertia_kgm2 <= o.reflected_inertia_kgm2,
        ];
        let gt = [
            self.impedance_nms_per_rad < o.impedance_nms_per_rad,
            self.stall_torque_nm > o.stall_torque_nm,
            self.efficiency > o.efficiency,
            self.reflected_inertia_kgm2 < o.reflected_inertia_kgm2,
        ];
        ge.iter().all(|&b| b) && gt.iter().any(|&b| b)
    }
}

/// The figures of a design measured by running its scenario.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Verified {
    /// Steady ω2 with no load damping, rad/s.
    pub no_load_speed_rad_s: f64,
    /// Steady ω2 against the target load damping (the scenario as written), rad/s.
    pub rated_speed_rad_s: f64,
    /// τ·ω1 there, W.
    pub rated_drive_power_w: f64,
    /// Steady damper torque with the output held, N·m.
    pub stall_torque_nm: f64,
    /// |Z| measured by back-driving with a sine at the target frequency, motor shorted.
    pub impedance_nms_per_rad: f64,
}

impl Verified {
    /// Whether the runs meet the targets.
    pub fn meets(&self, t: &Targets) -> bool {
        let w = if t.rated {
            self.rated_speed_rad_s
        } else {
            self.no_load_speed_rad_s
        };
        t.speed_ok(w)
            && self.stall_torque_nm >= t.peak_torque_nm
            && self.impedance_nms_per_rad <= t.impedance_nms_per_rad
    }
}

/// A listed design: its rank, figures, scenario and what its runs gave.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Listed {
    /// 1 = best.
    pub rank: usize,
    /// The design.
    pub design: Design,
    /// Its scenario (TOML).
    pub scenario_toml: String,
    /// Its runs.
    pub verified: Verified,
}

/// The result of a search.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DesignResult {
    /// The targets.
    pub targets: Targets,
    /// Candidates evaluated (motor × g × B1 within the speed band).
    pub candidates: usize,
    /// Candidates that meet every target (closed form).
    pub feasible: usize,
    /// The Pareto front of the feasible ones (impedance, torque, efficiency, reflected
    /// inertia), best first: lowest impedance, then lowest reflected inertia.
    pub front: Vec<Design>,
    /// The best design of each motor on the front, in front order, checked by running
    /// their scenarios (those whose runs missed a target are left out and counted).
    pub listed: Vec<Listed>,
    /// Front designs whose runs missed a target.
    pub rejected_by_runs: usize,
}

fn geometric(lo: f64, hi: f64, ratio: f64) -> Vec<f64> {
    let n = ((hi / lo).ln() / ratio.ln()).floor() as usize;
    (0..=n).map(|k| lo * ratio.powi(k as i32)).collect()
}

/// Grid spacing of g and B1 (1 %).
const GRID_RATIO: f64 = 1.01;
/// g range.
const G_RANGE: (f64, f64) = (2.0, 2000.0);
/// B1 range, N·m·s/rad.
const B1_RANGE: (f64, f64) = (1e-4, 1.0);

/// Searches the grid for designs that meet `t` with `motors`; the closed-form screen only
/// (see [`design`] for the whole procedure, each design checked by running it).
pub fn search(t: &Targets, motors: &[Motor]) -> Result<(usize, Vec<Design>), DesignError> {
    t.validate()?;
    let gs = geometric(G_RANGE.0, G_RANGE.1, GRID_RATIO);
    let b1s = geometric(B1_RANGE.0, B1_RANGE.1, GRID_RATIO);
    let mut candidates = 0;
    let mut feasible = Vec::new();
    // For the explanation when nothing is feasible: the range of the speeds the target
    // names over every design evaluated, and the best of those within the speed band.
    let mut speeds = (f64::INFINITY, 0.0f64);
    let mut best_torque: Option<Design> = None;
    let mut best_torque_within_z: Option<Design> = None;
    let mut lowest_z: Option<Design> = None;
    let band = t.speed_tolerance * t.speed_rad_s;
    for m in motors {
        for &g in &gs {
            // The no-load speed V/(g·KT) does not depend on B1 and bounds the rated speed:
            // skip the gear ratios it rules out before the B1 loop.
            let w0 = t.supply_v / (g * m.torque_constant_nm_per_a);
            // The named speed rises with B1 (eq. 15) or does not depend on it: its range
            // at this g is that at the ends of the B1 grid.
            for b1 in [b1s[0], b1s[b1s.len() - 1]] {
                let w = Design::new(m, g, b1, t).speed(t);
                speeds = (speeds.0.min(w), speeds.1.max(w));
            }
            if w0 < t.speed_rad_s - band || (!t.rated && w0 > t.speed_rad_s + band) {
                continue;
            }
            for &b1 in &b1s {
                let d = Design::new(m, g, b1, t);
                if !d.meets_speed(t) {
                    continue;
                }
                candidates += 1;
                let better = |cur: &Option<Design>, f: &dyn Fn(&Design) -> f64| {
                    cur.as_ref().is_none_or(|c| f(&d) > f(c))
                };
                if better(&best_torque, &|x| x.stall_torque_nm) {
                    best_torque = Some(d.clone());
                }
                if d.impedance_nms_per_rad <= t.impedance_nms_per_rad
                    && better(&best_torque_within_z, &|x| x.stall_torque_nm)
                {
                    best_torque_within_z = Some(d.clone());
                }
                if better(&lowest_z, &|x| -x.impedance_nms_per_rad) {
                    lowest_z = Some(d.clone());
                }
                if d.meets(t) {
                    feasible.push(d);
                }
            }
        }
    }
    if feasible.is_empty() {
        return Err(DesignError::Infeasible(explain(
            t,
            speeds,
            best_torque,
            best_torque_within_z,
            lowest_z,
        )));
    }
    Ok((candidates, feasible))
}

/// Which target cannot be met, in one line. `speeds` is the range of the named speed
/// (no-load or rated) over the whole grid; the designs are the best within the speed band.
fn explain(
    t: &Targets,
    speeds: (f64, f64),
    best_torque: Option<Design>,
    best_torque_within_z: Option<Design>,
    lowest_z: Option<Design>,
) -> String {
    let pct = 100.0 * t.speed_tolerance;
    let speed = t.speed_name();
    let name = |d: &Design| {
        format!(
            "motor {}, g = {:.2}, B1 = {:.3e} N·m·s/rad",
            d.motor, d.gear_ratio, d.b1_nms_per_rad
        )
    };
    let Some(b) = best_torque else {
        return format!(
            "--speed-rad-s: {} rad/s (±{pct} %) as {speed} cannot be met at {} V: the catalogue's motors with g in [{}, {}] and B1 in [{:e}, {}] N·m·s/rad give {:.4} to {:.4} rad/s",
            t.speed_rad_s, t.supply_v, G_RANGE.0, G_RANGE.1, B1_RANGE.0, B1_RANGE.1, speeds.0, speeds.1
        );
    };
    if b.stall_torque_nm < t.peak_torque_nm {
        let stall = b.sva().drive.torque_per_volt_nm_per_v() * t.supply_v;
        return format!(
            "--torque-nm: {} N·m cannot be met at {} V with {speed} within ±{pct} % of {} rad/s: the most any candidate gives is {:.4e} N·m ({}; its motor's own stall torque at the output, g·KT·V/R, is {:.4e} N·m)",
            t.peak_torque_nm, t.supply_v, t.speed_rad_s, b.stall_torque_nm, name(&b), stall
        );
    }
    match (best_torque_within_z, lowest_z) {
        (None, Some(z)) => format!(
            "--impedance-nms-per-rad: {} N·m·s/rad at {} Hz cannot be met with {speed} within ±{pct} % of {} rad/s: the lowest any candidate gives is {:.4e} ({})",
            t.impedance_nms_per_rad, t.impedance_hz, t.speed_rad_s, z.impedance_nms_per_rad, name(&z)
        ),
        (Some(b), _) => format!(
            "--torque-nm {} N·m and --impedance-nms-per-rad {} N·m·s/rad at {} Hz cannot be met together: with |Z| within it, the most torque any candidate gives is {:.4e} N·m ({})",
            t.peak_torque_nm, t.impedance_nms_per_rad, t.impedance_hz, b.stall_torque_nm, name(&b)
        ),
        // Unreachable: a design in the band sets lowest_z too.
        (None, None) => "no candidate to evaluate".into(),
    }
}

/// The Pareto front of `feasible`, best first (lowest impedance, then lowest reflected
/// inertia, then highest torque).
pub fn pareto_front(mut feasible: Vec<Design>) -> Vec<Design> {
    feasible.sort_by(|a, b| {
        a.impedance_nms_per_rad
            .total_cmp(&b.impedance_nms_per_rad)
            .then(
                a.reflected_inertia_kgm2
                    .total_cmp(&b.reflected_inertia_kgm2),
            )
            .then(b.stall_torque_nm.total_cmp(&a.stall_torque_nm))
    });
    let mut front: Vec<Design> = Vec::new();
    for d in feasible {
        // Sorted by impedance, so only an earlier design can dominate a later one, except
        // among equal impedances, which the sort's later keys order.
        if !front.iter().any(|f| f.dominates(&d)) {
            front.push(d);
        }
    }
    front
}

/// The joint of the bench robot the scenarios drive.
pub const BENCH_JOINT: &str = "output_shaft";

/// `design` as a ready-to-run bench scenario (TOML): the `[joints.output_shaft.actuator]`
/// table is the design proper, the rest puts it on the bench rig `robot` with the target
/// load damping and the supply voltage as a constant command.
pub fn scenario_toml(d: &Design, t: &Targets, rank: usize, robot: &Path) -> String {
    let mut s = String::new();
    s += &format!(
        "# svasim design, rank {rank}: motor {}, g = {:.4}, B1 = {:.4e} N·m·s/rad.\n",
        d.motor, d.gear_ratio, d.b1_nms_per_rad
    );
    s += &format!(
        "# Claimed at {} V (eqs. 15-17, 21): stall torque {:.5e} N·m (output held), no-load speed {:.5} rad/s,\n",
        t.supply_v, d.stall_torque_nm, d.no_load_speed_rad_s
    );
    s += &format!(
        "# rated speed {:.5} rad/s against the load damping below (this scenario as written), drive power there {:.5e} W,\n",
        d.rated_speed_rad_s, d.rated_drive_power_w
    );
    s += &format!(
        "# |Z(j2π·{} Hz)| = {:.5e} N·m·s/rad (motor shorted), efficiency {:.4} at B_load = {:e} N·m·s/rad (eq. 17),\n",
        t.impedance_hz, d.impedance_nms_per_rad, d.efficiency, t.load_damping_nms_per_rad
    );
    s += &format!(
        "# reflected inertia {:.4e} kg·m². The [joints.{BENCH_JOINT}.actuator] table is the design: paste it into any scenario.\n",
        d.reflected_inertia_kgm2
    );
    s += &format!("name = \"design_{rank}\"\n");
    s += &format!(
        "description = \"svasim design rank {rank}: {} g={:.4} B1={:.4e}\"\n",
        d.motor, d.gear_ratio, d.b1_nms_per_rad
    );
    s += &format!(
        "robot = {}\n",
        toml::Value::String(robot.display().to_string())
    );
    s += "duration_s = 2.0\n\n[integration]\ndt_s = 0.001\n\n";
    s += &format!(
        "[joints.{BENCH_JOINT}]\ndamping_nms_per_rad = {:?}\n\n",
        t.load_damping_nms_per_rad
    );
    s += &format!(
        "[joints.{BENCH_JOINT}.actuator]\ntype = \"sva\"\nsva = {{ b1_nms_per_rad = {:?} }}\n\n",
        d.b1_nms_per_rad
    );
    s += &format!(
        "[joints.{BENCH_JOINT}.actuator.drive]\ngear_ratio = {:?}\ntorque_constant_nm_per_a = {:?}\nresistance_ohm = {:?}\nrotor_inertia_kgm2 = {:?}\ngearbox_inertia_kgm2 = {:?}\nsupply_voltage_v = {:?}\n\n",
        d.gear_ratio,
        d.torque_constant_nm_per_a,
        d.resistance_ohm,
        d.rotor_inertia_kgm2,
        d.gearbox_inertia_kgm2,
        t.supply_v
    );
    s += &format!(
        "[joints.{BENCH_JOINT}.command]\nvin_v = {{ type = \"constant\", value = {:?} }}\n",
        t.supply_v
    );
    s
}

/// Runs a design's scenario (`toml_text`, resolved as if at `path`) four ways through the
/// scenario loader and runner: as written (rated speed), no load damping (no-load speed),
/// the output held by a stiff damper (stall torque), and back-driven by a sine of 1 rad/s at `f_hz` with the motor
/// shorted (|Z|).
pub fn run_scenario(path: &Path, toml_text: &str, f_hz: f64) -> Result<Verified, String> {
    let table: toml::Table = toml::from_str(toml_text).map_err(|e| e.to_string())?;
    let with_damping = |b: f64| -> Result<scenario::Scenario, String> {
        let mut t = table.clone();
        let joint = t
            .get_mut("joints")
            .and_then(|j| j.get_mut(BENCH_JOINT))
            .and_then(|j| j.as_table_mut())
            .ok_or("no joint table")?;
        joint.insert("damping_nms_per_rad".into(), toml::Value::Float(b));
        scenario::resolve_table(path, t).map_err(|e| e.to_string())
    };
    // (ω2, τ, ω1) at the end of the run.
    let last = |scn: &scenario::Scenario| -> Result<(f64, f64, f64), String> {
        let log = runner::run(scn, Logging::FinalOnly).map_err(|e| e.to_string())?;
        let s = log
            .samples
            .last()
            .and_then(|s| s.first())
            .ok_or("no sample")?;
        Ok((s.omega2_rad_s, s.tau_nm, s.omega1_rad_s))
    };
    let (w0, _, _) = last(&with_damping(0.0)?)?;
    let (_, tau, _) = last(&with_damping(HOLDING_DAMPING_NMS_PER_RAD)?)?;
    let scn = scenario::resolve_table(path, table).map_err(|e| e.to_string())?;
    let (rated, rated_tau, rated_w1) = last(&scn)?;
    let setup = ImpedanceSetup {
        joint: 0,
        actuators: vec![ActuatorKind::Sva],
        amplitude_rad_s: 1.0,
        shorted: true,
    };
    let z = impedance::measure_frequency(&scn, &setup, ActuatorKind::Sva, f_hz)
        .map_err(|e| e.to_string())?;
    Ok(Verified {
        no_load_speed_rad_s: w0,
        rated_speed_rad_s: rated,
        rated_drive_power_w: rated_tau * rated_w1,
        stall_torque_nm: tau,
        impedance_nms_per_rad: z.norm(),
    })
}

/// The whole procedure: search, front, and the best design of each motor (up to `top`),
/// each written for `robot` and checked by running it.
pub fn design(
    t: &Targets,
    motors: &[Motor],
    top: usize,
    robot: &Path,
) -> Result<DesignResult, DesignError> {
    let (candidates, feasible) = search(t, motors)?;
    let n_feasible = feasible.len();
    let front = pareto_front(feasible);
    let mut listed = Vec::new();
    let mut rejected = 0;
    let mut seen: Vec<&str> = Vec::new();
    for d in &front {
        if listed.len() >= top {
            break;
        }
        if seen.contains(&d.motor.as_str()) {
            continue;
        }
        let rank = listed.len() + 1;
        let text = scenario_toml(d, t, rank, robot);
        let path = robot
            .parent()
            .unwrap_or(Path::new("."))
            .join(format!("design_{rank}.toml"));
        let verified = run_scenario(&path, &text, t.impedance_hz)
            .map_err(|reason| DesignError::Run { rank, reason })?;
        if !verified.meets(t) {
            rejected += 1;
            continue;
        }
        seen.push(&d.motor);
        listed.push(Listed {
            rank,
            design: d.clone(),
            scenario_toml: text,
            verified,
        });
    }
    Ok(DesignResult {
        targets: t.clone(),
        candidates,
        feasible: n_feasible,
        front,
        listed,
        rejected_by_runs: rejected,
    })
}

impl DesignResult {
    /// The report a user reads.
    pub fn table(&self) -> String {
        use std::fmt::Write;
        let t = &self.targets;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "Targets at {} V: stall torque ≥ {} N·m, {} {} rad/s ± {} %, |Z(j2π·{} Hz)| ≤ {} N·m·s/rad (motor shorted); efficiency at B_load = {} N·m·s/rad",
            t.supply_v,
            t.peak_torque_nm,
            t.speed_name(),
            t.speed_rad_s,
            100.0 * t.speed_tolerance,
            t.impedance_hz,
            t.impedance_nms_per_rad,
            t.load_damping_nms_per_rad
        );
        let _ = writeln!(
            s,
            "{} candidates in the speed band, {} feasible, {} on the Pareto front (impedance, torque, efficiency, reflected inertia)",
            self.candidates,
            self.feasible,
            self.front.len()
        );
        let head = format!(
            "{:<4} {:<20} {:>8} {:>11} {:>11} {:>10} {:>10} {:>11} {:>6} {:>10}",
            "rank",
            "motor",
            "g",
            "B1",
            "stall N·m",
            "ω0 rad/s",
            "ωL rad/s",
            "|Z| N·m·s",
            "η",
            "Jd kg·m²"
        );
        let row = |r: &str, d: &Design| {
            format!(
                "{:<4} {:<20} {:>8.3} {:>11.4e} {:>11.4e} {:>10.4} {:>10.4} {:>11.4e} {:>6.3} {:>10.3e}",
                r,
                d.motor,
                d.gear_ratio,
                d.b1_nms_per_rad,
                d.stall_torque_nm,
                d.no_load_speed_rad_s,
                d.rated_speed_rad_s,
                d.impedance_nms_per_rad,
                d.efficiency,
                d.reflected_inertia_kgm2
            )
        };
        let _ = writeln!(
            s,
            "\nPareto front (first 15, best first; ω0 no-load, ωL rated against B_load)\n{head}"
        );
        for (i, d) in self.front.iter().take(15).enumerate() {
            let _ = writeln!(s, "{}", row(&format!("{}", i + 1), d));
        }
        if self.front.len() > 15 {
            let _ = writeln!(s, "… {} more in the JSON", self.front.len() - 15);
        }
        let _ = writeln!(
            s,
            "\nBest design per motor, each run as a scenario (as written, no-load, output held, back-driven at {} Hz)\n{head}",
            t.impedance_hz
        );
        for l in &self.listed {
            let _ = writeln!(s, "{}", row(&format!("{}", l.rank), &l.design));
            let v = &l.verified;
            let _ = writeln!(
                s,
                "     run: stall {:.4e} N·m, ω0 {:.4} rad/s, ωL {:.4} rad/s, |Z| {:.4e} N·m·s/rad: meets the targets; drive power at ωL {:.4e} W (claimed {:.4e})",
                v.stall_torque_nm,
                v.no_load_speed_rad_s,
                v.rated_speed_rad_s,
                v.impedance_nms_per_rad,
                v.rated_drive_power_w,
                l.design.rated_drive_power_w
            );
        }
        if self.rejected_by_runs > 0 {
            let _ = writeln!(
                s,
                "{} front designs left out: their runs missed a target",
                self.rejected_by_runs
            );
        }
        s
    }

    /// |Z(j2πf)| of each listed design by eq. 21, with the target.
    pub fn figure(&self) -> Figure {
        let t = &self.targets;
        let fs: Vec<f64> = (0..=120)
            .map(|k| t.impedance_hz * 10f64.powf(-2.0 + 4.0 * k as f64 / 120.0))
            .collect();
        let mut series: Vec<Curve> = self
            .listed
            .iter()
            .map(|l| Curve {
                name: format!(
                    "{}: {} g={:.1} B1={:.2e}",
                    l.rank, l.design.motor, l.design.gear_ratio, l.design.b1_nms_per_rad
                ),
                points: fs.iter().map(|&f| (f, l.design.impedance_at(f))).collect(),
                style: Style::Line,
                color: l.rank - 1,
            })
            .collect();
        series.push(Curve {
            name: format!(
                "target ≤ {} at {} Hz",
                t.impedance_nms_per_rad, t.impedance_hz
            ),
            points: vec![(t.impedance_hz, t.impedance_nms_per_rad)],
            style: Style::Markers,
            color: 5,
        });
        series.extend(self.listed.iter().map(|l| Curve {
            name: format!("{}: measured by a run", l.rank),
            points: vec![(t.impedance_hz, l.verified.impedance_nms_per_rad)],
            style: Style::Markers,
            color: l.rank - 1,
        }));
        Figure {
            width_px: 900,
            panel_height_px: 520,
            panels: vec![Panel {
                title: "Backdrive impedance of the listed designs, motor shorted (eq. 21)".into(),
                x_label: "frequency [Hz]".into(),
                y_label: "|Z| [N·m·s/rad]".into(),
                log_x: true,
                // Linear: the designs differ by a few per cent, which a log axis flattens.
                log_y: false,
                series,
            }],
        }
    }
}
