//! `svasim fake-drive`: a simulated drive on UDP, for testing `drive --driver udp://…`
//! without hardware.

use super::common;
use crate::hw::fake_drive::{self, FakeDriveConfig, FakeFaults};
use crate::hw::safety;
use anyhow::{bail, Result};
use std::path::PathBuf;
use std::process::ExitCode;

/// The command line of `svasim fake-drive`.
#[derive(Debug, Clone, clap::Args)]
#[command(allow_negative_numbers = true)]
pub struct Args {
    /// The scenario whose arm and actuators it simulates (its dt_s is the period).
    pub scenario: PathBuf,
    /// The address to listen on.
    #[arg(long, default_value = "127.0.0.1:9700")]
    pub listen: std::net::SocketAddr,
    /// Encoder counts per revolution it reports (default: the scenario's
    /// drive.encoder_counts_per_rev, else 2^20).
    #[arg(long)]
    pub counts_per_rev: Option<u32>,
    /// Stop after this many seconds (default: run until Ctrl-C).
    #[arg(long)]
    pub duration_s: Option<f64>,
}

/// Runs the command until `--duration-s` or Ctrl-C.
pub fn exec(args: &Args) -> Result<ExitCode> {
    let (listen, counts_per_rev, duration_s) = (args.listen, args.counts_per_rev, args.duration_s);
    let scn = common::load_scenario(&args.scenario)?;
    if let Some(d) = duration_s {
        if !(d.is_finite() && d > 0.0) {
            bail!("--duration-s: must be a positive number of seconds, got {d}");
        }
    }
    let cpr = counts_per_rev
        .or(scn.drive.encoder_counts_per_rev)
        .unwrap_or(1 << 20);
    if cpr == 0 {
        bail!("--counts-per-rev: must be at least 1");
    }
    let max_periods = duration_s.map(|d| (d / scn.dt_s).round() as u64);
    let config = FakeDriveConfig {
        listen,
        counts_per_rev: cpr,
        watchdog_periods: 2 * scn.drive.watchdog_missed_periods.max(1),
        max_periods,
        faults: FakeFaults::default(),
        scenario: scn,
    };
    println!(
        "fake drive on {listen}: {} joint(s), period {} s, {cpr} counts/rev (Ctrl-C to stop)",
        config.scenario.joints.len(),
        config.scenario.dt_s
    );
    let report = fake_drive::run(config, &safety::interrupt_flag())?;
    println!(
        "fake drive: {} periods, {} states sent, {} commands received, {} datagrams ignored, mean period {:.6} s",
        report.periods,
        report.states_sent,
        report.commands_received,
        report.ignored,
        report.mean_period_s
    );
    Ok(ExitCode::SUCCESS)
}
