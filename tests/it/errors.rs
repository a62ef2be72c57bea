//! Bad input: every broken URDF and scenario under tests/data gives a one-line error naming
//! the file, the element or key and the reason, a non-zero exit, no panic and no output.

use crate::common::{at, scratch, svasim};

fn expectations(dir: &str) -> Vec<(String, String)> {
    let text = std::fs::read_to_string(at(&format!("{dir}/EXPECTED.md"))).unwrap();
    text.lines()
        .filter_map(|l| l.split_once(" | "))
        .map(|(f, s)| (f.trim().to_string(), s.trim().to_string()))
        .collect()
}

fn assert_one_line_error(stderr: &str, file: &str, needle: &str) {
    let lines: Vec<&str> = stderr.lines().collect();
    assert_eq!(lines.len(), 1, "{file}: expected one line, got:\n{stderr}");
    let line = lines[0];
    assert!(line.starts_with("error: "), "{file}: {line}");
    assert!(
        line.contains(file),
        "{file}: the error does not name the file: {line}"
    );
    assert!(
        line.contains(needle),
        "{file}: the error lacks '{needle}': {line}"
    );
    assert!(!stderr.contains("panicked"), "{file}: panic: {stderr}");
}

#[test]
fn broken_urdfs_are_rejected_by_check() {
    let cases = expectations("tests/data/broken");
    assert!(cases.len() >= 8, "at least 8 broken URDFs");
    for (file, needle) in cases {
        let path = format!("tests/data/broken/{file}");
        let (ok, _, stderr) = svasim(&["check", &path]);
        assert!(!ok, "{file} passed check");
        assert_one_line_error(&stderr, &file, &needle);
    }
}

#[test]
fn broken_scenarios_fail_run_and_leave_no_output() {
    let cases = expectations("tests/data/broken_scenarios");
    assert!(cases.len() >= 8, "at least 8 broken scenarios");
    for (file, needle) in cases {
        let out = scratch(&format!("broken-{file}"));
        let path = format!("tests/data/broken_scenarios/{file}");
        let (ok, _, stderr) = svasim(&["run", &path, "--out", out.to_str().unwrap()]);
        assert!(!ok, "{file} ran");
        assert_one_line_error(&stderr, &file, &needle);
        let left: Vec<_> = std::fs::read_dir(&out).unwrap().collect();
        assert!(left.is_empty(), "{file} left output behind: {left:?}");
    }
}

#[test]
fn an_output_folder_that_cannot_be_created_is_an_error_before_the_run() {
    let dir = scratch("not-a-dir");
    let blocker = dir.join("file");
    std::fs::write(&blocker, "x").unwrap();
    let out = blocker.join("runs");
    let (ok, stdout, stderr) = svasim(&[
        "run",
        "scenarios/thesis_step.toml",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!ok);
    assert!(stdout.is_empty(), "the run went ahead: {stdout}");
    assert_one_line_error(&stderr, "file/runs", "cannot create the output folder");
}

#[test]
fn a_sweep_with_a_bad_value_fails_before_any_run() {
    let dir = scratch("bad-sweep");
    let text = std::fs::read_to_string(at("scenarios/thesis_damper_grid.toml"))
        .unwrap()
        .replace("../robots/", &format!("{}/robots/", at("").display()))
        .replace("\"B2L\"]", "\"B2Q\"]");
    let path = crate::common::write(&dir, "grid.toml", &text);
    let out = dir.join("out");
    let (ok, _, stderr) = svasim(&[
        "sweep",
        path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!ok);
    assert_one_line_error(&stderr, "grid.toml", "B2Q");
    assert!(
        !out.exists(),
        "output folder created for a sweep that cannot run"
    );
}
