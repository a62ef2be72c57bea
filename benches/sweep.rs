//! An uneven sweep on all cores (`cargo bench --bench sweep`): one point 10× longer than
//! the others. Prints each case's lower bound, max(longest point, total work ÷ cores),
//! from every point timed alone, beside the wall time of `sweep::run` (rayon, work
//! stealing) and of the fixed-stride split it replaced (point i on thread i mod cores),
//! and whether the sweep finished within 15 % of the bound. A benchmark, not a test: the
//! figures depend on the machine and its load, which is printed with them.

use std::path::{Path, PathBuf};
use std::time::Instant;
use svasim::analysis::sweep;
use svasim::scenario::Scenario;
use svasim::sim::runner::Logging;

/// Simulated seconds of the long point and of every short one.
const LONG_S: f64 = 20.0;
const SHORT_S: f64 = 2.0;
/// Timed repetitions of each parallel run (the fastest is kept: load only slows it).
const REPEAT: usize = 3;

fn scenario_file(dir: &Path, shorts: usize) -> PathBuf {
    let robot = Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/sva_bench.urdf");
    let mut values = vec![format!("{LONG_S:?}")];
    values.extend((0..shorts).map(|_| format!("{SHORT_S:?}")));
    let text = format!(
        r#"name = "uneven_sweep_{shorts}"
robot = "{}"
duration_s = {SHORT_S:?}

[integration]
dt_s = 0.001

[joints.output_shaft]
damping_preset = "B2H"

[joints.output_shaft.actuator]
type = "sva"
sva = {{ b1_preset = "B1H" }}

[joints.output_shaft.command]
vin_v = {{ type = "constant", value = 10.0 }}

[[sweep.axis]]
key = "duration_s"
values = [{}]
"#,
        robot.display(),
        values.join(", ")
    );
    let p = dir.join(format!("uneven_sweep_{shorts}.toml"));
    std::fs::write(&p, text).expect("the scratch folder is writable");
    p
}

/// One point as `sweep::run` runs it (twenty logged samples; no reference run, as the
/// bench rig has no patient).
fn run_point(scn: &Scenario) {
    let every = (scn.n_steps() / 20).max(1) as u32;
    std::hint::black_box(
        svasim::analysis::outcome::simulate_in_memory(scn, Logging::Every(every), None)
            .expect("the bench rig runs"),
    );
}

/// The split `sweep::run` used before rayon: point i on thread i mod `threads`.
fn strided(points: &[Scenario], threads: usize) {
    std::thread::scope(|s| {
        for t in 0..threads {
            s.spawn(move || {
                for scn in points.iter().skip(t).step_by(threads) {
                    run_point(scn);
                }
            });
        }
    });
}

/// User + system CPU time of this process, s (Linux: `/proc/self/stat`, 100 ticks/s).
fn cpu_s() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let after = stat.rsplit(')').next().unwrap_or("");
    let f: Vec<f64> = after
        .split_whitespace()
        .filter_map(|x| x.parse().ok())
        .collect();
    // Fields 14 and 15 of the line, counted after the command name in parentheses.
    f.get(10)
        .zip(f.get(11))
        .map_or(f64::NAN, |(u, s)| (u + s) / 100.0)
}

/// The fastest of `REPEAT` runs: (wall s, cores it kept busy = CPU s / wall s).
fn best_of(mut f: impl FnMut()) -> (f64, f64) {
    (0..REPEAT)
        .map(|_| {
            let (t0, c0) = (Instant::now(), cpu_s());
            f();
            let wall = t0.elapsed().as_secs_f64();
            (wall, (cpu_s() - c0) / wall)
        })
        .fold(
            (f64::INFINITY, f64::NAN),
            |a, b| if b.0 < a.0 { b } else { a },
        )
}

fn main() {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let dir = std::env::temp_dir().join(format!("svasim-bench-sweep-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a scratch folder");
    let load = |when: &str| {
        let l = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
        println!("load average {when}: {}", l.trim());
    };
    println!("{cores} cores; points of {LONG_S} s and {SHORT_S} s simulated on the SVA bench rig");
    load("before");
    for shorts in [9, 19] {
        let path = scenario_file(&dir, shorts);
        let (_, points) = sweep::expand(&path).expect("the sweep resolves");
        let points: Vec<Scenario> = points.into_iter().map(|(_, s)| s).collect();
        let alone: Vec<f64> = points
            .iter()
            .map(|scn| best_of(|| run_point(scn)).0)
            .collect();
        let longest = alone.iter().cloned().fold(0.0, f64::max);
        let total: f64 = alone.iter().sum();
        let bound = longest.max(total / cores as f64);
        let (rayon_s, rayon_cores) = best_of(|| {
            sweep::run(&path).expect("the sweep runs");
        });
        let (strided_s, strided_cores) = best_of(|| strided(&points, cores));
        println!(
            "1 x {LONG_S} s + {shorts} x {SHORT_S} s: longest point {longest:.3} s, total work {total:.3} s, bound {bound:.3} s"
        );
        // On a loaded machine the process gets fewer cores than it has threads: the bound
        // with the cores it actually kept busy says whether the split, not the load, lost.
        let busy_bound = |c: f64| longest.max(total / c.clamp(1.0, cores as f64));
        println!(
            "  sweep::run (rayon)   {rayon_s:.3} s = {:.3} x bound ({rayon_cores:.2} cores busy; {:.3} x the bound on those): {}",
            rayon_s / bound,
            rayon_s / busy_bound(rayon_cores),
            if rayon_s <= 1.15 * bound {
                "within 15 %"
            } else {
                "NOT within 15 %"
            }
        );
        println!(
            "  fixed strides (old)  {strided_s:.3} s = {:.3} x bound ({strided_cores:.2} cores busy; {:.3} x the bound on those)",
            strided_s / bound,
            strided_s / busy_bound(strided_cores)
        );
    }
    load("after");
    let _ = std::fs::remove_dir_all(&dir);
}
