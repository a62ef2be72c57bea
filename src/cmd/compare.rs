//! `svasim compare`: one scenario once per actuator kind, all else equal, side by side.

use super::common::{self, prepare_out_dir};
use super::progress::Progress;
use crate::actuator::ActuatorKind;
use crate::analysis::compare;
use crate::format::record::{self, CsvStream};
use crate::format::spool::Spool;
use crate::report;
use crate::report::schema::CompareReport;
use crate::scenario;
use crate::sim::runner::{Frame, RunLog, Sink, SinkError};
use anyhow::{anyhow, bail, Result};
use compare::Variant;
use std::path::{Path, PathBuf};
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
    let scn = common::load_scenario(&args.scenario)?;
    common::refuse_closed_loop(&scn, "compare")?;
    for &k in kinds {
        compare::variant(&scn, k)?;
    }
    prepare_out_dir(out)?;
    let json_path = out.join(format!("{}.compare.json", scn.name));
    common::remove_previous(&[&json_path])?;
    let bar = progress.items("compare", kinds.len(), "variants");
    let csv_path = |k: ActuatorKind| out.join(format!("{}.{}.csv", scn.name, k.name()));
    let make = |k: ActuatorKind, v: &scenario::Scenario| {
        Ok(VariantFiles::create(&csv_path(k), out, &scn.name, k, v))
    };
    let mut variants = compare::run_into(&scn, kinds, &make, &|d, n| bar.done(d, n))?;
    drop(bar);
    for v in &mut variants {
        v.log.finish()?;
    }
    let rrd = out.join(format!("{}.rrd", scn.name));
    let mut events = Vec::new();
    for v in &variants {
        events.extend(report::verdict_events(&v.outcome, v.kind.name()));
        events.extend(report::protection_events(&scn, &v.outcome, v.kind.name()));
    }
    if scn.output.rrd {
        write_combined_rrd(&rrd, &mut variants, events)?;
    }
    record::write_json(&json_path, &CompareReport::new(&scn, &variants))?;
    print!("{}", compare::table(&scn, &variants));
    if scn.output.csv {
        for v in &variants {
            println!("wrote {}", csv_path(v.kind).display());
        }
    }
    if scn.output.rrd {
        println!("wrote {}", rrd.display());
    }
    println!("wrote {}", json_path.display());
    let outcomes: Vec<_> = variants.iter().map(|v| v.outcome.clone()).collect();
    Ok(common::exit_for(&scn, &outcomes))
}

/// Logged frames gathered before they are written: a bounded buffer, so that a comparison's
/// memory does not grow with the run's length.
const CHUNK_ROWS: usize = 1024;

/// A variant's logged frames streamed to its CSV, and to a spool of the same rows from which
/// the comparison's recording is written once every variant is done (the recording holds
/// the variants side by side on one timeline, which parallel runs cannot write as they go).
struct VariantFiles {
    csv_path: PathBuf,
    spool_dir: PathBuf,
    spool_name: String,
    prefix: &'static str,
    chunk: RunLog,
    /// Whether the scenario's `[output]` asks for the CSV, and for the recording (so the
    /// spool).
    want: (bool, bool),
    /// Opened at the first flush, when the columns are known (the patient's appear with
    /// its first sample); each `None` where `[output]` turns it off.
    files: Option<(Option<CsvStream>, Option<Spool>)>,
    /// The recording's series of this variant (entity paths under its prefix).
    specs: Vec<record::SeriesSpec>,
    /// The rows to record, once the variant is done.
    spool: Option<Spool>,
    /// With contact: the body regions and each pair's region (the run's contact columns).
    contact: Option<(Vec<String>, Vec<usize>)>,
    /// Per buffered frame, the largest contact force of each region, N.
    contact_rows: Vec<f64>,
    /// One frame's region forces (reused).
    contact_scratch: Vec<f64>,
}

impl VariantFiles {
    fn create(
        csv_path: &Path,
        dir: &Path,
        name: &str,
        kind: ActuatorKind,
        scn: &scenario::Scenario,
    ) -> Self {
        VariantFiles {
            csv_path: csv_path.to_owned(),
            spool_dir: dir.to_owned(),
            spool_name: format!("{name}.{}", kind.name()),
            prefix: kind.name(),
            chunk: RunLog::for_scenario(scn),
            want: (scn.output.csv, scn.output.rrd),
            files: None,
            specs: Vec::new(),
            spool: None,
            contact: scn.contact.as_ref().map(report::contact_regions),
            contact_rows: Vec::new(),
            contact_scratch: Vec::new(),
        }
    }

    /// Writes the gathered frames and empties the buffer.
    fn flush(&mut self) -> Result<()> {
        if self.chunk.times_s.is_empty() {
            return Ok(());
        }
        let cols = report::series_log(&self.chunk);
        let (csv, spool) = match &mut self.files {
            Some(files) => files,
            None if self.spool.is_some() => bail!(
                "{}: a frame after the variant's files were finished",
                self.csv_path.display()
            ),
            files @ None => {
                let contact_names: Vec<String> = self
                    .contact
                    .iter()
                    .flat_map(|(regions, _)| regions.iter())
                    .map(|r| format!("contact.{r}.force_n"))
                    .collect();
                let names: Vec<&str> = cols
                    .series
                    .iter()
                    .map(|s| s.csv_column.as_str())
                    .chain(contact_names.iter().map(String::as_str))
                    .collect();
                let csv = if self.want.0 {
                    Some(CsvStream::create(&self.csv_path, &names)?)
                } else {
                    None
                };
                let spool = if self.want.1 {
                    Some(Spool::create(
                        &self.spool_dir,
                        &self.spool_name,
                        names.len(),
                    )?)
                } else {
                    None
                };
                self.specs = report::series_log_prefixed(&self.chunk, self.prefix)
                    .series
                    .into_iter()
                    .map(|s| record::SeriesSpec {
                        entity_path: s.entity_path,
                        label: s.csv_column,
                        // One colour per variant: each compare plot overlays the
                        // variants of one quantity.
                        rgba: Some(report::actuator_rgba(self.prefix)),
                    })
                    .chain(
                        self.contact
                            .iter()
                            .flat_map(|(regions, _)| regions.iter())
                            .map(|r| record::SeriesSpec {
                                entity_path: format!(
                                    "{}/{}/{r}/force_n",
                                    self.prefix,
                                    report::CONTACTS
                                ),
                                label: format!("{}.contact.{r}.force_n", self.prefix),
                                rgba: Some(report::actuator_rgba(self.prefix)),
                            }),
                    )
                    .collect();
                files.insert((csv, spool))
            }
        };
        let n_regions = self.contact.as_ref().map_or(0, |(r, _)| r.len());
        let mut row = vec![0.0; cols.series.len() + n_regions];
        for (k, &t) in cols.times_s.iter().enumerate() {
            for (v, s) in row.iter_mut().zip(&cols.series) {
                *v = s.values[k];
            }
            row[cols.series.len()..]
                .copy_from_slice(&self.contact_rows[k * n_regions..(k + 1) * n_regions]);
            if let Some(csv) = csv {
                csv.row(t, &row)?;
            }
            if let Some(spool) = spool {
                spool.row(t, &row)?;
            }
        }
        self.chunk.times_s.clear();
        self.chunk.samples.clear();
        self.chunk.cuffs.clear();
        self.chunk.patient.clear();
        self.chunk.hand_m.clear();
        self.contact_rows.clear();
        Ok(())
    }

    /// Writes what is left, renames the CSV over its target and makes the spool readable.
    fn finish(&mut self) -> Result<()> {
        self.flush()?;
        let (csv, spool) = self
            .files
            .take()
            .ok_or_else(|| anyhow!("{}: the variant logged nothing", self.csv_path.display()))?;
        if let Some(csv) = csv {
            csv.finish()?;
        }
        if let Some(mut spool) = spool {
            if spool.width() != self.specs.len() {
                bail!(
                    "{}: {} recording series for {} columns",
                    self.csv_path.display(),
                    self.specs.len(),
                    spool.width()
                );
            }
            spool.rewind()?;
            self.spool = Some(spool);
        }
        Ok(())
    }
}

impl Sink for VariantFiles {
    fn frame(&mut self, frame: &Frame) -> Result<(), SinkError> {
        self.chunk.frame(frame)?;
        if let Some((regions, of_pair)) = &self.contact {
            report::contact_region_forces(
                of_pair,
                regions.len(),
                frame.contacts,
                &mut self.contact_scratch,
            );
            self.contact_rows.extend_from_slice(&self.contact_scratch);
        }
        if self.chunk.times_s.len() >= CHUNK_ROWS {
            self.flush()?;
        }
        Ok(())
    }
}

/// Rows sent to the recording before waiting for it to write them: the spool is read far
/// faster than rerun encodes, and the rows would otherwise pile up in its queue, in memory.
const ROWS_PER_FLUSH: usize = 4096;

/// The comparison's recording: every variant's series under `<actuator>/…` on one timeline
/// (a variant that diverged stops early: its series end there), and the events, read from
/// the variants' spools row by row.
fn write_combined_rrd(
    path: &Path,
    variants: &mut [Variant<VariantFiles>],
    mut events: Vec<record::TextEvent>,
) -> Result<()> {
    let widths: Vec<usize> = variants.iter().map(|v| v.log.specs.len()).collect();
    let prefixes: Vec<&str> = variants.iter().map(|v| v.log.prefix).collect();
    // A contact region gets a plot only if some variant touched it: runaway_strike has
    // seven regions and one strike, on the chest.
    let touched: Vec<&str> = variants
        .iter()
        .filter_map(|v| Some((v.outcome.safety.as_ref()?, v.log.contact.as_ref()?)))
        .flat_map(|(safety, (regions, of_pair))| {
            safety
                .contacts
                .iter()
                .zip(of_pair)
                .filter(|(m, _)| m.first_t_s.is_some())
                .map(|(_, &r)| regions[r].as_str())
        })
        .collect();
    let contact_root = format!("{}/", report::CONTACTS);
    let quantities: Vec<String> = variants.first().map_or(Vec::new(), |v| {
        let prefix = format!("{}/", v.log.prefix);
        v.log
            .specs
            .iter()
            .filter_map(|s| s.entity_path.strip_prefix(&prefix))
            .filter(|q| {
                q.strip_prefix(&contact_root)
                    .and_then(|r| r.strip_suffix("/force_n"))
                    .is_none_or(|r| touched.contains(&r))
            })
            .map(str::to_string)
            .collect()
    });
    let layout = record::RecordingLayout {
        blueprint: Some(report::compare_layout(&prefixes, &quantities)),
        series: variants
            .iter()
            .flat_map(|v| v.log.specs.iter().cloned())
            .collect(),
        expected_rows: variants
            .iter()
            .map(|v| v.log.spool.as_ref().map_or(0, Spool::rows))
            .max(),
        ..Default::default()
    };
    let rows = layout.expected_rows.unwrap_or(0);
    let target = record::RrdTarget {
        file: Some(path.to_owned()),
        ..Default::default()
    };
    let mut stream = record::RrdStream::create(&target, "svasim", "svasim", &layout)?;
    // Each event at the first row at or after its time, as `record::write_rrd` places it.
    events.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
    let mut pending = events.iter().peekable();
    let mut row = vec![f64::NAN; widths.iter().sum()];
    for k in 0..rows {
        let mut t_s = None;
        let mut at = 0;
        for (v, &w) in variants.iter_mut().zip(&widths) {
            let cells = &mut row[at..at + w];
            let spool = v
                .log
                .spool
                .as_mut()
                .ok_or_else(|| anyhow!("{}: a variant's rows are missing", path.display()))?;
            match spool.next(cells)? {
                Some(t) => {
                    t_s.get_or_insert(t);
                }
                None => cells.fill(f64::NAN),
            }
            at += w;
        }
        let t_s = t_s.ok_or_else(|| anyhow!("{}: row {k} of {rows} is missing", path.display()))?;
        while let Some(e) = pending.next_if(|e| e.t_s <= t_s) {
            stream.event(&e.entity_path, k as i64, e.t_s, e.level, &e.text)?;
        }
        stream.push(k as i64, t_s, &row, &[], &[])?;
        if (k + 1).is_multiple_of(ROWS_PER_FLUSH) {
            stream.flush()?;
        }
    }
    for e in pending {
        stream.event(&e.entity_path, rows as i64, e.t_s, e.level, &e.text)?;
    }
    stream.finish()?;
    Ok(())
}
