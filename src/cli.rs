//! The command line: clap commands resolved into runs. Everything that prints or writes
//! files for a user is here or in [`crate::output`].

use crate::bench;
use crate::compare;
use crate::model::load_urdf;
use crate::output::{self, RunFiles};
use crate::record;
use crate::record::SeriesLog;
use crate::runner::{self, Logging};
use crate::scenario;
use crate::summary;
use crate::sweep;
use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

/// svasim: simulate rehabilitation arms driven by series viscous actuators.
#[derive(Debug, Parser)]
#[command(name = "svasim", version, about)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run a scenario: writes DIR/<name>.rrd, DIR/<name>.csv and DIR/<name>.summary.json,
    /// and prints the steady state beside the thesis's closed form.
    Run {
        /// The scenario file (TOML).
        scenario: PathBuf,
        /// Output folder.
        #[arg(long, default_value = "runs")]
        out: PathBuf,
    },
    /// Run the parameter grid declared in a scenario's [sweep]; writes
    /// DIR/<name>.sweep.csv and DIR/<name>.sweep.json.
    Sweep {
        /// The scenario file (TOML) with a [sweep] table.
        scenario: PathBuf,
        /// Output folder.
        #[arg(long, default_value = "runs")]
        out: PathBuf,
    },
    /// Run a scenario once per actuator kind (every actuated joint swapped, all else
    /// equal); writes DIR/<name>.rrd (variants under <actuator>/…), DIR/<name>.<actuator>.csv
    /// and DIR/<name>.compare.json, and prints the metrics side by side.
    Compare {
        /// The scenario file (TOML).
        scenario: PathBuf,
        /// Comma-separated actuator kinds: sva, stiff, sea, ideal, none.
        #[arg(long, default_value = "sva,stiff,sea,ideal")]
        actuators: String,
        /// Output folder.
        #[arg(long, default_value = "runs")]
        out: PathBuf,
    },
    /// Measure the output impedance Z = τ/ω at a joint by back-driving it in simulation
    /// (sinusoids, or constant speeds with --mode speed); writes a CSV, a Bode plot (PNG
    /// and SVG) and prints the table beside the closed form.
    Impedance {
        /// The scenario file (TOML).
        scenario: PathBuf,
        /// The joint to back-drive.
        #[arg(long)]
        joint: String,
        /// `frequency` (sinusoids from fmin to fmax) or `speed` (constant speeds).
        #[arg(long, default_value = "frequency")]
        mode: String,
        /// Lowest frequency, Hz (frequency mode) or speed, rad/s (speed mode).
        #[arg(long, default_value_t = 0.1)]
        fmin: f64,
        /// Highest frequency, Hz (frequency mode) or speed, rad/s (speed mode).
        #[arg(long, default_value_t = 50.0)]
        fmax: f64,
        /// Number of frequencies (log-spaced) or speeds (evenly spaced).
        #[arg(long, default_value_t = 15)]
        points: usize,
        /// Back-driving speed amplitude, rad/s (frequency mode).
        #[arg(long, default_value_t = 1.0)]
        amplitude: f64,
        /// Comma-separated actuator kinds.
        #[arg(long, default_value = "sva,stiff,sea")]
        actuators: String,
        /// Run the scenario's own command instead of shorting the motor.
        #[arg(long)]
        under_command: bool,
        /// Output folder.
        #[arg(long, default_value = "runs")]
        out: PathBuf,
    },
    /// Validate URDF (.urdf) and scenario (.toml) files without running them.
    Check {
        /// Files to check.
        #[arg(required = true)]
        files: Vec<PathBuf>,
    },
    /// Measure simulation speed (steps per second) with and without recording.
    Bench {
        /// Scenarios to time.
        #[arg(default_values = ["scenarios/thesis_step.toml", "scenarios/chain7_sva.toml"])]
        scenarios: Vec<PathBuf>,
        /// Repetitions per case (the median is reported).
        #[arg(long, default_value_t = 5)]
        repeat: usize,
    },
}

/// Runs the parsed command line.
pub fn main(cli: Cli) -> Result<ExitCode> {
    match cli.command {
        Command::Run { scenario, out } => cmd_run(&scenario, &out),
        Command::Sweep { scenario, out } => cmd_sweep(&scenario, &out),
        Command::Check { files } => Ok(cmd_check(&files)),
        Command::Compare {
            scenario,
            actuators,
            out,
        } => cmd_compare(&scenario, &actuators, &out),
        Command::Impedance {
            scenario,
            joint,
            mode,
            fmin,
            fmax,
            points,
            amplitude,
            actuators,
            under_command,
            out,
        } => crate::impedance_cli::run(&crate::impedance_cli::Request {
            scenario,
            joint,
            mode,
            fmin,
            fmax,
            points,
            amplitude,
            actuators,
            under_command,
            out,
        }),
        Command::Bench { scenarios, repeat } => {
            let report = bench::run(&scenarios, repeat.max(1))?;
            print!("{}", report.table());
            Ok(ExitCode::SUCCESS)
        }
    }
}

/// Fails early, before a run, when the output folder cannot be created.
pub(crate) fn prepare_out_dir(out: &Path) -> Result<()> {
    std::fs::create_dir_all(out)
        .with_context(|| format!("{}: cannot create the output folder", out.display()))?;
    if !out.is_dir() {
        bail!("{}: the output path is not a folder", out.display());
    }
    Ok(())
}

fn cmd_run(path: &Path, out: &Path) -> Result<ExitCode> {
    let scn = scenario::load(path)?;
    prepare_out_dir(out)?;
    let started = Instant::now();
    let log = runner::run(&scn, Logging::Every(scn.output.log_every_n_steps))?;
    let wall = started.elapsed().as_secs_f64();
    let cmp = summary::steady_comparisons(&scn, &log);
    let safety = crate::metrics::evaluate(&scn, &log);
    let reference = crate::metrics::reference_run(&scn)?;
    let json = summary::summary_json(
        &scn,
        &log,
        &cmp,
        wall,
        scn.patient.as_ref().map(|_| (&safety, reference.as_ref())),
    );
    let files = RunFiles::new(out, &scn.name, scn.output.rrd, scn.output.csv);
    let events = if scn.patient.is_some() {
        output::safety_events(&safety, log.times_s.last().copied().unwrap_or(0.0), "")
    } else {
        Vec::new()
    };
    output::write_run(&files, "svasim", &log, &json, events)?;
    println!(
        "{}: {} steps of {} s ({} substep(s), {:?} coupling) in {:.3} s wall",
        scn.name,
        scn.n_steps(),
        scn.dt_s,
        scn.substeps,
        scn.coupling,
        wall
    );
    print!("{}", summary::steady_table(&cmp));
    if scn.patient.is_some() {
        print!("{}", crate::metrics::table(&scn, &safety));
        if let Some(r) = &reference {
            let (max, rms) = crate::metrics::path_deviation(&log, r);
            println!(
                "hand path deviation from the unassisted reach: max {max:.4e} m, rms {rms:.4e} m"
            );
        }
    }
    for p in [&files.rrd, &files.csv].into_iter().flatten() {
        println!("wrote {}", p.display());
    }
    println!("wrote {}", files.summary.display());
    Ok(ExitCode::SUCCESS)
}

fn cmd_compare(path: &Path, actuators: &str, out: &Path) -> Result<ExitCode> {
    let kinds = compare::parse_kinds(actuators)?;
    let scn = scenario::load(path)?;
    for &k in &kinds {
        compare::variant(&scn, k)?;
    }
    prepare_out_dir(out)?;
    let variants = compare::run(&scn, &kinds)?;
    let reference = crate::metrics::reference_run(&scn)?;
    let mut columns = SeriesLog::default();
    for v in &variants {
        let cols = output::series_log_prefixed(&v.log, v.kind.name());
        record::write_csv(
            &out.join(format!("{}.{}.csv", scn.name, v.kind.name())),
            &output::series_log(&v.log),
        )?;
        columns.times_s = cols.times_s;
        columns.series.extend(cols.series);
        if scn.patient.is_some() {
            columns.events.extend(output::safety_events(
                &v.safety,
                v.log.times_s.last().copied().unwrap_or(0.0),
                v.kind.name(),
            ));
        }
    }
    let rrd = out.join(format!("{}.rrd", scn.name));
    record::write_rrd(&rrd, "svasim", &columns)?;
    let json_path = out.join(format!("{}.compare.json", scn.name));
    record::write_json(
        &json_path,
        &compare::json(&scn, &variants, reference.as_ref()),
    )?;
    print!("{}", compare::table(&scn, &variants));
    if let Some(r) = &reference {
        for v in &variants {
            let (max, rms) = crate::metrics::path_deviation(&v.log, r);
            println!(
                "{}: hand path deviation from the unassisted reach: max {max:.4e} m, rms {rms:.4e} m",
                v.kind.name()
            );
        }
    }
    for v in &variants {
        println!(
            "wrote {}",
            out.join(format!("{}.{}.csv", scn.name, v.kind.name()))
                .display()
        );
    }
    println!("wrote {}\nwrote {}", rrd.display(), json_path.display());
    Ok(ExitCode::SUCCESS)
}

fn cmd_sweep(path: &Path, out: &Path) -> Result<ExitCode> {
    // Resolve the whole grid before creating anything, so a bad point costs no run.
    sweep::expand(path)?;
    prepare_out_dir(out)?;
    let result = sweep::run(path)?;
    print!("{}", result.table());
    let csv = out.join(format!("{}.sweep.csv", result.name));
    let json = out.join(format!("{}.sweep.json", result.name));
    record::write_text(&csv, &result.csv())?;
    record::write_json(&json, &result.json())?;
    println!("wrote {}\nwrote {}", csv.display(), json.display());
    Ok(ExitCode::SUCCESS)
}

fn cmd_check(files: &[PathBuf]) -> ExitCode {
    let mut failed = false;
    for f in files {
        let is_urdf = f
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("urdf"));
        let outcome: Result<String> = if is_urdf {
            load_urdf(f).map(|m| m.joint_table()).map_err(Into::into)
        } else {
            check_scenario(f)
        };
        match outcome {
            Ok(text) => {
                println!("ok: {}", f.display());
                print!("{text}");
            }
            Err(e) => {
                failed = true;
                eprintln!("error: {e:#}");
            }
        }
    }
    if failed {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    }
}

fn check_scenario(path: &Path) -> Result<String> {
    let scn = scenario::load(path)?;
    let mut s = format!(
        "scenario '{}': robot {} ({} moving joints), {} s at dt = {} s × {} substep(s)\n",
        scn.name,
        scn.robot.source.display(),
        scn.joints.len(),
        scn.duration_s,
        scn.dt_s,
        scn.substeps
    );
    for j in &scn.joints {
        s.push_str(&format!(
            "  {:<16} actuator {:<5} damping {:.4e} N·m·s/rad  command {:?}\n",
            j.name,
            j.actuator.kind_name(),
            j.damping_nms_per_rad,
            j.command.file()
        ));
    }
    if scn.sweep.is_some() {
        let (_, points) = sweep::expand(path)?;
        s.push_str(&format!(
            "  sweep: {} grid points, all valid\n",
            points.len()
        ));
    }
    Ok(s)
}
