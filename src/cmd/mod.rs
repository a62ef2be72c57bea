//! The command line: one file per subcommand, each with its typed clap `Args` and its
//! `exec`. Everything that prints or writes files for a user is here or in
//! [`crate::report`]; orchestration of runs into files (reference runs, the streaming
//! writer around a run) lives here too, so the layers below stay free of I/O policy.

// The `Args` doc comments are the command line's help text, where `<name>` is a
// placeholder the user fills in, not HTML.
#![allow(rustdoc::invalid_html_tags)]

pub mod bench;
pub mod check;
pub mod common;
pub mod compare;
pub mod design;
pub mod drive;
pub mod fake_drive;
pub mod fit_friction;
pub mod identify;
pub mod impedance;
pub mod merge;
pub mod population;
pub mod progress;
pub mod run;
pub mod sweep;
pub mod workprec;

use anyhow::Result;
use clap::{Parser, Subcommand};
pub use common::{log_every, EXIT_DIVERGED};
use std::process::ExitCode;

/// svasim: simulate rehabilitation arms driven by series viscous actuators.
#[derive(Debug, Parser)]
#[command(name = "svasim", version, about)]
pub struct Cli {
    /// No progress bars on standard error (they are only drawn when it is a terminal).
    #[arg(long, global = true)]
    pub quiet: bool,
    /// Allow runs and sweeps past the default size bounds (steps to 1e11, substeps in a run
    /// to 1e12, sweep points to 1e6); the error without it states the cost.
    #[arg(long, global = true)]
    pub force: bool,
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run a scenario: writes DIR/<name>.rrd, DIR/<name>.csv and DIR/<name>.summary.json,
    /// and prints the steady state beside the thesis's closed form.
    Run(run::Args),
    /// Run the parameter grid declared in a scenario's [sweep]; writes
    /// DIR/<name>.sweep.csv and DIR/<name>.sweep.json.
    Sweep(sweep::Args),
    /// Run the sampled population declared in a scenario's [population] (Latin hypercube,
    /// crossed with its actuators and grid); prints pass rates with 95 % Wilson intervals
    /// and the worst cases, writes DIR/<name>.population.csv and .json.
    Population(population::Args),
    /// Join shard tables of `population --shard K/N` into the table (and summary) one run
    /// writes; refuses missing, repeated or foreign shards.
    Merge(merge::Args),
    /// Run a scenario once per actuator kind (every actuated joint swapped, all else
    /// equal); writes DIR/<name>.rrd (variants under <actuator>/…), DIR/<name>.<actuator>.csv
    /// and DIR/<name>.compare.json, and prints the metrics side by side.
    Compare(compare::Args),
    /// Measure the output impedance Z = τ/ω at a joint by back-driving it in simulation
    /// (sinusoids, or constant speeds with --mode speed); writes a CSV, a Bode plot (PNG
    /// and SVG) and prints the table beside the closed form.
    Impedance(impedance::Args),
    /// Validate URDF (.urdf) and scenario (.toml) files without running them.
    Check(check::Args),
    /// Run the scenario's controllers against a driver (sim, mock, replay:LOG.csv,
    /// udp://HOST:PORT) through the limits and watchdog; writes
    /// DIR/<name>.drive-<driver>.rrd, .csv and .summary.json.
    Drive(drive::Args),
    /// Act as a drive on UDP (the svasim drive protocol), simulating the scenario's arm:
    /// for testing `drive --driver udp://…` without hardware.
    FakeDrive(fake_drive::Args),
    /// Identify a damper from a rig log (thesis section 3.2, Tables 2 and 3) with linear,
    /// Coulomb + viscous and power-law fits; writes DIR/<log>.identify.json and .png.
    Identify(identify::Args),
    /// The thesis's section 5 design procedure: motor (from a catalogue), gear ratio and
    /// damper B1 for torque, speed and backdrive-impedance targets; prints the Pareto front
    /// and the best designs, each written as DIR/design_<rank>.toml and checked by running
    /// it; writes DIR/design.{json,png,svg}.
    Design(design::Args),
    /// Fit drive and output-shaft friction and the damper law to measured steady states of
    /// the bench (default: the thesis's Table 4) by simulating each one; prints measured vs
    /// eq. 17 vs fitted, writes DIR/<data>.fit-friction.{json,png,svg}.
    FitFriction(fit_friction::Args),
    /// Measure run time with recording off, at full rate, at 100 Hz, and with .rrd + .csv.
    Bench(bench::Args),
    /// Work–precision of the stepping methods on a free arm or one driven by open-loop SVAs
    /// (no patient): max joint-angle error against an independent reference (recursive
    /// Newton–Euler + RK4, the SVA rotors in its stages) vs wall time, per method, step and
    /// engine; writes DIR/<name>.workprec.{json,csv,png}.
    Workprec(workprec::Args),
}

/// Runs the parsed command line. A run stopped by SIGINT or SIGTERM fails naming its file
/// and [`crate::util::interrupt::Interrupted`], whatever layer it unwound through.
pub fn main(cli: Cli) -> Result<ExitCode> {
    let progress = progress::Progress::new(cli.quiet);
    crate::scenario::bounds::force(cli.force);
    let result = match &cli.command {
        Command::Run(a) => run::exec(a, progress),
        Command::Sweep(a) => sweep::exec(a, progress),
        Command::Population(a) => population::exec(a, progress),
        Command::Merge(a) => merge::exec(a),
        Command::Compare(a) => compare::exec(a, progress),
        Command::Impedance(a) => impedance::exec(a, progress),
        Command::Check(a) => Ok(check::exec(a)),
        Command::Drive(a) => drive::exec(a),
        Command::FakeDrive(a) => fake_drive::exec(a),
        Command::Identify(a) => identify::exec(a),
        Command::FitFriction(a) => fit_friction::exec(a),
        Command::Design(a) => design::exec(a),
        Command::Bench(a) => bench::exec(a, progress),
        Command::Workprec(a) => workprec::exec(a, progress),
    };
    match result {
        Err(_) if crate::util::interrupt::requested() => Err(anyhow::anyhow!(
            "{}: {}",
            cli.command.input().display(),
            crate::util::interrupt::Interrupted
        )),
        other => other,
    }
}

impl Command {
    /// The file the command reads first (its scenario, log or first file), for messages.
    pub fn input(&self) -> &std::path::Path {
        match self {
            Command::Run(a) => &a.scenario,
            Command::Sweep(a) => &a.scenario,
            Command::Population(a) => &a.scenario,
            Command::Merge(a) => &a.out,
            Command::Compare(a) => &a.scenario,
            Command::Impedance(a) => &a.scenario,
            Command::Check(a) => a.files.first().map_or(std::path::Path::new("check"), |p| p),
            Command::Drive(a) => &a.scenario,
            Command::FakeDrive(a) => &a.scenario,
            Command::Identify(a) => &a.log,
            Command::FitFriction(a) => fit_friction::input(a),
            Command::Design(a) => design::input(a),
            Command::Bench(a) => a
                .scenarios
                .first()
                .map_or(std::path::Path::new("bench"), |p| p),
            Command::Workprec(a) => &a.scenario,
        }
    }
}
