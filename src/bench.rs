//! `svasim bench`: run time of shipped scenarios with recording off, at full rate, and
//! decimated to 100 Hz. A benchmark, not a test: figures depend on the machine and are
//! printed, never asserted.

use crate::cli::log_every;
use crate::model::PackagePath;
use crate::output::{self, RunFiles};
use crate::record::Viewer;
use crate::runner::{self, Logging};
use crate::scenario;
use anyhow::{Context, Result};
use std::path::PathBuf;
use std::time::Instant;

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
}

impl BenchCase {
    /// Steps per second at the median.
    pub fn steps_per_s(&self) -> f64 {
        self.steps as f64 / self.median_s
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

/// Times each scenario `repeat` times in each [`Recording`] mode (files go to a temporary
/// folder that is removed afterwards).
pub fn run(paths: &[PathBuf], repeat: usize) -> Result<BenchReport> {
    let dir = std::env::temp_dir().join(format!("svasim-bench-{}", std::process::id()));
    let mut cases = Vec::new();
    for p in paths {
        let scn = scenario::load(p)?;
        let (drawn, _) = scn.robot.resolve_visuals(&PackagePath::from_env(&[]));
        let mut off_s = f64::NAN;
        for recording in [
            Recording::Off,
            Recording::RrdFull,
            Recording::Rrd100Hz,
            Recording::RrdCsvFull,
        ] {
            let (every, csv) = match recording {
                Recording::Off => (0, false),
                Recording::RrdFull => (1, false),
                Recording::Rrd100Hz => (log_every(100.0, scn.dt_s)?, false),
                Recording::RrdCsvFull => (1, true),
            };
            let files = RunFiles::new(&dir, "bench", true, csv);
            let mut times = Vec::with_capacity(repeat);
            let mut samples = 1;
            for _ in 0..repeat {
                let t0 = Instant::now();
                if recording == Recording::Off {
                    std::hint::black_box(runner::run(&scn, Logging::FinalOnly)?);
                } else {
                    let w = output::run_to_files(&scn, &files, &drawn, Viewer::None, every)?;
                    samples = w.samples;
                }
                times.push(t0.elapsed().as_secs_f64());
            }
            let median_s = median(times);
            if recording == Recording::Off {
                off_s = median_s;
            }
            cases.push(BenchCase {
                scenario: scn.name.clone(),
                joints: scn.joints.len(),
                recording,
                steps: scn.n_steps(),
                samples,
                median_s,
                off_s,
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
    /// The printed table.
    pub fn table(&self) -> String {
        let mut s = format!(
            "{:<16} {:>6} {:>13} {:>7} {:>8} {:>10} {:>11} {:>8} {:>9}\n",
            "scenario",
            "joints",
            "recording",
            "steps",
            "samples",
            "median s",
            "steps/s",
            "µs/step",
            "overhead"
        );
        for c in &self.cases {
            s.push_str(&format!(
                "{:<16} {:>6} {:>13} {:>7} {:>8} {:>10.4} {:>11.0} {:>8.2} {:>8.1}%\n",
                c.scenario,
                c.joints,
                c.recording.label(),
                c.steps,
                c.samples,
                c.median_s,
                c.steps_per_s(),
                1e6 / c.steps_per_s(),
                100.0 * c.overhead()
            ));
        }
        s
    }
}
