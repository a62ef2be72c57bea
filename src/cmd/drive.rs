//! `svasim drive`: the scenario's controllers against a driver through the safety layer.

use super::common::{self, prepare_out_dir};
use crate::control::JointControllers;
use crate::hw::session::{self, DriveOptions};
use crate::hw::{safety, DriverSpec};
use crate::report::schema::DriveSummary;
use crate::report::{self, RunFiles};
use crate::scenario;
use anyhow::{Context, Result};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

/// The command line of `svasim drive`.
#[derive(Debug, Clone, clap::Args)]
#[command(allow_negative_numbers = true)]
pub struct Args {
    /// The scenario file (TOML); its joints' [controller] tables say what runs.
    pub scenario: PathBuf,
    /// sim | mock | replay:LOG.csv | udp://HOST:PORT
    #[arg(long, default_value = "sim", value_parser = DriverSpec::parse)]
    pub driver: DriverSpec,
    /// Output folder.
    #[arg(long, default_value = "runs")]
    pub out: PathBuf,
    /// udp: the local address to bind (default 127.0.0.1 on any port).
    #[arg(long)]
    pub bind: Option<std::net::SocketAddr>,
    /// replay: the torque-gage calibration table (default LOG.calibration.csv if present).
    #[arg(long)]
    pub calibration: Option<PathBuf>,
}

impl Args {
    /// The driver as it would be written on the command line.
    fn driver_text(&self) -> String {
        match &self.driver {
            DriverSpec::Replay(p) => format!("replay:{}", p.display()),
            DriverSpec::Udp(a) => format!("udp://{a}"),
            other => other.tag().to_string(),
        }
    }
}

/// The options that only one driver uses are named when another is chosen, instead of
/// being ignored without a word.
fn warn_unused(args: &Args) {
    if args.calibration.is_some() && !matches!(args.driver, DriverSpec::Replay(_)) {
        eprintln!(
            "warning: --calibration: used by the replay driver only; ignored with --driver {}",
            args.driver_text()
        );
    }
    if args.bind.is_some() && !matches!(args.driver, DriverSpec::Udp(_)) {
        eprintln!(
            "warning: --bind: used by the udp driver only; ignored with --driver {}",
            args.driver_text()
        );
    }
}

/// Runs the command.
pub fn exec(args: &Args) -> Result<ExitCode> {
    let (path, out) = (args.scenario.as_path(), args.out.as_path());
    let spec = args.driver.clone();
    let scn = scenario::load(path)?;
    warn_unused(args);
    // The session keeps every period's samples until it writes them.
    let row =
        (std::mem::size_of::<crate::hw::session::DriveSample>() * scn.joints.len() + 64) as u64;
    scenario::bounds::check_in_memory(&scn.source, "drive", scn.n_steps() as u64, row)?;
    prepare_out_dir(out)?;
    let opts = DriveOptions {
        spec,
        bind: args.bind,
        calibration: args.calibration.clone(),
        interrupt: Some(safety::interrupt_flag()),
    };
    let name = format!("{}.drive-{}", scn.name, opts.spec.tag());
    let files = RunFiles::new(out, &name, scn.output.rrd, scn.output.csv);
    common::remove_previous(&[&files.summary])?;
    let mut drv = session::build_driver(&scn, &opts)?;
    let mut law = JointControllers::new(&session::controller_specs(&scn));
    let started = Instant::now();
    let log = session::run_with_faults(&mut drv, &mut law, scn.n_steps(), &scn.faults)
        .with_context(|| format!("{}: drive with {}", path.display(), args.driver_text()))?;
    let wall = started.elapsed().as_secs_f64();
    let summary = DriveSummary::new(&scn, &opts, &log, wall);
    report::write_drive(&files, "svasim", &log, &summary)
        .inspect_err(|_| common::remove_run_files(&files))?;
    print!("{}", summary.text());
    common::print_written(&files);
    Ok(ExitCode::SUCCESS)
}
