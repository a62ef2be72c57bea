//! `svasim design`: the thesis's section 5 design procedure as a search over a motor
//! catalogue, gear ratios and dampers; prints the Pareto front and the best few designs,
//! each written as a ready-to-run scenario and checked by running it.

use super::common::prepare_out_dir;
use crate::analysis::design::{self, Targets};
use crate::format::record;
use crate::util::files::{read_text_bounded, MAX_SCENARIO_BYTES};
use anyhow::{bail, Context, Result};
use std::path::PathBuf;
use std::process::ExitCode;

/// The shipped catalogue, `data/motors.toml`.
pub const MOTORS_TOML: &str = include_str!("../../data/motors.toml");

/// The command line of `svasim design`.
#[derive(Debug, Clone, clap::Args)]
#[command(allow_negative_numbers = true)]
pub struct Args {
    /// Least stall torque at the output (output held), N·m.
    #[arg(long)]
    pub torque_nm: f64,
    /// Output speed wanted, rad/s: no-load, or with --rated the rated speed.
    #[arg(long)]
    pub speed_rad_s: f64,
    /// --speed-rad-s is the rated speed: the steady output speed against
    /// --load-damping-nms-per-rad (eq. 15), not the no-load speed.
    #[arg(long)]
    pub rated: bool,
    /// Allowed relative deviation of the speed.
    #[arg(long, default_value_t = 0.05)]
    pub speed_tolerance: f64,
    /// Largest backdrive impedance |Z| (motor shorted), N·m·s/rad, at --at-hz.
    #[arg(long)]
    pub impedance_nms_per_rad: f64,
    /// Frequency of the impedance target, Hz.
    #[arg(long, default_value_t = 1.0)]
    pub at_hz: f64,
    /// Supply voltage, V.
    #[arg(long)]
    pub supply_v: f64,
    /// The load's damping for the efficiency (eq. 17) and the rated speed, N·m·s/rad
    /// (default: the thesis's B2H, Table 3).
    #[arg(long, default_value_t = 5.40e-3)]
    pub load_damping_nms_per_rad: f64,
    /// A motor catalogue (TOML, as data/motors.toml) instead of the shipped one.
    #[arg(long)]
    pub catalogue: Option<PathBuf>,
    /// The bench robot the scenarios put the designs on.
    #[arg(long, default_value = "robots/sva_bench.urdf")]
    pub robot: PathBuf,
    /// How many designs to list (the best of each motor).
    #[arg(long, default_value_t = 3)]
    pub top: usize,
    /// Output folder.
    #[arg(long, default_value = "runs")]
    pub out: PathBuf,
}

/// The file the command reads first, for messages.
pub fn input(args: &Args) -> &std::path::Path {
    args.catalogue
        .as_deref()
        .unwrap_or(std::path::Path::new("data/motors.toml"))
}

/// Runs the command.
pub fn exec(args: &Args) -> Result<ExitCode> {
    let (name, text) = match &args.catalogue {
        Some(p) => (
            p.display().to_string(),
            read_text_bounded(p, MAX_SCENARIO_BYTES, "motor catalogue")
                .with_context(|| format!("{}: (file)", p.display()))?,
        ),
        None => ("data/motors.toml".to_string(), MOTORS_TOML.to_string()),
    };
    let motors = design::parse_catalogue(&name, &text)?;
    if args.top == 0 {
        bail!("--top: list at least one design");
    }
    let robot = std::fs::canonicalize(&args.robot)
        .with_context(|| format!("--robot: {}", args.robot.display()))?;
    let targets = Targets {
        peak_torque_nm: args.torque_nm,
        speed_rad_s: args.speed_rad_s,
        rated: args.rated,
        speed_tolerance: args.speed_tolerance,
        impedance_nms_per_rad: args.impedance_nms_per_rad,
        impedance_hz: args.at_hz,
        supply_v: args.supply_v,
        load_damping_nms_per_rad: args.load_damping_nms_per_rad,
    };
    let result = design::design(&targets, &motors, args.top, &robot)?;
    prepare_out_dir(&args.out)?;
    let mut written = Vec::new();
    for l in &result.listed {
        let p = args.out.join(format!("design_{}.toml", l.rank));
        record::write_text(&p, &l.scenario_toml)?;
        written.push(p);
    }
    let json = args.out.join("design.json");
    let png = args.out.join("design.png");
    let svg = args.out.join("design.svg");
    let fig = result.figure();
    fig.write_png(&png)?;
    fig.write_svg(&svg)?;
    record::write_json(&json, &result)?;
    print!("{}", result.table());
    for p in written.iter().chain([&json, &png, &svg]) {
        println!("wrote {}", p.display());
    }
    Ok(ExitCode::SUCCESS)
}
