//! `svasim bench`: run time of shipped scenarios with recording off, at full rate, and
//! decimated to 100 Hz. A benchmark, not a test: figures depend on the machine and are
//! printed, never asserted.

use super::common;
use crate::cmd::common::log_every;
use crate::format::record::Viewer;
use crate::model::PackagePath;
use crate::physics::EngineKind;
use crate::report::RunFiles;
use crate::sim::runner::{self, Logging};
use crate::sim::stepping::Method;
use anyhow::{Context, Result};
use std::path::PathBuf;
use std::time::Instant;

/// The command line of `svasim bench`.
#[derive(Debug, Clone, clap::Args)]
#[command(allow_negative_numbers = true)]
pub struct Args {
    /// Scenarios to time.
    #[arg(default_values = ["scenarios/thesis_step.toml", "scenarios/arm4_sva.toml", "scenarios/chain7_sva.toml"])]
    pub scenarios: Vec<PathBuf>,
    /// Repetitions per case (the median is reported).
    #[arg(long, default_value_t = 5, value_parser = super::common::repeat_count)]
    pub repeat: usize,
    /// Run each scenario for this long instead of its own duration_s (e.g. 60 for the
    /// long-run figures).
    #[arg(long, value_name = "S")]
    pub duration_s: Option<f64>,
    /// Comma-separated multibody engines to time each scenario on.
    #[arg(
        long,
        value_delimiter = ',',
        value_parser = super::common::engine_kind,
        default_value = "articulated,rapier"
    )]
    pub engines: Vec<EngineKind>,
    /// Run every scenario under this stepping method instead of its own
    /// `[integration] method`: euler, extrapolated-K (K = 2..8), adaptive-TOL or dopri5
    /// (a scenario the method cannot run is refused, as `svasim run` would).
    #[arg(long, value_parser = super::common::stepping_method)]
    pub method: Option<Method>,
    /// Time recording off only (skip the three recording cases).
    #[arg(long)]
    pub off_only: bool,
    /// Also write the cases as JSON here (`BenchReportJson`, docs/schema.md).
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
}

/// Runs the command: times every case, prints the table.
pub fn exec(args: &Args, progress: super::progress::Progress) -> Result<std::process::ExitCode> {
    let bar = progress.items("bench", 0, "runs");
    if args.engines.is_empty() {
        anyhow::bail!("--engines: name at least one engine");
    }
    super::common::distinct(&args.engines, "--engines", |e| e.name())?;
    let recordings: &[Recording] = if args.off_only {
        &[Recording::Off]
    } else {
        &Recording::ALL
    };
    let report = run(
        &args.scenarios,
        &Plan {
            repeat: args.repeat,
            duration_s: args.duration_s,
            engines: &args.engines,
            method: args.method,
            recordings,
        },
        &|d, n| bar.done(d, n),
    )?;
    drop(bar);
    print!("{}", report.table());
    if let Some(path) = &args.json {
        crate::format::record::write_json(path, &report.json(args.repeat))?;
        println!("wrote {}", path.display());
    }
    Ok(std::process::ExitCode::SUCCESS)
}

/// What a case writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Recording {
    /// Nothing: the final state only, in memory.
    Off,
    /// The `.rrd` at every step (geometry, poses, scalars).
    RrdFull,
    /// The `.rrd` at 100 Hz (`--log-hz 100`).
    Rrd100Hz,
    /// What `svasim run` writes by default: `.rrd` and `.csv` at every step.
    RrdCsvFull,
}

impl Recording {
    /// Every mode, in the table's order (off first: the others are reported against it).
    pub const ALL: [Recording; 4] = [
        Recording::Off,
        Recording::RrdFull,
        Recording::Rrd100Hz,
        Recording::RrdCsvFull,
    ];

    /// The label in the table.
    pub fn label(self) -> &'static str {
        match self {
            Recording::Off => "off",
            Recording::RrdFull => "rrd full",
            Recording::Rrd100Hz => "rrd 100 Hz",
            Recording::RrdCsvFull => "rrd+csv full",
        }
    }
}

/// One timed case.
#[derive(Debug, Clone)]
pub struct BenchCase {
    /// Scenario name.
    pub scenario: String,
    /// The multibody engine.
    pub engine: EngineKind,
    /// The stepping method (`extrapolated-5`, `dopri5`, …).
    pub method: String,
    /// Simulated time per run, s.
    pub duration_s: f64,
    /// Moving joints.
    pub joints: usize,
    /// What the case writes.
    pub recording: Recording,
    /// Steps per run.
    pub steps: usize,
    /// Samples logged per run.
    pub samples: usize,
    /// Median wall time per run, s.
    pub median_s: f64,
    /// Median wall time of the same scenario with recording off, s.
    pub off_s: f64,
    /// Mean CPU time per run of the whole process (rerun's writer threads included), s,
    /// where the platform tells.
    pub cpu_s: Option<f64>,
    /// Mean CPU time per run of the simulating thread alone, s: the critical path when
    /// rerun's threads have a core of their own.
    pub main_cpu_s: Option<f64>,
    /// Median CPU time per run of the simulating thread, s (`CLOCK_THREAD_CPUTIME_ID`, ns
    /// resolution), where the platform tells.
    pub thread_cpu_s: Option<f64>,
}

/// CPU time, s, of the clock `clock` (`CLOCK_PROCESS_CPUTIME_ID`: every thread of the
/// process; `CLOCK_THREAD_CPUTIME_ID`: the calling thread), from `clock_gettime`: ns
/// resolution, fine enough to time one short run (`/proc`'s clock ticks are 10 ms).
fn cpu_s(clock: libc::clockid_t) -> Option<f64> {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; the call only writes it.
    let rc = unsafe { libc::clock_gettime(clock, &mut ts) };
    (rc == 0).then_some(ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9)
}

impl BenchCase {
    /// Steps per second at the median.
    pub fn steps_per_s(&self) -> f64 {
        self.steps as f64 / self.median_s
    }

    /// Simulated time per wall time at the median: above 1, faster than real time.
    pub fn real_time_factor(&self) -> f64 {
        self.duration_s / self.median_s
    }

    /// Extra run time over recording off, as a fraction.
    pub fn overhead(&self) -> f64 {
        self.median_s / self.off_s - 1.0
    }
}

/// All cases of one `bench` call.
#[derive(Debug, Clone)]
pub struct BenchReport {
    /// The cases, in order.
    pub cases: Vec<BenchCase>,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// What a `bench` call times.
#[derive(Debug, Clone, Copy)]
pub struct Plan<'a> {
    /// Repetitions per case (the median is reported).
    pub repeat: usize,
    /// Run each scenario for this long instead of its own duration, s.
    pub duration_s: Option<f64>,
    /// The engines, each scenario on each.
    pub engines: &'a [EngineKind],
    /// The stepping method for every scenario (`None`: each scenario's own).
    pub method: Option<Method>,
    /// The recording modes; [`Recording::Off`] first when the others are to be compared
    /// with it.
    pub recordings: &'a [Recording],
}

/// Times each scenario on each engine of `plan`, `plan.repeat` times in each recording
/// mode (files go to a temporary folder that is removed afterwards).
/// Reports `(runs done, total)` to `on_done` after each timed run.
pub fn run(
    paths: &[PathBuf],
    plan: &Plan,
    on_done: crate::util::jobs::OnDone,
) -> Result<BenchReport> {
    let Plan {
        repeat,
        duration_s,
        engines,
        method,
        recordings,
    } = *plan;
    let total = paths.len() * engines.len() * recordings.len() * repeat;
    if let Some(d) = duration_s {
        if !(d.is_finite() && d > 0.0) {
            anyhow::bail!("--duration-s: must be a positive number of seconds, got {d}");
        }
    }
    let dir = std::env::temp_dir().join(format!("svasim-bench-{}", std::process::id()));
    let mut cases = Vec::new();
    for (p, &engine) in paths
        .iter()
        .flat_map(|p| engines.iter().map(move |e| (p, e)))
    {
        let mut scn = common::load_scenario(p)?;
        scn.engine = engine;
        if let Some(m) = method {
            scn.stepping.method = m;
        }
        if let Some(d) = duration_s {
            scn.duration_s = d;
        }
        let (drawn, _) = scn.robot.resolve_visuals(&PackagePath::from_env(&[]));
        let mut off_s = f64::NAN;
        for &recording in recordings {
            let (every, csv) = match recording {
                Recording::Off => (0, false),
                Recording::RrdFull => (1, false),
                Recording::Rrd100Hz => (log_every(&scn, 100.0)?, false),
                Recording::RrdCsvFull => (1, true),
            };
            let files = RunFiles::new(&dir, "bench", true, csv);
            let mut times = Vec::with_capacity(repeat);
            let mut thread_cpu = Vec::with_capacity(repeat);
            let mut samples = 1;
            let process0 = cpu_s(libc::CLOCK_PROCESS_CPUTIME_ID);
            for _ in 0..repeat {
                let c0 = cpu_s(libc::CLOCK_THREAD_CPUTIME_ID);
                let t0 = Instant::now();
                if recording == Recording::Off {
                    std::hint::black_box(runner::run(&scn, Logging::FinalOnly)?);
                } else {
                    let (w, _) = super::run::run_to_files(
                        &scn,
                        &files,
                        &drawn,
                        Viewer::None,
                        every,
                        None,
                        &|_| {},
                    )?;
                    samples = w.samples;
                }
                times.push(t0.elapsed().as_secs_f64());
                if let (Some(a), Some(b)) = (c0, cpu_s(libc::CLOCK_THREAD_CPUTIME_ID)) {
                    thread_cpu.push(b - a);
                }
                on_done(cases.len() * repeat + times.len(), total);
            }
            let process_cpu_s = cpu_s(libc::CLOCK_PROCESS_CPUTIME_ID)
                .zip(process0)
                .map(|(b, a)| (b - a) / repeat as f64);
            let thread_cpu = (thread_cpu.len() == repeat).then_some(thread_cpu);
            let median_s = median(times);
            if recording == Recording::Off {
                off_s = median_s;
            }
            cases.push(BenchCase {
                scenario: scn.name.clone(),
                engine,
                method: crate::analysis::workprec::label(&scn.stepping.method),
                duration_s: scn.duration_s,
                joints: scn.joints.len(),
                recording,
                steps: scn.n_steps(),
                samples,
                median_s,
                off_s,
                cpu_s: process_cpu_s,
                main_cpu_s: thread_cpu
                    .as_ref()
                    .map(|t| t.iter().sum::<f64>() / repeat as f64),
                thread_cpu_s: thread_cpu.map(median),
            });
        }
    }
    if dir.exists() {
        std::fs::remove_dir_all(&dir)
            .with_context(|| format!("{}: cannot clean up", dir.display()))?;
    }
    Ok(BenchReport { cases })
}

impl BenchReport {
    /// The report as `--json` writes it.
    pub fn json(&self, repeat: usize) -> crate::report::schema::BenchReportJson {
        use crate::report::schema::{BenchCaseJson, BenchReportJson, SCHEMA_VERSION};
        BenchReportJson {
            schema_version: SCHEMA_VERSION,
            repeat,
            cases: self
                .cases
                .iter()
                .map(|c| BenchCaseJson {
                    scenario: c.scenario.clone(),
                    engine: c.engine.name().into(),
                    method: c.method.clone(),
                    joints: c.joints,
                    recording: c.recording.label().into(),
                    steps: c.steps,
                    samples: c.samples,
                    duration_s: c.duration_s,
                    median_s: c.median_s,
                    us_per_step: 1e6 / c.steps_per_s(),
                    real_time_factor: c.real_time_factor(),
                    thread_cpu_s: c.thread_cpu_s.unwrap_or(f64::NAN),
                    off_median_s: c.off_s,
                })
                .collect(),
        }
    }

    /// The printed table.
    pub fn table(&self) -> String {
        let mut s = format!(
            "{:<16} {:<11} {:<14} {:>6} {:>13} {:>7} {:>8} {:>10} {:>8} {:>9} {:>9} {:>7} {:>11}\n",
            "scenario",
            "engine",
            "method",
            "joints",
            "recording",
            "steps",
            "samples",
            "median s",
            "µs/step",
            "× real",
            "overhead",
            "cpu s",
            "main cpu s"
        );
        let opt = |v: Option<f64>| v.map_or("-".to_string(), |x| format!("{x:.3}"));
        for c in &self.cases {
            s.push_str(&format!(
                "{:<16} {:<11} {:<14} {:>6} {:>13} {:>7} {:>8} {:>10.4} {:>8.2} {:>9.1} {:>8.1}% {:>7} {:>11}\n",
                c.scenario,
                c.engine.name(),
                c.method,
                c.joints,
                c.recording.label(),
                c.steps,
                c.samples,
                c.median_s,
                1e6 / c.steps_per_s(),
                c.real_time_factor(),
                100.0 * c.overhead(),
                opt(c.cpu_s),
                opt(c.main_cpu_s)
            ));
        }
        s.push_str(
            "× real: simulated time over median wall time. overhead: median wall time over \
             recording off (NaN when off was not timed). cpu s: mean CPU per run, all \
             threads (the recording is encoded and written on threads of its own); main cpu \
             s: the simulating thread alone.\n",
        );
        s
    }
}
