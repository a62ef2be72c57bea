"""svasim from Python: scenarios, runs, comparisons, impedance, population studies (locally
or on a Ray cluster) and the closed forms of the series viscous actuator (SVA).

Everything runs in svasim's Rust core (the extension ``svasim._svasim``, the same code as
the ``svasim`` command); this module turns its plain data into pyarrow tables, pandas frames
and dicts. Errors are :class:`SvasimError` (a ``ValueError``) with the command line's
one-line message, ``<file>: <key>: <reason>``; a run that diverges raises
:class:`SvasimDiverged` and leaves no file behind.

Example::

    import svasim
    scn = svasim.load("scenarios/thesis_step.toml").set("integration.dt_s", 5e-4)
    result = svasim.run(scn)
    result.table          # pyarrow.Table, one column per series (t_s first)
    result.summary        # the run's summary (as <name>.summary.json)
    study = svasim.population("scenarios/spasm_elbow.toml", workers=2)
    study.table.to_pandas().groupby("actuator").verdict.value_counts()
"""

from __future__ import annotations

import json
import math
import os
import shutil
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from . import _svasim
from ._svasim import Scenario, SvasimDiverged, SvasimError, __version__

__all__ = [
    "Scenario",
    "SvasimError",
    "SvasimDiverged",
    "load",
    "from_dict",
    "run",
    "RunResult",
    "compare",
    "CompareResult",
    "impedance",
    "population",
    "PopulationResult",
    "sva",
    "__version__",
]

ScenarioLike = Union[Scenario, str, os.PathLike, Mapping[str, Any]]
"""A scenario, the path of its file, or a dict of its tables."""


def load(path: Union[str, os.PathLike]) -> Scenario:
    """Reads and validates the scenario file at ``path``."""
    return Scenario.load(os.fspath(path))


def from_dict(table: Mapping[str, Any], name: Optional[str] = None) -> Scenario:
    """A scenario from a dict of its tables (as the TOML file holds them). Relative paths
    (``robot``) are from the current folder; messages name it ``name`` (``<dict>``)."""
    return Scenario.from_dict(dict(table), name)


def _scenario(s: ScenarioLike, overrides: Optional[Mapping[str, Any]] = None) -> Scenario:
    if isinstance(s, Scenario):
        scn = s
    elif isinstance(s, Mapping):
        scn = from_dict(s)
    else:
        scn = load(s)
    for key, value in (overrides or {}).items():
        scn = scn.set(key, value)
    return scn


def _table(names: Sequence[str], columns: Sequence[bytes]) -> pa.Table:
    return pa.table({n: np.frombuffer(c, dtype="<f8") for n, c in zip(names, columns)})


@dataclass
class RunResult:
    """A run: its logged series, its summary, the files kept."""

    table: pa.Table
    """One float64 column per CSV column (``t_s`` first), equal to the CSV to the bit."""
    summary: Dict[str, Any]
    """The summary, as ``<name>.summary.json`` holds it."""
    files: List[str] = field(default_factory=list)
    """The files written (empty unless ``out`` was given)."""

    def to_pandas(self):  # -> pandas.DataFrame
        """The series as a pandas DataFrame."""
        return self.table.to_pandas()


def run(
    scenario: ScenarioLike,
    *,
    overrides: Optional[Mapping[str, Any]] = None,
    out: Optional[Union[str, os.PathLike]] = None,
    rrd: bool = False,
) -> RunResult:
    """Runs a scenario as ``svasim run`` does (the scenario's logging, the safety and task
    checks at every substep). ``overrides`` sets dotted keys first (``{"integration.dt_s":
    5e-4}``). With ``out`` the CSV and summary (and with ``rrd`` the recording) are kept
    there; otherwise nothing is left on disk. A diverging run raises
    :class:`SvasimDiverged` and keeps no file."""
    scn = _scenario(scenario, overrides)
    (names, cols), summary, files = _svasim.run(
        scn, None if out is None else os.fspath(out), rrd
    )
    return RunResult(_table(names, cols), json.loads(summary), list(files))


@dataclass
class CompareResult:
    """The same scenario once per actuator kind."""

    report: Dict[str, Any]
    """As ``<name>.compare.json`` holds it."""
    text: str
    """The table ``svasim compare`` prints."""
    tables: Dict[str, pa.Table]
    """Per actuator kind, its logged series (``t_s`` first)."""


def compare(
    scenario: ScenarioLike,
    actuators: Sequence[str] = ("sva", "stiff", "sea", "ideal"),
    *,
    overrides: Optional[Mapping[str, Any]] = None,
) -> CompareResult:
    """``svasim compare`` in memory: every actuated joint swapped to each kind in turn."""
    scn = _scenario(scenario, overrides)
    report, text, variants = _svasim.compare(scn, list(actuators))
    return CompareResult(
        json.loads(report), text, {k: _table(n, c) for k, (n, c) in variants}
    )


def impedance(
    scenario: ScenarioLike,
    joint: str,
    *,
    mode: str = "frequency",
    fmin: float = 0.1,
    fmax: float = 50.0,
    points: int = 15,
    amplitude_rad_s: float = 1.0,
    actuators: Sequence[str] = ("sva", "stiff", "sea"),
    under_command: bool = False,
    overrides: Optional[Mapping[str, Any]] = None,
) -> Dict[str, Any]:
    """``svasim impedance`` in memory: the joint back-driven at each frequency (Hz) or speed
    (rad/s), the measured impedance beside the closed form; the report as
    ``<name>.impedance.json`` holds it."""
    scn = _scenario(scenario, overrides)
    return json.loads(
        _svasim.impedance(
            scn,
            joint,
            mode,
            float(fmin),
            float(fmax),
            int(points),
            float(amplitude_rad_s),
            list(actuators),
            bool(under_command),
        )
    )


@dataclass
class PopulationResult:
    """A population study: its table, summary and the files written."""

    table: pa.Table
    """One row per run, typed as ``<name>.population.parquet`` (read back from it)."""
    summary: Dict[str, Any]
    """As ``<name>.population.json`` holds it."""
    text: str
    """The summary ``svasim population`` prints."""
    files: List[str] = field(default_factory=list)
    """The CSV, Parquet and JSON written (empty unless ``out`` was given)."""
    wall_s: float = 0.0
    """Wall time of the runs, s."""

    def to_pandas(self):  # -> pandas.DataFrame
        """The table as a pandas DataFrame."""
        return self.table.to_pandas()


ProgressArg = Union[None, bool, Callable[[int, int], None]]


def _progress(progress: ProgressArg) -> Optional[Callable[[int, int], None]]:
    if callable(progress):
        return progress
    if progress is None:
        progress = sys.stderr.isatty()
    if not progress:
        return None

    tty = sys.stderr.isatty()

    def show(done: int, total: int) -> None:
        # On a terminal one line redrawn; elsewhere (a log) a line per report.
        if tty:
            end = "\n" if done == total else ""
            sys.stderr.write(f"\rpopulation: {done}/{total} runs{end}")
        else:
            sys.stderr.write(f"population: {done}/{total} runs\n")
        sys.stderr.flush()

    return show


def population(
    scenario: ScenarioLike,
    *,
    overrides: Optional[Mapping[str, Any]] = None,
    out: Optional[Union[str, os.PathLike]] = None,
    workers: Optional[int] = None,
    executor: str = "local",
    chunk_size: Optional[int] = None,
    progress: ProgressArg = None,
    keep_diverged: bool = False,
) -> PopulationResult:
    """``svasim population``: the scenario's ``[population]`` sampled (Latin hypercube),
    every run judged, the table and its summary. The table is the same bit for bit whatever
    runs it:

    - ``executor="local"``: this process, on ``workers`` threads (default: every core);
    - ``executor="ray"``: one Ray task per chunk of ``chunk_size`` runs on the cluster
      ``ray.init()`` joined (started locally when none is), the rows gathered in run order.

    Every run is resolved first, so bad input raises before anything runs. A run that
    diverges raises :class:`SvasimDiverged` and writes no table (``keep_diverged=True``
    writes it with those runs as FAIL, ``complete = false``, as the command line does).
    ``progress``: a callable ``(done, total)``, True/False, or None (shown on a terminal).
    With ``out`` the CSV, Parquet and JSON are kept there."""
    scn = _scenario(scenario, overrides)
    runs, _cells, _params, _grid = _svasim.population_plan(scn)
    indices = list(range(runs))
    _svasim.population_validate(scn, indices, workers)
    show = _progress(progress)
    started = time.perf_counter()
    if executor == "local":
        header, rows = _svasim.population_rows(scn, indices, workers)
        if show:
            show(runs, runs)
    elif executor == "ray":
        header, rows = _ray_rows(scn, indices, chunk_size, show)
    else:
        raise SvasimError(f"{scn.path}: executor: '{executor}' is neither 'local' nor 'ray'")
    wall_s = time.perf_counter() - started
    keep = out is not None
    folder = os.fspath(out) if keep else tempfile.mkdtemp(prefix="svasim-population-")
    try:
        csv, parquet, js, text = _svasim.population_write(
            scn, header, rows, folder, keep_diverged
        )
        table = pq.read_table(parquet)
        with open(js, encoding="utf-8") as f:
            summary = json.load(f)
    finally:
        if not keep:
            shutil.rmtree(folder, ignore_errors=True)
    return PopulationResult(
        table, summary, text, [csv, parquet, js] if keep else [], wall_s
    )


def _ray_rows(
    scn: Scenario,
    indices: List[int],
    chunk_size: Optional[int],
    show: Optional[Callable[[int, int], None]],
) -> Tuple[List[str], List[List[str]]]:
    import ray

    if not ray.is_initialized():
        ray.init()
    if chunk_size is None:
        cpus = max(1, int(ray.cluster_resources().get("CPU", 1)))
        # Four chunks per CPU: even loads, and a task's overhead spread over several runs.
        chunk_size = max(1, math.ceil(len(indices) / (4 * cpus)))
    if chunk_size < 1:
        raise SvasimError(f"{scn.path}: chunk_size: {chunk_size} must be at least 1")
    # A task rebuilds the scenario from its table; named by its absolute path, so that the
    # robot and meshes (relative to the file, or to this folder for a dict) are found from
    # whatever folder the worker runs in (on a cluster: the same paths on every node).
    name = os.path.abspath(scn.path)
    table_ref = ray.put(scn.to_dict())
    chunks = [indices[i : i + chunk_size] for i in range(0, len(indices), chunk_size)]
    pending = {
        _ray_chunk.remote(table_ref, name, chunk): k for k, chunk in enumerate(chunks)
    }
    results: List[Optional[Tuple[List[str], List[List[str]]]]] = [None] * len(chunks)
    done = 0
    try:
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            for ref in ready:
                k = pending.pop(ref)
                try:
                    results[k] = ray.get(ref)
                except ray.exceptions.RayTaskError as e:
                    cause = getattr(e, "cause", None)
                    if isinstance(cause, _TaskError):
                        kind = SvasimDiverged if cause.diverged else SvasimError
                        raise kind(cause.message) from None
                    raise
                done += len(chunks[k])
                if show:
                    show(done, len(indices))
    except BaseException:
        for ref in pending:
            ray.cancel(ref, force=True)
        raise
    header: List[str] = []
    rows: List[List[str]] = []
    for k, part in enumerate(results):
        assert part is not None
        h, r = part
        if not header:
            header = h
        elif h != header:
            raise SvasimError(
                f"{scn.path}: population.grid: chunk {k} has other columns than chunk 0"
            )
        rows.extend(r)
    return header, rows


def _ray_task(table: Dict[str, Any], name: str, runs: List[int]):
    try:
        scn = Scenario.from_dict(table, name)
        return _svasim.population_rows(scn, runs, 1)
    except SvasimError as e:
        # Ray wraps task errors; carry the one-line message back as svasim's own.
        raise _TaskError(str(e), isinstance(e, SvasimDiverged)) from None


class _TaskError(Exception):
    def __init__(self, message: str, diverged: bool):
        super().__init__(message, diverged)  # both in args: pickled across processes
        self.message = message
        self.diverged = diverged


def _lazy_remote():
    import ray

    return ray.remote(num_cpus=1, max_retries=0)(_ray_task)


class _Remote:
    """``ray.remote`` applied on first use, so that importing svasim needs no Ray."""

    _f = None

    def remote(self, *args):
        if _Remote._f is None:
            _Remote._f = _lazy_remote()
        return _Remote._f.remote(*args)


_ray_chunk = _Remote()

from . import sva  # noqa: E402  (the closed forms, after the names they use)
