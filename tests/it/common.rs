//! Helpers shared by the test modules.

use std::path::{Path, PathBuf};

/// The crate root (where Cargo.toml is).
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A path below the crate root.
pub fn at(rel: &str) -> PathBuf {
    root().join(rel)
}

/// A fresh, empty scratch folder for one test, removed with everything in it when the
/// guard is dropped at the end of the test — unless the test is failing, so that what it
/// wrote can be looked at. Without the removal every run of the suite left its outputs
/// (recordings included) in the temporary folder: 6 000 folders and 14 GB after a few
/// dozen runs here.
pub struct Scratch(PathBuf);

impl std::ops::Deref for Scratch {
    type Target = PathBuf;
    fn deref(&self) -> &PathBuf {
        &self.0
    }
}

impl AsRef<Path> for Scratch {
    fn as_ref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<std::ffi::OsStr> for Scratch {
    fn as_ref(&self) -> &std::ffi::OsStr {
        self.0.as_os_str()
    }
}

impl Scratch {
    /// The folder, kept after the guard goes: for a helper whose small input files (a
    /// URDF, a scenario) its caller reads after it returns.
    pub fn keep(self) -> PathBuf {
        let d = self.0.clone();
        std::mem::forget(self);
        d
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

/// A fresh, empty scratch folder for one test (see [`Scratch`]).
pub fn scratch(name: &str) -> Scratch {
    let d = std::env::temp_dir().join(format!("svasim-test-{}-{name}", std::process::id()));
    if d.exists() {
        std::fs::remove_dir_all(&d).unwrap();
    }
    std::fs::create_dir_all(&d).unwrap();
    Scratch(d)
}

/// Writes `text` to `dir/name` and returns the path.
pub fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// Runs the svasim binary with `args`; returns (exit success, stdout, stderr).
pub fn svasim(args: &[&str]) -> (bool, String, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_svasim"))
        .args(args)
        .current_dir(root())
        .output()
        .expect("the svasim binary runs");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Runs the svasim binary with `args` and extra environment variables; returns (exit
/// success, stdout, stderr).
pub fn svasim_env(args: &[&str], env: &[(&str, &std::ffi::OsStr)]) -> (bool, String, String) {
    let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_svasim"));
    cmd.args(args).current_dir(root());
    for (k, v) in env {
        cmd.env(k, v);
    }
    let out = cmd.output().expect("the svasim binary runs");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Copies the folder `from` into `to` (created), recursively.
pub fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let target = to.join(e.file_name());
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &target);
        } else {
            std::fs::copy(e.path(), target).unwrap();
        }
    }
}

/// A copy of a shipped scenario in `dir` with its robot path made absolute and `edits`
/// (`(from, to)` text replacements) applied; returns its path.
pub fn scenario_copy(dir: &Path, shipped: &str, edits: &[(&str, &str)]) -> PathBuf {
    let mut text = std::fs::read_to_string(at(shipped)).unwrap();
    text = text.replace("\"../robots/", &format!("\"{}/robots/", root().display()));
    for (from, to) in edits {
        assert!(text.contains(from), "{shipped} has no {from:?}");
        text = text.replace(from, to);
    }
    let name = Path::new(shipped).file_name().unwrap().to_string_lossy();
    write(dir, &name, &text)
}

/// Reads a JSON file svasim wrote as its schema type, and checks that the type holds all of
/// it: the file deserializes (`deny_unknown_fields` refuses a field the type does not know)
/// and the type serializes back to the same JSON value.
pub fn read_typed<T>(path: &Path) -> T
where
    T: serde::de::DeserializeOwned + serde::Serialize,
{
    let text = std::fs::read_to_string(path).unwrap();
    let typed: T = serde_json::from_str(&text).unwrap_or_else(|e| {
        panic!(
            "{}: not a {}: {e}",
            path.display(),
            std::any::type_name::<T>()
        )
    });
    let value: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(
        serde_json::to_value(&typed).unwrap(),
        value,
        "{}: the schema type does not round-trip",
        path.display()
    );
    typed
}

/// Parses a JSON file written by svasim, after checking it against its schema type (by its
/// name: `.summary.json`, `.drive-*.summary.json`, `.compare.json`, `.sweep.json`,
/// `.impedance.json`, `.identify.json`) with [`read_typed`].
pub fn read_json(path: &Path) -> serde_json::Value {
    use svasim::report::schema::*;
    // `read_typed` checked that the type serializes back to the file's value, so its
    // value is the file's.
    fn value<T: serde::Serialize>(typed: T) -> serde_json::Value {
        serde_json::to_value(typed).unwrap()
    }
    let name = path.file_name().unwrap().to_string_lossy().into_owned();
    if name.contains(".drive-") && name.ends_with(".summary.json") {
        value(read_typed::<DriveSummary>(path))
    } else if name.ends_with(".summary.json") {
        let s: RunSummary = read_typed(path);
        assert_eq!(s.schema_version, SCHEMA_VERSION);
        value(s)
    } else if name.ends_with(".compare.json") {
        value(read_typed::<CompareReport>(path))
    } else if name.ends_with(".sweep.json") {
        value(read_typed::<SweepReport>(path))
    } else if name.ends_with(".impedance.json") || name.ends_with(".impedance_speed.json") {
        value(read_typed::<ImpedanceReport>(path))
    } else if name.ends_with(".identify.json") {
        value(read_typed::<IdentifyReport>(path))
    } else {
        panic!("{name}: no schema type for this file");
    }
}

/// One classical RK4 step of q̈ = accel(q, q̇) (the independent reference integrator of
/// the dynamics tests).
pub fn rk4(accel: impl Fn(&[f64], &[f64]) -> Vec<f64>, q: &mut [f64], v: &mut [f64], h: f64) {
    let add = |a: &[f64], b: &[f64], s: f64| -> Vec<f64> {
        a.iter().zip(b).map(|(x, y)| x + s * y).collect()
    };
    let k1v = accel(q, v);
    let k1q = v.to_vec();
    let (q2, v2) = (add(q, &k1q, h / 2.0), add(v, &k1v, h / 2.0));
    let k2v = accel(&q2, &v2);
    let (q3, v3) = (add(q, &v2, h / 2.0), add(v, &k2v, h / 2.0));
    let k3v = accel(&q3, &v3);
    let (q4, v4) = (add(q, &v3, h), add(v, &k3v, h));
    let k4v = accel(&q4, &v4);
    for i in 0..q.len() {
        q[i] += h / 6.0 * (k1q[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]);
        v[i] += h / 6.0 * (k1v[i] + 2.0 * k2v[i] + 2.0 * k3v[i] + k4v[i]);
    }
}

/// A shipped scenario with one dotted key set (as `svasim sweep` sets it), resolved.
pub fn shipped_with(rel: &str, key: &str, value: toml::Value) -> svasim::scenario::Scenario {
    let path = at(rel);
    let mut table = svasim::scenario::read_table(&path).unwrap();
    svasim::scenario::set_key(&path, &mut table, key, value).unwrap();
    svasim::scenario::resolve_table(&path, table).unwrap()
}

/// Both multibody engines, for the physics-level tests that must hold on each.
pub const ENGINES: [svasim::physics::EngineKind; 2] = [
    svasim::physics::EngineKind::Articulated,
    svasim::physics::EngineKind::Rapier,
];

/// Checks that the recording at `rrd` holds the CSV table at `csv` under `prefix` (`""`, or
/// a comparison variant's `"sva/"`): every joint column `J.ch` as the series
/// `/<prefix>joints/J/ch`, with the CSV's times and values bit for bit (NaN as NaN), and as
/// many series under the prefix as the table has value columns. Returns the rows checked.
pub fn assert_recording_holds_csv(rrd: &Path, csv: &Path, prefix: &str) -> usize {
    let scalars = svasim::format::record::read_rrd_scalars(rrd).unwrap();
    let rows = svasim::format::record::read_csv(csv).unwrap();
    let header: Vec<String> = rows[0].iter().map(str::to_string).collect();
    assert_eq!(header[0], "t_s");
    let under: Vec<&String> = scalars
        .keys()
        .filter(|k| k.starts_with(&format!("/{prefix}")) && !k.starts_with("/events"))
        .collect();
    let values = header.len() - 1;
    if prefix.is_empty() {
        assert!(under.len() >= values, "{}: {under:?}", rrd.display());
    } else {
        assert_eq!(under.len(), values, "{}: {under:?}", rrd.display());
    }
    let num = |s: &str| s.parse::<f64>().unwrap();
    let mut joint_columns = 0;
    for (c, name) in header.iter().enumerate().skip(1) {
        let Some((joint, ch)) = name.split_once('.') else {
            continue;
        };
        let key = format!("/{prefix}joints/{joint}/{ch}");
        let Some(series) = scalars.get(&key) else {
            continue;
        };
        joint_columns += 1;
        assert_eq!(series.len(), rows.len() - 1, "{key}");
        for (r, &(t, v)) in rows[1..].iter().zip(series) {
            let (t_csv, v_csv) = (num(r.get(0).unwrap()), num(r.get(c).unwrap()));
            assert!((t - t_csv).abs() <= 1e-9, "{key}: t {t} vs {t_csv}");
            assert!(
                v.to_bits() == v_csv.to_bits() || (v.is_nan() && v_csv.is_nan()),
                "{key} at {t}: {v} vs {v_csv}"
            );
        }
    }
    assert!(
        joint_columns > 0,
        "{}: no joint column recorded",
        rrd.display()
    );
    rows.len() - 1
}
