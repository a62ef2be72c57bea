//! Rig logs: the CSV a hardware rig (or svasim) records, modelled on the thesis's bench —
//! command voltage, two encoder angles and a torque gage, sampled at a fixed rate (2 kHz
//! in the thesis, section 3.2). Read by the `replay` driver and by `svasim identify`.
//!
//! Both the log and the calibration table are read by svasim's one CSV reader
//! ([`record::read_csv`]): lines whose first non-blank character is `#` are comments, blank
//! lines are skipped, cells may be quoted (RFC 4180, as svasim writes a column name that
//! needs it) and surrounding whitespace is dropped. Every error names the file, the line
//! (and column) and the reason.
//!
//! # Columns
//! The first record is the header; `t_s` is the first column, then per joint
//! `<joint>.<quantity>`:
//!
//! | column | unit | required | meaning |
//! |---|---|---|---|
//! | `t_s` | s | yes | sample time, strictly increasing |
//! | `<joint>.vin_v` | V | yes | commanded motor voltage, held until the next sample |
//! | `<joint>.theta1_rad` | rad | yes | gearbox-output (damper casing) encoder |
//! | `<joint>.theta2_rad` | rad | no (0) | joint (damper rotor) encoder; absent when the far end is held by the gage |
//! | `<joint>.gage_v` | V | no | raw torque-gage voltage, converted by a calibration table |
//! | `<joint>.gage_nm` | N·m | no | torque-gage reading already in N·m |
//! | `<joint>.current_a` | A | no | motor current |
//!
//! Other columns (e.g. the estimates `svasim run` and `svasim drive` also write) are
//! ignored and listed as such, so the CSV of a run can be replayed or identified directly.
//! Optional columns may hold `NaN` for "not measured"; required ones must be finite.
//!
//! # Calibration table
//! A CSV with header `gage_v,torque_nm` and at least two rows with strictly increasing
//! voltages (the maker's calibration sheet). Between rows the torque is interpolated
//! linearly; beyond the ends the end segments are extended.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::record::{self, CsvRecord};

/// A rig-log or calibration error: file, where, why (one line).
#[derive(Debug, thiserror::Error)]
#[error("{file}: {place}: {reason}")]
pub struct RigLogError {
    /// The file.
    pub file: String,
    /// Line and/or column.
    pub place: String,
    /// What is wrong.
    pub reason: String,
}

fn error(file: &Path, place: impl Into<String>, reason: impl Into<String>) -> RigLogError {
    RigLogError {
        file: file.display().to_string(),
        place: place.into(),
        reason: reason.into(),
    }
}

/// One joint's columns.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RigJoint {
    /// Joint name (the column prefix).
    pub name: String,
    /// Commanded voltage, V.
    pub vin_v: Vec<f64>,
    /// θ1, rad.
    pub theta1_rad: Vec<f64>,
    /// θ2, rad, if logged.
    pub theta2_rad: Option<Vec<f64>>,
    /// Raw gage voltage, V, if logged.
    pub gage_v: Option<Vec<f64>>,
    /// Gage reading in N·m, if logged so.
    pub gage_nm: Option<Vec<f64>>,
    /// Motor current, A, if logged.
    pub current_a: Option<Vec<f64>>,
}

/// A parsed rig log.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RigLog {
    /// The file.
    pub path: PathBuf,
    /// Sample times, s.
    pub times_s: Vec<f64>,
    /// Joints in the order their `theta1_rad` columns appear.
    pub joints: Vec<RigJoint>,
    /// Columns not used.
    pub ignored_columns: Vec<String>,
}

/// Reads `path` with the one CSV reader ([`record::read_csv`]): comments and blank lines
/// skipped, cells unquoted and trimmed, each record with its line.
fn records(path: &Path) -> Result<Vec<CsvRecord>, RigLogError> {
    record::read_csv(path).map_err(|e| {
        let place = e.line.map_or("(file)".to_string(), |n| format!("line {n}"));
        error(path, place, e.reason)
    })
}

/// A cell as a number: `NaN`, `inf` and `-inf` included (Rust's `f64` syntax).
fn number(cell: &str) -> Option<f64> {
    cell.parse().ok()
}

/// The cells of a record for an error message, as the file would show them.
fn shown(r: &CsvRecord) -> String {
    r.iter().collect::<Vec<_>>().join(",")
}

/// The quantities a rig log may carry per joint, and whether each is required.
const QUANTITIES: [(&str, bool); 6] = [
    ("vin_v", true),
    ("theta1_rad", true),
    ("theta2_rad", false),
    ("gage_v", false),
    ("gage_nm", false),
    ("current_a", false),
];

impl RigLog {
    /// Reads a rig log.
    pub fn read(path: &Path) -> Result<RigLog, RigLogError> {
        let (names, columns, line_numbers) = read_columns(path)?;
        let times_s = columns[0].clone();
        check_times(path, &times_s, &line_numbers)?;
        let (order, by_joint, ignored) = group_columns(path, &names)?;
        let mut joints = Vec::new();
        for jn in order {
            joints.push(joint(path, &jn, &by_joint[&jn], &columns)?);
        }
        if joints.is_empty() {
            return Err(error(
                path,
                "line 1",
                "no joint columns: expected <joint>.vin_v and <joint>.theta1_rad",
            ));
        }
        Ok(RigLog {
            path: path.to_path_buf(),
            times_s,
            joints,
            ignored_columns: ignored,
        })
    }

    /// The joint named `name`.
    pub fn joint(&self, name: &str) -> Option<&RigJoint> {
        self.joints.iter().find(|j| j.name == name)
    }

    /// Joint `j`'s gage torque in N·m: `gage_nm` as logged, or `gage_v` through
    /// `calibration`; `Ok(None)` if the joint has no gage.
    pub fn gage_torque_nm(
        &self,
        j: &RigJoint,
        calibration: Option<&Calibration>,
    ) -> Result<Option<Vec<f64>>, RigLogError> {
        if let Some(nm) = &j.gage_nm {
            return Ok(Some(nm.clone()));
        }
        match (&j.gage_v, calibration) {
            (None, _) => Ok(None),
            (Some(v), Some(cal)) => Ok(Some(v.iter().map(|&x| cal.torque_nm(x)).collect())),
            (Some(_), None) => Err(error(
                &self.path,
                format!("column '{}.gage_v'", j.name),
                "a gage voltage needs a calibration table: pass --calibration CAL.csv or put LOG.calibration.csv beside the log",
            )),
        }
    }

    /// The calibration table beside `log` (`<stem>.calibration.csv`), if there is one.
    pub fn sidecar_calibration(log: &Path) -> Option<PathBuf> {
        let stem = log.file_stem()?.to_string_lossy().into_owned();
        let p = log.with_file_name(format!("{stem}.calibration.csv"));
        p.exists().then_some(p)
    }
}

/// The header and every column of a log as numbers, with each data row's line number.
type Columns = (Vec<String>, Vec<Vec<f64>>, Vec<usize>);

fn read_columns(path: &Path) -> Result<Columns, RigLogError> {
    let mut rows = records(path)?.into_iter();
    let header = rows
        .next()
        .ok_or_else(|| error(path, "(file)", "no header line: the log is empty"))?;
    let names: Vec<String> = header.iter().map(str::to_string).collect();
    if names.first().map(String::as_str) != Some("t_s") {
        return Err(error(
            path,
            format!("line {}", header.line()),
            format!("the first column must be t_s, got '{}'", names[0]),
        ));
    }
    let mut columns: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
    let mut line_numbers = Vec::new();
    for row in rows {
        let i = row.line();
        line_numbers.push(i);
        if row.len() != names.len() {
            return Err(error(
                path,
                format!("line {i}"),
                format!("{} fields, the header has {}", row.len(), names.len()),
            ));
        }
        for (c, f) in row.iter().enumerate() {
            let v = number(f).ok_or_else(|| {
                error(
                    path,
                    format!("line {i}, column '{}'", names[c]),
                    if f.is_empty() {
                        "an empty cell is not a number (write NaN for \"not measured\")".to_string()
                    } else {
                        format!("'{f}' is not a number")
                    },
                )
            })?;
            columns[c].push(v);
        }
    }
    Ok((names, columns, line_numbers))
}

/// At least two samples, at finite and strictly increasing times.
fn check_times(path: &Path, times_s: &[f64], line_numbers: &[usize]) -> Result<(), RigLogError> {
    if times_s.len() < 2 {
        return Err(error(path, "(file)", "needs at least two samples"));
    }
    for (k, w) in times_s.windows(2).enumerate() {
        if !(w[0].is_finite() && w[1].is_finite() && w[1] > w[0]) {
            return Err(error(
                path,
                format!("line {}, column 't_s'", line_numbers[k + 1]),
                format!(
                    "times must be finite and strictly increasing ({} after {})",
                    w[1], w[0]
                ),
            ));
        }
    }
    Ok(())
}

/// Joints in the order their first column appears, each quantity's column index, and the
/// columns no joint uses.
type Grouped = (
    Vec<String>,
    BTreeMap<String, BTreeMap<&'static str, usize>>,
    Vec<String>,
);

fn group_columns(path: &Path, names: &[String]) -> Result<Grouped, RigLogError> {
    let mut by_joint: BTreeMap<String, BTreeMap<&'static str, usize>> = BTreeMap::new();
    let mut order: Vec<String> = Vec::new();
    let mut ignored = Vec::new();
    for (c, name) in names.iter().enumerate().skip(1) {
        let hit = name.rsplit_once('.').and_then(|(joint, q)| {
            QUANTITIES
                .iter()
                .find(|(n, _)| *n == q)
                .map(|(n, _)| (joint, *n))
        });
        match hit {
            Some((joint, q)) => {
                if !by_joint.contains_key(joint) {
                    order.push(joint.to_string());
                }
                if by_joint
                    .entry(joint.to_string())
                    .or_default()
                    .insert(q, c)
                    .is_some()
                {
                    return Err(error(
                        path,
                        format!("column '{name}'"),
                        "appears more than once",
                    ));
                }
            }
            None => ignored.push(name.clone()),
        }
    }
    Ok((order, by_joint, ignored))
}

/// Joint `jn`'s signals from its columns `cols`: the required ones finite, an optional one
/// that is NaN throughout counted as absent.
fn joint(
    path: &Path,
    jn: &str,
    cols: &BTreeMap<&'static str, usize>,
    columns: &[Vec<f64>],
) -> Result<RigJoint, RigLogError> {
    let get = |q: &str, required: bool| -> Result<Option<Vec<f64>>, RigLogError> {
        let Some(&c) = cols.get(q) else {
            return if required {
                Err(error(
                    path,
                    format!("column '{jn}.{q}'"),
                    "missing (see the rig-log columns in docs/hardware/drivers.md)",
                ))
            } else {
                Ok(None)
            };
        };
        let v = &columns[c];
        if required {
            if let Some(k) = v.iter().position(|x| !x.is_finite()) {
                return Err(error(
                    path,
                    format!("column '{jn}.{q}', sample {k}"),
                    format!("must be finite, got {}", v[k]),
                ));
            }
        } else if v.iter().all(|x| x.is_nan()) {
            return Ok(None);
        }
        Ok(Some(v.clone()))
    };
    Ok(RigJoint {
        name: jn.to_string(),
        vin_v: get("vin_v", QUANTITIES[0].1)?.unwrap_or_default(),
        theta1_rad: get("theta1_rad", QUANTITIES[1].1)?.unwrap_or_default(),
        theta2_rad: get("theta2_rad", false)?,
        gage_v: get("gage_v", false)?,
        gage_nm: get("gage_nm", false)?,
        current_a: get("current_a", false)?,
    })
}

/// A torque-gage calibration: gage voltage → torque, piecewise linear.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    /// (gage_v, torque_nm), voltages strictly increasing, at least two.
    pub points: Vec<(f64, f64)>,
}

impl Calibration {
    /// Reads a calibration table (header `gage_v,torque_nm`).
    pub fn read(path: &Path) -> Result<Calibration, RigLogError> {
        let mut rows = records(path)?.into_iter();
        match rows.next() {
            Some(h) if h.iter().eq(["gage_v", "torque_nm"]) => {}
            Some(h) => {
                return Err(error(
                    path,
                    format!("line {}", h.line()),
                    format!("the header must be 'gage_v,torque_nm', got '{}'", shown(&h)),
                ))
            }
            None => return Err(error(path, "(file)", "empty calibration table")),
        }
        let mut points = Vec::new();
        for r in rows {
            let finite = |c: Option<&str>| c.and_then(number).filter(|v| v.is_finite());
            match (r.len(), finite(r.get(0)), finite(r.get(1))) {
                (2, Some(v), Some(t)) => points.push((v, t)),
                _ => {
                    return Err(error(
                        path,
                        format!("line {}", r.line()),
                        format!(
                            "expected two finite numbers gage_v,torque_nm, got '{}'",
                            shown(&r)
                        ),
                    ))
                }
            }
        }
        Calibration::new(points).map_err(|why| error(path, "(table)", why))
    }

    /// A table from points; at least two, voltages strictly increasing.
    pub fn new(points: Vec<(f64, f64)>) -> Result<Calibration, String> {
        if points.len() < 2 {
            return Err("needs at least two points".into());
        }
        if points.windows(2).any(|w| w[1].0 <= w[0].0) {
            return Err("gage voltages must be strictly increasing".into());
        }
        Ok(Calibration { points })
    }

    /// The torque for gage voltage `v`, N·m.
    pub fn torque_nm(&self, v: f64) -> f64 {
        let p = &self.points;
        let k = p
            .windows(2)
            .position(|w| v <= w[1].0)
            .unwrap_or(p.len() - 2);
        let ((v0, t0), (v1, t1)) = (p[k], p[k + 1]);
        t0 + (v - v0) * (t1 - t0) / (v1 - v0)
    }
}
