//! `svasim population`: the scenario's `[population]` sampled, every run judged, the table
//! and the pass rates with their Wilson intervals.

use super::common::{self, prepare_out_dir};
use super::progress::Progress;
use crate::analysis::population::{self, Plan, Shard};
use crate::format::record;
use crate::report::schema::{PopulationReport, ShardJson};
use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// The command line of `svasim population`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// The scenario file (TOML) with a [population] table.
    pub scenario: PathBuf,
    /// Output folder.
    #[arg(long, default_value = "runs")]
    pub out: PathBuf,
    /// Worker threads (default: every core, or RAYON_NUM_THREADS); the table is the same
    /// whatever the count.
    #[arg(long, value_parser = workers)]
    pub workers: Option<usize>,
    /// Run only shard K of N (runs r with r % N = K - 1), writing
    /// <name>.population.shard-K-of-N.csv and .json for `svasim merge`.
    #[arg(long, value_parser = Shard::parse)]
    pub shard: Option<Shard>,
}

/// Most `--workers`.
pub const MAX_WORKERS: usize = 1024;

fn workers(s: &str) -> Result<usize, String> {
    match s.trim().parse::<usize>() {
        Ok(n) if (1..=MAX_WORKERS).contains(&n) => Ok(n),
        _ => Err(format!(
            "'{s}' is not a whole number of workers from 1 to {MAX_WORKERS}"
        )),
    }
}

/// The table and summary paths of a population (or of its shard) in `out`.
pub fn output_paths(out: &Path, name: &str, shard: Option<Shard>) -> (PathBuf, PathBuf) {
    let stem = match shard {
        None => format!("{name}.population"),
        Some(s) => format!("{name}.population.shard-{}-of-{}", s.index, s.count),
    };
    (
        out.join(format!("{stem}.csv")),
        out.join(format!("{stem}.json")),
    )
}

/// The Parquet table beside the CSV one: the same name with `.parquet`.
pub fn parquet_path(csv: &Path) -> PathBuf {
    csv.with_extension("parquet")
}

/// Writes the table (CSV, then the same as Parquet) and then its summary (the summary last: on its failure the table goes
/// too), the summary computed from the table's text as `svasim merge` computes it.
pub fn write_outputs(
    csv: &Path,
    json: &Path,
    table: &record::CsvTable,
    report: impl FnOnce(&population::Summary) -> PopulationReport,
    parameters: &[String],
    grid: &[String],
) -> Result<population::Summary> {
    let rows = population::text_rows(table);
    let summary = population::summarise(&table.header, &rows, parameters, grid)
        .map_err(|e| anyhow::anyhow!("{}: {e}", csv.display()))?;
    let parquet = parquet_path(csv);
    common::remove_previous(&[&parquet])?;
    record::write_table(csv, table)?;
    let types = population::column_types(&table.header, &rows, parameters, grid);
    record::write_parquet(&parquet, &table.header, &types, &rows)
        .map_err(anyhow::Error::from)
        .and_then(|()| record::write_json(json, &report(&summary)).map_err(Into::into))
        .inspect_err(|_| {
            let _ = std::fs::remove_file(csv);
            let _ = std::fs::remove_file(&parquet);
        })?;
    Ok(summary)
}

/// Writes the table of `plan` (or of its `shard`) to `csv`, the same as Parquet beside it,
/// and its summary to `json`; the summary.
pub fn write_study(
    plan: &Plan,
    shard: Option<Shard>,
    csv: &Path,
    json: &Path,
    table: &record::CsvTable,
) -> Result<population::Summary> {
    let parameters: Vec<String> = plan.spec.parameters.iter().map(|p| p.key.clone()).collect();
    let grid: Vec<String> = plan.spec.grid.iter().map(|a| a.key.clone()).collect();
    let shard_json = shard.map(|s| ShardJson {
        index: s.index,
        count: s.count,
    });
    write_outputs(
        csv,
        json,
        table,
        |s| PopulationReport::new(plan, shard_json, table.rows.len(), s),
        &parameters,
        &grid,
    )
}

/// Runs the command.
pub fn exec(args: &Args, progress: Progress) -> Result<ExitCode> {
    let path = args.scenario.as_path();
    let plan = Plan::new(path)?;
    common::warn_over_default(&plan.base);
    let pool = match args.workers {
        Some(n) => rayon::ThreadPoolBuilder::new().num_threads(n).build(),
        None => rayon::ThreadPoolBuilder::new().build(),
    }
    .context("cannot start the worker threads")?;
    let shard = args.shard.unwrap_or(Shard::WHOLE);
    if shard.index > plan.runs() {
        bail!(
            "{}: --shard {}/{}: the study has {} runs, so this shard would hold none",
            path.display(),
            shard.index,
            shard.count,
            plan.runs()
        );
    }
    // Every run resolved before anything is created or run: a bad sample costs no run.
    pool.install(|| plan.validate(shard))?;
    prepare_out_dir(&args.out)?;
    let (csv, json) = output_paths(&args.out, &plan.base.name, args.shard);
    common::remove_previous(&[&json, &csv])?;
    let n = shard.runs(plan.runs()).count();
    let bar = progress.items("population", n, "runs");
    let started = std::time::Instant::now();
    let rows = pool.install(|| plan.run(shard, &|d, n| bar.done(d, n)))?;
    let wall_s = started.elapsed().as_secs_f64();
    drop(bar);
    let table = population::table(path, &rows)?;
    let summary = write_study(&plan, args.shard, &csv, &json, &table)?;
    // Printed once the files are complete (a closed pipe ends the process by SIGPIPE).
    print!("{}", summary.render());
    let threads = pool.current_num_threads();
    println!(
        "{n} runs in {wall_s:.2} s on {threads} worker(s): {:.2} runs/s, {:.2} runs/s per worker",
        n as f64 / wall_s,
        n as f64 / wall_s / threads as f64
    );
    println!(
        "wrote {}\nwrote {}\nwrote {}",
        csv.display(),
        parquet_path(&csv).display(),
        json.display()
    );
    let diverged = summary.cells.iter().map(|c| c.diverged).sum::<usize>();
    if diverged > 0 {
        eprintln!(
            "error: {}: {diverged} run(s) diverged (verdict FAIL; their rows say complete = false; check the sampled ranges, or try a smaller integration.dt_s)",
            path.display()
        );
        return Ok(ExitCode::from(common::EXIT_DIVERGED));
    }
    Ok(ExitCode::SUCCESS)
}
