//! `svasim._svasim`: the Python extension of svasim (PyO3). It hands Python plain data —
//! column names with little-endian `f64` bytes, table cells as the CSV writes them, JSON
//! text of the summaries — and the pure-Python package `svasim` (python/svasim) turns them
//! into pyarrow tables, pandas frames and dicts. Every svasim error is raised as
//! `svasim.SvasimError` (a `ValueError`) with the one-line message the command line prints
//! after `error: `; a run that diverges as `svasim.SvasimDiverged`, its subclass.

use anyhow::Context as _;
use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyBytes, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use std::path::{Path, PathBuf};
use svasim::actuator::sva::analytic::{self, Complex64};
use svasim::actuator::sva::{BenchLoad, SvaParams};
use svasim::analysis::population::{self, Plan};
use svasim::format::record::{self, CsvTable};

create_exception!(
    svasim,
    SvasimError,
    PyValueError,
    "Bad input, an I/O error or a failed run: the one-line message of the command line."
);
create_exception!(
    svasim,
    SvasimDiverged,
    SvasimError,
    "A simulation diverged; nothing was written."
);

/// The name a scenario given as a dict goes by in messages (and the base of its relative
/// paths: the current folder).
const DICT_NAME: &str = "<dict>";

fn to_py(e: anyhow::Error) -> PyErr {
    let line = svasim::cmd::common::error_line(&e);
    let diverged = e.chain().any(|c| c.is::<svasim::cmd::run::Diverged>());
    if diverged {
        SvasimDiverged::new_err(line)
    } else {
        SvasimError::new_err(line)
    }
}

fn bad(path: &Path, key: &str, reason: impl std::fmt::Display) -> PyErr {
    SvasimError::new_err(format!("{}: {key}: {reason}", path.display()))
}

/// A Python value as a TOML value (`key` names it in the error).
fn toml_of(path: &Path, key: &str, v: &Bound<'_, PyAny>) -> PyResult<toml::Value> {
    // bool before int: Python's bool is an int.
    if let Ok(b) = v.cast::<PyBool>() {
        return Ok(toml::Value::Boolean(b.is_true()));
    }
    if let Ok(i) = v.cast::<PyInt>() {
        return i
            .extract::<i64>()
            .map(toml::Value::Integer)
            .map_err(|_| bad(path, key, "the integer does not fit in 64 bits"));
    }
    if let Ok(f) = v.cast::<PyFloat>() {
        return Ok(toml::Value::Float(f.value()));
    }
    if let Ok(s) = v.cast::<PyString>() {
        return Ok(toml::Value::String(s.extract::<String>()?));
    }
    if let Ok(d) = v.cast::<PyDict>() {
        return Ok(toml::Value::Table(table_of(path, key, d)?));
    }
    if v.cast::<PyList>().is_ok() || v.cast::<PyTuple>().is_ok() {
        let mut out = Vec::new();
        for (i, item) in v.try_iter()?.enumerate() {
            out.push(toml_of(path, &format!("{key}[{i}]"), &item?)?);
        }
        return Ok(toml::Value::Array(out));
    }
    // numpy scalars and other numbers: through float() when they have it.
    if let Ok(f) = v.extract::<f64>() {
        return Ok(toml::Value::Float(f));
    }
    let ty = v.get_type().name()?.to_string();
    Err(bad(
        path,
        key,
        format!("a Python {ty} has no scenario value (give a bool, int, float, str, list or dict)"),
    ))
}

fn table_of(path: &Path, key: &str, d: &Bound<'_, PyDict>) -> PyResult<toml::Table> {
    let mut t = toml::Table::new();
    for (k, v) in d.iter() {
        let Ok(k) = k.cast::<PyString>() else {
            return Err(bad(path, key, "a dict key is not a string"));
        };
        let k: String = k.extract()?;
        let at = if key.is_empty() {
            k.clone()
        } else {
            format!("{key}.{k}")
        };
        let value = toml_of(path, &at, &v)?;
        t.insert(k, value);
    }
    Ok(t)
}

/// A TOML value as a Python value.
fn py_of<'py>(py: Python<'py>, v: &toml::Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        toml::Value::String(s) => PyString::new(py, s).into_any(),
        toml::Value::Integer(i) => i.into_pyobject(py)?.into_any(),
        toml::Value::Float(f) => PyFloat::new(py, *f).into_any(),
        toml::Value::Boolean(b) => PyBool::new(py, *b).to_owned().into_any(),
        toml::Value::Datetime(d) => PyString::new(py, &d.to_string()).into_any(),
        toml::Value::Array(a) => {
            let items = a
                .iter()
                .map(|x| py_of(py, x))
                .collect::<PyResult<Vec<_>>>()?;
            PyList::new(py, items)?.into_any()
        }
        toml::Value::Table(t) => {
            let d = PyDict::new(py);
            for (k, x) in t {
                d.set_item(k, py_of(py, x)?)?;
            }
            d.into_any()
        }
    })
}

/// A scenario: its file (or `<dict>`) and its TOML table, validated. Immutable: `set`
/// returns a new one.
#[pyclass(module = "svasim._svasim", frozen)]
#[derive(Clone)]
struct Scenario {
    path: PathBuf,
    table: toml::Table,
    name: String,
}

impl Scenario {
    fn new(path: PathBuf, table: toml::Table) -> PyResult<Scenario> {
        let scn =
            svasim::scenario::resolve_table(&path, table.clone()).map_err(|e| to_py(e.into()))?;
        Ok(Scenario {
            path,
            table,
            name: scn.name,
        })
    }

    fn resolve(&self) -> anyhow::Result<svasim::scenario::Scenario> {
        Ok(svasim::scenario::resolve_table(
            &self.path,
            self.table.clone(),
        )?)
    }
}

#[pymethods]
impl Scenario {
    /// Reads and validates the scenario file at `path`.
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Scenario> {
        let table = svasim::scenario::read_table(&path).map_err(|e| to_py(e.into()))?;
        Scenario::new(path, table)
    }

    /// A scenario from a dict of the file's tables (relative paths from the current
    /// folder); messages name it `name`.
    #[staticmethod]
    #[pyo3(signature = (table, name = None))]
    fn from_dict(table: &Bound<'_, PyDict>, name: Option<String>) -> PyResult<Scenario> {
        let path = PathBuf::from(name.unwrap_or_else(|| DICT_NAME.to_string()));
        let t = table_of(&path, "", table)?;
        Scenario::new(path, t)
    }

    /// A copy with the dotted `key` (as `sweep` and `population` take it, e.g.
    /// `joints.elbow.actuator.b1_nms_per_rad` or `patient.behaviours[0].peak_nm`) set to
    /// `value`, validated.
    fn set(&self, key: &str, value: &Bound<'_, PyAny>) -> PyResult<Scenario> {
        let v = toml_of(&self.path, key, value)?;
        let mut t = self.table.clone();
        svasim::scenario::set_key_at(&self.path, &mut t, key, v, "set")
            .map_err(|e| to_py(e.into()))?;
        Scenario::new(self.path.clone(), t)
    }

    /// The scenario's tables as a dict.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        py_of(py, &toml::Value::Table(self.table.clone()))
    }

    /// The scenario's name (its outputs are `<name>.*`).
    #[getter]
    fn name(&self) -> String {
        self.name.clone()
    }

    /// The file it was read from, or `<dict>`.
    #[getter]
    fn path(&self) -> String {
        self.path.display().to_string()
    }

    fn __repr__(&self) -> String {
        format!("Scenario({:?} from {})", self.name, self.path.display())
    }
}

/// Little-endian bytes of `values` (numpy.frombuffer(..., "<f8") reads them back).
fn f64_bytes<'py>(py: Python<'py>, values: &[f64]) -> Bound<'py, PyBytes> {
    let mut b = Vec::with_capacity(values.len() * 8);
    for v in values {
        b.extend_from_slice(&v.to_le_bytes());
    }
    PyBytes::new(py, &b)
}

/// The columns of a CSV file svasim wrote, as numbers: each cell parsed from its text (the
/// shortest form that reads back to the same f64); an empty cell is NaN.
fn csv_columns(path: &Path) -> anyhow::Result<(Vec<String>, Vec<Vec<f64>>)> {
    let mut records = record::read_csv(path)?.into_iter();
    let head = records
        .next()
        .with_context(|| format!("{}: empty table", path.display()))?;
    let header: Vec<String> = head.iter().map(str::to_string).collect();
    let mut cols = vec![Vec::new(); header.len()];
    for r in records {
        for (c, cell) in r.iter().enumerate() {
            let v = if cell.is_empty() {
                f64::NAN
            } else {
                cell.parse::<f64>().map_err(|_| {
                    anyhow::anyhow!(
                        "{}: line {}: column {}: '{cell}' is not a number",
                        path.display(),
                        r.line(),
                        header[c]
                    )
                })?
            };
            cols[c].push(v);
        }
    }
    Ok((header, cols))
}

static SCRATCH: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

/// A fresh private folder for a run whose files the caller did not ask for.
fn scratch_dir() -> PathBuf {
    let n = SCRATCH.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    std::env::temp_dir().join(format!("svasim-py-{}-{n}", std::process::id()))
}

/// Column names and each column's f64 bytes.
type Columns<'py> = (Vec<String>, Vec<Bound<'py, PyBytes>>);

/// An actuator kind and its logged columns.
type Variant<'py> = (String, Columns<'py>);

/// Runs `scenario` as `svasim run` does; returns ((columns, f64 bytes per column), summary
/// JSON, files written). The series are the CSV's; `out` keeps the files (the recording
/// too with `rrd`), else they go to a scratch folder removed afterwards.
#[pyfunction]
#[pyo3(signature = (scenario, out = None, rrd = false))]
fn run<'py>(
    py: Python<'py>,
    scenario: &Scenario,
    out: Option<PathBuf>,
    rrd: bool,
) -> PyResult<(Columns<'py>, String, Vec<String>)> {
    let scn = scenario.resolve().map_err(to_py)?;
    let keep = out.is_some();
    let dir = out.unwrap_or_else(scratch_dir);
    let result = py.detach(|| -> anyhow::Result<_> {
        let done = svasim::cmd::run::run_to_dir(&scn, &dir, rrd)?;
        let csv = done.files.csv.clone().context("the run wrote no CSV")?;
        let (header, cols) = csv_columns(&csv)?;
        let summary = serde_json::to_string(&done.summary)?;
        let mut written: Vec<String> = vec![csv.display().to_string()];
        if let Some(r) = &done.files.rrd {
            written.push(r.display().to_string());
        }
        written.push(done.files.summary.display().to_string());
        Ok((header, cols, summary, written))
    });
    if !keep {
        let _ = std::fs::remove_dir_all(&dir);
    }
    let (header, cols, summary, written) = result.map_err(to_py)?;
    let bytes = cols.iter().map(|c| f64_bytes(py, c)).collect();
    Ok((
        (header, bytes),
        summary,
        if keep { written } else { Vec::new() },
    ))
}

/// The scenario once per actuator kind, all else equal, in memory: (the comparison's JSON
/// as `compare.json` holds it, the printed table, per kind its name and logged columns).
#[pyfunction]
#[pyo3(signature = (scenario, actuators = vec!["sva".to_string(), "stiff".to_string(), "sea".to_string(), "ideal".to_string()]))]
fn compare<'py>(
    py: Python<'py>,
    scenario: &Scenario,
    actuators: Vec<String>,
) -> PyResult<(String, String, Vec<Variant<'py>>)> {
    use svasim::cmd::common;
    let scn = scenario.resolve().map_err(to_py)?;
    let kinds = actuators
        .iter()
        .map(|k| common::actuator_kind(k).map_err(|e| bad(&scenario.path, "actuators", e)))
        .collect::<PyResult<Vec<_>>>()?;
    let done = py.detach(|| -> anyhow::Result<_> {
        common::distinct_kinds(&kinds)?;
        common::refuse_closed_loop(&scn, "compare")?;
        for &k in &kinds {
            svasim::analysis::compare::variant(&scn, k)?;
        }
        let variants = svasim::analysis::compare::run(&scn, &kinds)?;
        let report =
            serde_json::to_string(&svasim::report::schema::CompareReport::new(&scn, &variants))?;
        let table = svasim::analysis::compare::table(&scn, &variants);
        let logs: Vec<(String, record::SeriesLog)> = variants
            .iter()
            .map(|v| {
                (
                    v.kind.name().to_string(),
                    svasim::report::columns::series_log(&v.log),
                )
            })
            .collect();
        Ok((report, table, logs))
    });
    let (report, table, logs) = done.map_err(to_py)?;
    let variants = logs
        .into_iter()
        .map(|(k, log)| {
            let mut names = vec!["t_s".to_string()];
            let mut cols = vec![f64_bytes(py, &log.times_s)];
            for s in &log.series {
                names.push(s.csv_column.clone());
                cols.push(f64_bytes(py, &s.values));
            }
            (k, (names, cols))
        })
        .collect();
    Ok((report, table, variants))
}

/// `svasim impedance` in memory: the report's JSON (as `<name>.impedance.json` holds it).
#[pyfunction]
#[pyo3(signature = (scenario, joint, mode = "frequency", fmin = 0.1, fmax = 50.0, points = 15, amplitude_rad_s = 1.0, actuators = vec!["sva".to_string(), "stiff".to_string(), "sea".to_string()], under_command = false))]
#[allow(clippy::too_many_arguments)]
fn impedance(
    py: Python<'_>,
    scenario: &Scenario,
    joint: String,
    mode: &str,
    fmin: f64,
    fmax: f64,
    points: usize,
    amplitude_rad_s: f64,
    actuators: Vec<String>,
    under_command: bool,
) -> PyResult<String> {
    use svasim::cmd::impedance::{self as imp, Mode};
    let scn = scenario.resolve().map_err(to_py)?;
    let mode = match mode {
        "frequency" => Mode::Frequency,
        "speed" => Mode::Speed,
        other => {
            return Err(bad(
                &scenario.path,
                "mode",
                format!("'{other}' is neither 'frequency' nor 'speed'"),
            ))
        }
    };
    if points > imp::MAX_POINTS {
        return Err(bad(
            &scenario.path,
            "points",
            format!("{points} is over the {} points allowed", imp::MAX_POINTS),
        ));
    }
    let kinds = actuators
        .iter()
        .map(|k| {
            svasim::cmd::common::actuator_kind(k).map_err(|e| bad(&scenario.path, "actuators", e))
        })
        .collect::<PyResult<Vec<_>>>()?;
    let args = imp::Args {
        scenario: scenario.path.clone(),
        joint,
        mode,
        fmin,
        fmax,
        points,
        amplitude: amplitude_rad_s,
        actuators: kinds,
        under_command,
        out: PathBuf::new(),
    };
    py.detach(|| -> anyhow::Result<String> {
        let (setup, pts) =
            imp::setup(&args, &scn).map_err(|e| e.context(scn.source.display().to_string()))?;
        let speed = args.mode == Mode::Speed;
        let curves = imp::measure(&scn, &setup, &pts, speed, &|_, _| {})?;
        Ok(serde_json::to_string(&imp::report(
            &args, &scn, &setup, &pts, &curves,
        ))?)
    })
    .map_err(to_py)
}

fn plan_of(scenario: &Scenario) -> anyhow::Result<Plan> {
    Ok(Plan::from_table(&scenario.path, scenario.table.clone())?)
}

/// The study of a scenario's `[population]`: (runs, cells, parameter keys, grid keys).
#[pyfunction]
fn population_plan(scenario: &Scenario) -> PyResult<(usize, usize, Vec<String>, Vec<String>)> {
    let plan = plan_of(scenario).map_err(to_py)?;
    Ok((
        plan.runs(),
        plan.cells.len(),
        plan.spec.parameters.iter().map(|p| p.key.clone()).collect(),
        plan.spec.grid.iter().map(|a| a.key.clone()).collect(),
    ))
}

/// Resolves every run of `runs` without running it (the first bad one is the error).
#[pyfunction]
#[pyo3(signature = (scenario, runs, workers = None))]
fn population_validate(
    py: Python<'_>,
    scenario: &Scenario,
    runs: Vec<usize>,
    workers: Option<usize>,
) -> PyResult<()> {
    let plan = plan_of(scenario).map_err(to_py)?;
    py.detach(|| pool(workers)?.install(|| Ok(plan.validate_runs(&runs)?)))
        .map_err(to_py)
}

fn pool(workers: Option<usize>) -> anyhow::Result<rayon::ThreadPool> {
    let b = rayon::ThreadPoolBuilder::new();
    match workers {
        Some(n) => b.num_threads(n),
        None => b,
    }
    .build()
    .context("cannot start the worker threads")
}

/// Runs the given runs of the study (on `workers` threads); (header, rows of text cells as
/// the CSV holds them). One task of a cluster calls this on its chunk.
#[pyfunction]
#[pyo3(signature = (scenario, runs, workers = None))]
fn population_rows(
    py: Python<'_>,
    scenario: &Scenario,
    runs: Vec<usize>,
    workers: Option<usize>,
) -> PyResult<(Vec<String>, Vec<Vec<String>>)> {
    let plan = plan_of(scenario).map_err(to_py)?;
    py.detach(|| -> anyhow::Result<_> {
        let rows = pool(workers)?.install(|| plan.run_runs(&runs, &|_, _| {}))?;
        let table = population::table(&plan.path, &rows)?;
        Ok((table.header.clone(), population::text_rows(&table)))
    })
    .map_err(to_py)
}

/// Writes the whole study's table (CSV, Parquet) and summary to `out` from its rows, as
/// `svasim population` does; (csv, parquet, json paths, the printed summary). The rows must
/// be every run once, in order; a table with a diverged run raises `SvasimDiverged` and
/// writes nothing unless `keep_diverged`.
#[pyfunction]
#[pyo3(signature = (scenario, header, rows, out, keep_diverged = false))]
fn population_write(
    py: Python<'_>,
    scenario: &Scenario,
    header: Vec<String>,
    rows: Vec<Vec<String>>,
    out: PathBuf,
    keep_diverged: bool,
) -> PyResult<(String, String, String, String)> {
    let plan = plan_of(scenario).map_err(to_py)?;
    py.detach(|| -> anyhow::Result<_> {
        let path = plan.path.display().to_string();
        let col = |name: &str| {
            header
                .iter()
                .position(|h| h == name)
                .with_context(|| format!("{path}: population table: no column '{name}'"))
        };
        let (run_c, complete_c) = (col("run")?, col("complete")?);
        if rows.len() != plan.runs() {
            anyhow::bail!(
                "{path}: population table: {} rows for a study of {} runs",
                rows.len(),
                plan.runs()
            );
        }
        for (i, r) in rows.iter().enumerate() {
            if r.len() != header.len() || r[run_c] != i.to_string() {
                anyhow::bail!("{path}: population table: row {i} is not run {i} (every run once, in order, with the header's columns)");
            }
        }
        let diverged = rows.iter().filter(|r| r[complete_c] != "true").count();
        if diverged > 0 && !keep_diverged {
            return Err(svasim::cmd::run::Diverged(format!(
                "{path}: {diverged} run(s) diverged (verdict FAIL, complete = false); no table written (keep_diverged=True writes it; check the sampled ranges, or try a smaller integration.dt_s)"
            ))
            .into());
        }
        let table = CsvTable::from_text_rows(header.clone(), &rows);
        svasim::cmd::common::prepare_out_dir(&out)?;
        let (csv, json) = svasim::cmd::population::output_paths(&out, &plan.base.name, None);
        svasim::cmd::common::remove_previous(&[&json, &csv])?;
        let summary = svasim::cmd::population::write_study(&plan, None, &csv, &json, &table)?;
        Ok((
            csv.display().to_string(),
            svasim::cmd::population::parquet_path(&csv)
                .display()
                .to_string(),
            json.display().to_string(),
            summary.render(),
        ))
    })
    .map_err(to_py)
}

/// The thesis SVA (damper B1H, Table 1's motor and gearbox) on the thesis bench (Jl, and
/// damper B2 = B2M), with `params` overriding any of: b1_nms_per_rad, b2_nms_per_rad,
/// jl_kgm2, gear_ratio, torque_constant_nm_per_a, resistance_ohm, rotor_inertia_kgm2,
/// gearbox_inertia_kgm2.
fn sva_of(params: &Bound<'_, PyDict>) -> PyResult<(SvaParams, BenchLoad)> {
    use svasim::actuator::thesis;
    let mut p = thesis::sva_b1h();
    let mut load = BenchLoad {
        jl_kgm2: thesis::LOAD_INERTIA_KGM2,
        b2_nms_per_rad: thesis::damper_preset("B2M").unwrap_or(f64::NAN),
    };
    let at = Path::new("sva");
    for (k, v) in params.iter() {
        let k: String = k.extract()?;
        let x: f64 = v.extract().map_err(|_| bad(at, &k, "not a number"))?;
        if !x.is_finite() {
            return Err(bad(at, &k, format!("{x} is not a finite number")));
        }
        let slot = match k.as_str() {
            "b1_nms_per_rad" => &mut p.b1_nms_per_rad,
            "b2_nms_per_rad" => &mut load.b2_nms_per_rad,
            "jl_kgm2" => &mut load.jl_kgm2,
            "gear_ratio" => &mut p.drive.gear_ratio,
            "torque_constant_nm_per_a" => &mut p.drive.torque_constant_nm_per_a,
            "resistance_ohm" => &mut p.drive.resistance_ohm,
            "rotor_inertia_kgm2" => &mut p.drive.rotor_inertia_kgm2,
            "gearbox_inertia_kgm2" => &mut p.drive.gearbox_inertia_kgm2,
            other => return Err(bad(at, other, "unknown parameter (known: b1_nms_per_rad, b2_nms_per_rad, jl_kgm2, gear_ratio, torque_constant_nm_per_a, resistance_ohm, rotor_inertia_kgm2, gearbox_inertia_kgm2)")),
        };
        *slot = x;
    }
    Ok((p, load))
}

/// The parameters [`sva_of`] starts from, by name.
#[pyfunction]
fn sva_thesis_parameters() -> Vec<(String, f64)> {
    use svasim::actuator::thesis;
    let p = thesis::sva_b1h();
    [
        ("b1_nms_per_rad", p.b1_nms_per_rad),
        (
            "b2_nms_per_rad",
            thesis::damper_preset("B2M").unwrap_or(f64::NAN),
        ),
        ("jl_kgm2", thesis::LOAD_INERTIA_KGM2),
        ("gear_ratio", p.drive.gear_ratio),
        ("torque_constant_nm_per_a", p.drive.torque_constant_nm_per_a),
        ("resistance_ohm", p.drive.resistance_ohm),
        ("rotor_inertia_kgm2", p.drive.rotor_inertia_kgm2),
        ("gearbox_inertia_kgm2", p.drive.gearbox_inertia_kgm2),
    ]
    .map(|(k, v)| (k.to_string(), v))
    .to_vec()
}

/// Thesis eqs. 13–16: (ω1, ω2, τ) at steady state under `vin_v` volts.
#[pyfunction]
fn sva_steady_state(vin_v: f64, params: &Bound<'_, PyDict>) -> PyResult<(f64, f64, f64)> {
    let (p, load) = sva_of(params)?;
    let s = analytic::steady_state(&p, &load, vin_v);
    Ok((s.omega1_rad_s, s.omega2_rad_s, s.tau_nm))
}

/// A transfer function (`omega1`, `omega2`, `tau`: thesis eqs. 10–12; `impedance`: the
/// shorted output impedance, eq. 21) at each s = re + j·im; (re, im) of the values.
#[pyfunction]
fn sva_transfer(
    which: &str,
    re: Vec<f64>,
    im: Vec<f64>,
    params: &Bound<'_, PyDict>,
) -> PyResult<(Vec<f64>, Vec<f64>)> {
    let (p, load) = sva_of(params)?;
    let f: Box<dyn Fn(Complex64) -> Complex64> = match which {
        "omega1" => Box::new(|s| analytic::transfer_omega1(&p, &load, s)),
        "omega2" => Box::new(|s| analytic::transfer_omega2(&p, &load, s)),
        "tau" => Box::new(|s| analytic::transfer_tau(&p, &load, s)),
        "impedance" => Box::new(|s| analytic::impedance_shorted(&p, s)),
        other => {
            return Err(bad(
                Path::new("sva"),
                "transfer",
                format!("'{other}' is none of omega1, omega2, tau, impedance"),
            ))
        }
    };
    if re.len() != im.len() {
        return Err(bad(
            Path::new("sva"),
            "s",
            "real and imaginary parts differ in length",
        ));
    }
    let z: Vec<Complex64> = re
        .iter()
        .zip(&im)
        .map(|(&a, &b)| f(Complex64::new(a, b)))
        .collect();
    Ok((
        z.iter().map(|c| c.re).collect(),
        z.iter().map(|c| c.im).collect(),
    ))
}

/// Z_SVA(0) = B1·Beff/(B1 + Beff) (thesis eq. 21 at s = 0), N·m·s/rad.
#[pyfunction]
fn sva_impedance_dc(params: &Bound<'_, PyDict>) -> PyResult<f64> {
    Ok(analytic::impedance_shorted_dc(&sva_of(params)?.0))
}

/// η = B1/(B1 + B2) (thesis eq. 17).
#[pyfunction]
fn sva_efficiency(b1_nms_per_rad: f64, b2_nms_per_rad: f64) -> f64 {
    analytic::efficiency(b1_nms_per_rad, b2_nms_per_rad)
}

/// The extension module.
#[pymodule]
fn _svasim(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("SvasimError", py.get_type::<SvasimError>())?;
    m.add("SvasimDiverged", py.get_type::<SvasimDiverged>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<Scenario>()?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(compare, m)?)?;
    m.add_function(wrap_pyfunction!(impedance, m)?)?;
    m.add_function(wrap_pyfunction!(population_plan, m)?)?;
    m.add_function(wrap_pyfunction!(population_validate, m)?)?;
    m.add_function(wrap_pyfunction!(population_rows, m)?)?;
    m.add_function(wrap_pyfunction!(population_write, m)?)?;
    m.add_function(wrap_pyfunction!(sva_thesis_parameters, m)?)?;
    m.add_function(wrap_pyfunction!(sva_steady_state, m)?)?;
    m.add_function(wrap_pyfunction!(sva_transfer, m)?)?;
    m.add_function(wrap_pyfunction!(sva_impedance_dc, m)?)?;
    m.add_function(wrap_pyfunction!(sva_efficiency, m)?)?;
    Ok(())
}
