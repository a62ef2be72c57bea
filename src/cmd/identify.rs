//! `svasim identify`: a damper's characteristic from a rig log (thesis section 3.2).

use super::common::prepare_out_dir;
use crate::analysis::identify::{self, IdentifyOptions};
use crate::format::record;
use crate::format::riglog::{Calibration, RigLog};
use crate::report::schema::IdentifyReport;
use anyhow::Result;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// The command line of `svasim identify`.
#[derive(Debug, Clone, clap::Args)]
#[command(allow_negative_numbers = true)]
pub struct Args {
    /// The rig log (CSV: t_s, <joint>.vin_v, <joint>.theta1_rad, [<joint>.theta2_rad],
    /// <joint>.gage_v or <joint>.gage_nm).
    pub log: PathBuf,
    /// Gage calibration table, CSV gage_v,torque_nm (default LOG.calibration.csv if present).
    #[arg(long)]
    pub calibration: Option<PathBuf>,
    /// The joint to identify (default: the only one with a gage).
    #[arg(long)]
    pub joint: Option<String>,
    /// Median filter window on the gage signal, samples (the thesis: 20).
    #[arg(long, default_value_t = 20)]
    pub median_window: usize,
    /// Fraction of each voltage step discarded as transient.
    #[arg(long, default_value_t = 0.5)]
    pub settle_fraction: f64,
    /// Output folder.
    #[arg(long, default_value = "runs")]
    pub out: PathBuf,
}

/// Runs the command.
pub fn exec(args: &Args) -> Result<ExitCode> {
    let (log, calibration, out) = (
        args.log.as_path(),
        args.calibration.as_deref(),
        args.out.as_path(),
    );
    let opts = &IdentifyOptions {
        joint: args.joint.clone(),
        median_window: args.median_window,
        settle_fraction: args.settle_fraction,
    };
    let rig = RigLog::read(log)?;
    let cal_path = calibration
        .map(Path::to_path_buf)
        .or_else(|| RigLog::sidecar_calibration(log));
    let cal = cal_path.as_deref().map(Calibration::read).transpose()?;
    let id = identify::identify(&rig, cal.as_ref(), opts)?;
    prepare_out_dir(out)?;
    let stem = log
        .file_stem()
        .map_or_else(|| "log".into(), |s| s.to_string_lossy().into_owned());
    let png = out.join(format!("{stem}.identify.png"));
    let json = out.join(format!("{stem}.identify.json"));
    id.figure().write_png(&png)?;
    let report = IdentifyReport::new(&id, cal_path.map(|p| p.display().to_string()));
    record::write_json(&json, &report)?;
    print!("{}", id.table());
    println!("wrote {}\nwrote {}", png.display(), json.display());
    Ok(ExitCode::SUCCESS)
}
