//! `svasim merge`: shard tables of `svasim population --shard K/N` joined into the table
//! and summary a single run writes, byte for byte; a missing, repeated, foreign or
//! incomplete shard, or a run out of place, is refused.

use super::population::write_outputs;
use crate::analysis::population::Shard;
use crate::format::record::{self, Cell, CsvTable};
use crate::report::schema::PopulationReport;
use anyhow::{bail, Result};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// The command line of `svasim merge`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// The merged table (`….csv`); its summary goes beside it as `….json`.
    pub out: PathBuf,
    /// The shard tables (`<name>.population.shard-K-of-N.csv`), each with its `.json`
    /// summary beside it, in any order.
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
}

struct ShardTable {
    path: PathBuf,
    report: PopulationReport,
    shard: Shard,
    header: Vec<String>,
    rows: Vec<Vec<String>>,
}

fn read_shard(csv: &Path) -> Result<ShardTable> {
    let json = csv.with_extension("json");
    let text = match crate::util::files::read_text_bounded(&json, 1 << 30, "a shard summary") {
        Ok(t) => t,
        Err(e) => bail!(
            "{}: no readable summary beside it ({}: {e}): the shard did not finish, or this is not a shard table",
            csv.display(),
            json.display()
        ),
    };
    let report: PopulationReport = serde_json::from_str(&text).map_err(|e| {
        anyhow::anyhow!(
            "{}: not a population shard summary: {}",
            json.display(),
            e.to_string().replace('\n', " ")
        )
    })?;
    let Some(s) = report.shard else {
        bail!(
            "{}: a whole study's summary, not a shard's (it has no \"shard\")",
            json.display()
        );
    };
    let shard = Shard::parse(&format!("{}/{}", s.index, s.count))
        .map_err(|e| anyhow::anyhow!("{}: shard: {e}", json.display()))?;
    let mut records = record::read_csv(csv)?.into_iter();
    let Some(head) = records.next() else {
        bail!("{}: empty table", csv.display());
    };
    let header: Vec<String> = head.iter().map(str::to_string).collect();
    let rows: Vec<Vec<String>> = records
        .map(|r| {
            if r.len() != header.len() {
                bail!(
                    "{}: line {}: {} cells for {} columns",
                    csv.display(),
                    r.line(),
                    r.len(),
                    header.len()
                );
            }
            Ok(r.iter().map(str::to_string).collect())
        })
        .collect::<Result<_>>()?;
    Ok(ShardTable {
        path: csv.to_path_buf(),
        report,
        shard,
        header,
        rows,
    })
}

/// Whether the summary beside `csv` is a sweep's (it names its `"sweep"`).
fn is_sweep_shard(csv: &Path) -> bool {
    std::fs::read_to_string(csv.with_extension("json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .is_some_and(|v| v.get("sweep").is_some())
}

/// The table of `csv`: header and rows as text.
fn read_table(csv: &Path) -> Result<(Vec<String>, Vec<Vec<String>>)> {
    let mut records = record::read_csv(csv)?.into_iter();
    let Some(head) = records.next() else {
        bail!("{}: empty table", csv.display());
    };
    let header: Vec<String> = head.iter().map(str::to_string).collect();
    let rows = records
        .map(|r| r.iter().map(str::to_string).collect())
        .collect();
    Ok((header, rows))
}

fn text_cell(c: &str) -> Cell {
    if c.is_empty() {
        Cell::Empty
    } else {
        Cell::Text(c.to_string())
    }
}

/// `svasim sweep --shard` tables: point `i` is row `i / N` of shard `i % N + 1`.
fn merge_sweep(args: &Args) -> Result<ExitCode> {
    use crate::report::schema::SweepReport;
    struct Part {
        path: PathBuf,
        report: SweepReport,
        header: Vec<String>,
        rows: Vec<Vec<String>>,
    }
    let mut parts = Vec::new();
    for csv in &args.files {
        let json = csv.with_extension("json");
        let text = std::fs::read_to_string(&json).map_err(|e| {
            anyhow::anyhow!(
                "{}: no readable summary beside it ({}: {e}): the shard did not finish",
                csv.display(),
                json.display()
            )
        })?;
        let report: SweepReport = serde_json::from_str(&text).map_err(|e| {
            anyhow::anyhow!(
                "{}: not a sweep shard summary: {}",
                json.display(),
                e.to_string().replace('\n', " ")
            )
        })?;
        if report.shard.is_none() || report.grid_points.is_none() {
            bail!("{}: a whole sweep's summary, not a shard's", json.display());
        }
        let (header, rows) = read_table(csv)?;
        parts.push(Part {
            path: csv.clone(),
            report,
            header,
            rows,
        });
    }
    let first = &parts[0];
    let (count, total) = (
        first.report.shard.map_or(1, |s| s.count),
        first.report.grid_points.unwrap_or(0),
    );
    let mut slots: Vec<Option<&Part>> = vec![None; count];
    for p in &parts {
        let s = p
            .report
            .shard
            .unwrap_or(crate::report::schema::ShardJson { index: 0, count: 0 });
        if p.report.sweep != first.report.sweep
            || p.report.keys != first.report.keys
            || s.count != count
            || p.report.grid_points != Some(total)
            || s.index == 0
            || s.index > count
        {
            bail!(
                "{}: shard {}/{} of another sweep than {}: name, keys, grid and shard count must agree",
                p.path.display(),
                s.index,
                s.count,
                first.path.display()
            );
        }
        if p.header != first.header {
            bail!(
                "{}: its columns differ from those of {}",
                p.path.display(),
                first.path.display()
            );
        }
        let expected = (s.index - 1..total).step_by(count).count();
        if p.rows.len() != expected || p.report.points.len() != expected {
            bail!(
                "{}: {} rows where shard {}/{count} holds {expected} points",
                p.path.display(),
                p.rows.len(),
                s.index
            );
        }
        let slot = &mut slots[s.index - 1];
        if let Some(other) = slot {
            bail!(
                "{}: shard {}/{count} given twice (also {}): its points would be duplicated",
                p.path.display(),
                s.index,
                other.path.display()
            );
        }
        *slot = Some(p);
    }
    if let Some(k) = slots.iter().position(Option::is_none) {
        bail!(
            "{}: shard {}/{count} is missing: its points would be missing from the table",
            args.out.display(),
            k + 1
        );
    }
    let slots: Vec<&Part> = slots.into_iter().flatten().collect();
    let mut table = CsvTable::new(first.header.clone());
    let mut points = Vec::with_capacity(total);
    for i in 0..total {
        let p = slots[i % count];
        table.push(p.rows[i / count].iter().map(|c| text_cell(c)).collect());
        points.push(p.report.points[i / count].clone());
    }
    let report = SweepReport {
        complete: points.iter().all(|p| p.complete),
        points,
        shard: None,
        grid_points: None,
        ..first.report.clone()
    };
    let csv = args.out.clone();
    let json = csv.with_extension("json");
    crate::cmd::common::remove_previous(&[&json, &csv])?;
    record::write_table(&csv, &table)?;
    record::write_json(&json, &report).inspect_err(|_| {
        let _ = std::fs::remove_file(&csv);
    })?;
    println!(
        "merged {count} shards, {total} points\nwrote {}\nwrote {}",
        csv.display(),
        json.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// Runs the command.
pub fn exec(args: &Args) -> Result<ExitCode> {
    if args.out.extension().and_then(|e| e.to_str()) != Some("csv") {
        bail!(
            "{}: the merged table's name must end in .csv (its summary is written beside it as .json)",
            args.out.display()
        );
    }
    if is_sweep_shard(&args.files[0]) {
        return merge_sweep(args);
    }
    let shards = args
        .files
        .iter()
        .map(|f| read_shard(f))
        .collect::<Result<Vec<_>>>()?;
    let first = &shards[0];
    let count = first.shard.count;
    // The study each shard belongs to: everything in its summary but its own share.
    let study = |r: &PopulationReport| {
        (
            r.population.clone(),
            r.seed,
            r.size,
            r.runs,
            r.parameters.clone(),
            r.grid.clone(),
        )
    };
    let mut slots: Vec<Option<&ShardTable>> = vec![None; count];
    for s in &shards {
        if study(&s.report) != study(&first.report) || s.shard.count != count {
            bail!(
                "{}: shard {}/{} of another study than {} (shard {}/{}): name, seed, size, runs, parameters, grid and shard count must agree",
                s.path.display(),
                s.shard.index,
                s.shard.count,
                first.path.display(),
                first.shard.index,
                count
            );
        }
        if s.header != first.header {
            bail!(
                "{}: its columns differ from those of {}",
                s.path.display(),
                first.path.display()
            );
        }
        let slot = &mut slots[s.shard.index - 1];
        if let Some(other) = slot {
            bail!(
                "{}: shard {}/{count} given twice (also {}): its runs would be duplicated",
                s.path.display(),
                s.shard.index,
                other.path.display()
            );
        }
        *slot = Some(s);
    }
    if let Some(k) = slots.iter().position(Option::is_none) {
        bail!(
            "{}: shard {}/{count} is missing: its runs would be missing from the table",
            args.out.display(),
            k + 1
        );
    }
    let run_col = first
        .header
        .iter()
        .position(|h| h == "run")
        .ok_or_else(|| anyhow::anyhow!("{}: no column 'run'", first.path.display()))?;
    let total = first.report.runs;
    let mut merged: Vec<Option<&Vec<String>>> = vec![None; total];
    for s in slots.iter().flatten() {
        let expected: Vec<usize> = s.shard.runs(total).collect();
        for (i, row) in s.rows.iter().enumerate() {
            let r: usize = row[run_col].parse().map_err(|_| {
                anyhow::anyhow!(
                    "{}: row {}: run '{}' is not a run index",
                    s.path.display(),
                    i + 1,
                    row[run_col]
                )
            })?;
            if expected.get(i) != Some(&r) {
                bail!(
                    "{}: row {}: run {r} where shard {}/{count} holds run {} (a table edited, truncated or from another shard)",
                    s.path.display(),
                    i + 1,
                    s.shard.index,
                    expected.get(i).map_or("none".into(), |e| e.to_string())
                );
            }
            merged[r] = Some(row);
        }
        if s.rows.len() != expected.len() || s.report.rows != expected.len() {
            bail!(
                "{}: {} rows where shard {}/{count} holds {} runs: runs are missing",
                s.path.display(),
                s.rows.len(),
                s.shard.index,
                expected.len()
            );
        }
    }
    let table = CsvTable::from_text_rows(first.header.clone(), merged.iter().flatten().copied());
    let csv = args.out.clone();
    let json = csv.with_extension("json");
    crate::cmd::common::remove_previous(&[&json, &csv])?;
    let report = first.report.clone();
    let (parameters, grid) = (report.parameters.clone(), report.grid.clone());
    let summary = write_outputs(
        &csv,
        &json,
        &table,
        |s| PopulationReport {
            shard: None,
            rows: total,
            complete: s.complete,
            cells: s
                .cells
                .iter()
                .map(crate::report::schema::PopulationCellJson::new)
                .collect(),
            worst: s
                .worst
                .iter()
                .map(crate::report::schema::WorstCaseJson::new)
                .collect(),
            ..report
        },
        &parameters,
        &grid,
    )?;
    print!("{}", summary.render());
    println!(
        "merged {} shards, {total} runs\nwrote {}\nwrote {}\nwrote {}",
        count,
        csv.display(),
        super::population::parquet_path(&csv).display(),
        json.display()
    );
    Ok(ExitCode::SUCCESS)
}
