//! Peak memory against run length (`cargo bench --bench rss`): each command that runs a
//! scenario (`run`, `sweep`, `compare`, `drive --driver sim`, `workprec`) on the same
//! scenario at 10 s and 100 s of simulated time, as a child process, its peak resident set
//! read from `wait4`. Prints both figures and their ratio, and whether they are within 20 %
//! of each other (flat in run length). A benchmark, not a test: the figures depend on the
//! allocator and the machine.

use std::path::{Path, PathBuf};
use std::process::Command;

/// Simulated seconds of the short and the long run.
const SHORT_S: f64 = 10.0;
const LONG_S: f64 = 100.0;

/// `scenarios/NAME.toml` rewritten to `duration_s` (and given its robot's absolute path)
/// in `dir`, plus `extra`.
fn scenario(dir: &Path, name: &str, duration_s: f64, extra: &str) -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join(format!("scenarios/{name}.toml"))).unwrap();
    let mut out = String::new();
    let mut first = true;
    for line in text.lines() {
        if first && line.starts_with("duration_s") {
            first = false;
            out.push_str(&format!("duration_s = {duration_s:?}\n"));
        } else if let Some(rest) = line.strip_prefix("robot = \"../") {
            out.push_str(&format!("robot = \"{}/{rest}\n", root.display()));
        } else {
            out.push_str(line);
            out.push('\n');
        }
    }
    out.push_str(extra);
    let p = dir.join(format!("{name}_{duration_s}.toml"));
    std::fs::write(&p, out).unwrap();
    p
}

/// Runs `svasim args…` and returns its peak RSS, MiB, and wall time, s.
fn peak_rss_mib(args: &[&str]) -> (f64, f64) {
    let started = std::time::Instant::now();
    // Reaped by `wait4` below, which `Child::wait` cannot do: it drops the child's rusage.
    #[allow(clippy::zombie_processes)]
    let child = Command::new(env!("CARGO_BIN_EXE_svasim"))
        .args(args)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let pid = child.id() as libc::pid_t;
    let mut status = 0;
    // SAFETY: a zeroed rusage is a valid value; wait4 fills it for our own child.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: waits for our own child, with valid pointers.
    let r = unsafe { libc::wait4(pid, &mut status, 0, &mut usage) };
    assert_eq!(r, pid, "wait4");
    if !(libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 0) {
        let mut err = String::new();
        if let Some(mut e) = child.stderr {
            let _ = std::io::Read::read_to_string(&mut e, &mut err);
        }
        panic!("{args:?} failed (status {status}): {err}");
    }
    // ru_maxrss is in KiB on Linux.
    (
        usage.ru_maxrss as f64 / 1024.0,
        started.elapsed().as_secs_f64(),
    )
}

fn main() {
    let dir = std::env::temp_dir().join(format!("svasim-rss-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("out");
    let o = out.to_str().unwrap().to_string();
    let sweep_axis = "\n[[sweep.axis]]\nkey = \"gravity_m_s2\"\nvalues = [[0.0, 0.0, -9.81], [0.0, 0.0, -9.0]]\n";
    println!(
        "{:<10} {:<22} {:>12} {:>12} {:>8} {:>7}  (wall s)",
        "command", "scenario", "10 s: MiB", "100 s: MiB", "ratio", "flat"
    );
    type Case<'a> = (&'a str, &'a str, &'a str, Vec<&'a str>);
    let cases: Vec<Case> = vec![
        ("run", "arm4_sva", "", vec![]),
        ("sweep", "arm4_sva", sweep_axis, vec![]),
        ("compare", "arm4_sva", "", vec!["--actuators", "sva,stiff"]),
        ("drive", "bench_torque_step", "", vec!["--driver", "sim"]),
        (
            "workprec",
            "two_link_release",
            "",
            vec!["--methods", "euler", "--dts", "0.001", "--repeat", "1"],
        ),
    ];
    // `cargo bench --bench rss -- compare drive`: only those commands.
    let only: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with('-'))
        .collect();
    for (command, name, extra, more) in cases {
        if !only.is_empty() && !only.iter().any(|o| o == command) {
            continue;
        }
        let mut figures = Vec::new();
        for d in [SHORT_S, LONG_S] {
            let p = scenario(&dir, name, d, extra);
            let mut args = vec![command, p.to_str().unwrap(), "--out", o.as_str()];
            args.extend(more.iter().copied());
            figures.push(peak_rss_mib(&args));
        }
        let ratio = figures[1].0 / figures[0].0;
        println!(
            "{command:<10} {name:<22} {:>12.1} {:>12.1} {ratio:>8.2} {:>7}  ({:.1}, {:.1})",
            figures[0].0,
            figures[1].0,
            if ratio <= 1.2 { "yes" } else { "NO" },
            figures[0].1,
            figures[1].1
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
