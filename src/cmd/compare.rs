//! `svasim compare`: one scenario once per actuator kind, all else equal, side by side.

use super::common::{self, prepare_out_dir};
use super::progress::Progress;
use crate::actuator::ActuatorKind;
use crate::analysis::compare;
use crate::format::record::{self, SeriesLog};
use crate::report;
use crate::report::schema::CompareReport;
use crate::scenario;
use anyhow::Result;
use std::path::PathBuf;
use std::process::ExitCode;

/// The command line of `svasim compare`.
#[derive(Debug, Clone, clap::Args)]
#[command(allow_negative_numbers = true)]
pub struct Args {
    /// The scenario file (TOML).
    pub scenario: PathBuf,
    /// Comma-separated actuator kinds: sva, stiff, sea, ideal, none.
    #[arg(
        long,
        value_delimiter = ',',
        value_parser = common::actuator_kind,
        default_value = "sva,stiff,sea,ideal"
    )]
    pub actuators: Vec<ActuatorKind>,
    /// Output folder.
    #[arg(long, default_value = "runs")]
    pub out: PathBuf,
}

/// Runs the command.
pub fn exec(args: &Args, progress: Progress) -> Result<ExitCode> {
    let (kinds, out) = (&args.actuators, args.out.as_path());
    common::distinct_kinds(kinds)?;
    let scn = scenario::load(&args.scenario)?;
    common::refuse_closed_loop(&scn, "compare")?;
    for &k in kinds {
        compare::variant(&scn, k)?;
    }
    // Each variant keeps every substep's joint samples for its metrics, all variants at once.
    let substeps = (scn.n_steps() as u64).saturating_mul(u64::from(scn.substeps));
    let row =
        (std::mem::size_of::<crate::sim::runner::JointSample>() * scn.joints.len() + 64) as u64;
    scenario::bounds::check_in_memory(
        &scn.source,
        "compare",
        substeps.saturating_mul(kinds.len() as u64),
        row,
    )?;
    prepare_out_dir(out)?;
    let json_path = out.join(format!("{}.compare.json", scn.name));
    common::remove_previous(&[&json_path])?;
    let bar = progress.items("compare", kinds.len(), "variants");
    let variants = compare::run_with_progress(&scn, kinds, &|d, n| bar.done(d, n))?;
    drop(bar);
    let mut columns = SeriesLog::default();
    for v in &variants {
        let cols = report::series_log_prefixed(&v.log, v.kind.name());
        record::write_csv(
            &out.join(format!("{}.{}.csv", scn.name, v.kind.name())),
            &report::series_log(&v.log),
        )?;
        // Variants that diverged stop early: the recording's times are the longest run's.
        if cols.times_s.len() > columns.times_s.len() {
            columns.times_s = cols.times_s;
        }
        columns.series.extend(cols.series);
        columns
            .events
            .extend(report::verdict_events(&v.outcome, v.kind.name()));
        columns
            .events
            .extend(report::protection_events(&scn, &v.outcome, v.kind.name()));
    }
    let n = columns.times_s.len();
    for s in &mut columns.series {
        s.values.resize(n, f64::NAN);
    }
    let rrd = out.join(format!("{}.rrd", scn.name));
    record::write_rrd(&rrd, "svasim", &columns)?;
    record::write_json(&json_path, &CompareReport::new(&scn, &variants))?;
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
    Ok(common::exit_for(&scn, &outcomes))
}
