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

/// Runs the command.
pub fn exec(args: &Args) -> Result<ExitCode> {
    let (path, out) = (args.scenario.as_path(), args.out.as_path());
    let spec = args.driver.clone();
    let scn = scenario::load(path)?;
    prepare_out_dir(out)?;
    let opts = DriveOptions {
        spec,
        bind: args.bind,
        calibration: args.calibration.clone(),
        interrupt: Some(safety::interrupt_flag()),
    };
    let mut drv = session::build_driver(&scn, &opts)?;
    let mut law = JointControllers::new(&session::controller_specs(&scn));
    let started = Instant::now();
    let log = session::run_with_faults(&mut drv, &mut law, scn.n_steps(), &scn.faults)
        .with_context(|| format!("{}: drive with {}", path.display(), args.driver_text()))?;
    let wall = started.elapsed().as_secs_f64();
    let summary = DriveSummary::new(&scn, &opts, &log, wall);
    let name = format!("{}.drive-{}", scn.name, opts.spec.tag());
    let files = RunFiles::new(out, &name, scn.output.rrd, scn.output.csv);
    report::write_drive(&files, "svasim", &log, &summary)?;
    print!("{}", summary.text());
    common::print_written(&files);
    Ok(ExitCode::SUCCESS)
}
