//! Hostile input (issue 17): each class of the fuzz campaign's findings ends in the
//! documented one-line error or a correct result, on inputs of our own: the minimised
//! corpus under tests/data/corpus, bounds, the command line's form, reading only regular
//! files, transactional outputs, and SIGINT/SIGTERM mid-run.

use crate::common::{at, scratch, svasim, write};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// The names of the entries of `dir`, sorted.
fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

fn assert_one_line(stderr: &str, needles: &[&str]) {
    let lines: Vec<&str> = stderr.lines().collect();
    assert_eq!(lines.len(), 1, "expected one line, got:\n{stderr}");
    assert!(lines[0].starts_with("error: "), "{stderr}");
    for n in needles {
        assert!(lines[0].contains(n), "lacks '{n}': {stderr}");
    }
    assert!(!stderr.contains("panicked"), "{stderr}");
}

#[test]
fn every_minimised_case_is_refused_by_check_and_by_its_command() {
    let text = std::fs::read_to_string(at("tests/data/corpus/EXPECTED.md")).unwrap();
    let cases: Vec<Vec<&str>> = text
        .lines()
        .filter(|l| l.matches(" | ").count() == 2)
        .map(|l| l.split(" | ").map(str::trim).collect())
        .collect();
    assert!(cases.len() >= 10, "{}", cases.len());
    for c in cases {
        let (file, command, needle) = (c[0], c[1], c[2]);
        let path = format!("tests/data/corpus/{file}");
        let started = Instant::now();
        let (ok, _, stderr) = svasim(&["check", &path]);
        assert!(!ok, "{file} passed check");
        assert_one_line(&stderr, &[file, needle]);
        assert!(
            started.elapsed() < Duration::from_secs(5),
            "{file}: check took {:?}",
            started.elapsed()
        );
        if command != "check" {
            let out = scratch(&format!("corpus-{file}"));
            let (ok, _, stderr) = svasim(&[command, &path, "--out", out.to_str().unwrap()]);
            assert!(!ok, "{command} {file} succeeded");
            assert_one_line(&stderr, &[file, needle]);
            assert!(entries(&out).is_empty(), "{file}: {:?}", entries(&out));
        }
    }
}

#[test]
fn names_at_the_bound_pass_and_one_byte_more_does_not() {
    let dir = scratch("name-bound");
    let urdf = std::fs::read_to_string(at("robots/sva_bench.urdf")).unwrap();
    for (len, ok) in [(256, true), (257, false), (65_536, false)] {
        let name = "q".repeat(len);
        let p = write(
            &dir,
            &format!("n{len}.urdf"),
            &urdf.replace("name=\"output_shaft\"", &format!("name=\"{name}\"")),
        );
        let (passed, stdout, stderr) = svasim(&["check", p.to_str().unwrap()]);
        assert_eq!(passed, ok, "{len}: {stderr}");
        if ok {
            assert!(stdout.contains(&name), "the table shows the name");
        } else {
            assert_one_line(
                &stderr,
                &[&format!("n{len}.urdf"), "over the bound of 256 bytes"],
            );
        }
    }
}

/// A copy of thesis_step in `dir` with `edits` applied (and extra text appended).
fn thesis_step(dir: &Path, name: &str, edits: &[(&str, &str)], extra: &str) -> String {
    let mut t = std::fs::read_to_string(at("scenarios/thesis_step.toml")).unwrap();
    let robot = at("robots/sva_bench.urdf");
    t = t.replace(
        "robot = \"../robots/sva_bench.urdf\"",
        &format!("robot = \"{}\"", robot.display()),
    );
    t = t.replace("name = \"thesis_step\"", &format!("name = \"{name}\""));
    for (a, b) in edits {
        assert!(t.contains(a), "{a}");
        t = t.replace(a, b);
    }
    t.push_str(extra);
    write(dir, &format!("{name}.toml"), &t)
        .to_string_lossy()
        .into_owned()
}

#[test]
fn step_substep_and_grid_bounds_are_checked_at_validation() {
    let dir = scratch("bounds");
    // 1e8 steps exactly is allowed by check (nothing runs); one step more is not.
    let at_bound = thesis_step(
        &dir,
        "at_bound",
        &[("duration_s = 1.0", "duration_s = 1e5")],
        "",
    );
    let (ok, _, stderr) = svasim(&["check", &at_bound]);
    assert!(ok, "{stderr}");
    let over = thesis_step(
        &dir,
        "over",
        &[("duration_s = 1.0", "duration_s = 100000.001")],
        "",
    );
    let (ok, _, stderr) = svasim(&["check", &over]);
    assert!(!ok);
    assert_one_line(
        &stderr,
        &[
            "over.toml",
            "duration_s:",
            "over the bound of 1e8 steps",
            // What forcing would cost: 1e8 steps at 50 µs each is 1.4 h.
            "`--force` allows up to 1e11, at a cost of about 1.4 h of wall time",
        ],
    );
    // Forced, the same file passes, with a warning restating the cost.
    let (ok, stdout, stderr) = svasim(&["check", "--force", &over]);
    assert!(ok, "{stderr}");
    assert!(stdout.contains("scenario 'over'"), "{stdout}");
    assert!(
        stderr.starts_with("warning: ")
            && stderr.contains("over.toml: duration_s: 1.00000001e8 steps")
            && stderr.contains("allowed by --force: about 1.4 h of wall time"),
        "{stderr}"
    );
    // The forced bound is the last: past it, no hint, whatever the flag.
    let far = thesis_step(
        &dir,
        "far",
        &[("duration_s = 1.0", "duration_s = 1.1e8")],
        "",
    );
    for force in [false, true] {
        let args: &[&str] = if force {
            &["check", "--force", &far]
        } else {
            &["check", &far]
        };
        let (ok, _, stderr) = svasim(args);
        assert!(!ok);
        assert_one_line(&stderr, &["far.toml", "duration_s:", "1.1e11 steps"]);
        assert!(!stderr.contains("--force"), "{stderr}");
    }
    // Steps × substeps wraps nothing: 1e8 steps of 10 000 substeps.
    let product = thesis_step(
        &dir,
        "product",
        &[
            ("duration_s = 1.0", "duration_s = 1e5"),
            ("substeps = 1", "substeps = 10000"),
        ],
        "",
    );
    let (ok, _, stderr) = svasim(&["check", &product]);
    assert!(!ok);
    assert_one_line(&stderr, &["product.toml", "substeps in a run"]);
    // 100 × 100 = 10 000 points is the bound; check counts them without holding them.
    let vals: Vec<String> = (0..100)
        .map(|i| format!("{}", 1.0 + i as f64 * 0.01))
        .collect();
    let axis = |key: &str| {
        format!(
            "\n[[sweep.axis]]\nkey = \"{key}\"\nvalues = [{}]\n",
            vals.join(", ")
        )
    };
    let grid = thesis_step(
        &dir,
        "grid",
        &[],
        &(axis("duration_s") + &axis("joints.output_shaft.actuator.drive.resistance_ohm")),
    );
    let (ok, stdout, stderr) = svasim(&["check", &grid]);
    assert!(ok, "{stderr}");
    assert!(
        stdout.contains("sweep: 10000 grid points, all valid"),
        "{stdout}"
    );
    let grid3 = thesis_step(
        &dir,
        "grid3",
        &[],
        &(axis("duration_s")
            + &axis("joints.output_shaft.actuator.drive.resistance_ohm")
            + "\n[[sweep.axis]]\nkey = \"gravity_m_s2\"\nvalues = [[0.0, 0.0, 0.0], [0.0, 0.0, -9.81]]\n"),
    );
    let (ok, _, stderr) = svasim(&["check", &grid3]);
    assert!(!ok);
    assert_one_line(
        &stderr,
        &["grid3.toml", "more than 10000 points", "axis 2", "--force"],
    );
    // Forced, a grid over a million points is still refused, before any point resolves.
    let grid_far = thesis_step(
        &dir,
        "grid_far",
        &[],
        &(axis("duration_s")
            + &axis("joints.output_shaft.actuator.drive.resistance_ohm")
            + &axis("joints.output_shaft.actuator.drive.gear_ratio")
            + "\n[[sweep.axis]]\nkey = \"gravity_m_s2\"\nvalues = [[0.0, 0.0, 0.0], [0.0, 0.0, -9.81]]\n"),
    );
    let (ok, _, stderr) = svasim(&["check", "--force", &grid_far]);
    assert!(!ok);
    assert_one_line(
        &stderr,
        &["grid_far.toml", "more than 1000000 points", "axis 3"],
    );
    assert!(!stderr.contains("pass --force"), "{stderr}");
}

#[test]
fn options_take_negative_numbers_and_say_what_is_wrong_on_one_line() {
    let dir = scratch("options");
    let out = dir.join("out");
    let o = out.to_str().unwrap();
    let s = "scenarios/thesis_step.toml";
    // A negative value reaches the option's own check (it used to be "unexpected argument").
    let (ok, _, stderr) = svasim(&["run", s, "--log-hz", "-1", "--out", o]);
    assert!(!ok);
    assert_one_line(
        &stderr,
        &[s, "--log-hz: must be a positive number of Hz, got -1"],
    );
    // A rate so low that the interval did not fit a u32 (an error outside the documented
    // form): now what any rate below once a run gives, the start alone logged.
    let (ok, stdout, stderr) = svasim(&["run", s, "--log-hz", "1e-300", "--out", o]);
    assert!(ok, "{stderr}");
    assert!(
        stdout.contains(" in ") && stdout.contains("s wall, 1 samples logged"),
        "{stdout}"
    );
    // clap's usage errors are one line too, exit status 2.
    for args in [
        &["run", s, "--bogus"][..],
        &["bench", "--repeat", "0"],
        &[
            "impedance",
            "scenarios/thesis_impedance.toml",
            "--points",
            "100000000000",
        ],
        &["run"],
    ] {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_svasim"))
            .args(args)
            .current_dir(crate::common::root())
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert_one_line(&stderr, &[]);
    }
}

#[test]
fn an_option_the_driver_does_not_use_is_a_warning() {
    let dir = scratch("unused-option");
    let (ok, _, stderr) = svasim(&[
        "drive",
        "scenarios/exo4_hold.toml",
        "--driver",
        "mock",
        "--calibration",
        "nowhere.csv",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(
        stderr
            .lines()
            .any(|l| l == "warning: --calibration: used by the replay driver only; ignored with --driver mock"),
        "{ok} {stderr}"
    );
}

#[test]
fn only_regular_files_are_read_and_each_cause_is_printed_once() {
    let dir = scratch("not-regular");
    let folder = dir.join("folder.toml");
    std::fs::create_dir_all(&folder).unwrap();
    let (ok, _, stderr) = svasim(&["check", folder.to_str().unwrap()]);
    assert!(!ok);
    assert_one_line(&stderr, &["folder.toml", "not a regular file (a folder)"]);
    assert_eq!(stderr.matches("not a regular file").count(), 1, "{stderr}");
    let (ok, _, stderr) = svasim(&["check", "/dev/zero"]);
    assert!(!ok);
    assert_one_line(
        &stderr,
        &["/dev/zero", "not a regular file (a character device)"],
    );
    // A FIFO with no writer: refused at once, not read (which would block for ever).
    let fifo = dir.join("fifo.urdf");
    let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
    // SAFETY: mkfifo with a valid NUL-terminated path.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
    let mut child = Command::new(env!("CARGO_BIN_EXE_svasim"))
        .args(["check", fifo.to_str().unwrap()])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let started = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if started.elapsed() > Duration::from_secs(10) {
            let _ = child.kill();
            panic!("check blocked on a FIFO");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    assert!(!status.success());
    // Larger than the bound: refused before reading.
    let big = dir.join("big.toml");
    std::fs::write(&big, vec![b'#'; (1 << 20) + 1]).unwrap();
    let (ok, _, stderr) = svasim(&["check", big.to_str().unwrap()]);
    assert!(!ok);
    assert_one_line(
        &stderr,
        &[
            "big.toml",
            "1048577 bytes is over the 1048576-byte bound for a scenario file",
        ],
    );
}

#[test]
fn a_failed_final_rename_leaves_neither_the_runs_files_nor_an_old_summary() {
    let dir = scratch("failed-rename");
    let scn = thesis_step(&dir, "fr", &[], "");
    let out = dir.join("out");
    std::fs::create_dir_all(&out).unwrap();
    // An earlier run's summary, and a CSV target that cannot be replaced (a non-empty
    // folder of that name), so the run fails at its CSV's rename, after the recording's.
    std::fs::write(out.join("fr.summary.json"), "{\"complete\": true}\n").unwrap();
    std::fs::create_dir_all(out.join("fr.csv/x")).unwrap();
    let (ok, _, stderr) = svasim(&["run", &scn, "--out", out.to_str().unwrap()]);
    assert!(!ok);
    assert_one_line(&stderr, &["fr.csv"]);
    assert_eq!(
        entries(&out),
        ["fr.csv"],
        "only the blocking folder is left"
    );
}

/// Starts `svasim args…`, waits until `ready(out)` (or 20 s), sends `signal` (twice with
/// `twice`), and returns (exit code, stderr, time from the signal to the exit).
fn interrupt(
    args: &[&str],
    out: &Path,
    signal: i32,
    twice: bool,
) -> (Option<i32>, String, Duration) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_svasim"))
        .args(args)
        .current_dir(crate::common::root())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let started = Instant::now();
    // Mid-run: once a temporary exists, or (for commands that write at the end) after a
    // short while.
    loop {
        let tmp = out.exists() && entries(out).iter().any(|e| e.contains(".tmp-"));
        if tmp || started.elapsed() > Duration::from_millis(1500) {
            break;
        }
        assert!(
            child.try_wait().unwrap().is_none(),
            "{args:?} ended before the signal"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    assert!(
        child.try_wait().unwrap().is_none(),
        "{args:?} ended before the signal"
    );
    let pid = child.id() as i32;
    // SAFETY: kill on our own child's pid.
    assert_eq!(unsafe { libc::kill(pid, signal) }, 0);
    if twice {
        std::thread::sleep(Duration::from_millis(5));
        // SAFETY: as above (the child may have exited already; the result is not needed).
        unsafe { libc::kill(pid, signal) };
    }
    let signalled = Instant::now();
    let done = child.wait_with_output().unwrap();
    (
        done.status.code(),
        String::from_utf8_lossy(&done.stderr).into_owned(),
        signalled.elapsed(),
    )
}

fn assert_nothing_claims_completeness(out: &Path, what: &str) {
    for e in entries(out) {
        // Temporaries (`.NAME.tmp-…`) and spools (`.NAME.spool-…`) are all hidden files.
        assert!(!e.starts_with('.'), "{what}: a temporary is left: {e}");
        let text = std::fs::read_to_string(out.join(&e)).unwrap_or_default();
        assert!(
            !(e.ends_with(".json") && text.contains("\"complete\": true")),
            "{what}: {e} claims a complete run"
        );
    }
}

#[test]
fn sigint_and_sigterm_stop_every_long_command_leaving_nothing_that_claims_completion() {
    let dir = scratch("sigint");
    // Long enough never to finish before the signal (1e6 steps, each logged).
    let long = thesis_step(
        &dir,
        "long",
        &[("duration_s = 1.0", "duration_s = 1000.0")],
        "",
    );
    let sweep = thesis_step(
        &dir,
        "long_sweep",
        &[("duration_s = 1.0", "duration_s = 1000.0")],
        "\n[[sweep.axis]]\nkey = \"joints.output_shaft.actuator.sva.b1_preset\"\nvalues = [\"B1H\", \"B1L\", \"B1H\", \"B1L\"]\n",
    );
    for (what, args, signal, twice, old) in [
        (
            "run SIGINT",
            vec!["run", long.as_str()],
            libc::SIGINT,
            false,
            "long.summary.json",
        ),
        (
            "run SIGTERM",
            vec!["run", long.as_str()],
            libc::SIGTERM,
            false,
            "long.summary.json",
        ),
        (
            "run SIGINT twice",
            vec!["run", long.as_str()],
            libc::SIGINT,
            true,
            "long.summary.json",
        ),
        (
            "compare SIGINT",
            vec!["compare", long.as_str(), "--actuators", "sva,stiff"],
            libc::SIGINT,
            false,
            "long.compare.json",
        ),
        (
            "compare SIGINT twice",
            vec!["compare", long.as_str(), "--actuators", "sva,stiff"],
            libc::SIGINT,
            true,
            "long.compare.json",
        ),
        (
            "drive SIGINT",
            vec!["drive", long.as_str(), "--driver", "sim"],
            libc::SIGINT,
            false,
            "long.drive-sim.summary.json",
        ),
        // Interrupted in its reference integration (1e8 RK4 steps of 1e-5 s).
        (
            "workprec SIGTERM",
            vec![
                "workprec",
                long.as_str(),
                "--methods",
                "euler",
                "--dts",
                "0.001",
            ],
            libc::SIGTERM,
            false,
            "long.workprec.json",
        ),
        (
            "sweep SIGINT",
            vec!["sweep", sweep.as_str()],
            libc::SIGINT,
            false,
            "long_sweep.sweep.json",
        ),
    ] {
        let out = dir.join(what.replace(' ', "_"));
        std::fs::create_dir_all(&out).unwrap();
        // An earlier complete run of the same name must not survive beside this one.
        std::fs::write(out.join(old), "{\"complete\": true}\n").unwrap();
        let mut full: Vec<&str> = args.clone();
        full.extend(["--out", out.to_str().unwrap()]);
        let (code, stderr, took) = interrupt(&full, &out, signal, twice);
        assert_eq!(code, Some(130), "{what}: {stderr}");
        if !twice {
            assert!(
                stderr
                    .lines()
                    .last()
                    .is_some_and(|l| l.starts_with("error: ")
                        && l.contains(".toml: interrupted (SIGINT or SIGTERM)")),
                "{what}: {stderr}"
            );
        }
        assert!(took < Duration::from_secs(10), "{what}: {took:?} to stop");
        assert_nothing_claims_completeness(&out, what);
    }
}

#[test]
fn sweep_table_columns_stay_apart_for_long_keys() {
    let dir = scratch("sweep-header");
    let key = "joints.output_shaft.actuator.drive.gearbox_inertia_kgm2";
    let scn = thesis_step(
        &dir,
        "hdr",
        &[("duration_s = 1.0", "duration_s = 0.05")],
        &format!("\n[[sweep.axis]]\nkey = \"{key}\"\nvalues = [1.24e-4, 2.48e-4]\n"),
    );
    let out = dir.join("out");
    let (ok, stdout, stderr) = svasim(&["sweep", &scn, "--out", out.to_str().unwrap()]);
    assert!(ok, "{stderr}");
    // The key's last segment (20 characters) is followed by a space, not run into the next
    // column's name.
    assert!(
        stdout
            .lines()
            .any(|l| l.starts_with("gearbox_inertia_kgm2 ")),
        "{stdout}"
    );
    assert!(!stdout.contains("gearbox_inertia_kgm2joint"), "{stdout}");
}

#[test]
fn an_impedance_run_too_long_for_the_bounds_is_refused_before_any_point_runs() {
    let dir = scratch("impedance-fmin");
    let started = Instant::now();
    let (ok, _, stderr) = svasim(&[
        "impedance",
        "scenarios/thesis_impedance.toml",
        "--joint",
        "output_shaft",
        "--fmin",
        "1e-9",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(!ok);
    assert_one_line(
        &stderr,
        &[
            "error: scenarios/thesis_impedance.toml: --fmin: 1e-9 Hz needs a measurement of",
            "over the bound of 1e8 steps",
        ],
    );
    assert!(
        started.elapsed() < Duration::from_secs(5),
        "{:?}",
        started.elapsed()
    );
    assert!(entries(&dir).is_empty());
}

#[test]
fn a_closed_standard_output_ends_a_command_quietly_after_its_files_are_complete() {
    use std::os::unix::process::ExitStatusExt;
    let dir = scratch("closed_pipe");
    let o = dir.to_str().unwrap();
    for args in [
        &["check", "scenarios/thesis_step.toml"][..],
        &["run", "scenarios/thesis_step.toml", "--out", o],
    ] {
        // The reading end closed before the command starts: its first line hits a closed pipe.
        let (reader, writer) = std::io::pipe().unwrap();
        drop(reader);
        let done = Command::new(env!("CARGO_BIN_EXE_svasim"))
            .args(args)
            .current_dir(crate::common::root())
            .stdout(writer)
            .stderr(Stdio::piped())
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&done.stderr);
        assert_eq!(
            done.status.signal(),
            Some(libc::SIGPIPE),
            "{args:?}: {:?} {stderr}",
            done.status
        );
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
    }
    // The run's files were complete before it printed anything.
    let summary = std::fs::read_to_string(dir.join("thesis_step.summary.json")).unwrap();
    assert!(summary.contains("\"complete\": true"), "{summary}");
    assert!(dir.join("thesis_step.csv").exists());
    assert!(
        entries(&dir).iter().all(|e| !e.starts_with('.')),
        "{:?}",
        entries(&dir)
    );
}
