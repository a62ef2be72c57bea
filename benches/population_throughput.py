"""Throughput of a population study from Python: runs per second per core on local worker
threads, and through Ray on a local cluster, with Ray's overhead per run.

    python benches/population_throughput.py [--size 100] [--duration-s 1.5] [--cpus 2]

(needs the svasim wheel and ray: python/test.sh builds both into the target's venv). The
study is spasm_elbow's population with its own SVAs, `size` patients of `duration-s` each.
Every mode produces the same table (checked here too). The machine may be shared, so beside
the wall time (runs/s per core) it prints the CPU time per run: this process's threads
plus every process Ray started (GCS, raylet, workers); Ray's overhead per run is its CPU per run over the local
one-thread run's (task start, argument and result transfer, the scenario rebuilt per task).
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from pathlib import Path

import svasim

# A local cluster: no usage statistics sent over the network.
os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
ROOT = Path(__file__).resolve().parents[1]


def study(size: int, duration_s: float) -> svasim.Scenario:
    return (
        svasim.load(ROOT / "scenarios" / "spasm_elbow.toml")
        .set("duration_s", duration_s)
        .set("population.size", size)
        .set("population.actuators", ["sva"])
    )


def timed(f):
    """Wall time, and the CPU time of this process (every thread) and of Ray's workers
    (this process's descendants in /proc, read before and after)."""
    t, c, w = time.perf_counter(), time.process_time(), ray_workers_cpu_s()
    r = f()
    return time.perf_counter() - t, time.process_time() - c, ray_workers_cpu_s() - w, r


def ray_workers_cpu_s() -> float:
    """utime + stime of every live descendant of this process (Ray's GCS, raylet and
    workers, which ray.init starts as children), s."""
    tick = os.sysconf("SC_CLK_TCK")
    procs = {}
    for pid in os.listdir("/proc"):
        if not pid.isdigit():
            continue
        try:
            with open(f"/proc/{pid}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
        except OSError:
            continue
        procs[int(pid)] = (int(fields[1]), (int(fields[11]) + int(fields[12])) / tick)
    me, total = os.getpid(), 0.0
    for pid, (ppid, cpu) in procs.items():
        p = ppid
        while p > 1 and p != me:
            p = procs.get(p, (0, 0.0))[0]
        if p == me:
            total += cpu
    return total


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=100)
    ap.add_argument("--duration-s", type=float, default=1.5)
    ap.add_argument("--cpus", type=int, default=2)
    a = ap.parse_args()
    os.chdir(ROOT)
    scn = study(a.size, a.duration_s)
    n = a.size
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores; "
          f"{n} runs of {a.duration_s} s (spasm_elbow, sva)")
    print(f"load average before: {os.getloadavg()[0]:.1f}")
    results = {}
    for workers in sorted({1, a.cpus}):
        results[f"local x{workers}"] = timed(
            lambda: svasim.population(scn, workers=workers, progress=False)
        ) + (workers,)
    import ray

    ray.init(num_cpus=a.cpus, include_dashboard=False, log_to_driver=False)
    try:
        # Warm the workers (process start, import) outside the timing, as a long-lived
        # cluster would be; then chunks of the default size and of one run each.
        svasim.population(study(2 * a.cpus, 0.01), executor="ray", chunk_size=1, progress=False)
        for label, chunk in (("ray default chunks", None), ("ray 1 run/task", 1)):
            results[label] = timed(
                lambda: svasim.population(scn, executor="ray", chunk_size=chunk, progress=False)
            ) + (a.cpus,)
    finally:
        ray.shutdown()
    reference = results["local x1"][3].table
    local_cpu = results["local x1"][1]
    print(f"{'mode':<20} {'wall':>8} {'runs/s':>8} {'per core':>9} {'CPU/run':>9}")
    for label, (wall, cpu, workers_cpu, r, cores) in results.items():
        assert r.table.equals(reference), f"{label}: another table"
        per_run = (cpu + workers_cpu) / n
        line = (
            f"{label:<20} {wall:7.2f}s {n / wall:8.2f} {n / wall / cores:9.2f} "
            f"{1e3 * per_run:7.1f}ms"
        )
        if label.startswith("ray"):
            line += f"  Ray overhead {1e3 * (per_run - local_cpu / n):+.1f} ms CPU per run"
        print(line)
    print(f"load average after: {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
