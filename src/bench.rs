//! `svasim bench`: steps per second of shipped scenarios, with recording off and on.
//! A benchmark, not a test: figures depend on the machine and are printed, never asserted.

use crate::output;
use crate::record;
use crate::runner::{self, Logging};
use crate::scenario;
use anyhow::{Context, Result};
use std::path::PathBuf;
use std::time::Instant;

/// One timed case.
#[derive(Debug, Clone)]
pub struct BenchCase {
    /// Scenario name.
    pub scenario: String,
    /// Moving joints.
    pub joints: usize,
    /// Whether the run logged every step and wrote .rrd + .csv.
    pub recording: bool,
    /// Steps per run.
    pub steps: usize,
    /// Median wall time per run, s.
    pub median_s: f64,
}

impl BenchCase {
    /// Steps per second at the median.
    pub fn steps_per_s(&self) -> f64 {
        self.steps as f64 / self.median_s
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

/// Times each scenario `repeat` times without and with recording.
pub fn run(paths: &[PathBuf], repeat: usize) -> Result<BenchReport> {
    let dir = std::env::temp_dir().join(format!("svasim-bench-{}", std::process::id()));
    let mut cases = Vec::new();
    for p in paths {
        let scn = scenario::load(p)?;
        for recording in [false, true] {
            let mut times = Vec::with_capacity(repeat);
            for _ in 0..repeat {
                let t0 = Instant::now();
                if recording {
                    let log = runner::run(&scn, Logging::Every(1))?;
                    let cols = output::series_log(&log);
                    record::write_rrd(&dir.join("bench.rrd"), "svasim-bench", &cols)?;
                    record::write_csv(&dir.join("bench.csv"), &cols)?;
                } else {
                    std::hint::black_box(runner::run(&scn, Logging::FinalOnly)?);
                }
                times.push(t0.elapsed().as_secs_f64());
            }
            cases.push(BenchCase {
                scenario: scn.name.clone(),
                joints: scn.joints.len(),
                recording,
                steps: scn.n_steps(),
                median_s: median(times),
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
            "{:<22} {:>6} {:>10} {:>8} {:>12} {:>14} {:>12}\n",
            "scenario", "joints", "recording", "steps", "median s", "steps/s", "µs/step"
        );
        for c in &self.cases {
            s.push_str(&format!(
                "{:<22} {:>6} {:>10} {:>8} {:>12.4} {:>14.0} {:>12.2}\n",
                c.scenario,
                c.joints,
                if c.recording { "rrd+csv" } else { "off" },
                c.steps,
                c.median_s,
                c.steps_per_s(),
                1e6 / c.steps_per_s()
            ));
        }
        s
    }
}
