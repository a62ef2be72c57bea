//! `svasim workprec`: error against an independent reference vs wall time, per stepping
//! method and step.

use super::common;
use super::progress::Progress;
use crate::analysis::workprec;
use crate::format::record;
use crate::scenario;
use crate::sim::stepping::Method;
use anyhow::Result;
use std::path::PathBuf;
use std::process::ExitCode;

/// A stepping method of `--methods`, for clap.
fn method(s: &str) -> Result<Method, String> {
    workprec::parse_method(s.trim()).map_err(|e| format!("{e:#}"))
}

/// The command line of `svasim workprec`.
#[derive(Debug, Clone, clap::Args)]
#[command(allow_negative_numbers = true)]
pub struct Args {
    /// The scenario file (TOML) of a free arm or one driven by open-loop SVAs, e.g.
    /// scenarios/chain7_release.toml or scenarios/chain7_sva.toml.
    pub scenario: PathBuf,
    /// Comma-separated methods: euler, extrapolated-K (K = 2..8; 5 is the default method),
    /// adaptive-TOL, dopri5.
    #[arg(
        long,
        value_delimiter = ',',
        value_parser = method,
        default_value = "euler,extrapolated-2,extrapolated-4,extrapolated-5,extrapolated-6,adaptive-1e-8"
    )]
    pub methods: Vec<Method>,
    /// Comma-separated steps, s (each a multiple of the smallest).
    #[arg(
        long,
        value_delimiter = ',',
        value_parser = common::positive_seconds,
        default_value = "0.008,0.004,0.002,0.001,0.0005,0.00025"
    )]
    pub dts: Vec<f64>,
    /// The reference's RK4 step, s.
    #[arg(long, default_value_t = 1e-5)]
    pub reference_step_s: f64,
    /// Timed repetitions per row (the median is reported).
    #[arg(long, default_value_t = 3, value_parser = super::common::repeat_count)]
    pub repeat: usize,
    /// Output folder.
    #[arg(long, default_value = "runs")]
    pub out: PathBuf,
    /// Also write the report's JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Only write the reference trajectory (CSV, one row per ms) here and stop.
    #[arg(long)]
    pub export_reference: Option<PathBuf>,
    /// Comma-separated multibody engines (articulated, rapier) to measure, each against the
    /// same reference; with more than one, each row's method is named `ENGINE/METHOD`.
    /// Default: the scenario's `[integration] engine`.
    #[arg(long, value_delimiter = ',', value_parser = common::engine_kind)]
    pub engines: Vec<crate::physics::EngineKind>,
}

/// Runs the command.
pub fn exec(args: &Args, progress: Progress) -> Result<ExitCode> {
    let (reference_step_s, out) = (args.reference_step_s, args.out.as_path());
    let scn = common::load_scenario(&args.scenario)?;
    if !(reference_step_s > 0.0 && reference_step_s.is_finite()) {
        anyhow::bail!("--reference-step-s must be positive, not {reference_step_s}");
    }
    // The reference's RK4 steps and the runs at the shortest step are bounded as a
    // scenario's own steps are.
    let bounded = |what: &str, step_s: f64| -> Result<()> {
        scenario::bounds::check_run_size(&scn.source, scn.duration_s, step_s, 1)
            .map_err(|e| anyhow::anyhow!("{}: {what}: {}", scn.source.display(), e.reason))
    };
    bounded("--reference-step-s", reference_step_s)?;
    let dt_min = args.dts.iter().copied().fold(f64::INFINITY, f64::min);
    bounded("--dts", dt_min)?;
    if let Some(p) = &args.export_reference {
        workprec::write_reference_csv(&scn, 1e-3, reference_step_s, p)?;
        println!(
            "reference trajectory (RNEA + RK4 at {reference_step_s} s, every 1 ms) written to {}",
            p.display()
        );
        return Ok(ExitCode::SUCCESS);
    }
    let (methods, dts) = (&args.methods, &args.dts);
    let engines = if args.engines.is_empty() {
        vec![scn.engine]
    } else {
        args.engines.clone()
    };
    common::distinct(&engines, "--engines", |e| e.name())?;
    common::prepare_out_dir(out)?;
    // An earlier report of the same name must not stand beside an interrupted or failed one.
    let previous = workprec::Report::paths(out, &scn.name);
    common::remove_previous(&previous.iter().map(|p| p.as_path()).collect::<Vec<_>>())?;
    let per_engine = 2 + methods.len() * dts.len();
    let bar = progress.items("workprec", engines.len() * per_engine, "runs");
    let mut report: Option<workprec::Report> = None;
    for (k, &engine) in engines.iter().enumerate() {
        let mut s = scn.clone();
        s.engine = engine;
        let mut r = workprec::measure_with_progress(
            &s,
            methods,
            dts,
            reference_step_s,
            args.repeat,
            Some(out),
            &|d, _| bar.done(k * per_engine + d, engines.len() * per_engine),
        )?;
        if engines.len() > 1 {
            for row in &mut r.rows {
                row.method = format!("{}/{}", engine.name(), row.method);
            }
        }
        match report.as_mut() {
            None => report = Some(r),
            Some(all) => all.rows.extend(r.rows),
        }
    }
    drop(bar);
    let report = report.expect("at least one engine");
    let mut written = report.write(out)?;
    if let Some(p) = &args.json {
        let text = serde_json::to_string_pretty(&report.json())?;
        record::write_text(p, &text)?;
        written.push(p.clone());
    }
    // Printed once the files are complete (a closed pipe ends the process by SIGPIPE).
    print!("{}", report.table());
    for p in written {
        println!("wrote {}", p.display());
    }
    Ok(ExitCode::SUCCESS)
}
