//! The command line: clap commands resolved into runs. Everything that prints or writes
//! files for a user is here or in [`crate::output`].

use crate::bench;
use crate::model::{load_urdf, ArmModel, DrawnVisual, PackagePath};
use crate::output::{self, RunFiles};
use crate::record::{self, Viewer};
use crate::scenario;
use crate::summary;
use crate::sweep;
use anyhow::{bail, Context, Result};
use clap::{Args, Parser, Subcommand};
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
        /// Log at this rate (Hz) instead of the scenario's `output.log_every_n_steps`:
        /// every round(1/(HZ·dt)) steps, at most every step.
        #[arg(long, value_name = "HZ")]
        log_hz: Option<f64>,
        /// Also show the run live in a local rerun viewer (started if none is running).
        #[arg(long, conflicts_with = "connect")]
        spawn: bool,
        /// Also stream the run to a running viewer, e.g. rerun+http://127.0.0.1:9876/proxy.
        #[arg(long, value_name = "URL")]
        connect: Option<String>,
        /// Mesh search path and strictness.
        #[command(flatten)]
        meshes: MeshArgs,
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
    /// Validate URDF (.urdf) and scenario (.toml) files without running them.
    Check {
        /// Files to check.
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// Mesh search path and strictness.
        #[command(flatten)]
        meshes: MeshArgs,
    },
    /// Measure run time with recording off, at full rate, at 100 Hz, and with .rrd + .csv.
    Bench {
        /// Scenarios to time.
        #[arg(default_values = ["scenarios/thesis_step.toml", "scenarios/arm4_sva.toml", "scenarios/chain7_sva.toml"])]
        scenarios: Vec<PathBuf>,
        /// Repetitions per case (the median is reported).
        #[arg(long, default_value_t = 5)]
        repeat: usize,
    },
}

/// Where meshes are looked for, and what a missing one means.
#[derive(Debug, Clone, Args)]
pub struct MeshArgs {
    /// A folder searched for `package://NAME/…` meshes (a package is a folder named NAME or
    /// holding a package.xml naming it); may be repeated; searched before ROS_PACKAGE_PATH.
    #[arg(long = "package-path", value_name = "DIR")]
    pub package_path: Vec<PathBuf>,
    /// Make a mesh that cannot be found or read an error instead of a warning.
    #[arg(long)]
    pub strict: bool,
}

impl MeshArgs {
    /// Resolves the visuals of `model`: prints a warning per unusable mesh, or fails on the
    /// first one under `--strict`.
    fn visuals(&self, model: &ArmModel) -> Result<Vec<Vec<DrawnVisual>>> {
        let (drawn, warnings) = model.resolve_visuals(&PackagePath::from_env(&self.package_path));
        if let (true, Some(w)) = (self.strict, warnings.first()) {
            bail!(
                "{}: link '{}' visual {}: mesh '{}' {} (--strict)",
                w.urdf.display(),
                w.link,
                w.visual,
                w.problem.uri,
                w.problem.reason
            );
        }
        for w in &warnings {
            eprintln!("warning: {w}");
        }
        Ok(drawn)
    }
}

/// How `run` shows and logs a run, resolved from its options.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Output folder.
    pub out: PathBuf,
    /// `--log-hz`.
    pub log_hz: Option<f64>,
    /// The live viewer.
    pub viewer: Viewer,
    /// Mesh search and strictness.
    pub meshes: MeshArgs,
}

/// Steps between logged samples for a logging rate of `hz` at step `dt_s`.
pub fn log_every(hz: f64, dt_s: f64) -> Result<usize> {
    if !(hz.is_finite() && hz > 0.0) {
        bail!("--log-hz: must be a positive number of Hz, got {hz}");
    }
    Ok(((1.0 / (hz * dt_s)).round() as usize).max(1))
}

/// Runs the parsed command line.
pub fn main(cli: Cli) -> Result<ExitCode> {
    match cli.command {
        Command::Run {
            scenario,
            out,
            log_hz,
            spawn,
            connect,
            meshes,
        } => {
            let viewer = match (spawn, connect) {
                (_, Some(url)) => Viewer::Connect(url),
                (true, None) => Viewer::Spawn,
                (false, None) => Viewer::None,
            };
            let opts = RunOptions {
                out,
                log_hz,
                viewer,
                meshes,
            };
            cmd_run(&scenario, &opts)
        }
        Command::Sweep { scenario, out } => cmd_sweep(&scenario, &out),
        Command::Check { files, meshes } => Ok(cmd_check(&files, &meshes)),
        Command::Bench { scenarios, repeat } => {
            let report = bench::run(&scenarios, repeat.max(1))?;
            print!("{}", report.table());
            Ok(ExitCode::SUCCESS)
        }
    }
}

/// Fails early, before a run, when the output folder cannot be created.
fn prepare_out_dir(out: &Path) -> Result<()> {
    std::fs::create_dir_all(out)
        .with_context(|| format!("{}: cannot create the output folder", out.display()))?;
    if !out.is_dir() {
        bail!("{}: the output path is not a folder", out.display());
    }
    Ok(())
}

fn cmd_run(path: &Path, opts: &RunOptions) -> Result<ExitCode> {
    let scn = scenario::load(path)?;
    let every = match opts.log_hz {
        Some(hz) => log_every(hz, scn.dt_s)?,
        None => scn.output.log_every_n_steps as usize,
    };
    let drawn = opts.meshes.visuals(&scn.robot)?;
    prepare_out_dir(&opts.out)?;
    let files = RunFiles::new(&opts.out, &scn.name, scn.output.rrd, scn.output.csv);
    let viewer = match &opts.viewer {
        Viewer::Spawn if record::viewer_on_path().is_none() => {
            let open = files
                .rrd
                .as_ref()
                .map(|p| {
                    format!(
                        "; open the recording afterwards with `rerun {}`",
                        p.display()
                    )
                })
                .unwrap_or_default();
            eprintln!(
                "warning: --spawn: no `rerun` viewer on PATH; install it with `{}`{open}",
                record::VIEWER_INSTALL
            );
            Viewer::None
        }
        v => v.clone(),
    };
    let started = Instant::now();
    let written = output::run_to_files(&scn, &files, &drawn, viewer, every)?;
    let wall = started.elapsed().as_secs_f64();
    let log = &written.summary_log;
    let cmp = summary::steady_comparisons(&scn, log);
    let mut json = summary::summary_json(&scn, log, written.samples, &cmp, wall);
    json["log_every_n_steps"] = every.into();
    json["events_total"] = written.events_total.into();
    json["events"] = written
        .events
        .iter()
        .map(|e| serde_json::json!({"t_s": e.t_s, "level": e.level.as_str(), "text": e.text}))
        .collect();
    output::write_summary(&files, &json)?;
    if let Some(w) = &written.viewer_warning {
        eprintln!("warning: {w}");
    }
    println!(
        "{}: {} steps of {} s ({} substep(s), {:?} coupling) in {:.3} s wall, {} samples logged",
        scn.name,
        scn.n_steps(),
        scn.dt_s,
        scn.substeps,
        scn.coupling,
        wall,
        written.samples
    );
    for e in &written.events {
        println!(
            "event at t = {:.4} s: {}: {}",
            e.t_s,
            e.level.as_str(),
            e.text
        );
    }
    if written.events_total > written.events.len() {
        println!("… {} events in all", written.events_total);
    }
    print!("{}", summary::steady_table(&cmp));
    for p in [&files.rrd, &files.csv].into_iter().flatten() {
        println!("wrote {}", p.display());
    }
    println!("wrote {}", files.summary.display());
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

fn cmd_check(files: &[PathBuf], meshes: &MeshArgs) -> ExitCode {
    let mut failed = false;
    for f in files {
        let is_urdf = f
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("urdf"));
        let outcome: Result<String> = if is_urdf {
            load_urdf(f)
                .map_err(anyhow::Error::from)
                .and_then(|m| meshes.visuals(&m).map(|_| m.joint_table()))
        } else {
            check_scenario(f, meshes)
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

fn check_scenario(path: &Path, meshes: &MeshArgs) -> Result<String> {
    let scn = scenario::load(path)?;
    meshes.visuals(&scn.robot)?;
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
