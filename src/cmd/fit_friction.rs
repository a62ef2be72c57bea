//! `svasim fit-friction`: friction and damper-law parameters fitted to measured steady
//! states of the bench rig (by default the thesis's Table 4), by simulating each one.

use super::common::prepare_out_dir;
use crate::analysis::friction_fit::{self, FitSetup, FrictionParams};
use crate::format::record;
use crate::util::files::{read_text_bounded, MAX_SCENARIO_BYTES};
use anyhow::{bail, Context, Result};
use std::path::PathBuf;
use std::process::ExitCode;

/// The thesis's Table 4 with Table 3's dampers, as shipped in `data/thesis_table4.csv`.
pub const THESIS_TABLE4_CSV: &str = include_str!("../../data/thesis_table4.csv");

/// The command line of `svasim fit-friction`.
#[derive(Debug, Clone, clap::Args)]
#[command(allow_negative_numbers = true)]
pub struct Args {
    /// Measured steady states, CSV with columns b1_nms_per_rad, b2_nms_per_rad, vin_v and
    /// ratio (or omega1_rad_s and omega2_rad_s), optional label; `#` comment lines.
    /// Default: the thesis's Table 4 (data/thesis_table4.csv, built in).
    pub data: Option<PathBuf>,
    /// The parameters to fit, comma-separated (load_coulomb_nm, load_static_excess_nm,
    /// drive_coulomb_nm, drive_static_excess_nm, drive_viscous_nms_per_rad,
    /// damper_exponent).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "load_coulomb_nm,drive_coulomb_nm,damper_exponent"
    )]
    pub fit: Vec<String>,
    /// NAME=VALUE: a held parameter's value, or a fitted one's start (repeatable).
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
    /// Terminal resistance of the drive, Ω (the thesis's Table 1: 120).
    #[arg(long, default_value_t = crate::actuator::thesis::RESISTANCE_OHM)]
    pub resistance_ohm: f64,
    /// Skip the leave-one-out refits.
    #[arg(long)]
    pub no_loo: bool,
    /// Output folder.
    #[arg(long, default_value = "runs")]
    pub out: PathBuf,
}

/// The file the command reads, for messages.
pub fn input(args: &Args) -> &std::path::Path {
    args.data
        .as_deref()
        .unwrap_or(std::path::Path::new("data/thesis_table4.csv"))
}

/// Runs the command.
pub fn exec(args: &Args) -> Result<ExitCode> {
    let (source, text, stem) = match &args.data {
        Some(p) => (
            p.display().to_string(),
            read_text_bounded(p, MAX_SCENARIO_BYTES, "measurement CSV")
                .with_context(|| format!("{}: (file)", p.display()))?,
            p.file_stem()
                .map_or_else(|| "data".into(), |s| s.to_string_lossy().into_owned()),
        ),
        None => (
            "thesis Table 4 (data/thesis_table4.csv)".to_string(),
            THESIS_TABLE4_CSV.to_string(),
            "thesis_table4".to_string(),
        ),
    };
    let cells = friction_fit::parse_cells(&source, &text)?;
    let mut setup = FitSetup::default();
    if !(args.resistance_ohm.is_finite() && args.resistance_ohm > 0.0) {
        bail!(
            "--resistance-ohm: {} must be a positive number of Ω",
            args.resistance_ohm
        );
    }
    setup.bench.drive.resistance_ohm = args.resistance_ohm;
    setup.fitted.clear();
    for name in &args.fit {
        let i = friction_fit::param_index(name).map_err(|e| anyhow::anyhow!("--fit: {e}"))?;
        if setup.fitted.contains(&i) {
            bail!("--fit: {name} is given twice");
        }
        setup.fitted.push(i);
    }
    if setup.fitted.is_empty() {
        bail!("--fit: name at least one parameter");
    }
    if setup.fitted.len() >= cells.len() {
        bail!(
            "--fit: {} parameters cannot be fitted to {} measurements ({source}): fit fewer",
            setup.fitted.len(),
            cells.len()
        );
    }
    let mut start = FrictionParams::START;
    for s in &args.set {
        let Some((name, value)) = s.split_once('=') else {
            bail!("--set: '{s}' is not NAME=VALUE");
        };
        let v: f64 = value
            .trim()
            .parse()
            .map_err(|_| anyhow::anyhow!("--set: {name}: '{value}' is not a number"))?;
        start
            .set(name.trim(), v)
            .map_err(|e| anyhow::anyhow!("--set: {e}"))?;
    }
    // A held parameter's START value would silently add friction: hold what is not
    // fitted at the linear model's value unless --set says otherwise.
    let given: Vec<&str> = args
        .set
        .iter()
        .filter_map(|s| s.split_once('=').map(|(n, _)| n.trim()))
        .collect();
    let mut v = start.to_vec();
    let lin = FrictionParams::LINEAR.to_vec();
    for (i, (name, _)) in friction_fit::PARAM_NAMES.iter().enumerate() {
        if !setup.fitted.contains(&i) && !given.contains(name) {
            v[i] = lin[i];
        }
    }
    setup.start = FrictionParams::from_vec(v);
    setup.leave_one_out = !args.no_loo;
    let result = friction_fit::fit(&source, &cells, &setup);
    prepare_out_dir(&args.out)?;
    let json = args.out.join(format!("{stem}.fit-friction.json"));
    let png = args.out.join(format!("{stem}.fit-friction.png"));
    let svg = args.out.join(format!("{stem}.fit-friction.svg"));
    let fig = result.figure();
    fig.write_png(&png)?;
    fig.write_svg(&svg)?;
    record::write_json(&json, &result)?;
    print!("{}", result.table());
    println!(
        "wrote {}\nwrote {}\nwrote {}",
        json.display(),
        png.display(),
        svg.display()
    );
    Ok(ExitCode::SUCCESS)
}
