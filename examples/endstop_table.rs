//! The peak cuff force of an end-stop impact by stepping method and step: the README's
//! *End stops* table.
//!
//! `cargo run --release --example endstop_table [SCENARIO]` (default
//! `scenarios/endstop_impact.toml`): runs the scenario at dt, dt/2, dt/4 and dt/16 with each
//! method and prints the peak |F| of every cuff, the run's located end-stop contacts and its
//! base substeps per step.

use std::path::PathBuf;
use svasim::sim::runner::{run, Logging};
use svasim::sim::stepping::Method;

fn main() -> anyhow::Result<()> {
    let path = std::env::args().nth(1).map_or_else(
        || PathBuf::from("scenarios/endstop_impact.toml"),
        PathBuf::from,
    );
    let base = svasim::scenario::load(&path)?;
    let methods = [
        ("euler", Method::Euler),
        ("extrapolated", Method::Extrapolated { order: 4 }),
        (
            "adaptive",
            Method::Adaptive {
                tolerance_rad: 1e-7,
                max_order: 6,
            },
        ),
    ];
    println!("| method | dt | peak |F| per cuff (N) | contacts | base substeps per step |");
    println!("|---|---|---|---|---|");
    for (name, method) in methods {
        for div in [1u32, 2, 4, 16] {
            let mut scn = base.clone();
            scn.stepping.method = method;
            scn.dt_s = base.dt_s / div as f64;
            let log = run(&scn, Logging::Every(1))?;
            let report = svasim::analysis::metrics::evaluate(&scn, &log);
            let peaks: Vec<String> = log
                .cuff_names
                .iter()
                .zip(&report.cuffs)
                .map(|(n, c)| format!("{n} {:.1}", c.peak_force_n))
                .collect();
            let acc = log.accuracy.unwrap_or_default();
            println!(
                "| {name} | {:.3e} s | {} | {} | {:.1} |",
                scn.dt_s,
                peaks.join(", "),
                acc.stop_contacts,
                acc.base_substeps as f64 / acc.steps.max(1) as f64
            );
        }
    }
    Ok(())
}
