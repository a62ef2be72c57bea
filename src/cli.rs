//! The command line: clap commands resolved into runs. Everything that prints or writes
//! files for a user is here or in [`crate::output`].

use crate::bench;
pub use crate::cmd_common::log_every;
use crate::cmd_common::prepare_out_dir;
use crate::compare;
use crate::control::JointControllers;
use crate::driver::fake_drive::{self, FakeDriveConfig, FakeFaults};
use crate::driver::{safety, DriverSpec};
use crate::identify::{self, IdentifyOptions};
use crate::model::{load_urdf, ArmModel, DrawnVisual, PackagePath};
use crate::output::{self, RunFiles};
use crate::record::SeriesLog;
use crate::record::{self, Viewer};
use crate::riglog::{Calibration, RigLog};
use crate::scenario;
use crate::session::{self, DriveOptions};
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
    /// No progress bars on standard error (they are only drawn when it is a terminal).
    #[arg(long, global = true)]
    pub quiet: bool,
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
    Impedance(crate::impedance_cli::Request),
    /// Validate URDF (.urdf) and scenario (.toml) files without running them.
    Check {
        /// Files to check.
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// Mesh search path and strictness.
        #[command(flatten)]
        meshes: MeshArgs,
    },
    /// Run the scenario's controllers against a driver (sim, mock, replay:LOG.csv,
    /// udp://HOST:PORT) through the limits and watchdog; writes
    /// DIR/<name>.drive-<driver>.rrd, .csv and .summary.json.
    Drive {
        /// The scenario file (TOML); its joints' [controller] tables say what runs.
        scenario: PathBuf,
        /// sim | mock | replay:LOG.csv | udp://HOST:PORT
        #[arg(long, default_value = "sim")]
        driver: String,
        /// Output folder.
        #[arg(long, default_value = "runs")]
        out: PathBuf,
        /// udp: the local address to bind (default 127.0.0.1 on any port).
        #[arg(long)]
        bind: Option<std::net::SocketAddr>,
        /// replay: the torque-gage calibration table (default LOG.calibration.csv if present).
        #[arg(long)]
        calibration: Option<PathBuf>,
    },
    /// Act as a drive on UDP (the svasim drive protocol), simulating the scenario's arm:
    /// for testing `drive --driver udp://…` without hardware.
    FakeDrive {
        /// The scenario whose arm and actuators it simulates (its dt_s is the period).
        scenario: PathBuf,
        /// The address to listen on.
        #[arg(long, default_value = "127.0.0.1:9700")]
        listen: std::net::SocketAddr,
        /// Encoder counts per revolution it reports (default: the scenario's
        /// drive.encoder_counts_per_rev, else 2^20).
        #[arg(long)]
        counts_per_rev: Option<u32>,
        /// Stop after this many seconds (default: run until Ctrl-C).
        #[arg(long)]
        duration_s: Option<f64>,
    },
    /// Identify a damper from a rig log (thesis section 3.2, Tables 2 and 3) with linear,
    /// Coulomb + viscous and power-law fits; writes DIR/<log>.identify.json and .png.
    Identify {
        /// The rig log (CSV: t_s, <joint>.vin_v, <joint>.theta1_rad, [<joint>.theta2_rad],
        /// <joint>.gage_v or <joint>.gage_nm).
        log: PathBuf,
        /// Gage calibration table, CSV gage_v,torque_nm (default LOG.calibration.csv if present).
        #[arg(long)]
        calibration: Option<PathBuf>,
        /// The joint to identify (default: the only one with a gage).
        #[arg(long)]
        joint: Option<String>,
        /// Median filter window on the gage signal, samples (the thesis: 20).
        #[arg(long, default_value_t = 20)]
        median_window: usize,
        /// Fraction of each voltage step discarded as transient.
        #[arg(long, default_value_t = 0.5)]
        settle_fraction: f64,
        /// Output folder.
        #[arg(long, default_value = "runs")]
        out: PathBuf,
    },
    /// Measure run time with recording off, at full rate, at 100 Hz, and with .rrd + .csv.
    Bench {
        /// Scenarios to time.
        #[arg(default_values = ["scenarios/thesis_step.toml", "scenarios/arm4_sva.toml", "scenarios/chain7_sva.toml"])]
        scenarios: Vec<PathBuf>,
        /// Repetitions per case (the median is reported).
        #[arg(long, default_value_t = 5)]
        repeat: usize,
        /// Run each scenario for this long instead of its own duration_s (e.g. 60 for the
        /// long-run figures).
        #[arg(long, value_name = "S")]
        duration_s: Option<f64>,
    },
    /// Work–precision of the stepping methods on a free arm (no actuators or patient):
    /// max joint-angle error against an independent reference (recursive Newton–Euler +
    /// RK4) vs wall time, per method and step; writes DIR/<name>.workprec.{json,csv,png}.
    Workprec {
        /// The scenario file (TOML) of a free arm, e.g. scenarios/chain7_release.toml.
        scenario: PathBuf,
        /// Comma-separated methods: euler, extrapolated-K (K = 2..8), adaptive-TOL.
        #[arg(
            long,
            default_value = "euler,extrapolated-2,extrapolated-4,extrapolated-6,adaptive-1e-8"
        )]
        methods: String,
        /// Comma-separated steps, s (each a multiple of the smallest).
        #[arg(long, default_value = "0.008,0.004,0.002,0.001,0.0005,0.00025")]
        dts: String,
        /// The reference's RK4 step, s.
        #[arg(long, default_value_t = 1e-5)]
        reference_step_s: f64,
        /// Timed repetitions per row (the median is reported).
        #[arg(long, default_value_t = 3)]
        repeat: usize,
        /// Output folder.
        #[arg(long, default_value = "runs")]
        out: PathBuf,
        /// Also write the report's JSON here.
        #[arg(long)]
        json: Option<PathBuf>,
        /// Only write the reference trajectory (CSV, one row per ms) here and stop.
        #[arg(long)]
        export_reference: Option<PathBuf>,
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

/// Runs the parsed command line.
pub fn main(cli: Cli) -> Result<ExitCode> {
    let progress = crate::progress::Progress::new(cli.quiet);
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
            cmd_run(&scenario, &opts, progress)
        }
        Command::Sweep { scenario, out } => cmd_sweep(&scenario, &out, progress),
        Command::Check { files, meshes } => Ok(cmd_check(&files, &meshes)),
        Command::Drive {
            scenario,
            driver,
            out,
            bind,
            calibration,
        } => cmd_drive(&scenario, &driver, &out, bind, calibration),
        Command::Identify {
            log,
            calibration,
            joint,
            median_window,
            settle_fraction,
            out,
        } => cmd_identify(
            &log,
            calibration.as_deref(),
            &IdentifyOptions {
                joint,
                median_window,
                settle_fraction,
            },
            &out,
        ),
        Command::FakeDrive {
            scenario,
            listen,
            counts_per_rev,
            duration_s,
        } => cmd_fake_drive(&scenario, listen, counts_per_rev, duration_s),
        Command::Compare {
            scenario,
            actuators,
            out,
        } => cmd_compare(&scenario, &actuators, &out, progress),
        Command::Impedance(req) => crate::impedance_cli::run(&req, progress),
        Command::Bench {
            scenarios,
            repeat,
            duration_s,
        } => {
            let bar = progress.items("bench", 0, "runs");
            let report = bench::run(&scenarios, repeat.max(1), duration_s, &|d, n| {
                bar.done(d, n)
            })?;
            drop(bar);
            print!("{}", report.table());
            Ok(ExitCode::SUCCESS)
        }
        Command::Workprec {
            scenario,
            methods,
            dts,
            reference_step_s,
            repeat,
            out,
            json,
            export_reference,
        } => cmd_workprec(
            &scenario,
            &methods,
            &dts,
            reference_step_s,
            repeat,
            &out,
            json.as_deref(),
            export_reference.as_deref(),
            progress,
        ),
    }
}

/// The one-line account of a finished run.
fn print_run_line(scn: &scenario::Scenario, wall_s: f64, samples: usize) {
    println!(
        "{}: {} steps of {} s ({} substep(s), {:?} coupling) in {:.3} s wall, {} samples logged",
        scn.name,
        scn.n_steps(),
        scn.dt_s,
        scn.substeps,
        scn.base_coupling(),
        wall_s,
        samples
    );
}

/// The run's accuracy line, and its warning on standard error.
fn print_accuracy(scn: &scenario::Scenario, accuracy: Option<&crate::stepping::AccuracyReport>) {
    let (line, warning) = summary::accuracy_lines(scn, accuracy);
    println!("{line}");
    if let Some(w) = warning {
        eprintln!("warning: {w}");
    }
}

/// Lists the files a run wrote (the summary last, as it was written).
fn print_written(files: &RunFiles) {
    for p in [&files.rrd, &files.csv].into_iter().flatten() {
        println!("wrote {}", p.display());
    }
    println!("wrote {}", files.summary.display());
}

/// `run` and `compare` apply the open-loop command; a closed-loop controller would be
/// silently skipped there, so it is refused with a pointer to `drive`.
fn refuse_closed_loop(scn: &scenario::Scenario, command: &str) -> Result<()> {
    use crate::control::ControllerSpec;
    if let Some(js) = scn.joints.iter().find(|j| {
        matches!(
            j.controller,
            ControllerSpec::Torque { .. } | ControllerSpec::Impedance { .. }
        )
    }) {
        bail!(
            "{}: joints.{}.controller: `svasim {command}` applies the open-loop command only; run this closed-loop controller with `svasim drive {} --driver sim`",
            scn.source.display(),
            js.name,
            scn.source.display()
        );
    }
    Ok(())
}

fn cmd_run(
    path: &Path,
    opts: &RunOptions,
    progress: crate::progress::Progress,
) -> Result<ExitCode> {
    let scn = scenario::load(path)?;
    refuse_closed_loop(&scn, "run")?;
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
    // With a reaching patient, the same patient unstrapped, at every substep: the
    // transparency reference (its hand path only is kept).
    let reference = crate::outcome::reference_hand_path(&scn)
        .context("the unassisted reference run (the patient without cuffs)")?;
    let bar = progress.sim_time(&scn.name, scn.duration_s);
    let started = Instant::now();
    let (written, outcome) = output::run_to_files(
        &scn,
        &files,
        &drawn,
        viewer,
        every,
        reference.as_deref(),
        &|t_s| bar.sim_time(t_s),
    )?;
    let wall = started.elapsed().as_secs_f64();
    drop(bar);
    let log = &written.summary_log;
    let cmp = if scn.is_bench() && outcome.complete() {
        summary::steady_comparisons(&scn, log)
    } else {
        Vec::new()
    };
    let mut json = summary::summary_json(&scn, &outcome, written.samples, &cmp, wall);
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
    print_run_line(&scn, wall, written.samples);
    print_accuracy(&scn, outcome.accuracy.as_ref());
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
    if scn.is_bench() && outcome.complete() {
        print!("{}", summary::steady_table(&cmp));
    }
    if let Some(p) = &scn.patient {
        print!("{}", summary::registration_line(p));
    }
    if let Some(report) = &outcome.safety {
        print!("{}", crate::metrics::table(&scn, report));
    } else {
        print!("{}", outcome.verdict_line());
    }
    if !outcome.task.joints.is_empty() {
        print!("{}", outcome.task.table());
    }
    if let Some((max, rms)) = outcome.transparency {
        println!("hand path deviation from the unassisted reach: max {max:.4e} m, rms {rms:.4e} m");
    }
    print_written(&files);
    Ok(exit_for(&scn, std::slice::from_ref(&outcome)))
}

/// Exit status of a run that could not be judged completely: one of its simulations
/// diverged (its files were written up to the divergence and say `"complete": false`).
pub const EXIT_DIVERGED: u8 = 3;

/// `EXIT_DIVERGED` when any outcome diverged (and a line on standard error saying so),
/// else success: a FAIL verdict is a result, not an error.
fn exit_for(scn: &scenario::Scenario, outcomes: &[crate::outcome::RunOutcome]) -> ExitCode {
    let diverged: Vec<_> = outcomes
        .iter()
        .filter_map(|o| o.divergence.as_ref())
        .collect();
    if diverged.is_empty() {
        return ExitCode::SUCCESS;
    }
    for d in diverged {
        eprintln!(
            "error: {}: the simulation diverged at t = {:.6} s: {} = {:.4e} (verdict FAIL; outputs written up to there, marked \"complete\": false; check the parameters and the initial state, or try a smaller integration.dt_s)",
            scn.source.display(),
            d.t_s,
            d.what,
            d.value
        );
    }
    ExitCode::from(EXIT_DIVERGED)
}

fn cmd_drive(
    path: &Path,
    driver: &str,
    out: &Path,
    bind: Option<std::net::SocketAddr>,
    calibration: Option<PathBuf>,
) -> Result<ExitCode> {
    let spec = DriverSpec::parse(driver).map_err(|e| anyhow::anyhow!("--driver: {e}"))?;
    let scn = scenario::load(path)?;
    prepare_out_dir(out)?;
    let opts = DriveOptions {
        spec,
        bind,
        calibration,
        interrupt: Some(safety::interrupt_flag()),
    };
    let mut drv = session::build_driver(&scn, &opts)?;
    let mut law = JointControllers::new(&session::controller_specs(&scn));
    let started = Instant::now();
    let log = session::run(&mut drv, &mut law, scn.n_steps())
        .with_context(|| format!("{}: drive with {driver}", path.display()))?;
    let wall = started.elapsed().as_secs_f64();
    let json = session::summary_json(&scn, &opts, &log, wall);
    let name = format!("{}.drive-{}", scn.name, opts.spec.tag());
    let files = RunFiles::new(out, &name, scn.output.rrd, scn.output.csv);
    output::write_drive(&files, "svasim", &log, &json)?;
    print!("{}", session::summary_text(&json));
    print_written(&files);
    Ok(ExitCode::SUCCESS)
}

fn cmd_identify(
    log: &Path,
    calibration: Option<&Path>,
    opts: &IdentifyOptions,
    out: &Path,
) -> Result<ExitCode> {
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
    let mut value = id.json();
    value["calibration"] = serde_json::json!(cal_path.map(|p| p.display().to_string()));
    record::write_json(&json, &value)?;
    print!("{}", id.table());
    println!("wrote {}\nwrote {}", png.display(), json.display());
    Ok(ExitCode::SUCCESS)
}

fn cmd_fake_drive(
    path: &Path,
    listen: std::net::SocketAddr,
    counts_per_rev: Option<u32>,
    duration_s: Option<f64>,
) -> Result<ExitCode> {
    let scn = scenario::load(path)?;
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

fn cmd_compare(
    path: &Path,
    actuators: &str,
    out: &Path,
    progress: crate::progress::Progress,
) -> Result<ExitCode> {
    let kinds = compare::parse_kinds(actuators)?;
    let scn = scenario::load(path)?;
    refuse_closed_loop(&scn, "compare")?;
    for &k in &kinds {
        compare::variant(&scn, k)?;
    }
    prepare_out_dir(out)?;
    let bar = progress.items("compare", kinds.len(), "variants");
    let variants = compare::run_with_progress(&scn, &kinds, &|d, n| bar.done(d, n))?;
    drop(bar);
    let mut columns = SeriesLog::default();
    for v in &variants {
        let cols = output::series_log_prefixed(&v.log, v.kind.name());
        record::write_csv(
            &out.join(format!("{}.{}.csv", scn.name, v.kind.name())),
            &output::series_log(&v.log),
        )?;
        // Variants that diverged stop early: the recording's times are the longest run's.
        if cols.times_s.len() > columns.times_s.len() {
            columns.times_s = cols.times_s;
        }
        columns.series.extend(cols.series);
        columns
            .events
            .extend(output::verdict_events(&v.outcome, v.kind.name()));
    }
    let n = columns.times_s.len();
    for s in &mut columns.series {
        s.values.resize(n, f64::NAN);
    }
    let rrd = out.join(format!("{}.rrd", scn.name));
    record::write_rrd(&rrd, "svasim", &columns)?;
    let json_path = out.join(format!("{}.compare.json", scn.name));
    record::write_json(&json_path, &compare::json(&scn, &variants))?;
    print!("{}", compare::table(&scn, &variants));
    for v in &variants {
        println!(
            "wrote {}",
            out.join(format!("{}.{}.csv", scn.name, v.kind.name()))
                .display()
        );
    }
    println!("wrote {}\nwrote {}", rrd.display(), json_path.display());
    let outcomes: Vec<_> = variants.iter().map(|v| v.outcome.clone()).collect();
    Ok(exit_for(&scn, &outcomes))
}

fn cmd_sweep(path: &Path, out: &Path, progress: crate::progress::Progress) -> Result<ExitCode> {
    // Resolve the whole grid before creating anything, so a bad point costs no run.
    let (base, points) = sweep::expand(path)?;
    prepare_out_dir(out)?;
    let bar = progress.items("sweep", points.len(), "points");
    let result = sweep::run_with_progress(path, &|d, n| bar.done(d, n))?;
    drop(bar);
    print!("{}", result.table());
    let csv = out.join(format!("{}.sweep.csv", result.name));
    let json = out.join(format!("{}.sweep.json", result.name));
    record::write_text(&csv, &result.csv())?;
    record::write_json(&json, &result.json())?;
    println!("wrote {}\nwrote {}", csv.display(), json.display());
    let outcomes: Vec<_> = result.points.iter().map(|p| p.outcome.clone()).collect();
    Ok(exit_for(&base, &outcomes))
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

#[allow(clippy::too_many_arguments)]
fn cmd_workprec(
    path: &Path,
    methods: &str,
    dts: &str,
    reference_step_s: f64,
    repeat: usize,
    out: &Path,
    json: Option<&Path>,
    export_reference: Option<&Path>,
    progress: crate::progress::Progress,
) -> Result<ExitCode> {
    let scn = scenario::load(path)?;
    if !(reference_step_s > 0.0 && reference_step_s.is_finite()) {
        anyhow::bail!("--reference-step-s must be positive, not {reference_step_s}");
    }
    if let Some(p) = export_reference {
        let text = crate::workprec::Report::reference_csv(&scn, 1e-3, reference_step_s);
        record::write_text(p, &text)?;
        println!(
            "reference trajectory (RNEA + RK4 at {reference_step_s} s, every 1 ms) written to {}",
            p.display()
        );
        return Ok(ExitCode::SUCCESS);
    }
    let methods = methods
        .split(',')
        .map(|m| crate::workprec::parse_method(m.trim()))
        .collect::<Result<Vec<_>>>()?;
    let dts = dts
        .split(',')
        .map(|d| {
            d.trim()
                .parse::<f64>()
                .ok()
                .filter(|v| *v > 0.0 && v.is_finite())
                .with_context(|| format!("--dts: '{d}' is not a positive number of seconds"))
        })
        .collect::<Result<Vec<_>>>()?;
    let bar = progress.items("workprec", 2 + methods.len() * dts.len(), "runs");
    let report = crate::workprec::measure_with_progress(
        &scn,
        &methods,
        &dts,
        reference_step_s,
        repeat,
        &|d, n| bar.done(d, n),
    )?;
    drop(bar);
    print!("{}", report.table());
    for p in report.write(out)? {
        println!("wrote {}", p.display());
    }
    if let Some(p) = json {
        let text = serde_json::to_string_pretty(&report.json())?;
        record::write_text(p, &text)?;
        println!("wrote {}", p.display());
    }
    Ok(ExitCode::SUCCESS)
}
