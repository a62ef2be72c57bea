//! `svasim sweep`: the parameter grid of a scenario's `[sweep]`, one run per point.

use super::common::{self, prepare_out_dir};
use super::progress::Progress;
use crate::analysis::sweep;
use crate::format::record;
use crate::report::schema::SweepReport;
use anyhow::Result;
use std::path::PathBuf;
use std::process::ExitCode;

/// The command line of `svasim sweep`.
#[derive(Debug, Clone, clap::Args)]
#[command(allow_negative_numbers = true)]
pub struct Args {
    /// The scenario file (TOML) with a [sweep] table.
    pub scenario: PathBuf,
    /// Output folder.
    #[arg(long, default_value = "runs")]
    pub out: PathBuf,
}

/// Runs the command.
pub fn exec(args: &Args, progress: Progress) -> Result<ExitCode> {
    let (path, out) = (args.scenario.as_path(), args.out.as_path());
    // Resolve the whole grid before creating anything, so a bad point costs no run.
    let (base, points) = sweep::expand(path)?;
    common::warn_over_default(&base);
    // (A key swept twice is refused when the scenario is resolved: scenario::bounds.)
    prepare_out_dir(out)?;
    let csv = out.join(format!("{}.sweep.csv", base.name));
    let json = out.join(format!("{}.sweep.json", base.name));
    common::remove_previous(&[&json, &csv])?;
    let bar = progress.items("sweep", points.len(), "points");
    let result = sweep::run_with_progress(path, &|d, n| bar.done(d, n))?;
    drop(bar);
    record::write_table(&csv, &result.csv())?;
    // The report last: on its failure the table of this sweep goes too.
    record::write_json(&json, &SweepReport::new(&result)).inspect_err(|_| {
        let _ = std::fs::remove_file(&csv);
    })?;
    // Printed once the files are complete: a reader that closes the pipe early ends the
    // process (SIGPIPE) without leaving a half-written output.
    print!("{}", result.table());
    println!("wrote {}\nwrote {}", csv.display(), json.display());
    let outcomes: Vec<_> = result.points.iter().map(|p| p.outcome.clone()).collect();
    Ok(common::exit_for(&base, &outcomes))
}
