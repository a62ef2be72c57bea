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
    // The CSV names a column after each axis: a key swept twice would give two columns of
    // one name, which the CSV writer refuses; say so now rather than after every run.
    if let Some(grid) = &base.sweep {
        let mut seen = std::collections::HashSet::new();
        if let Some(a) = grid.axis.iter().find(|a| !seen.insert(a.key.as_str())) {
            anyhow::bail!(
                "{}: sweep.axis: the key '{}' is swept twice (one axis per key)",
                path.display(),
                a.key
            );
        }
    }
    prepare_out_dir(out)?;
    let bar = progress.items("sweep", points.len(), "points");
    let result = sweep::run_with_progress(path, &|d, n| bar.done(d, n))?;
    drop(bar);
    print!("{}", result.table());
    let csv = out.join(format!("{}.sweep.csv", result.name));
    let json = out.join(format!("{}.sweep.json", result.name));
    record::write_table(&csv, &result.csv())?;
    record::write_json(&json, &SweepReport::new(&result))?;
    println!("wrote {}\nwrote {}", csv.display(), json.display());
    let outcomes: Vec<_> = result.points.iter().map(|p| p.outcome.clone()).collect();
    Ok(common::exit_for(&base, &outcomes))
}
