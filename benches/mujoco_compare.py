#!/usr/bin/env python3
"""Work-precision comparison of MuJoCo's integrators with svasim on one URDF, contacts off.

Runs MuJoCo's Euler and RK4 integrators (any other ``mjINT_*`` with
``--integrators``) over a list of time steps on the URDF that svasim reads,
measures every run against one reference trajectory with one error measure, and
times the stepping loop only, so that the ratios between integrators (and, with
``--svasim``, between engines) come out of the same run on the same machine.
It is a side tool: the crate never depends on it, nor on MuJoCo.

Setup (once)::

    python3 -m venv /root/.cache/svasim/mjvenv && \
        /root/.cache/svasim/mjvenv/bin/pip install -r benches/requirements.txt

which pins mujoco==4.0.1 (a plain ``pip install mujoco numpy`` ends there too:
the newest ``mujoco``, 4.1.0, is a 100 kB pure-Python meta wheel whose engine,
``mujoco-core==4.1.0``, is not on the registry, so pip falls back to 4.0.1,
whose ``mujoco-core`` wheel carries libmujoco.so.4.0.1).

Usage (PY=/root/.cache/svasim/mjvenv/bin/python)::

    # side by side with svasim, both against svasim's independent reference
    # (`workprec --export-reference`: RNEA + RK4 at 1e-5 s); the scenario's damping,
    # gravity and q0 apply to MuJoCo too
    $PY benches/mujoco_compare.py --urdf robots/chain7.urdf \
        --svasim target/release/svasim --scenario scenarios/chain7_release.toml --json OUT.json
    # MuJoCo alone, against a reference it makes itself (RK4 at 1e-5 s, every 1 ms)
    $PY benches/mujoco_compare.py --urdf robots/two_link_arm.urdf \
        --make-reference /tmp/two_link_ref.csv --q0 1.5707963267948966,1.5707963267948966 \
        --duration 2 --json /tmp/two_link_mj.json
    # or against any reference CSV
    $PY benches/mujoco_compare.py --urdf robots/chain7.urdf --reference REF.csv

Reference CSV: header ``t_s,<joint1>,<joint2>,...``, evenly spaced rows (1 ms in
svasim's export), joint angles in rad, columns named after the URDF's moving
joints and matched to MuJoCo's qpos by name. Row 0 is the initial state; initial
speeds are 0 (or the scenario's ``qd0_rad_s``).

Error measure: max over joints and over the common grid of |q - q_ref| (rad); the
grid is every lcm(dt, reference spacing), i.e. every max(dt, 1 ms) for the usual
steps. Angles are compared unwrapped, as both sides integrate them.

Timing: ``wall_s`` times ``mujoco.rollout``, which steps in C++ with no Python
between steps, like svasim's own loop. Each point is run at least ``--repeat``
times and for at least ``--min-time`` s, timed in segments of about 4 ms of
stepping; ``--stat best`` (default) adds up each segment's fastest run, the
least disturbed cost on a shared machine, ``--stat median`` takes the median
whole run (as svasim's workprec does). The same runs are also timed as a Python
loop of ``mj_step`` (``wall_s_python_loop``): the difference is the Python call
overhead, which is also measured on an empty model. Compilation is not timed.

"Time to reach 1e-3 rad" is interpolated log-log between the two runs that
bracket 1e-3 rad on the error-vs-wall-time curve ("all below" when even the
cheapest run is within 1e-3 rad, "not reached" when none is), by the same rule
for every engine and method.

Caveats:
  * MuJoCo's Euler is semi-implicit (velocity first, then position with the new
    velocity) and by default integrates joint damping implicitly; pass
    ``--euler-damping explicit`` (mjDSBL_EULERDAMP) for an explicit damper.
  * Contacts are disabled, joint limits are not: a reference that leaves a
    limited joint's range is flagged in the checks.
  * svasim's rows are its own: its error is taken at every step (finer than the
    1 ms grid here for dt < 1 ms) against its own reference, and its wall time
    is the median of whole runs, set-up included.
  * A reference made here by MuJoCo RK4 measures MuJoCo's truncation error only;
    a model difference between the engines shows only against a reference that
    neither engine's stepper made, such as svasim's export.
"""

import argparse
import copy
import csv
import json
import math
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
import tomllib
import xml.etree.ElementTree as ET

import numpy as np

try:
    import mujoco
    import mujoco.rollout
except ImportError as err:  # the one dependency; say how to get it
    sys.exit(f"cannot import mujoco ({err}); set up the venv as in this script's docstring")

GRAVITY = (0.0, 0.0, -9.81)
TARGET_ERROR_RAD = 1e-3
# Runs are timed in segments of about this much stepping (see `timed`).
SEGMENT_S = 4e-3
# MuJoCo's instability warnings: on any of them mj_step resets the data to qpos0 and goes on.
UNSTABLE = ("mjWARN_BADQACC", "mjWARN_BADQVEL", "mjWARN_BADQPOS")
# Time grid resolution used to find the common grid of dt and the reference spacing.
TICK_S = 1e-9


# ---------------------------------------------------------------------------------
# URDF: what the file says, to check what MuJoCo made of it


def rpy_matrix(rpy):
    """URDF's fixed-axis roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])


def floats(text, default):
    return [float(v) for v in text.split()] if text else list(default)


def parse_origin(elem):
    origin = elem.find("origin") if elem is not None else None
    if origin is None:
        return np.zeros(3), np.zeros(3)
    return np.array(floats(origin.get("xyz"), (0, 0, 0))), np.array(floats(origin.get("rpy"), (0, 0, 0)))


def read_urdf(path):
    """Links' inertials and joints as the URDF states them (inertia in the link frame)."""
    root = ET.parse(path).getroot()
    links = {}
    for link in root.findall("link"):
        inertial = link.find("inertial")
        if inertial is None:
            links[link.get("name")] = None
            continue
        xyz, rpy = parse_origin(inertial)
        i = inertial.find("inertia")
        g = lambda k: float(i.get(k, 0.0))  # noqa: E731
        tensor = np.array([
            [g("ixx"), g("ixy"), g("ixz")],
            [g("ixy"), g("iyy"), g("iyz")],
            [g("ixz"), g("iyz"), g("izz")],
        ])
        rot = rpy_matrix(rpy)
        links[link.get("name")] = {
            "mass": float(inertial.find("mass").get("value")),
            "com": xyz,
            "inertia": rot @ tensor @ rot.T,
        }
    joints = []
    for joint in root.findall("joint"):
        xyz, rpy = parse_origin(joint)
        dyn = joint.find("dynamics")
        axis = joint.find("axis")
        joints.append({
            "name": joint.get("name"),
            "type": joint.get("type"),
            "child": joint.find("child").get("link"),
            "xyz": xyz,
            "rot": rpy_matrix(rpy),
            "axis": np.array(floats(axis.get("xyz") if axis is not None else None, (1, 0, 0))),
            "damping": float(dyn.get("damping", 0.0)) if dyn is not None else 0.0,
            "friction": float(dyn.get("friction", 0.0)) if dyn is not None else 0.0,
        })
    return links, joints


def mujoco_ready_copy(urdf_path, out_dir):
    """Write a copy MuJoCo compiles as the URDF states it.

    Visuals and collisions go (meshes would need their files, and contacts are off
    anyway); the <mujoco> block keeps every link as its own body (fusestatic=false:
    no fixed-joint merging, so masses compare link by link), keeps the URDF
    inertia as written (balanceinertia=false) and never derives inertia from geoms.
    """
    tree = ET.parse(urdf_path)
    root = tree.getroot()
    for link in root.findall("link"):
        for tag in ("visual", "collision"):
            for elem in link.findall(tag):
                link.remove(elem)
    for old in root.findall("mujoco"):
        root.remove(old)
    block = ET.SubElement(root, "mujoco")
    ET.SubElement(block, "compiler", {
        "discardvisual": "true",
        "fusestatic": "false",
        "balanceinertia": "false",
        "inertiafromgeom": "false",
    })
    out = os.path.join(out_dir, os.path.basename(urdf_path))
    tree.write(out)
    return out


def load_model(urdf_path, euler_damping):
    with tempfile.TemporaryDirectory() as tmp:
        model = mujoco.MjModel.from_xml_path(mujoco_ready_copy(urdf_path, tmp))
    model.opt.gravity[:] = GRAVITY
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    if euler_damping == "explicit":
        model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_EULERDAMP)
    armature_before = model.dof_armature.copy()
    model.dof_armature[:] = 0.0  # URDF has no rotor inertia; MuJoCo must not add any
    return model, armature_before


def model_checks(model, urdf_path, armature_before):
    """Compare MuJoCo's compiled bodies and dofs with the URDF; returns a dict and prints it."""
    links, joints = read_urdf(urdf_path)
    rot9 = np.zeros(9)
    bodies = []
    for name, urdf in links.items():
        bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
        if bid < 0:
            bodies.append({"link": name, "missing_in_mujoco": True})
            continue
        mujoco.mju_quat2Mat(rot9, model.body_iquat[bid])
        rot = rot9.reshape(3, 3)
        inertia = rot @ np.diag(model.body_inertia[bid]) @ rot.T  # back to the link frame
        want = urdf or {"mass": 0.0, "com": np.zeros(3), "inertia": np.zeros((3, 3))}
        bodies.append({
            "link": name,
            "mass_urdf": want["mass"],
            "mass_mujoco": float(model.body_mass[bid]),
            # a massless link's centre of mass means nothing (MuJoCo puts it anywhere)
            "com_abs_diff_m": (float(np.max(np.abs(model.body_ipos[bid] - want["com"])))
                               if want["mass"] > 0 else None),
            "inertia_abs_diff": float(np.max(np.abs(inertia - want["inertia"]))),
            "inertia_rel_diff": float(np.max(np.abs(inertia - want["inertia"]))
                                      / max(np.max(np.abs(want["inertia"])), 1e-300)),
        })
    dofs = []
    for j in joints:
        if j["type"] == "fixed":
            continue
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, j["name"])
        if jid < 0:
            dofs.append({"joint": j["name"], "missing_in_mujoco": True})
            continue
        dof = model.jnt_dofadr[jid]
        bid = model.jnt_bodyid[jid]
        mujoco.mju_quat2Mat(rot9, model.body_quat[bid])
        axis = j["axis"] / np.linalg.norm(j["axis"])
        dofs.append({
            "joint": j["name"],
            "qposadr": int(model.jnt_qposadr[jid]),
            "body": model.body(bid).name,
            "child_link": j["child"],
            "damping_urdf": j["damping"],
            "damping_mujoco": float(model.dof_damping[dof]),
            "friction_urdf": j["friction"],
            "frictionloss_mujoco": float(model.dof_frictionloss[dof]),
            "armature_compiled": float(armature_before[dof]),
            "armature_used": float(model.dof_armature[dof]),
            "origin_abs_diff": float(max(np.max(np.abs(model.body_pos[bid] - j["xyz"])),
                                         np.max(np.abs(rot9.reshape(3, 3) - j["rot"])))),
            "axis_abs_diff": float(np.max(np.abs(model.jnt_axis[jid] - axis))),
            "limited": bool(model.jnt_limited[jid]),
            "range": [float(v) for v in model.jnt_range[jid]],
        })
    return {
        "bodies": bodies,
        "dofs": dofs,
        "qpos_order": [model.joint(i).name for i in range(model.njnt)],
        "gravity": [float(v) for v in model.opt.gravity],
        "contact_disabled": bool(model.opt.disableflags & int(mujoco.mjtDisableBit.mjDSBL_CONTACT)),
        "euler_damping_implicit": not bool(model.opt.disableflags
                                           & int(mujoco.mjtDisableBit.mjDSBL_EULERDAMP)),
        "ngeom": int(model.ngeom),
    }


def print_checks(checks):
    print("## Model checks (MuJoCo's compiled model against the URDF)\n")
    print("| link | mass URDF (kg) | mass MuJoCo (kg) | max abs Δcom (m) | max abs ΔI (kg·m²) | rel ΔI |")
    print("|---|---|---|---|---|---|")
    for b in checks["bodies"]:
        if b.get("missing_in_mujoco"):
            print(f"| {b['link']} | | missing in MuJoCo | | | |")
            continue
        print(f"| {b['link']} | {b['mass_urdf']:g} | {b['mass_mujoco']:g} | {fmt(b['com_abs_diff_m'], '.1e')} "
              f"| {b['inertia_abs_diff']:.1e} | {b['inertia_rel_diff']:.1e} |")
    print("\n| joint | qposadr | damping URDF | dof_damping | friction URDF | frictionloss "
          "| armature compiled → used | max abs Δorigin | max abs Δaxis | limited |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for d in checks["dofs"]:
        if d.get("missing_in_mujoco"):
            print(f"| {d['joint']} | missing in MuJoCo | | | | | | | | |")
            continue
        print(f"| {d['joint']} | {d['qposadr']} | {d['damping_urdf']:g} | {d['damping_mujoco']:g} "
              f"| {d['friction_urdf']:g} | {d['frictionloss_mujoco']:g} "
              f"| {d['armature_compiled']:g} → {d['armature_used']:g} | {d['origin_abs_diff']:.1e} "
              f"| {d['axis_abs_diff']:.1e} | {'yes ' + str(d['range']) if d['limited'] else 'no'} |")
    print(f"\nqpos order: {', '.join(checks['qpos_order'])}; gravity {checks['gravity']}; "
          f"contacts disabled: {checks['contact_disabled']}; geoms: {checks['ngeom']}; "
          f"Euler damping implicit: {checks['euler_damping_implicit']}")
    for note in checks.get("notes", []):
        print(f"- {note}")
    print()


# ---------------------------------------------------------------------------------
# Reference trajectory


def read_reference(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], [r for r in rows[1:] if r]
    if header[0] != "t_s":
        sys.exit(f"{path}: first column must be t_s, found {header[0]!r}")
    data = np.array(body, dtype=float)
    return data[:, 0], header[1:], data[:, 1:]


def write_reference(path, times, names, q):
    with open(path, "w", newline="") as f:
        out = csv.writer(f)
        out.writerow(["t_s", *names])
        for t, row in zip(times, q):
            out.writerow([f"{t:.6f}", *(repr(float(v)) for v in row)])


def qpos_columns(model, names):
    """qpos index of each reference column, matched by joint name, never by position."""
    cols = []
    for name in names:
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if jid < 0:
            sys.exit(f"reference column {name!r} is no joint of the model "
                     f"(joints: {[model.joint(i).name for i in range(model.njnt)]})")
        if model.jnt_type[jid] not in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)):
            sys.exit(f"joint {name!r} is not a 1-dof joint")
        cols.append(int(model.jnt_qposadr[jid]))
    if sorted(cols) != list(range(model.nq)):
        sys.exit(f"the reference must name every moving joint once; it names {names}")
    return np.array(cols)


# ---------------------------------------------------------------------------------
# The scenario, when one is given: it may override the URDF's damping and gravity


def read_scenario(path, model, urdf):
    """Apply a svasim scenario's physics to the MuJoCo model; returns (q0, qd0, duration, notes).

    svasim's `workprec` runs the URDF as the scenario amends it (`gravity_m_s2`,
    `[joints.X] damping_nms_per_rad`, `q0_rad`, `qd0_rad_s`), so MuJoCo must too.
    """
    with open(path, "rb") as f:
        scn = tomllib.load(f)
    notes = []
    robot = scn.get("robot")
    if robot:
        robot = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(path)), robot))
        if os.path.realpath(robot) != os.path.realpath(urdf):
            notes.append(f"WARNING: the scenario's robot is {robot}, not {urdf}: the engines run different arms")
    if "gravity_m_s2" in scn:
        model.opt.gravity[:] = scn["gravity_m_s2"]
        notes.append(f"gravity from the scenario: {scn['gravity_m_s2']}")
    q0, qd0 = np.zeros(model.nq), np.zeros(model.nv)
    for name, jf in scn.get("joints", {}).items():
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if jid < 0:
            continue  # a fixed joint, or not this robot: svasim itself will say so
        dof = model.jnt_dofadr[jid]
        q0[model.jnt_qposadr[jid]] = jf.get("q0_rad", 0.0)
        qd0[dof] = jf.get("qd0_rad_s", 0.0)
        if "damping_nms_per_rad" in jf:
            notes.append(f"damping of {name} from the scenario: {model.dof_damping[dof]:g} → "
                         f"{jf['damping_nms_per_rad']:g} N·m·s/rad")
            model.dof_damping[dof] = jf["damping_nms_per_rad"]
        if "damping_preset" in jf:
            notes.append(f"WARNING: {name} uses damping_preset {jf['damping_preset']!r}, "
                         "which this script cannot resolve: MuJoCo keeps the URDF damping")
    return q0, qd0, scn.get("duration_s"), notes


# ---------------------------------------------------------------------------------
# Runs


def copy_model(model, integrator, dt):
    m = copy.copy(model)  # each run gets its own options; the checks keep the original
    m.opt.integrator = int(integrator)
    m.opt.timestep = dt
    return m


def make_reference(model, cols, q0, qd0, duration, dt, every):
    """MuJoCo RK4 at a fine step, sampled every `every` s: a stand-in for svasim's export."""
    stride = grid_ratio(every, dt)
    nsamples = int(round(duration / every)) + 1
    m = copy_model(model, mujoco.mjtIntegrator.mjINT_RK4, dt)
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:] = q0, qd0
    q = np.empty((nsamples, len(cols)))
    q[0] = d.qpos[cols]
    for k in range(1, nsamples):
        mujoco.mj_step(m, d, nstep=stride)  # no Python between the steps of one sample
        q[k] = d.qpos[cols]
    return np.arange(nsamples) * every, q


def grid_ratio(coarse, fine):
    """coarse/fine as an int, or exit: the step must divide the grid exactly."""
    ratio = coarse / fine
    if abs(ratio - round(ratio)) > 1e-6 * ratio:
        sys.exit(f"{coarse:g} s is not a whole number of {fine:g} s steps")
    return int(round(ratio))


def common_grid(dt, spacing):
    """lcm(dt, reference spacing): the times both the run and the reference have."""
    a, b = int(round(dt / TICK_S)), int(round(spacing / TICK_S))
    return math.lcm(a, b) * TICK_S


def timed(run, repeat, min_time_s):
    """Time `run()`, which returns (result, wall time of each of its segments), at least
    `repeat` times and until the runs add up to `min_time_s`.

    Returns the result, the best wall time, the median and the number of runs. The best
    is each segment at its fastest run, added up: every run does the same work segment by
    segment, and on a shared machine a whole 0.1 s run is rarely left alone while a few
    ms segment often is, so this is the least disturbed cost of the run. The median is of
    whole runs (what svasim's workprec reports).
    """
    result, seg = run()
    runs = [seg]
    while len(runs) < repeat or (sum(r.sum() for r in runs) < min_time_s and len(runs) < 1000):
        runs.append(run()[1])
    runs = np.array(runs)
    return result, float(runs.min(axis=0).sum()), float(np.median(runs.sum(axis=1))), len(runs)


def unstable(d):
    """Whether MuJoCo flagged the run unstable (and so reset it to qpos0 mid-run)."""
    return any(d.warning[int(getattr(mujoco.mjtWarning, w))].number for w in UNSTABLE)


def rollout_run(m, x0, nsteps, step_stride, ngrid, qcols, roller, chunk):
    """One run of mujoco.rollout, in segments of `chunk` steps (each a C++ loop with no
    Python between steps); (q on the grid, diverged) and the wall time of each segment."""
    d = mujoco.MjData(m)
    buf = np.zeros((1, chunk, x0.shape[1]))
    q = np.empty((ngrid, len(qcols)))
    q[0] = x0[0, qcols]
    walls, done, diverged = [], 0, False
    while done < nsteps:
        n = min(chunk, nsteps - done)
        t0 = time.perf_counter()
        roller.rollout([m], [d], x0, None, skip_checks=True, nstep=n, state=buf[:, :n])
        walls.append(time.perf_counter() - t0)
        diverged |= unstable(d)  # each rollout call clears the warnings
        # buf[0, i] is the state after step done+i+1; keep the ones on the grid
        steps = np.arange(done + 1, done + n + 1)
        on_grid = steps[steps % step_stride == 0]
        q[on_grid // step_stride] = buf[0, on_grid - done - 1][:, qcols]
        x0 = buf[:, n - 1].copy()
        done += n
    return (q, diverged), np.array(walls)


def python_loop_run(m, q0, qd0, step_stride, ngrid, cols, chunk):
    """The same run as a Python loop of mj_step, one call per step, timed in segments of
    about `chunk` steps: the difference with the rollout is the Python overhead."""
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:] = q0, qd0
    step, qpos = mujoco.mj_step, d.qpos
    q = np.empty((ngrid, m.nq))  # whole qpos in the loop (one plain copy), columns after
    q[0] = qpos
    per_segment = max(1, chunk // step_stride)  # grid points per segment
    walls = []
    for start in range(1, ngrid, per_segment):
        t0 = time.perf_counter()
        for k in range(start, min(start + per_segment, ngrid)):
            for _ in range(step_stride):
                step(m, d)
            q[k] = qpos
        walls.append(time.perf_counter() - t0)
    return (q[:, cols], unstable(d)), np.array(walls)


def segment_steps(m, x0, roller, target_s=SEGMENT_S):
    """Steps per timed segment: about `target_s` of stepping, so that the fixed cost of a
    rollout call (some 20 µs) stays well under 1 % of a segment."""
    n = 200
    buf = np.zeros((1, n, x0.shape[1]))
    best = math.inf
    for _ in range(5):
        t0 = time.perf_counter()
        roller.rollout([m], [mujoco.MjData(m)], x0, None, skip_checks=True, nstep=n, state=buf)
        best = min(best, time.perf_counter() - t0)
    return max(1, int(target_s / (best / n)))


def python_call_overhead_us(roller, nsteps=20_000, min_time_s=0.2):
    """µs that the Python loop adds to each step, on a model with nothing to compute: the
    loop against mujoco.rollout, both timed as the runs are (`timed`, one sample a step)."""
    m = mujoco.MjModel.from_xml_string("<mujoco/>")
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    x0 = np.zeros((1, mujoco.mj_stateSize(m, spec)))
    cols = np.zeros(0, dtype=int)
    chunk = segment_steps(m, x0, roller)
    _, inside, _, _ = timed(lambda: rollout_run(m, x0, nsteps, 1, nsteps + 1, cols, roller, chunk),
                            3, min_time_s)
    _, loop, _, _ = timed(lambda: python_loop_run(m, [], [], 1, nsteps + 1, cols, chunk), 3, min_time_s)
    return (loop - inside) / nsteps * 1e6


def time_to_target(rows, target=TARGET_ERROR_RAD, wall_key="wall_s"):
    """Wall time at which the error-vs-wall curve first reaches `target`, log-log interpolated
    between the two runs that bracket it: (value, how, upper bound). When even the cheapest
    run is below the target the value is unknown but at most that run's wall time."""
    pts = sorted((r[wall_key], math.inf if r.get("diverged") else r["max_error_rad"])
                 for r in rows if r.get(wall_key))
    if not pts:
        return None, "no runs", None
    if pts[0][1] <= target:
        return None, "all below", pts[0][0]
    for (w0, e0), (w1, e1) in zip(pts, pts[1:]):
        if e0 > target >= e1:
            if e1 <= 0.0 or math.isinf(e0):  # no slope to interpolate on
                return w1, "at bracket end", w1
            frac = (math.log(target) - math.log(e0)) / (math.log(e1) - math.log(e0))
            return math.exp(math.log(w0) + frac * (math.log(w1) - math.log(w0))), "interpolated", None
    return None, "not reached", None


# ---------------------------------------------------------------------------------
# svasim: its reference export and its own work-precision rows (optional: skip if absent)


def run_svasim(args, extra):
    """`BIN workprec SCENARIO ...extra`, or None with a message when it cannot run."""
    try:
        proc = subprocess.run([args.svasim, "workprec", args.scenario, *extra],
                              capture_output=True, text=True, timeout=3600)
    except (OSError, subprocess.TimeoutExpired) as err:
        print(f"> svasim skipped: cannot run {args.svasim} ({err})\n")
        return None
    if proc.returncode != 0:
        why = (proc.stderr.strip().splitlines() or ["no message"])[0]
        if "unrecognized subcommand" in proc.stderr:
            why = "this svasim has no `workprec` subcommand yet"
        elif "unexpected argument" in proc.stderr:
            why = f"this svasim's `workprec` lacks an option ({why})"
        print(f"> svasim skipped: {why}\n")
        return None
    return proc


def svasim_reference(args, out_csv):
    """svasim's independent reference (its RNEA + RK4), written by `workprec --export-reference`."""
    return run_svasim(args, ["--export-reference", out_csv]) is not None and os.path.exists(out_csv)


def svasim_rows(args, tmp):
    out = os.path.join(tmp, "workprec.json")
    proc = run_svasim(args, ["--dts", args.dts, "--repeat", str(args.repeat),
                             "--out", tmp, "--json", out])  # --out: keep its files out of the cwd
    if proc is None or not os.path.exists(out):
        return [], None
    with open(out) as f:
        report = json.load(f)
    rows = []
    for r in report.get("rows", []):
        try:
            rows.append({
                "engine": "svasim",
                "method": str(r["method"]),
                "dt_s": float(r["dt_s"]),
                "max_error_rad": float(r["max_error_rad"]),
                "wall_s": float(r["wall_s"]),
                "steps_per_s": float(r["steps_per_s"]),
                "steps": int(round(float(r["wall_s"]) * float(r["steps_per_s"]))),
            })
        except (KeyError, TypeError, ValueError) as err:
            print(f"> svasim row skipped ({err!r}): {r}")
    return rows, report.get("reference")


# ---------------------------------------------------------------------------------
# Output


def fmt(v, spec):
    return "–" if v is None else format(v, spec)


def print_rows(rows):
    print("| engine | method | dt (s) | max error (rad) | wall (s) | µs/step | steps/s "
          "| Python-loop wall (s) | Python-loop µs/step |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        py = r.get("wall_s_python_loop")
        err = "diverged" if r.get("diverged") else f"{r['max_error_rad']:.3e}"
        print(f"| {r['engine']} | {r['method']} | {r['dt_s']:g} | {err} "
              f"| {r['wall_s']:.4g} | {r['wall_s'] / r['steps'] * 1e6:.3g} | {r['steps_per_s']:.3g} "
              f"| {fmt(py, '.4g')} | {fmt(py and py / r['steps'] * 1e6, '.3g')} |")
    print()


def print_targets(targets):
    base = next((t["value"] for t in targets
                 if t["engine"] == "mujoco" and t["method"] == "rk4" and t["value"]), None)
    best = min((t["value"] for t in targets if t["value"]), default=None)
    print(f"Wall time to reach {TARGET_ERROR_RAD:g} rad (log-log between the bracketing runs; "
          "'≤' when every run is below, a bound that no ratio uses):\n")
    print("| engine | method | time to 1e-3 rad (s) | how | ÷ MuJoCo RK4 | ÷ fastest |")
    print("|---|---|---|---|---|---|")
    for t in targets:
        v = t["value"]
        shown = f"≤ {t['upper_bound_s']:.3g}" if v is None and t["upper_bound_s"] else fmt(v, ".3g")
        print(f"| {t['engine']} | {t['method']} | {shown} | {t['status']} "
              f"| {fmt(v and base and v / base, '.3g')} | {fmt(v and best and v / best, '.3g')} |")
    print()


def cpu_name():
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


# ---------------------------------------------------------------------------------


def parse_args():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--urdf", required=True, help="robot URDF (the one the svasim scenario uses)")
    ap.add_argument("--reference", help="reference CSV: t_s,<joint>... (rad), row 0 = initial state "
                                         "(default: the --make-reference CSV if given, else svasim's export)")
    ap.add_argument("--dts", default="0.004,0.002,0.001,0.0005,0.00025", help="time steps (s)")
    ap.add_argument("--integrators", default="euler,rk4",
                    help="MuJoCo integrators by mjINT_ name (euler, rk4, implicit, implicitfast, ...)")
    ap.add_argument("--euler-damping", choices=("implicit", "explicit"), default="implicit",
                    help="implicit is MuJoCo's default; explicit sets mjDSBL_EULERDAMP")
    ap.add_argument("--repeat", type=int, default=3, help="timed runs per point (at least)")
    ap.add_argument("--min-time", type=float, default=0.5,
                    help="keep timing a point until its runs add up to this many s")
    ap.add_argument("--stat", choices=("best", "median"), default="best",
                    help="wall_s is the best (default) or the median of the timed runs")
    ap.add_argument("--no-python-loop", action="store_true", help="skip the Python mj_step loop timing")
    ap.add_argument("--json", help="write the rows and the times to 1e-3 rad here")
    ap.add_argument("--svasim", help="svasim binary, to add its `workprec` rows side by side")
    ap.add_argument("--scenario", help="svasim scenario TOML (its damping, gravity, q0 apply to MuJoCo too)")
    mk = ap.add_argument_group("making a MuJoCo reference (to test without svasim)")
    mk.add_argument("--make-reference", metavar="CSV",
                    help="write MuJoCo RK4 at --ref-dt, sampled every --ref-every, and use it "
                         "when --reference is not given")
    mk.add_argument("--q0", help="initial joint angles (rad), comma-separated, in qpos order "
                                 "(default: the scenario's q0_rad)")
    mk.add_argument("--duration", type=float, help="reference length (s) (default: the scenario's)")
    mk.add_argument("--ref-dt", type=float, default=1e-5)
    mk.add_argument("--ref-every", type=float, default=1e-3)
    args = ap.parse_args()
    if args.svasim and not args.scenario:
        ap.error("--svasim needs --scenario")
    if not (args.reference or args.make_reference or args.svasim):
        ap.error("give --reference, --make-reference (with --q0 and --duration) or --svasim")
    return ap, args


def main():
    ap, args = parse_args()
    tmp = tempfile.mkdtemp(prefix="mujoco_compare.")
    try:
        compare(ap, args, tmp)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def compare(ap, args, tmp):
    # An unstable run would print one warning per timed repeat; d.warning tells it instead.
    mujoco.set_mju_user_warning(lambda msg: None)
    model, armature_before = load_model(args.urdf, args.euler_damping)
    print(f"# MuJoCo {mujoco.__version__} on {args.urdf}\n")
    print(f"Machine: {cpu_name()}, {os.cpu_count()} cores; Python {platform.python_version()}, "
          f"numpy {np.__version__}.\n")
    checks = model_checks(model, args.urdf, armature_before)
    q0, qd0 = np.zeros(model.nq), np.zeros(model.nv)
    notes = []
    scenario_duration = None
    if args.scenario:
        q0, qd0, scenario_duration, notes = read_scenario(args.scenario, model, args.urdf)

    # The reference: given, made here by MuJoCo, or svasim's independent one.
    reference_source, reference_is_svasims = args.reference, False
    if not args.reference and args.make_reference:
        names = [model.joint(i).name for i in range(model.njnt)]  # qpos order
        cols = qpos_columns(model, names)
        if args.q0:
            q0 = np.array([float(v) for v in args.q0.split(",")])
            if len(q0) != model.nq:
                ap.error(f"--q0 has {len(q0)} values for {model.nq} joints {names}")
        duration = args.duration or scenario_duration
        if not duration:
            ap.error("--make-reference needs --duration (or a scenario)")
        t, q = make_reference(model, cols, q0, qd0, duration, args.ref_dt, args.ref_every)
        _, q_half = make_reference(model, cols, q0, qd0, duration, 2 * args.ref_dt, args.ref_every)
        write_reference(args.make_reference, t, names, q)
        args.reference = args.make_reference
        reference_source = (f"MuJoCo RK4 at {args.ref_dt:g} s, every {args.ref_every:g} s "
                            f"(against RK4 at {2 * args.ref_dt:g} s: {np.max(np.abs(q - q_half)):.1e} rad)")
        print(f"Reference: {reference_source}, {duration:g} s, written to {args.make_reference}.\n")
    elif not args.reference:
        path = os.path.join(tmp, "svasim_reference.csv")
        if not svasim_reference(args, path):
            sys.exit("no reference: svasim could not export one; give --reference or --make-reference")
        args.reference, reference_is_svasims = path, True
        reference_source = "svasim workprec --export-reference (its RNEA + RK4, independent of both engines' steppers)"
        print(f"Reference: {reference_source}.\n")

    t_ref, names, q_ref = read_reference(args.reference)
    cols = qpos_columns(model, names)
    spacing = float(np.median(np.diff(t_ref)))
    if np.max(np.abs(np.diff(t_ref) - spacing)) > 1e-6 * spacing + 1e-9:
        sys.exit(f"{args.reference}: rows are not evenly spaced")
    duration = t_ref[-1] - t_ref[0]
    q0 = q0.copy()
    q0[cols] = q_ref[0]  # the reference's first row is the initial state, whatever else said
    checks["reference_columns"] = names
    checks["reference_column_qposadr"] = cols.tolist()
    notes.insert(0, f"reference columns {names} → MuJoCo qpos {cols.tolist()} (matched by joint name)")
    if np.any(qd0):
        notes.append(f"initial speeds from the scenario: {qd0.tolist()}")
    for dof in checks["dofs"]:
        if dof.get("limited") and dof["joint"] in names:
            q = q_ref[:, names.index(dof["joint"])]
            lo, hi = dof["range"]
            if q.min() < lo or q.max() > hi:
                notes.append(f"WARNING: the reference leaves {dof['joint']}'s range {dof['range']}: "
                             "MuJoCo's limit constraint acts there")
    checks["notes"] = notes
    checks["damping_used"] = [float(v) for v in model.dof_damping]
    print_checks(checks)

    roller = mujoco.rollout.Rollout(nthread=0)  # on this thread: one trajectory, no pool
    overhead = python_call_overhead_us(roller)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    qpos_in_state = 1 + cols  # a FULLPHYSICS state is time, qpos, qvel, ...
    rows = []
    for name in args.integrators.split(","):
        name = name.strip().lower()
        integrator = getattr(mujoco.mjtIntegrator, "mjINT_" + name.upper())
        for dt in [float(v) for v in args.dts.split(",")]:
            grid = common_grid(dt, spacing)
            step_stride, row_stride = grid_ratio(grid, dt), grid_ratio(grid, spacing)
            # up to the last common grid time within the reference (its end when dt divides it)
            ngrid = int(math.floor(duration / grid + 1e-9)) + 1
            nsteps = (ngrid - 1) * step_stride
            want = q_ref[::row_stride][:ngrid]
            m = copy_model(model, integrator, dt)
            d = mujoco.MjData(m)
            d.qpos[:], d.qvel[:] = q0, qd0
            x0 = np.zeros((1, mujoco.mj_stateSize(m, spec)))
            mujoco.mj_getState(m, d, x0[0], spec)
            chunk = min(nsteps, segment_steps(m, x0, roller))
            (q, diverged), best, median, runs = timed(
                lambda: rollout_run(m, x0, nsteps, step_stride, ngrid, qpos_in_state, roller, chunk),
                args.repeat, args.min_time)
            wall = best if args.stat == "best" else median
            row = {
                "engine": "mujoco",
                "method": name,
                "dt_s": dt,
                "max_error_rad": float(np.max(np.abs(q - want))),
                "diverged": diverged,
                "wall_s": wall,
                "steps_per_s": nsteps / wall,
                "segment_steps": chunk,
                "steps": nsteps,
                "wall_s_best": best,
                "wall_s_median": median,
                "timed_runs": runs,
                "grid_s": grid,
                "timing": "mujoco.rollout",
            }
            if not args.no_python_loop:
                (q_py, _), best, median, _ = timed(
                    lambda: python_loop_run(m, q0, qd0, step_stride, ngrid, cols, chunk),
                    args.repeat, args.min_time)
                row["wall_s_python_loop"] = best if args.stat == "best" else median
                row["rollout_vs_loop_max_diff_rad"] = float(np.max(np.abs(q_py - q)))
            rows.append(row)

    svasim_reference_label = None
    if args.svasim:
        found, svasim_reference_label = svasim_rows(args, tmp)
        if found and svasim_reference_label and not reference_is_svasims:
            print(f"> note: svasim's rows are measured against its own reference "
                  f"({svasim_reference_label}), MuJoCo's against {args.reference}\n")
        rows += found

    targets = []
    for engine, method in dict.fromkeys((r["engine"], r["method"]) for r in rows):
        group = [r for r in rows if r["engine"] == engine and r["method"] == method]
        value, status, bound = time_to_target(group)
        entry = {"engine": engine, "method": method, "value": value, "status": status,
                 "upper_bound_s": bound}
        if engine == "mujoco" and not args.no_python_loop:
            entry["value_python_loop"], entry["status_python_loop"], _ = time_to_target(
                group, wall_key="wall_s_python_loop")
        targets.append(entry)

    print(f"## Work-precision: {duration:g} s, reference every {spacing:g} s, "
          f"MuJoCo wall = {args.stat} of ≥ {args.repeat} runs (≥ {args.min_time:g} s of runs)\n")
    print_rows(rows)
    print_targets(targets)
    worst = max((r.get("rollout_vs_loop_max_diff_rad", 0.0) for r in rows if not r.get("diverged")),
                default=0.0)
    print(f"MuJoCo's wall is mujoco.rollout (a C++ loop, no Python between steps). A Python loop "
          f"of mj_step costs {overhead:.2f} µs more per step (on an empty model, with one qpos copy "
          f"a step as at dt ≥ 1 ms); its "
          f"trajectories match the rollout's to {worst:.1e} rad. Model compilation is not timed.")
    if any(r.get("diverged") for r in rows):
        print("'diverged': MuJoCo found the run unstable and reset it to qpos0 mid-run "
              "(its error counts as infinite in the time to 1e-3 rad).")
    if any(r["engine"] == "svasim" for r in rows):
        print("svasim's wall is the median of its runs, each a whole `runner::run` (set-up included); "
              "use --stat median for like-for-like ratios.")

    if args.json:
        report = {
            "urdf": os.path.abspath(args.urdf),
            "scenario": args.scenario and os.path.abspath(args.scenario),
            "reference": reference_source,
            "svasim_reference": svasim_reference_label,
            "duration_s": duration,
            "reference_spacing_s": spacing,
            "mujoco_version": mujoco.__version__,
            "timing": f"mujoco.rollout, {args.stat} of >= {args.repeat} runs and >= {args.min_time} s; "
                      "wall_s_python_loop: a Python loop of mj_step",
            "python_call_overhead_us_per_step": overhead,
            "euler_damping": args.euler_damping,
            "machine": {"cpu": cpu_name(), "cores": os.cpu_count(), "python": platform.python_version()},
            "checks": checks,
            "rows": rows,
            "time_to_1e-3_rad_s": targets,
        }
        with open(args.json, "w") as f:
            json.dump(report, f, indent=2, default=float)
        print(f"\nJSON: {args.json}")


if __name__ == "__main__":
    main()
