//! `svasim sweep`: the parameter grid of a scenario's `[sweep]`, one run per point.

use super::common::{self, prepare_out_dir};
use super::progress::Progress;
use crate::analysis::sweep;
use crate::format::record;
use crate::report::schema::SweepReport;
use anyhow::{bail, Result};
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
    /// Run only shard K of N (points i with i % N = K - 1), writing
    /// <name>.sweep.shard-K-of-N.csv and .json for `svasim merge`.
    #[arg(long, value_parser = crate::analysis::population::Shard::parse)]
    pub shard: Option<crate::analysis::population::Shard>,
}

/// Runs the command.
pub fn exec(args: &Args, progress: Progress) -> Result<ExitCode> {
    let (path, out) = (args.scenario.as_path(), args.out.as_path());
    // Resolve the whole grid before creating anything, so a bad point costs no run.
    let (base, points) = sweep::expand(path)?;
    common::warn_over_default(&base);
    // (A key swept twice is refused when the scenario is resolved: scenario::bounds.)
    prepare_out_dir(out)?;
    let stem = match args.shard {
        None => format!("{}.sweep", base.name),
        Some(s) => {
            if base.sweep.as_ref().is_some_and(|s| s.reference.is_some()) {
                bail!(
                    "{}: sweep.reference: --shard: a reference table needs the whole grid in one run",
                    path.display()
                );
            }
            if s.index > points.len() {
                bail!(
                    "{}: --shard {}/{}: the grid has {} points, so this shard would hold none",
                    path.display(),
                    s.index,
                    s.count,
                    points.len()
                );
            }
            format!("{}.sweep.shard-{}-of-{}", base.name, s.index, s.count)
        }
    };
    let csv = out.join(format!("{stem}.csv"));
    let json = out.join(format!("{stem}.json"));
    common::remove_previous(&[&json, &csv])?;
    let shard = args
        .shard
        .unwrap_or(crate::analysis::population::Shard::WHOLE);
    let n = shard.runs(points.len()).count();
    let total = points.len();
    drop(points);
    let bar = progress.items("sweep", n, "points");
    let result = sweep::run_shard(path, shard, &|d, n| bar.done(d, n))?;
    drop(bar);
    let mut report = SweepReport::new(&result);
    if let Some(s) = args.shard {
        report.shard = Some(crate::report::schema::ShardJson {
            index: s.index,
            count: s.count,
        });
        report.grid_points = Some(total);
    }
    record::write_table(&csv, &result.csv())?;
    // The report last: on its failure the table of this sweep goes too.
    record::write_json(&json, &report).inspect_err(|_| {
        let _ = std::fs::remove_file(&csv);
    })?;
    // Printed once the files are complete: a reader that closes the pipe early ends the
    // process (SIGPIPE) without leaving a half-written output.
    print!("{}", result.table());
    println!("wrote {}\nwrote {}", csv.display(), json.display());
    let outcomes: Vec<_> = result.points.iter().map(|p| p.outcome.clone()).collect();
    Ok(common::exit_for(&base, &outcomes))
}
