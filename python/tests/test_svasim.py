"""The Python package against the command line (a separate process, the same scenarios):
the series of a run to the bit, a population study byte for byte locally and through Ray,
the closed forms against the thesis's equations written out again here, and bad input
raising the command line's one-line message."""

from __future__ import annotations

import cmath
import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

import svasim

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    tomllib = None

ROOT = Path(__file__).resolve().parents[2]


def svasim_bin() -> str:
    """The command line built by `cargo test --release` (python/test.sh says where)."""
    env = os.environ.get("SVASIM_BIN")
    if env:
        return env
    target = os.environ.get("CARGO_TARGET_DIR", str(ROOT / "target"))
    return str(Path(target) / "release" / "svasim")


def cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [svasim_bin(), *args], cwd=ROOT, capture_output=True, text=True, check=False
    )


@pytest.fixture(autouse=True)
def at_root(monkeypatch):
    monkeypatch.chdir(ROOT)


def scenario_copy(tmp: Path, shipped: str, edits=()) -> Path:
    """A shipped scenario copied to `tmp`, its robot path made absolute, `edits` applied."""
    text = (ROOT / shipped).read_text()
    text = text.replace('"../robots/', f'"{ROOT}/robots/')
    for old, new in edits:
        assert old in text, old
        text = text.replace(old, new)
    path = tmp / Path(shipped).name
    path.write_text(text)
    return path


def csv_columns(path: Path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], rows[1:]


def bits(values) -> np.ndarray:
    return np.asarray(values, dtype="<f8").view("<u8")


def test_run_of_thesis_step_is_the_command_lines_csv_to_the_bit(tmp_path):
    done = cli("run", "scenarios/thesis_step.toml", "--out", str(tmp_path))
    assert done.returncode == 0, done.stderr
    header, rows = csv_columns(tmp_path / "thesis_step.csv")
    result = svasim.run("scenarios/thesis_step.toml")
    assert result.table.column_names == header
    assert result.table.num_rows == len(rows) == 1001
    for c, name in enumerate(header):
        expected = bits([float(r[c]) for r in rows])
        got = bits(result.table.column(name).to_numpy())
        assert np.array_equal(got, expected), name
    frame = result.to_pandas()
    assert bits(frame["output_shaft.tau_nm"]).tolist() == bits(
        [float(r[header.index("output_shaft.tau_nm")]) for r in rows]
    ).tolist()
    cli_summary = json.loads((tmp_path / "thesis_step.summary.json").read_text())
    for d in (cli_summary, result.summary):
        d.pop("wall_time_s")
    assert result.summary == cli_summary
    assert result.files == []


def test_run_keeps_files_in_out_and_the_recording_on_request(tmp_path):
    result = svasim.run(
        "scenarios/thesis_step.toml",
        overrides={"duration_s": 0.1},
        out=tmp_path,
        rrd=True,
    )
    names = sorted(Path(f).name for f in result.files)
    assert names == ["thesis_step.csv", "thesis_step.rrd", "thesis_step.summary.json"]
    assert result.table.num_rows == 101
    header, rows = csv_columns(tmp_path / "thesis_step.csv")
    assert bits(result.table.column("t_s").to_numpy()).tolist() == bits(
        [float(r[0]) for r in rows]
    ).tolist()


def thesis_closed_form(p, vin_v):
    """Thesis eqs. 13-16 written out: N = B1·B2 + (B1 + B2)·Beff, Beff = (g·KT)²/R."""
    gk = p["gear_ratio"] * p["torque_constant_nm_per_a"]
    beff = gk * gk / p["resistance_ohm"]
    b1, b2 = p["b1_nms_per_rad"], p["b2_nms_per_rad"]
    n = b1 * b2 + (b1 + b2) * beff
    drive = gk / p["resistance_ohm"] * vin_v / n
    return (b1 + b2) * drive, b1 * drive, b1 * b2 * drive


def test_closed_forms_are_the_runs_and_the_thesis_equations():
    # The run's summary holds the Rust closed form its simulation is compared with
    # (thesis_step: B1H, B2H = 5.40e-3 N·m·s/rad): the Python function is the same to the bit.
    steady = svasim.run(
        "scenarios/thesis_step.toml", overrides={"duration_s": 0.01}
    ).summary["joints"]["output_shaft"]["steady_state"]
    b2 = steady["b2_nms_per_rad"]
    assert steady["b1_nms_per_rad"] == svasim.sva.THESIS["b1_nms_per_rad"] == 4.73e-3
    s = svasim.sva.steady_state(10.0, b2_nms_per_rad=b2)
    rust = steady["analytic_eqs_14_17"]
    for k in ("omega1_rad_s", "omega2_rad_s", "tau_nm"):
        assert s[k] == rust[k], k
    assert svasim.sva.impedance_dc() == steady["z_eq21_dc_nms_per_rad"]
    # Against the equations written out here (independent of the Rust code).
    p = dict(svasim.sva.THESIS, b2_nms_per_rad=b2)
    w1, w2, tau = thesis_closed_form(p, 10.0)
    assert s["omega1_rad_s"] == pytest.approx(w1, rel=1e-14)
    assert s["omega2_rad_s"] == pytest.approx(w2, rel=1e-14)
    assert s["tau_nm"] == pytest.approx(tau, rel=1e-14)
    assert svasim.sva.efficiency(4.73e-3, b2) == pytest.approx(4.73e-3 / (4.73e-3 + b2))
    # Transfer functions (eqs. 10-12) and the shorted impedance (eq. 21) at a few s.
    q = svasim.sva.THESIS
    jd = q["gearbox_inertia_kgm2"] + q["gear_ratio"] ** 2 * q["rotor_inertia_kgm2"]
    jl, b1, b2m = q["jl_kgm2"], q["b1_nms_per_rad"], q["b2_nms_per_rad"]
    gk = q["gear_ratio"] * q["torque_constant_nm_per_a"]
    beff, kv = gk * gk / q["resistance_ohm"], gk / q["resistance_ohm"]
    s_values = np.array([0.3j, 2j * np.pi, 40 + 300j, 2j * np.pi * 100])
    for sv in s_values:
        d = sv * sv * jd * jl + sv * (jl * (b1 + beff) + jd * (b1 + b2m)) + b1 * b2m + (b1 + b2m) * beff
        expect = {
            "omega1": (b1 + b2m + sv * jl) * kv / d,
            "omega2": b1 * kv / d,
            "tau": (b2m + sv * jl) * b1 * kv / d,
        }
        for which, value in expect.items():
            got = svasim.sva.transfer(which, sv)
            assert abs(got - value) <= 1e-13 * abs(value), which
        z = (sv * b1 * jd + b1 * beff) / (sv * jd + b1 + beff)
        assert abs(svasim.sva.impedance(sv) - z) <= 1e-13 * abs(z)
    vec = svasim.sva.impedance(s_values)
    assert vec.shape == (4,)
    # Eq. 21's limits: Z(0) = B1·Beff/(B1 + Beff), Z(s → ∞) = B1.
    assert svasim.sva.impedance(0j) == pytest.approx(b1 * beff / (b1 + beff), rel=1e-15)
    assert abs(svasim.sva.impedance(1e12j) - b1) < 1e-9 * b1
    with pytest.raises(svasim.SvasimError, match="sva: b3_nms_per_rad: unknown parameter"):
        svasim.sva.steady_state(10.0, b3_nms_per_rad=1.0)
    with pytest.raises(svasim.SvasimError, match="sva: b1_nms_per_rad: NaN is not a finite number"):
        svasim.sva.steady_state(10.0, b1_nms_per_rad=float("nan"))


BAD_INPUTS = [
    ("unknown key", "[integration]\ndt_s = 0.001", "[integration]\ndt_s = 0.001\nbogus = 1", ("integration.bogus", 1)),
    ("wrong type", "[integration]\ndt_s = 0.001", '[integration]\ndt_s = "fast"', ("integration.dt_s", "fast")),
    ("NaN", "[integration]\ndt_s = 0.001", "[integration]\ndt_s = nan", ("integration.dt_s", float("nan"))),
]


@pytest.mark.skipif(tomllib is None, reason="tomllib needs Python 3.11")
@pytest.mark.parametrize("what,old,new,override", BAD_INPUTS, ids=[b[0] for b in BAD_INPUTS])
def test_bad_input_raises_the_command_lines_one_line_message(tmp_path, what, old, new, override):
    bad = scenario_copy(tmp_path, "scenarios/thesis_step.toml", [(old, new)])
    done = cli("run", str(bad), "--out", str(tmp_path / "out"))
    assert done.returncode == 1, done.stdout
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), done.stderr
    message = lines[0][len("error: "):]
    assert str(bad) in message
    # The file, the same table as a dict named by it, and the key set on the good scenario.
    with pytest.raises(svasim.SvasimError) as e:
        svasim.load(bad)
    assert str(e.value) == message
    with pytest.raises(svasim.SvasimError) as e:
        svasim.from_dict(tomllib.loads(bad.read_text()), name=str(bad))
    assert str(e.value) == message
    (tmp_path / "good").mkdir()
    good = svasim.load(scenario_copy(tmp_path / "good", "scenarios/thesis_step.toml"))
    with pytest.raises(svasim.SvasimError) as e:
        good.set(*override)
    assert str(e.value) == message.replace(str(bad), good.path)
    assert isinstance(e.value, ValueError)
    assert "\n" not in str(e.value)


def test_a_dict_scenario_is_named_dict_and_python_values_it_cannot_hold_are_refused():
    table = tomllib.loads((ROOT / "scenarios/thesis_step.toml").read_text()) if tomllib else None
    if table is None:
        pytest.skip("tomllib needs Python 3.11")
    table["robot"] = "robots/sva_bench.urdf"  # relative to this folder, the repository
    scn = svasim.from_dict(table)
    assert scn.path == "<dict>" and scn.name == "thesis_step"
    assert scn.to_dict()["integration"]["dt_s"] == 0.001
    table["duration_s"] = None
    with pytest.raises(svasim.SvasimError, match=r"^<dict>: duration_s: a Python NoneType has no scenario value"):
        svasim.from_dict(table)


def violent(tmp_path: Path) -> Path:
    return scenario_copy(tmp_path, "scenarios/spasm_elbow.toml", [("peak_nm = 4.0", "peak_nm = 400.0")])


def test_a_diverging_run_raises_and_keeps_no_file(tmp_path):
    out = tmp_path / "out"
    with pytest.raises(svasim.SvasimDiverged, match="the simulation diverged at t = "):
        svasim.run(violent(tmp_path), out=out, rrd=True)
    assert list(out.iterdir()) == []


def short_study(tmp_path: Path) -> Path:
    """As the Rust test: spasm_elbow's 200 patients, 0.7 s a run, its own SVAs alone."""
    return scenario_copy(
        tmp_path,
        "scenarios/spasm_elbow.toml",
        [("duration_s = 1.5", "duration_s = 0.7"), ('actuators = ["sva", "stiff", "sea"]\n', "")],
    )


STUDY_FILES = [
    "spasm_elbow.population.csv",
    "spasm_elbow.population.parquet",
    "spasm_elbow.population.json",
]


@pytest.fixture(scope="module")
def serial_study(tmp_path_factory):
    """The 200-run study by the command line, on one worker."""
    tmp = tmp_path_factory.mktemp("serial")
    scn = short_study(tmp)
    done = cli("population", str(scn), "--workers", "1", "--out", str(tmp / "out"))
    assert done.returncode == 0, done.stderr
    return scn, tmp / "out"


def assert_same_study(a: Path, b: Path):
    for f in STUDY_FILES:
        assert (a / f).read_bytes() == (b / f).read_bytes(), f


def test_population_on_two_local_workers_is_the_command_lines_serial_study(serial_study, tmp_path):
    scn, serial = serial_study
    study = svasim.population(scn, workers=2, out=tmp_path, progress=False)
    assert_same_study(serial, tmp_path)
    assert study.table.num_rows == 200
    assert study.summary == json.loads((serial / STUDY_FILES[2]).read_text())
    assert "sva" in study.text and "95 % Wilson" in study.text
    # The Parquet read by pyarrow (an independent reader) holds the CSV's values: numbers
    # to the bit, typed columns, empty cells as nulls.
    header, rows = csv_columns(serial / STUDY_FILES[0])
    table = pq.read_table(serial / STUDY_FILES[1])
    assert table.column_names == header
    types = {f.name: str(f.type) for f in table.schema}
    assert types["run"] == "int64" and types["complete"] == "bool"
    assert types["verdict"] == "string" and types["patient.mass_kg"] == "double"
    for c, name in enumerate(header):
        col = table.column(name).to_pylist()
        for r, cell in enumerate(rows):
            v, text = col[r], cell[c]
            if text == "":
                assert v is None, (name, r)
            elif types[name] == "double":
                assert bits([v]) == bits([float(text)]), (name, r)
            elif types[name] == "bool":
                assert v == (text == "true"), (name, r)
            else:
                assert str(v) == text, (name, r)
    frame = study.to_pandas()
    assert frame["run"].tolist() == list(range(200))


def test_population_through_ray_on_a_local_cluster_is_the_serial_study(serial_study, tmp_path):
    ray = pytest.importorskip("ray")
    scn, serial = serial_study
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        seen = []
        study = svasim.population(
            scn,
            executor="ray",
            chunk_size=16,
            out=tmp_path,
            progress=lambda done, total: seen.append((done, total)),
        )
        # Through Ray too, a divergence raises and writes no table.
        diverging = (
            svasim.load(scn)
            .set("population.size", 2)
            .set("population.parameter[6].high", 401.0)
            .set("population.parameter[6].low", 400.0)
        )
        with pytest.raises(svasim.SvasimDiverged, match=r"2 run\(s\) diverged"):
            svasim.population(diverging, executor="ray", out=tmp_path / "div", progress=False)
        assert not (tmp_path / "div").exists() or list((tmp_path / "div").iterdir()) == []
    finally:
        ray.shutdown()
    assert_same_study(serial, tmp_path)
    assert study.table.num_rows == 200
    # One report per chunk of 16 (13 chunks), the last at 200 of 200.
    assert len(seen) == 13 and seen[-1] == (200, 200)
    assert all(a[0] < b[0] for a, b in zip(seen, seen[1:]))


def test_population_refuses_bad_input_before_running_and_a_divergence_writes_no_table(tmp_path):
    scn = svasim.load(short_study(tmp_path)).set("population.size", 2)
    with pytest.raises(svasim.SvasimError, match=r"population run \d+"):
        svasim.population(scn.set("population.parameter[1].low", -5.0).set("population.parameter[1].mean", -4.0), progress=False)
    out = tmp_path / "out"
    diverging = scn.set("population.parameter[6].high", 401.0).set("population.parameter[6].low", 400.0)
    with pytest.raises(svasim.SvasimDiverged, match=r"2 run\(s\) diverged"):
        svasim.population(diverging, out=out, progress=False)
    assert not out.exists() or list(out.iterdir()) == []
    kept = svasim.population(diverging, out=out, keep_diverged=True, progress=False)
    assert kept.table.column("complete").to_pylist() == [False, False]
    with pytest.raises(svasim.SvasimError, match="executor: 'dask' is neither"):
        svasim.population(scn, executor="dask")


def test_compare_and_impedance_in_memory():
    cmp = svasim.compare("scenarios/thesis_step.toml", ["sva", "stiff"], overrides={"duration_s": 0.2})
    assert set(cmp.tables) == {"sva", "stiff"}
    assert "sva" in cmp.text and "stiff" in cmp.text
    # The SVA variant is the scenario itself: its series are the run's, to the bit.
    run = svasim.run("scenarios/thesis_step.toml", overrides={"duration_s": 0.2})
    sva = cmp.tables["sva"]
    for name in ("t_s", "output_shaft.omega2_rad_s", "output_shaft.tau_nm"):
        assert bits(sva.column(name).to_numpy()).tolist() == bits(run.table.column(name).to_numpy()).tolist(), name
    with pytest.raises(svasim.SvasimError, match="warp"):
        svasim.compare("scenarios/thesis_step.toml", ["warp"])
    z = svasim.impedance(
        "scenarios/thesis_impedance.toml", "output_shaft", fmin=1.0, fmax=10.0, points=2, actuators=["sva"]
    )
    assert z["joint"] == "output_shaft" and z["points"] == pytest.approx([1.0, 10.0], rel=1e-15)
    # The report's closed form is eq. 21 for the thesis SVA (checked above against the
    # equation written out), and the back-driven simulation measures it (the linear model:
    # to 1e-6 here, 1e-11 seen).
    for f, point in zip(z["points"], z["curves"]["sva"]):
        analytic = abs(svasim.sva.impedance(2j * np.pi * f))
        assert point["mag_analytic_nms_per_rad"] == pytest.approx(analytic, rel=1e-14)
        assert point["mag_measured_nms_per_rad"] == pytest.approx(analytic, rel=1e-6)
    with pytest.raises(svasim.SvasimError, match="--joint: no moving joint 'knee'"):
        svasim.impedance("scenarios/thesis_step.toml", "knee")
