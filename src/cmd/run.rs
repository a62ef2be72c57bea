//! `svasim run`: one scenario into its recording, CSV and summary, with the verdict.

use super::common::{self, log_every, prepare_out_dir, MeshArgs};
use super::progress::{Progress, Watched};
use crate::analysis::outcome::{self, RunOutcome};
use crate::analysis::{metrics, summary};
use crate::format::record::{self, Viewer};
use crate::model::DrawnVisual;
use crate::report::schema::{EventJson, Logged, RunSummary};
use crate::report::{verdict_events, write_summary, RunFiles, RunWriter, Written};
use crate::scenario::Scenario;
use crate::sim::runner::Logging;
use crate::sim::stepping::AccuracyReport;
use anyhow::{Context, Result};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

/// The command line of `svasim run`.
#[derive(Debug, Clone, clap::Args)]
#[command(allow_negative_numbers = true)]
pub struct Args {
    /// The scenario file (TOML).
    pub scenario: PathBuf,
    /// Output folder.
    #[arg(long, default_value = "runs")]
    pub out: PathBuf,
    /// Log at this rate (Hz) instead of the scenario's `output.log_every_n_steps`:
    /// every round(1/(HZ·dt)) steps, at most every step.
    #[arg(long, value_name = "HZ")]
    pub log_hz: Option<f64>,
    /// Also show the run live in a local rerun viewer (started if none is running).
    #[arg(long, conflicts_with = "connect")]
    pub spawn: bool,
    /// Also stream the run to a running viewer, e.g. rerun+http://127.0.0.1:9876/proxy.
    #[arg(long, value_name = "URL")]
    pub connect: Option<String>,
    /// Run on this multibody engine (articulated, rapier) instead of the scenario's
    /// `[integration] engine`.
    #[arg(long, value_parser = common::engine_kind)]
    pub engine: Option<crate::physics::EngineKind>,
    /// Step by this method (euler, extrapolated-K, adaptive-TOL, dopri5) instead of the
    /// scenario's `[integration] method`.
    #[arg(long, value_parser = common::stepping_method)]
    pub method: Option<crate::sim::stepping::Method>,
    /// Mesh search path and strictness.
    #[command(flatten)]
    pub meshes: MeshArgs,
}

impl Args {
    /// The live viewer the options ask for.
    pub fn viewer(&self) -> Viewer {
        match (self.spawn, &self.connect) {
            (_, Some(url)) => Viewer::Connect(url.clone()),
            (true, None) => Viewer::Spawn,
            (false, None) => Viewer::None,
        }
    }
}

/// Runs the command.
pub fn exec(args: &Args, progress: Progress) -> Result<ExitCode> {
    let mut scn = common::load_scenario(&args.scenario)?;
    if let Some(engine) = args.engine {
        scn.engine = engine;
    }
    if let Some(method) = args.method {
        scn.stepping.method = method;
    }
    common::refuse_closed_loop(&scn, "run")?;
    let every = match args.log_hz {
        Some(hz) => log_every(&scn, hz)?,
        None => scn.output.log_every_n_steps as usize,
    };
    let drawn = args.meshes.visuals(&scn.robot)?;
    prepare_out_dir(&args.out)?;
    let files = RunFiles::new(&args.out, &scn.name, scn.output.rrd, scn.output.csv);
    common::remove_previous(&[&files.summary])?;
    let viewer = match &args.viewer() {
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
    let reference = outcome::reference_hand_path(&scn)
        .context("the unassisted reference run (the patient without cuffs)")?;
    let bar = progress.sim_time(&scn.name, scn.duration_s);
    let started = Instant::now();
    let (written, outcome) = run_to_files(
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
    let logged = logged(&written, every);
    let summary = RunSummary::new(&scn, &outcome, logged, &cmp, wall);
    write_summary(&files, &summary).inspect_err(|_| common::remove_run_files(&files))?;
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
    if let Some(p) = &summary.protective_stop {
        println!("{}", protective_stop_line(p));
    }
    if scn.is_bench() && outcome.complete() {
        print!("{}", summary::steady_table(&cmp));
    }
    if let Some(p) = &scn.patient {
        print!("{}", summary::registration_line(p));
    }
    if let Some(report) = &outcome.safety {
        print!("{}", metrics::table(&scn, report));
    } else {
        print!("{}", outcome.verdict_line());
    }
    if !outcome.task.joints.is_empty() {
        print!("{}", outcome.task.table());
    }
    if let Some((max, rms)) = outcome.transparency {
        println!("hand path deviation from the unassisted reach: max {max:.4e} m, rms {rms:.4e} m");
    }
    common::print_written(&files);
    Ok(common::exit_for(&scn, std::slice::from_ref(&outcome)))
}

/// A run that diverged, as an error (of [`run_to_dir`], and of the population written by
/// the Python package): its one-line message.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct Diverged(pub String);

/// What [`run_to_dir`] wrote and found.
#[derive(Debug)]
pub struct DirRun {
    /// The files written.
    pub files: RunFiles,
    /// The summary (as written to `files.summary`).
    pub summary: RunSummary,
    /// The outcome.
    pub outcome: RunOutcome,
}

/// Runs `scn` into `out` as `svasim run` does (the scenario's logging, recording if `rrd`,
/// always the CSV, the summary), printing nothing: the library's run (the Python
/// package's). A run that diverges is an error here, and leaves no file behind.
pub fn run_to_dir(scn: &Scenario, out: &std::path::Path, rrd: bool) -> Result<DirRun> {
    common::refuse_closed_loop(scn, "run")?;
    let every = scn.output.log_every_n_steps as usize;
    let drawn = MeshArgs {
        package_path: Vec::new(),
        strict: false,
    }
    .visuals(&scn.robot)?;
    prepare_out_dir(out)?;
    let files = RunFiles::new(out, &scn.name, rrd, true);
    common::remove_previous(&[&files.summary])?;
    let reference = outcome::reference_hand_path(scn)
        .context("the unassisted reference run (the patient without cuffs)")?;
    let started = Instant::now();
    let (written, outcome) = run_to_files(
        scn,
        &files,
        &drawn,
        Viewer::None,
        every,
        reference.as_deref(),
        &|_| {},
    )?;
    let wall = started.elapsed().as_secs_f64();
    if let Some(d) = &outcome.divergence {
        common::remove_run_files(&files);
        return Err(Diverged(format!(
            "{}: the simulation diverged at t = {} s ({} = {}); no file is kept: try a smaller integration.dt_s",
            scn.source.display(),
            d.t_s,
            d.what,
            d.value
        ))
        .into());
    }
    let cmp = if scn.is_bench() {
        summary::steady_comparisons(scn, &written.summary_log)
    } else {
        Vec::new()
    };
    let logged = logged(&written, every);
    let summary = RunSummary::new(scn, &outcome, logged, &cmp, wall);
    write_summary(&files, &summary).inspect_err(|_| common::remove_run_files(&files))?;
    Ok(DirRun {
        files,
        summary,
        outcome,
    })
}

/// The one-line account of a finished run.
fn print_run_line(scn: &Scenario, wall_s: f64, samples: usize) {
    // The explicit method has no coupled base substep, so no coupling scheme.
    let coupling = match scn.stepping.method {
        crate::sim::stepping::Method::Dopri5 => String::new(),
        _ => format!(", {:?} coupling", scn.base_coupling()),
    };
    println!(
        "{}: {} steps of {} s ({} substep(s){coupling}, {} engine) in {:.3} s wall, {} samples logged",
        scn.name,
        scn.n_steps(),
        scn.dt_s,
        scn.substeps,
        scn.engine.name(),
        wall_s,
        samples
    );
}

/// The run's accuracy line, and its warning on standard error.
fn print_accuracy(scn: &Scenario, accuracy: Option<&AccuracyReport>) {
    let (line, warning) = summary::accuracy_lines(scn, accuracy);
    println!("{line}");
    if let Some(w) = warning {
        eprintln!("warning: {w}");
    }
}

/// Runs `scn` logged every `every` steps, streaming its recording and CSV to `files` (and
/// `viewer`) as it goes, with the safety and task checks at every substep
/// ([`outcome::simulate`]); on an error no output file is left behind.
///
/// A run that diverges is not an error: its recording and CSV are completed up to the
/// divergence and its outcome says where it diverged (the caller marks the summary
/// incomplete). The verdict (known at the end) is logged to the recording as events at
/// `safety/violations` before it is finished ([`crate::report::safety_events`]); given the
/// unassisted reference run's hand path at every substep, the hand path deviation from it is
/// measured too. `on_frame_t_s` sees each logged frame's time (a progress bar), nothing else.
pub fn run_to_files(
    scn: &Scenario,
    files: &RunFiles,
    drawn: &[Vec<DrawnVisual>],
    viewer: Viewer,
    every: usize,
    reference_hand_m: Option<&[[f64; 3]]>,
    on_frame_t_s: &dyn Fn(f64),
) -> Result<(Written, RunOutcome)> {
    let every_u32 = u32::try_from(every).map_err(|_| {
        anyhow::anyhow!(
            "{}: output.log_every_n_steps: {every} steps is over the bound of {} steps",
            scn.source.display(),
            u32::MAX
        )
    })?;
    let mut writer = RunWriter::create(files, scn, drawn, viewer, every)?;
    let outcome = outcome::simulate(
        scn,
        Logging::Every(every_u32),
        &mut Watched::new(&mut writer, on_frame_t_s),
        reference_hand_m,
    )?;
    writer.log_events(&verdict_events(&outcome, ""))?;
    let mut written = writer.finish()?;
    written.safety = outcome.safety.clone();
    written.transparency = outcome.transparency;
    Ok((written, outcome))
}

/// One line on the protective stop of a run with faults: where it tripped and after how
/// long, or that it never did.
fn protective_stop_line(p: &crate::report::schema::ProtectiveStopJson) -> String {
    match (p.t_s, &p.joint, &p.check) {
        (Some(t), Some(joint), Some(check)) => format!(
            "protective stop: tripped at t = {t:.4} s on joint '{joint}' ({check}{}); every motor shorted {}",
            match (p.value, p.limit) {
                (Some(v), Some(l)) => format!(" {v:.4} beyond {l}"),
                _ => String::new(),
            },
            p.delay_s.map_or("before any fault fired".into(), |d| format!(
                "{:.1} ms after fault {}",
                1e3 * d,
                p.fault.unwrap_or(0)
            ))
        ),
        _ => format!(
            "protective stop: never tripped ({} control periods checked against [joints.NAME.limits])",
            p.periods_checked
        ),
    }
}

/// What the summary says of the frames and events a run's writer wrote (logged every
/// `every`-th step).
fn logged(written: &Written, every: usize) -> Logged {
    Logged {
        samples: written.samples,
        every,
        events_total: written.events_total,
        events: written
            .events
            .iter()
            .map(|e| EventJson {
                t_s: e.t_s,
                level: e.level.as_str().into(),
                text: e.text.clone(),
            })
            .collect(),
    }
}
