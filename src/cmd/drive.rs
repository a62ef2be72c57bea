//! `svasim drive`: the scenario's controllers against a driver through the safety layer.

use super::common::{self, prepare_out_dir};
use crate::control::JointControllers;
use crate::format::record::{self, CsvStream, RrdStream};
use crate::hw::session::{self, DriveLog, DriveOptions, DriveSample, DriveStats, PeriodSink};
use crate::hw::{safety, DriverSpec};
use crate::report::schema::DriveSummary;
use crate::report::{self, RunFiles};
use crate::sim::runner::SinkError;
use anyhow::{Context, Result};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

/// The command line of `svasim drive`.
#[derive(Debug, Clone, clap::Args)]
#[command(allow_negative_numbers = true)]
pub struct Args {
    /// The scenario file (TOML); its joints' controller tables say what runs.
    pub scenario: PathBuf,
    /// sim | mock | replay:LOG.csv | udp://HOST:PORT
    #[arg(long, default_value = "sim", value_parser = DriverSpec::parse)]
    pub driver: DriverSpec,
    /// Output folder.
    #[arg(long, default_value = "runs")]
    pub out: PathBuf,
    /// udp: the local address to bind (default 127.0.0.1 on any port).
    #[arg(long)]
    pub bind: Option<std::net::SocketAddr>,
    /// replay: the torque-gage calibration table (default LOG.calibration.csv if present).
    #[arg(long)]
    pub calibration: Option<PathBuf>,
}

impl Args {
    /// The driver as it would be written on the command line.
    fn driver_text(&self) -> String {
        match &self.driver {
            DriverSpec::Replay(p) => format!("replay:{}", p.display()),
            DriverSpec::Udp(a) => format!("udp://{a}"),
            other => other.tag().to_string(),
        }
    }
}

/// The options that only one driver uses are named when another is chosen, instead of
/// being ignored without a word.
fn warn_unused(args: &Args) {
    if args.calibration.is_some() && !matches!(args.driver, DriverSpec::Replay(_)) {
        eprintln!(
            "warning: --calibration: used by the replay driver only; ignored with --driver {}",
            args.driver_text()
        );
    }
    if args.bind.is_some() && !matches!(args.driver, DriverSpec::Udp(_)) {
        eprintln!(
            "warning: --bind: used by the udp driver only; ignored with --driver {}",
            args.driver_text()
        );
    }
}

/// Runs the command.
pub fn exec(args: &Args) -> Result<ExitCode> {
    let (path, out) = (args.scenario.as_path(), args.out.as_path());
    let spec = args.driver.clone();
    let scn = common::load_scenario(path)?;
    warn_unused(args);
    prepare_out_dir(out)?;
    let opts = DriveOptions {
        spec,
        bind: args.bind,
        calibration: args.calibration.clone(),
        interrupt: Some(safety::interrupt_flag()),
    };
    let name = format!("{}.drive-{}", scn.name, opts.spec.tag());
    let files = RunFiles::new(out, &name, scn.output.rrd, scn.output.csv);
    common::remove_previous(&[&files.summary])?;
    let mut drv = session::build_driver(&scn, &opts)?;
    let mut law = JointControllers::new(&session::controller_specs(&scn));
    let started = Instant::now();
    let mut stats = DriveStats::new(&DriveSummary::step_targets(&scn), Some((out, &name)))
        .with_context(|| format!("{}: drive", path.display()))?;
    let mut writer = DriveFiles::create(&files, "svasim", &drv.hardware().joint_names())?;
    let log = session::run_into(
        &mut drv,
        &mut law,
        scn.n_steps(),
        &scn.faults,
        &mut Both(&mut stats, &mut writer),
    )
    .with_context(|| format!("{}: drive with {}", path.display(), args.driver_text()))?;
    let wall = started.elapsed().as_secs_f64();
    stats
        .finish()
        .with_context(|| format!("{}: drive", path.display()))
        .inspect_err(|_| common::remove_run_files(&files))?;
    let summary = DriveSummary::new(&scn, &opts, &log, &stats, wall);
    writer
        .finish()
        .and_then(|()| Ok(record::write_json(&files.summary, &summary)?))
        .inspect_err(|_| common::remove_run_files(&files))?;
    print!("{}", summary.text());
    common::print_written(&files);
    if log.interrupted {
        // What was measured is kept (on hardware it cannot be had again); the summary says
        // it is incomplete, and the exit status says so to a script.
        eprintln!(
            "error: {}: interrupted (SIGINT or SIGTERM): stopped at the next control period after the safe state; the session's files are kept, its summary marked incomplete",
            path.display()
        );
        return Ok(ExitCode::from(crate::util::interrupt::EXIT_INTERRUPTED));
    }
    Ok(ExitCode::SUCCESS)
}

/// Periods gathered before they are written: a bounded buffer, so that a session's memory
/// does not grow with its length.
const CHUNK_PERIODS: usize = 1024;

/// Rows sent to the recording before waiting for it to write them: a simulated drive makes
/// rows faster than rerun encodes them, and they would otherwise queue up in memory.
const ROWS_PER_FLUSH: usize = 4096;

/// A session's periods streamed to its CSV and recording as it runs.
struct DriveFiles {
    chunk: DriveLog,
    csv: Option<CsvStream>,
    rrd: Option<RrdStream>,
    rows: usize,
}

impl DriveFiles {
    fn create(files: &RunFiles, app_id: &str, joint_names: &[String]) -> Result<Self> {
        let chunk = DriveLog {
            joint_names: joint_names.to_vec(),
            ..Default::default()
        };
        let cols = report::drive_series_log(&chunk);
        let names: Vec<&str> = cols.series.iter().map(|s| s.csv_column.as_str()).collect();
        let layout = record::RecordingLayout {
            series: cols
                .series
                .iter()
                .map(|s| record::SeriesSpec {
                    entity_path: s.entity_path.clone(),
                    label: s.csv_column.clone(),
                    rgba: None,
                })
                .collect(),
            ..Default::default()
        };
        let rrd = files
            .rrd
            .as_ref()
            .map(|p| {
                let target = record::RrdTarget {
                    file: Some(p.clone()),
                    ..Default::default()
                };
                RrdStream::create(&target, app_id, app_id, &layout)
            })
            .transpose()?;
        let csv = files
            .csv
            .as_ref()
            .map(|p| CsvStream::create(p, &names))
            .transpose()?;
        Ok(DriveFiles {
            chunk,
            csv,
            rrd,
            rows: 0,
        })
    }

    /// Writes the gathered periods and empties the buffer.
    fn flush(&mut self) -> Result<(), record::RecordError> {
        let cols = report::drive_series_log(&self.chunk);
        let mut row = vec![0.0; cols.series.len()];
        for (k, &t) in cols.times_s.iter().enumerate() {
            for (v, s) in row.iter_mut().zip(&cols.series) {
                *v = s.values[k];
            }
            if let Some(csv) = &mut self.csv {
                csv.row(t, &row)?;
            }
            if let Some(rrd) = &mut self.rrd {
                rrd.push(self.rows as i64, t, &row, &[], &[])?;
                if (self.rows + 1).is_multiple_of(ROWS_PER_FLUSH) {
                    rrd.flush()?;
                }
            }
            self.rows += 1;
        }
        self.chunk.times_s.clear();
        self.chunk.fresh.clear();
        self.chunk.samples.clear();
        Ok(())
    }

    /// Writes what is left and renames both files over their targets.
    fn finish(mut self) -> Result<()> {
        self.flush()?;
        if let Some(rrd) = self.rrd.take() {
            rrd.finish()?;
        }
        if let Some(csv) = self.csv.take() {
            csv.finish()?;
        }
        Ok(())
    }
}

impl PeriodSink for DriveFiles {
    fn period(&mut self, t_s: f64, fresh: bool, samples: &[DriveSample]) -> Result<(), SinkError> {
        self.chunk.period(t_s, fresh, samples)?;
        if self.chunk.times_s.len() >= CHUNK_PERIODS {
            self.flush()?;
        }
        Ok(())
    }
}

/// Hands each period to both.
struct Both<'a>(&'a mut DriveStats, &'a mut DriveFiles);

impl PeriodSink for Both<'_> {
    fn period(&mut self, t_s: f64, fresh: bool, samples: &[DriveSample]) -> Result<(), SinkError> {
        self.0.period(t_s, fresh, samples)?;
        self.1.period(t_s, fresh, samples)
    }
}
