# %% [markdown]
# # A 1 000-patient study on Ray
#
# The spasm scenario (`scenarios/spasm_elbow.toml`: an elbow-flexion spasm while the robot
# holds a posture) over 1 000 sampled patients, each with the scenario's SVA: is every
# patient safe, and how sure are we? Run it from the repository's root:
#
#     python docs/examples/population_ray.py            # a local Ray cluster
#     python docs/examples/population_ray.py --address auto   # the cluster `ray start` made
#
# Locally it starts Ray on this machine's cores. On a cluster, start a head node
# (`ray start --head`) and workers (`ray start --address HEAD:6379`), each with this
# repository at the same path and the svasim wheel installed, then run this script on the
# head with `--address auto`: every task runs a chunk of patients and the table comes back
# here, the same bit for bit as a run on one machine.

# %%
import argparse
import os
import sys
import time
from pathlib import Path

# Ray reports usage statistics unless told not to (set before ray is imported).
os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")

import ray  # noqa: E402

import svasim  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
os.chdir(ROOT)

ap = argparse.ArgumentParser()
ap.add_argument("--address", default=None, help="a Ray cluster (auto: the one on this node)")
ap.add_argument("--patients", type=int, default=1000)
ap.add_argument("--out", default="runs/population_ray")
args, _ = ap.parse_known_args()

# %% [markdown]
# The scenario, with the study's size and its own actuator (the file compares three; one
# keeps this example to 1 000 runs, about a minute on two cores). `set` takes the dotted keys
# of `svasim sweep`, and validates the scenario again.

# %%
study = (
    svasim.load("scenarios/spasm_elbow.toml")
    .set("population.size", args.patients)
    .set("population.actuators", ["sva"])
)

# %% [markdown]
# Ray: a local cluster unless an address is given. `executor="ray"` sends one task per chunk
# of runs (four chunks per CPU by default) and shows the runs done on standard error.

# %%
ray.init(address=args.address, include_dashboard=False)
print(f"Ray: {ray.cluster_resources().get('CPU', 0):.0f} CPUs", file=sys.stderr)
started = time.perf_counter()
result = svasim.population(study, executor="ray", out=args.out, progress=True)
wall_s = time.perf_counter() - started
ray.shutdown()

# %% [markdown]
# The summary as `svasim population` prints it, then the table with pandas.

# %%
print(result.text)
print(f"{result.table.num_rows} runs in {wall_s:.1f} s; wrote", *result.files, sep="\n  ")
frame = result.to_pandas()
cell = result.summary["cells"][0]
low, high = cell["wilson_95"]
print(
    f"PASS {cell['passes']}/{cell['cell_runs']}: the pass rate is in "
    f"[{100 * low:.2f} %, {100 * high:.2f} %] (95 % Wilson)"
)
print("task achieved:", int(frame["task_achieved"].sum()), "of", len(frame))
print(
    "worst cuff force over its transient limit:",
    f"{frame['cuff_force_over_transient_limit'].max():.3f}",
)
print(frame.groupby("patient.mas")["cuff_force_over_transient_limit"].describe())
