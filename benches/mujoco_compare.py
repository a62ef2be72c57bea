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

SVA mode (``--sva``): the scenario's SVA-driven arm
----------------------------------------------------
``--sva --scenario S.toml`` builds the arm of a svasim scenario whose joints carry
SVAs (``type = "sva"``, or passive) in MuJoCo the way MuJoCo users model a series
viscous actuator, and reports, in one run, the work-precision of MuJoCo's Euler,
implicitfast and RK4 and of svasim's two engines (``articulated``, the default, and
``rapier``, with the scenario's own method, default extrapolated order 5) against
one reference, with steps per second at equal accuracy (1e-6 rad, and 1e-3 rad).
Setup as above, plus a C compiler (``cc``, or ``$CC``) for the voltage callback
and a release build of svasim::

    cargo build --release
    $PY benches/mujoco_compare.py --sva --scenario scenarios/chain7_sva.toml \
        --svasim target/release/svasim --json /tmp/chain7_sva_mj.json
    $PY benches/mujoco_compare.py --sva --scenario scenarios/thesis_step.toml \
        --svasim target/release/svasim --json /tmp/thesis_step_mj.json
    # MuJoCo alone (no --svasim); --save-mjcf XML writes the MJCF it built;
    # --motor dcmotor uses MuJoCo's <dcmotor>; --mujoco-ctrl both adds runs with the
    # voltage held over each step; --svasim-methods euler,extrapolated-4 other methods

The MJCF SVA (``build_sva_model``), per SVA joint J (child link C, parent link P),
with svasim's numbers (``src/actuator/motor.rs``, ``src/actuator/sva/``, the
thesis defaults of ``src/actuator/thesis.rs`` where the scenario gives none):

  * a rotor body ``J_rotor`` in P at C's frame with a hinge ``J_rotor`` on J's axis:
    the gearbox output shaft (the damper casing), angle θ1. Its inertia is the
    reflected rotor inertia as ``armature`` Jd = Jg + g²·Jm (1.907e-3 kg·m² for the
    thesis drive): armature adds Jd to that one diagonal entry of M, so the rotor
    never couples inertially to the arm's motion — svasim's rotor ODE exactly
    (Jd lives in the actuator's state, never on the joint).
  * the motor torque on that hinge, ctrl = the terminal voltage V: ``--motor general``
    (default) a fixed-gain actuator, torque (g·KT/R)·V, with the back-EMF
    −(g·KT)²/R·ω1 = −Beff·ω1 as the hinge's joint damping (plus viscous drive friction
    bv); ``--motor dcmotor`` MuJoCo's ``<dcmotor>`` (gear g, motorconst KT KT,
    resistance R, inductance L, saturation current = svasim's current limit) with the
    back-EMF inside the actuator. The two agree to 1e-14 rad at L = 0 (RK4 at 1e-5 s on
    both shipped scenarios; Euler differs, its back-EMF being explicit in the actuator).
  * a fixed tendon ``J_B1`` = θ1 − θ2 with damping B1: −B1·(ω1 − ω2) on the rotor,
    +B1·(ω1 − ω2) on the joint (eqs. 7 and 9).
  * the supply limit as ``ctrlrange`` (MuJoCo clamps ctrl as svasim clamps Vin);
    the joint's B2 (URDF damping, ``damping_nms_per_rad`` or a Table 3
    ``damping_preset``) as its ``damping``; no armature on the arm joints.
  * the voltage profile (``command.vin_v``: constant, step, ramp, stair, sine,
    chirp, table, as ``src/signal/profile.rs``) is evaluated at ``d->time`` by a C
    ``mjcb_control`` compiled at start-up (``CTRL_CALLBACK_C``), called at every
    ``mj_forward`` — RK4's four stages included, at their own times — and inside
    ``mujoco.rollout``, as svasim evaluates V(t) at every substep. Setting
    ``d.ctrl`` once per step instead holds V over the step (``--mujoco-ctrl
    per-step``): RK4 then drops to first order (1.0e-2 rad at 1 ms on chain7_sva
    against 1.4e-8 with the callback); Euler and implicitfast are unchanged.

What MuJoCo cannot express, so the script refuses it: dry drive friction (svasim
sticks the rotor exactly; MuJoCo's ``frictionloss`` is a soft constraint), a
gearbox efficiency below 1 (power-direction switch), patients, cuffs,
controllers and back-driving. With ``--motor general`` it also refuses an
inductance (the electrical dynamics L·di/dt; a motor with L = 0 reduces to the
torque (KT/R)·(V − KE·ω), whose −KT·KE/R·ω part is the rotor damping) and a
current limit; ``--motor dcmotor`` carries both, the inductance only in the limit
dt → 0: MuJoCo 4.0.1 refuses a ``<dcmotor>`` with ``actearly="false"``, and with L > 0
its torque uses the current predicted one step ahead, so its model depends on dt
and converges at first order. On ``benches/thesis_step_inductance.toml`` (the bench
rig with L = 10 mH, L/R = 83 µs) RK4 at 10 and 5 µs differ by 1.2e-6 rad, svasim's
run is 1.2e-6 rad from RK4 at 5 µs but 2.5e-8 rad from the Richardson limit
2·q(5 µs) − q(10 µs): the same model, but not at any step worth timing (the script
warns, and its model check calls that comparison void). Neither shipped SVA
scenario needs any of this (L = 0, η = 1, no friction, no current limit), so svasim
runs the scenario itself, only its step, log and output keys changed
(``svasim_variant`` writes those TOMLs into a temporary folder).

The one model difference left is the rotor bodies: MuJoCo refuses a moving body
without mass and inertia (> mjMINVAL = 1e-15) even when its dof has armature, so
each carries 1e-14 kg and 1e-14 kg·m² on its axis. The run measures their effect
(the reference with them 1000× heavier; linear in the scale): 1.5e-11 rad on
chain7_sva, 1.7e-13 rad on thesis_step.

Reference and checks (all printed, all in the JSON): MuJoCo RK4 at ``--ref-dt``
(1e-5 s) on this MJCF with the callback, every 1 ms, against RK4 at 2e-5 s; the
compiled model's armature, damping, tendon, gain and ctrlrange beside svasim's
Jd, Beff, B1, g·KT/R and supply limit; the forces of one random state against
eqs. 7 and 9 computed in Python; the mass matrix's rotor–arm coupling (~1e-14);
the callback against the Python profile; and svasim's finest run (``--svasim-check-dt``,
1e-4 s, each engine) against the reference, which is the model check: it must
lie well below the error levels compared (the script warns, and calls the
comparison void, above 1 % of the smallest). Measured: 2.6e-11 rad (chain7_sva)
and 2.9e-12 rad (thesis_step), five to six orders below 1e-6 rad.

svasim's rows: per engine and step, the error is ``svasim run VARIANT --engine E``'s
``<joint>.theta2_rad`` against the reference on the same grid as MuJoCo's (every
max(dt, 1 ms)); the wall time is the median of ``svasim bench VARIANTS --engines
articulated,rapier --off-only --repeat N`` (whole ``runner::run`` calls, the engine's
set-up included, the scenario parsed once; set-up plus one step is printed, under
0.5 ms), read from its ``--json`` report. MuJoCo's wall time defaults to the median
of whole runs in this mode too (``--stat``). Both sides are timed in ``--rounds``
(3) alternating rounds — all MuJoCo points, then one ``svasim bench`` — and each
point keeps its least median: on a shared machine some rounds are disturbed,
rarely all, and both sides get the same treatment (with it, two full runs on the
loaded 2-core machine gave the same ratios to 1 %; without, 1.3× to 2.9×). Steps
that do not divide the run are left out of both lists. "Steps per second at 1e-6
rad" keeps the rule above: between the two runs that bracket the level on the
error-vs-wall curve, log(wall) and log(dt) are interpolated linearly in
log(error), and steps/s = (duration/dt)/wall there; the ratio is svasim's wall
time to that accuracy over MuJoCo RK4's (below 1: svasim is faster). A method
that never reaches the level gets a log-log extrapolation of its two costliest
runs, marked as such and used in no ratio. A second table compares at a fixed
step: at every step MuJoCo RK4 and a svasim variant both ran, the variant's steps
per second over RK4's, with both errors; a variant above the first error level at
that step is marked as not having done the task, and only the others get the
bold line at dt = 1 ms (the JSON's ``fixed_step``).

SVA-mode caveats:
  * Timing is of one thread each, on whatever the machine's load leaves; the
    run prints the load average at each round.
  * svasim's wall includes the engine's set-up; MuJoCo's compilation is not timed.
  * MuJoCo's Euler integrates joint damping (the rotor's Beff, the joint's B2)
    implicitly but the tendon damper B1 explicitly: on the bench rig with B1 raised
    to 1 N·m·s/rad (B1·h/Jl = 10 at 1 ms) it blows up at 1 ms. implicitfast puts the
    tendon's damping into D within M's sparsity pattern only; the rotor and the
    link are sibling branches, so D keeps B1 on both diagonal entries and drops the
    −B1 coupling (nD = nv here), and it stays stable there at 4 ms. svasim solves
    the rotor–joint pair implicitly as one system.
  * The comparison is of θ2 only (the URDF's joints); θ1 is not compared.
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


def qpos_columns(model, names, every_joint=True):
    """qpos index of each reference column, matched by joint name, never by position
    (with `every_joint`, the columns must name every moving joint of the model)."""
    cols = []
    for name in names:
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if jid < 0:
            sys.exit(f"reference column {name!r} is no joint of the model "
                     f"(joints: {[model.joint(i).name for i in range(model.njnt)]})")
        if model.jnt_type[jid] not in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)):
            sys.exit(f"joint {name!r} is not a 1-dof joint")
        cols.append(int(model.jnt_qposadr[jid]))
    if every_joint and sorted(cols) != list(range(model.nq)):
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


def mujoco_rows(model, args, q0, qd0, q_ref, spacing, duration, cols, roller, dts=None,
                integrators=None, control=None, label=""):
    """One row per MuJoCo integrator and step: the error on the common grid against q_ref
    (columns = qpos `cols`) and the wall time of mujoco.rollout (and of a Python loop).

    `control(dt, nsteps)`, when given, is the ctrl of every step, (nsteps, nu), held over
    each step (otherwise ctrl is whatever the control callback, if any, writes)."""
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    qpos_in_state = 1 + cols  # a FULLPHYSICS state is time, qpos, qvel, ...
    rows = []
    for name in (integrators or args.integrators).split(","):
        name = name.strip().lower()
        integrator = getattr(mujoco.mjtIntegrator, "mjINT_" + name.upper())
        for dt in [float(v) for v in (dts or args.dts).split(",")]:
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
            ctrl = None if control is None else control(dt, nsteps)
            chunk = min(nsteps, segment_steps(m, x0, roller))
            (q, diverged), best, median, runs = timed(
                lambda: rollout_run(m, x0, nsteps, step_stride, ngrid, qpos_in_state, roller, chunk, ctrl),
                args.repeat, args.min_time)
            wall = best if args.stat == "best" else median
            row = {
                "engine": "mujoco",
                "method": name + label,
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
                    lambda: python_loop_run(m, q0, qd0, step_stride, ngrid, cols, chunk, ctrl),
                    args.repeat, args.min_time)
                row["wall_s_python_loop"] = best if args.stat == "best" else median
                row["rollout_vs_loop_max_diff_rad"] = float(np.max(np.abs(q_py - q)))
            rows.append(row)
    return rows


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


def rollout_run(m, x0, nsteps, step_stride, ngrid, qcols, roller, chunk, ctrl=None):
    """One run of mujoco.rollout, in segments of `chunk` steps (each a C++ loop with no
    Python between steps); (q on the grid, diverged) and the wall time of each segment.
    `ctrl`: (nsteps, nu) controls, one per step, or None."""
    d = mujoco.MjData(m)
    buf = np.zeros((1, chunk, x0.shape[1]))
    q = np.empty((ngrid, len(qcols)))
    q[0] = x0[0, qcols]
    walls, done, diverged = [], 0, False
    while done < nsteps:
        n = min(chunk, nsteps - done)
        t0 = time.perf_counter()
        control = None if ctrl is None else ctrl[None, done:done + n]
        roller.rollout([m], [d], x0, control, skip_checks=True, nstep=n, state=buf[:, :n])
        walls.append(time.perf_counter() - t0)
        diverged |= unstable(d)  # each rollout call clears the warnings
        # buf[0, i] is the state after step done+i+1; keep the ones on the grid
        steps = np.arange(done + 1, done + n + 1)
        on_grid = steps[steps % step_stride == 0]
        q[on_grid // step_stride] = buf[0, on_grid - done - 1][:, qcols]
        x0 = buf[:, n - 1].copy()
        done += n
    return (q, diverged), np.array(walls)


def python_loop_run(m, q0, qd0, step_stride, ngrid, cols, chunk, ctrl=None):
    """The same run as a Python loop of mj_step, one call per step, timed in segments of
    about `chunk` steps: the difference with the rollout is the Python overhead.
    `ctrl`: (nsteps, nu) controls, one per step (copied into d.ctrl before it), or None."""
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
            if ctrl is None:
                for _ in range(step_stride):
                    step(m, d)
            else:
                for i in range((k - 1) * step_stride, k * step_stride):
                    d.ctrl[:] = ctrl[i]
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
    found = at_target(rows, target, wall_key)
    return found["wall_s"], found["status"], found["upper_bound_s"]


def at_target(rows, target, wall_key="wall_s"):
    """`time_to_target`'s rule, with the step and the steps per second at the target too:
    between the two runs that bracket `target` on the error-vs-wall curve, log(wall) and
    log(dt) are interpolated linearly in log(error), and steps/s = (duration/dt)/wall there
    (the same interpolation of log(steps/s), since every run covers the same duration)."""
    pts = sorted((r[wall_key], math.inf if r.get("diverged") else r["max_error_rad"], r["dt_s"],
                  r["steps"] * r["dt_s"]) for r in rows if r.get(wall_key))
    out = {"wall_s": None, "status": "no runs", "upper_bound_s": None, "dt_s": None, "steps_per_s": None}
    if not pts:
        return out
    if pts[0][1] <= target:
        return {**out, "status": "all below", "upper_bound_s": pts[0][0]}
    for (w0, e0, h0, t0), (w1, e1, h1, t1) in zip(pts, pts[1:]):
        if e0 > target >= e1:
            if e1 <= 0.0 or math.isinf(e0):  # no slope to interpolate on
                return {**out, "wall_s": w1, "status": "at bracket end", "upper_bound_s": w1,
                        "dt_s": h1, "steps_per_s": t1 / h1 / w1}
            frac = (math.log(target) - math.log(e0)) / (math.log(e1) - math.log(e0))
            wall = math.exp(math.log(w0) + frac * (math.log(w1) - math.log(w0)))
            dt = math.exp(math.log(h0) + frac * (math.log(h1) - math.log(h0)))
            return {**out, "wall_s": wall, "status": "interpolated", "dt_s": dt,
                    "steps_per_s": t0 / dt / wall}
    out["status"] = "not reached"
    # Not a measurement: the two costliest runs' log-log slope carried on to the target.
    (w0, e0, h0, _), (w1, e1, h1, _) = pts[-2:] if len(pts) > 1 else (pts[0], pts[0])
    if len(pts) > 1 and math.isfinite(e0) and 0.0 < e1 < e0:
        lt = math.log(target / e1) / math.log(e1 / e0)
        if abs(lt * math.log(w1 / w0)) < 50:  # a flat curve extrapolates to nothing useful
            out["extrapolated_wall_s"] = w1 * math.exp(lt * math.log(w1 / w0))
            out["extrapolated_dt_s"] = h1 * math.exp(lt * math.log(h1 / h0))
    return out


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
# SVA mode (--sva): the scenario's SVA-driven arm built in MuJoCo the way MuJoCo users
# model a series viscous actuator, against svasim's two engines on the same scenario

# Error levels of the SVA mode's "time to" columns; the first is the headline.
SVA_TARGETS_RAD = (1e-6, 1e-3)
# svasim's defaults for [joints.X.actuator.drive] (src/actuator/thesis.rs, scenario/actuator.rs):
# the thesis rig, no inductance, no limits, a lossless gearbox.
THESIS_DRIVE = {
    "gear_ratio": 837.0 / 13.0,
    "torque_constant_nm_per_a": 0.049,
    "resistance_ohm": 120.0,
    "inductance_h": 0.0,
    "rotor_inertia_kgm2": 4.3e-7,
    "gearbox_inertia_kgm2": 1.24e-4,
    "supply_voltage_v": None,
    "current_limit_a": None,
    "gearbox_efficiency": 1.0,
}
# Thesis Table 3 (src/actuator/thesis.rs): the damper presets, N·m·s/rad.
TABLE3_NMS_PER_RAD = {"B1H": 4.73e-3, "B1M": 3.14e-3, "B1L": 1.10e-3,
                      "B2H": 5.40e-3, "B2M": 3.11e-3, "B2L": 1.01e-3}
# MuJoCo refuses a moving body without mass and inertia (> mjMINVAL = 1e-15), even with
# armature: the rotor body carries this much, on its hinge axis (its effect is measured).
ROTOR_BODY_MASS_KG = 1e-14
ROTOR_BODY_INERTIA_KGM2 = 1e-14
# The voltage profiles, evaluated at MuJoCo's own (stage) time by a C control callback.
PROFILE_KINDS = ("constant", "step", "ramp", "stair", "sine", "chirp", "table")
CTRL_CALLBACK_C = r"""
#include <math.h>
#include <mujoco/mujoco.h>
/* ctrl[i] = profile i at d->time, as svasim's Profile::value (src/signal/profile.rs). */
#define MAXU 512
#define MAXP 65536
static int n_prof = 0, kind[MAXU], off[MAXU], len[MAXU];
static double par[MAXP];

int svasim_set(int n, const int* k, const int* o, const int* l, const double* p, int np) {
  if (n > MAXU || np > MAXP) return -1;
  for (int i = 0; i < n; i++) { kind[i] = k[i]; off[i] = o[i]; len[i] = l[i]; }
  for (int i = 0; i < np; i++) par[i] = p[i];
  n_prof = n;
  return 0;
}

double svasim_value(int i, double t) {
  const double* p = par + off[i];
  const double tau = 6.283185307179586;
  switch (kind[i]) {
    case 0: return p[0];                                         /* constant: value */
    case 1: return t >= p[2] ? p[1] : p[0];                      /* step: before after at */
    case 2: {                                                    /* ramp: start end t0 t1 */
      double u = (t - p[2]) / (p[3] - p[2]);
      u = u < 0 ? 0 : (u > 1 ? 1 : u);
      return p[0] + u * (p[1] - p[0]);
    }
    case 3: {                                                    /* stair: hold levels... */
      int nl = len[i] - 1, k = t <= 0 ? 0 : (int)floor(t / p[0]);
      return p[1 + (k < nl - 1 ? k : nl - 1)];
    }
    case 4: return p[2] + p[0] * sin(tau * p[1] * t + p[3]);     /* sine: A f offset phase */
    case 5: {                                                    /* chirp: A f0 f1 sweep off */
      double ts = t < p[3] ? t : p[3];
      double ph = p[1] * ts + (p[2] - p[1]) * ts * ts / (2 * p[3]);
      if (t > p[3]) ph += p[2] * (t - p[3]);
      return p[4] + p[0] * sin(tau * ph);
    }
    case 6: {                                                    /* table: t0 v0 t1 v1 ... */
      int np = len[i] / 2;
      if (t <= p[0]) return p[1];
      for (int j = 0; j + 1 < np; j++)
        if (t <= p[2 * j + 2]) {
          double u = (t - p[2 * j]) / (p[2 * j + 2] - p[2 * j]);
          return p[2 * j + 1] + u * (p[2 * j + 3] - p[2 * j + 1]);
        }
      return p[2 * np - 1];
    }
  }
  return 0;
}

void svasim_ctrl(const mjModel* m, mjData* d) {
  int n = n_prof < m->nu ? n_prof : m->nu;
  for (int i = 0; i < n; i++) d->ctrl[i] = svasim_value(i, d->time);
}
"""


def profile_params(prof, where):
    """A svasim profile table as (kind index, parameters) for the C callback, with svasim's defaults."""
    kind = prof.get("type")
    if kind not in PROFILE_KINDS:
        sys.exit(f"{where}: profile type {kind!r} is not one this script evaluates ({', '.join(PROFILE_KINDS)})")
    g = lambda k, default=None: float(prof[k] if k in prof or default is None else default)  # noqa: E731
    if kind == "constant":
        p = [g("value")]
    elif kind == "step":
        p = [g("before", 0.0), g("after"), g("at_s", 0.0)]
    elif kind == "ramp":
        p = [g("start"), g("end"), g("start_s"), g("end_s")]
    elif kind == "stair":
        p = [g("hold_s"), *(float(v) for v in prof["levels"])]
    elif kind == "sine":
        p = [g("amplitude"), g("frequency_hz"), g("offset", 0.0), math.radians(g("phase_deg", 0.0))]
    elif kind == "chirp":
        p = [g("amplitude"), g("f0_hz"), g("f1_hz"), g("sweep_s"), g("offset", 0.0)]
    else:
        p = [float(v) for point in prof["points"] for v in point]
    return PROFILE_KINDS.index(kind), p


def profile_value(kind, p, t):
    """The same profile in Python (for per-step controls and to check the callback)."""
    name = PROFILE_KINDS[kind]
    if name == "constant":
        return p[0]
    if name == "step":
        return p[1] if t >= p[2] else p[0]
    if name == "ramp":
        return p[0] + min(max((t - p[2]) / (p[3] - p[2]), 0.0), 1.0) * (p[1] - p[0])
    if name == "stair":
        levels = p[1:]
        return levels[0 if t <= 0 else min(int(math.floor(t / p[0])), len(levels) - 1)]
    if name == "sine":
        return p[2] + p[0] * math.sin(2 * math.pi * p[1] * t + p[3])
    if name == "chirp":
        ts = min(t, p[3])
        ph = p[1] * ts + (p[2] - p[1]) * ts * ts / (2 * p[3]) + (p[2] * (t - p[3]) if t > p[3] else 0.0)
        return p[4] + p[0] * math.sin(2 * math.pi * ph)
    pts = np.array(p).reshape(-1, 2)
    return float(np.interp(t, pts[:, 0], pts[:, 1]))


class VoltageCommands:
    """The scenario's terminal-voltage profiles as MuJoCo controls (actuator i = profile i).

    `install()` sets a C `mjcb_control` that writes ctrl = V(d->time) on every call of
    mj_forward, so that RK4 sees the voltage at each stage's own time, as svasim's
    substeps do; `per_step(dt, n)` is the alternative, the voltage at each step's start held
    over the step (what setting d.ctrl before mj_step gives)."""

    def __init__(self, profiles, tmp):
        self.profiles = [profile_params(p, where) for where, p in profiles]
        self.lib = None
        self.tmp = tmp

    def compile(self):
        import ctypes
        src, so = os.path.join(self.tmp, "svasim_ctrl.c"), os.path.join(self.tmp, "svasim_ctrl.so")
        with open(src, "w") as f:
            f.write(CTRL_CALLBACK_C)
        include = os.path.join(os.path.dirname(mujoco.__file__), "include")
        cc = os.environ.get("CC", "cc")
        proc = subprocess.run([cc, "-O2", "-shared", "-fPIC", "-I", include, src, "-o", so, "-lm"],
                              capture_output=True, text=True)
        if proc.returncode != 0:
            sys.exit(f"cannot compile the control callback with {cc} ({proc.stderr.strip()}); "
                     "it needs a C compiler (CC=...)")
        lib = ctypes.CDLL(so)
        lib.svasim_value.restype = ctypes.c_double
        lib.svasim_value.argtypes = (ctypes.c_int, ctypes.c_double)
        kinds = [k for k, _ in self.profiles]
        lens = [len(p) for _, p in self.profiles]
        offs = [sum(lens[:i]) for i in range(len(lens))]
        flat = [v for _, p in self.profiles for v in p]
        n = len(kinds)
        ints = ctypes.c_int * n
        if lib.svasim_set(n, ints(*kinds), ints(*offs), ints(*lens), (ctypes.c_double * max(1, len(flat)))(*flat),
                          len(flat)) != 0:
            sys.exit("too many profiles or profile parameters for the control callback")
        self.lib = lib
        return self

    def callback_check(self, duration):
        """Largest |C callback − Python| over the profiles on a 0.1 ms grid (should be ~1e-15)."""
        worst = 0.0
        for t in np.linspace(0.0, duration, int(round(duration / 1e-4)) + 1):
            for i, (k, p) in enumerate(self.profiles):
                worst = max(worst, abs(self.lib.svasim_value(i, float(t)) - profile_value(k, p, float(t))))
        return worst

    def install(self):
        mujoco.set_mjcb_control(self.lib.svasim_ctrl)

    @staticmethod
    def remove():
        mujoco.set_mjcb_control(None)

    def per_step(self, dt, nsteps):
        t = np.arange(nsteps) * dt
        return np.array([[profile_value(k, p, ti) for k, p in self.profiles] for ti in t]).reshape(nsteps, -1)


def read_sva_scenario(path, motor):
    """The scenario's arm, SVAs and commands, resolved as svasim resolves them (defaults,
    presets); exits on what this MJCF construction cannot reproduce."""
    with open(path, "rb") as f:
        raw = tomllib.load(f)
    where = os.path.abspath(path)
    for key in ("patient", "cuffs", "controller"):
        if key in raw:
            sys.exit(f"{where}: [{key}] is not built in MuJoCo by this script (SVA arms only)")
    robot = os.path.normpath(os.path.join(os.path.dirname(where), raw["robot"]))
    joints = {}
    for name, jf in raw.get("joints", {}).items():
        if "backdrive" in jf:
            sys.exit(f"{where}: joints.{name}.backdrive is not built in MuJoCo by this script")
        act = jf.get("actuator", {})
        kind = act.get("type", "none")
        damping = jf.get("damping_nms_per_rad")
        if damping is None and "damping_preset" in jf:
            damping = TABLE3_NMS_PER_RAD[jf["damping_preset"].upper()]
        entry = {"kind": kind, "q0": float(jf.get("q0_rad", 0.0)), "qd0": float(jf.get("qd0_rad_s", 0.0)),
                 "damping": damping}
        if kind == "sva":
            drive = {**THESIS_DRIVE, **act.get("drive", {})}
            friction = act.get("friction", {})
            sva = act.get("sva", {})
            b1 = sva.get("b1_nms_per_rad")
            if b1 is None:
                b1 = TABLE3_NMS_PER_RAD[sva["b1_preset"].upper()]
            g, kt, r = drive["gear_ratio"], drive["torque_constant_nm_per_a"], drive["resistance_ohm"]
            problems = []
            if friction.get("coulomb_nm", 0.0) or friction.get("static_nm", 0.0):
                problems.append("dry drive friction (svasim sticks exactly; MuJoCo's frictionloss is a soft constraint)")
            if drive["gearbox_efficiency"] != 1.0:
                problems.append("gearbox_efficiency < 1 (a power-direction switch MuJoCo has no element for)")
            if motor == "general" and drive["inductance_h"]:
                problems.append("inductance_h > 0 (use --motor dcmotor: its current is an activation state)")
            if motor == "general" and drive["current_limit_a"] is not None:
                problems.append("current_limit_a (use --motor dcmotor: saturation clamps K·i)")
            if problems:
                sys.exit(f"{where}: joints.{name}: " + "; ".join(problems))
            entry.update({
                "b1": float(b1),
                "drive": drive,
                "jd": drive["gearbox_inertia_kgm2"] + g * g * drive["rotor_inertia_kgm2"],
                "gk": g * kt,
                "beff": (g * kt) ** 2 / r,
                "torque_per_volt": g * kt / r,
                "viscous": float(friction.get("viscous_nms_per_rad", 0.0)),
                "omega1_0": float(act.get("omega1_0_rad_s", 0.0)),
                "vin": jf.get("command", {}).get("vin_v", {"type": "constant", "value": 0.0}),
            })
        elif kind != "none":
            sys.exit(f"{where}: joints.{name}: actuator type {kind!r}: only 'sva' and 'none' are built in MuJoCo")
        joints[name] = entry
    integ = raw.get("integration", {})
    return {"raw": raw, "path": where, "robot": robot, "name": raw.get("name", os.path.splitext(os.path.basename(path))[0]),
            "duration": float(raw["duration_s"]), "gravity": raw.get("gravity_m_s2", list(GRAVITY)),
            "joints": joints, "method": svasim_method_label(integ)}


# svasim's default `[integration] order` (`DEFAULT_ORDER` in src/scenario/integration.rs);
# every run's summary is checked against the label, so a change there stops the script.
SVASIM_DEFAULT_ORDER = 5


def svasim_method_label(integ):
    method = integ.get("method", "extrapolated")
    if method == "extrapolated":
        return f"extrapolated-{integ.get('order', SVASIM_DEFAULT_ORDER)}"
    if method == "adaptive":
        return f"adaptive-{integ.get('tolerance_rad', 1e-7):g}"
    return method


def rotor_name(joint):
    return f"{joint}_rotor"


def build_sva_model(scn, motor, euler_damping, rotor_scale=1.0):
    """The URDF arm plus, per SVA joint J with child link C on parent link P:

      * body `J_rotor` in P at C's frame, with a hinge `J_rotor` on J's axis: the gearbox
        output shaft (damper casing), angle θ1. Its inertia is armature Jd = Jg + g²·Jm on
        the hinge (the reflected rotor inertia: M gets Jd on that diagonal entry only, the
        rotor's own spin never couples to the arm's motion, as in svasim's ODE); the body
        itself carries only the tiny mass MuJoCo insists on;
      * the motor torque on that hinge: `general` (default) a fixed-gain actuator,
        torque = (g·KT/R)·V with ctrl = V, and the back-EMF −(g·KT)²/R·ω1 = −Beff·ω1 as the
        hinge's joint damping (with viscous drive friction bv added); `dcmotor` MuJoCo's
        own DC motor (gear g, motorconst KT KT, resistance R, inductance L), back-EMF inside;
      * a fixed tendon `J_B1` = θ1 − θ2 with damping B1: −B1·(ω1 − ω2) on the rotor,
        +B1·(ω1 − ω2) on the joint (eqs. 7 and 9);
      * the supply limit as ctrlrange (ctrl is clamped), the joint's B2 as its damping.

    `rotor_scale` multiplies the rotor bodies' mass and inertia (to measure their effect).
    Returns (model, spec, armature the URDF import gave each arm joint)."""
    with tempfile.TemporaryDirectory() as tmp:
        spec = mujoco.MjSpec.from_file(mujoco_ready_copy(scn["robot"], tmp))
    armature_before = {}
    for j in spec.joints:
        armature_before[j.name] = float(j.armature)
        j.armature = 0.0  # URDF has no rotor inertia; svasim never adds Jd to the joint
    for name, js in scn["joints"].items():
        j = spec.joint(name)
        if j is None:
            sys.exit(f"scenario joint {name!r} is no moving joint of {scn['robot']}")
        if js["damping"] is not None:
            j.damping = [js["damping"], 0.0, 0.0]
        if js["kind"] != "sva":
            continue
        child = j.parent
        rotor = child.parent.add_body(name=rotor_name(name), pos=child.pos, quat=child.quat)
        rotor.explicitinertial = True
        rotor.mass = ROTOR_BODY_MASS_KG * rotor_scale
        rotor.inertia = [ROTOR_BODY_INERTIA_KGM2 * rotor_scale] * 3
        rotor.ipos = j.pos
        drive = js["drive"]
        hinge = rotor.add_joint(name=rotor_name(name), type=mujoco.mjtJoint.mjJNT_HINGE, pos=j.pos, axis=j.axis)
        hinge.armature = js["jd"]
        hinge.damping = [(js["beff"] if motor == "general" else 0.0) + js["viscous"], 0.0, 0.0]
        tendon = spec.add_tendon(name=f"{name}_B1")
        tendon.damping = [js["b1"], 0.0, 0.0]
        tendon.wrap_joint(rotor_name(name), 1.0)
        tendon.wrap_joint(name, -1.0)
        act = spec.add_actuator(name=f"{name}_motor", target=rotor_name(name), trntype=mujoco.mjtTrn.mjTRN_JOINT)
        if motor == "general":
            act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
            act.gainprm[0] = js["torque_per_volt"]
            act.biastype = mujoco.mjtBias.mjBIAS_NONE
        else:
            kt = drive["torque_constant_nm_per_a"]
            imax = drive["current_limit_a"] or 0.0
            act.set_to_dcmotor(motorconst=[kt, kt], resistance=drive["resistance_ohm"],
                               inductance=[drive["inductance_h"], 0.0], saturation=[0.0, imax, 0.0])
            act.gear[0] = drive["gear_ratio"]
        if drive["supply_voltage_v"] is not None:
            act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
            act.ctrlrange = [-drive["supply_voltage_v"], drive["supply_voltage_v"]]
    model = spec.compile()
    model.opt.gravity[:] = scn["gravity"]
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    if euler_damping == "explicit":
        model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_EULERDAMP)
    return model, spec, armature_before


def sva_initial_state(model, scn):
    q0, qd0 = np.zeros(model.nq), np.zeros(model.nv)
    for name, js in scn["joints"].items():
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        q0[model.jnt_qposadr[jid]], qd0[model.jnt_dofadr[jid]] = js["q0"], js["qd0"]
        if js["kind"] == "sva":
            rid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, rotor_name(name))
            qd0[model.jnt_dofadr[rid]] = js["omega1_0"]
    return q0, qd0


def sva_model_checks(model, scn, commands, motor, seed=1):
    """The compiled MJCF's SVA numbers beside svasim's, and the equations at a random state:
    MuJoCo's rotor torque Jd·dω1/dt and joint torque against eqs. 7 and 9 computed here."""
    dof = lambda n: int(model.jnt_dofadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n)])  # noqa: E731
    rows = []
    for name, js in scn["joints"].items():
        row = {"joint": name, "kind": js["kind"], "b2_mujoco": float(model.dof_damping[dof(name)]),
               "armature_joint_mujoco": float(model.dof_armature[dof(name)])}
        if js["kind"] == "sva":
            r = dof(rotor_name(name))
            tid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TENDON, f"{name}_B1")
            aid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, f"{name}_motor")
            adr, num = model.tendon_adr[tid], model.tendon_num[tid]
            bid = model.jnt_bodyid[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, rotor_name(name))]
            row.update({
                "jd_svasim": js["jd"], "jd_mujoco": float(model.dof_armature[r]),
                "beff_svasim": js["beff"] + js["viscous"],
                "rotor_damping_mujoco": float(model.dof_damping[r]),
                "b1_svasim": js["b1"], "b1_mujoco": float(model.tendon_damping[tid]),
                "tendon": {model.joint(int(model.wrap_objid[adr + k])).name: float(model.wrap_prm[adr + k])
                           for k in range(num)},
                "torque_per_volt_svasim": js["torque_per_volt"],
                "actuator": motor,
                "ctrlrange": [float(v) for v in model.actuator_ctrlrange[aid]] if model.actuator_ctrllimited[aid]
                else None,
                "supply_voltage_v": js["drive"]["supply_voltage_v"],
                "rotor_body_mass_kg": float(model.body_mass[bid]),
                "rotor_body_inertia_kgm2": [float(v) for v in model.body_inertia[bid]],
            })
        rows.append(row)
    # The equations at a random state (time, angles, speeds), voltages from the commands.
    rng = np.random.default_rng(seed)
    d = mujoco.MjData(model)
    d.qpos[:] = rng.uniform(-1, 1, model.nq)
    d.qvel[:] = rng.uniform(-3, 3, model.nv)
    d.act[:] = rng.uniform(-0.1, 0.1, model.na)  # currents, A (dcmotor with inductance)
    d.time = float(rng.uniform(0, scn["duration"]))
    commands.install()
    mujoco.mj_forward(model, d)
    commands.remove()
    worst_rotor = worst_joint = scale = 0.0
    vins, skipped = {}, []
    act = 0
    for name, js in scn["joints"].items():
        j = dof(name)
        w2 = d.qvel[j]
        damper = 0.0
        if js["kind"] == "sva":
            r = dof(rotor_name(name))
            w1 = d.qvel[r]
            v = commands.profiles[act]
            vin = profile_value(v[0], v[1], d.time)
            vmax = js["drive"]["supply_voltage_v"]
            vin = vin if vmax is None else min(max(vin, -vmax), vmax)
            vins[name] = vin
            act += 1
            damper = js["b1"] * (w1 - w2)
            if js["drive"]["inductance_h"] > 0:
                # <dcmotor> with L > 0 is actearly: its torque uses the current predicted one
                # step ahead, not d.act, so there is no instantaneous equation to check.
                skipped.append(name)
            else:
                rhs = js["torque_per_volt"] * vin - (js["beff"] + js["viscous"]) * w1 - damper  # eq. 7
                got = d.qfrc_passive[r] + d.qfrc_actuator[r]
                worst_rotor = max(worst_rotor, abs(got - rhs))
                scale = max(scale, abs(rhs))
        want = damper - model.dof_damping[j] * w2  # eq. 9 plus the joint's own damping B2
        worst_joint = max(worst_joint, abs(d.qfrc_passive[j] + d.qfrc_actuator[j] - want))
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, d, full)
    rotor_dofs = [dof(rotor_name(n)) for n, js in scn["joints"].items() if js["kind"] == "sva"]
    arm_dofs = [i for i in range(model.nv) if i not in rotor_dofs]
    coupling = float(np.max(np.abs(full[np.ix_(rotor_dofs, arm_dofs)]))) if rotor_dofs else 0.0
    rotor_extra = float(max(abs(full[r, r] - model.dof_armature[r]) for r in rotor_dofs)) if rotor_dofs else 0.0
    return {
        "joints": rows,
        "motor": motor,
        "equation_state": {"time_s": float(d.time), "vin_v": vins},
        "rotor_torque_abs_diff_nm": float(worst_rotor),
        "rotor_torque_check_skipped": skipped,
        "rotor_torque_scale_nm": float(scale),
        "joint_torque_abs_diff_nm": float(worst_joint),
        "mass_matrix_rotor_arm_coupling_max": coupling,
        "mass_matrix_rotor_diag_minus_armature_max": rotor_extra,
        "callback_vs_python_max_abs_v": commands.callback_check(scn["duration"]),
        "qpos_order": [model.joint(i).name for i in range(model.njnt)],
        "gravity": [float(v) for v in model.opt.gravity],
    }


def print_sva_checks(checks, notes):
    print("## The MJCF SVA against svasim's parameters\n")
    print("| joint | Jd svasim → armature (kg·m²) | Beff + bv svasim → rotor damping (N·m·s/rad) "
          "| B1 svasim → tendon damping | tendon coefficients | g·KT/R (N·m/V) | ctrlrange (V) "
          "| B2 (joint damping) | joint armature |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in checks["joints"]:
        if r["kind"] != "sva":
            print(f"| {r['joint']} (passive) | | | | | | | {r['b2_mujoco']:g} | {r['armature_joint_mujoco']:g} |")
            continue
        tendon = ", ".join(f"{k} {v:+g}" for k, v in r["tendon"].items())
        print(f"| {r['joint']} | {r['jd_svasim']:.6g} → {r['jd_mujoco']:.6g} "
              f"| {r['beff_svasim']:.6g} → {r['rotor_damping_mujoco']:.6g} "
              f"| {r['b1_svasim']:g} → {r['b1_mujoco']:g} | {tendon} | {r['torque_per_volt_svasim']:.6g} "
              f"({r['actuator']}) | {fmt(r['ctrlrange'] and r['ctrlrange'][1], 'g')} "
              f"| {r['b2_mujoco']:g} | {r['armature_joint_mujoco']:g} |")
    print(f"\nEquations at a random state (t = {checks['equation_state']['time_s']:.4f} s): MuJoCo's "
          f"rotor torque − eq. 7: {checks['rotor_torque_abs_diff_nm']:.1e} N·m (of "
          f"{checks['rotor_torque_scale_nm']:.2g}); joint torque − eq. 9 − B2·ω2: "
          f"{checks['joint_torque_abs_diff_nm']:.1e} N·m; mass matrix rotor–arm coupling "
          f"{checks['mass_matrix_rotor_arm_coupling_max']:.1e}, rotor diagonal − armature "
          f"{checks['mass_matrix_rotor_diag_minus_armature_max']:.1e} kg·m² (the rotor bodies' "
          f"{ROTOR_BODY_MASS_KG:g} kg, {ROTOR_BODY_INERTIA_KGM2:g} kg·m²); "
          f"voltage callback − Python profile: {fmt(checks['callback_vs_python_max_abs_v'], '.1e')} V.")
    if checks["rotor_torque_check_skipped"]:
        print(f"(rotor torque not checked at {', '.join(checks['rotor_torque_check_skipped'])}: "
              "an inductive <dcmotor> is actearly)")
    for note in notes:
        print(f"- {note}")
    print()


# --- svasim's side: scenario variants, `run` for the errors, `bench --off-only` for the times

def toml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        if isinstance(v, float) and not math.isfinite(v):
            sys.exit(f"cannot write {v} to TOML")
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{toml_key(k)} = {toml_value(x)}" for k, x in v.items()) + " }"
    sys.exit(f"cannot write {type(v).__name__} to TOML")


def toml_key(k):
    return k if all(c.isalnum() or c in "_-" for c in k) else json.dumps(k)


def toml_dumps(d, prefix=()):
    """A TOML document for the plain tables tomllib reads (tables as [a.b] headers, arrays
    and any table inside one inline)."""
    lines = [f"{toml_key(k)} = {toml_value(v)}" for k, v in d.items() if not isinstance(v, dict)]
    for k, v in d.items():
        if isinstance(v, dict):
            path = (*prefix, k)
            lines.append("")
            lines.append("[" + ".".join(toml_key(p) for p in path) + "]")
            lines.append(toml_dumps(v, path))
    return "\n".join(lines)


def svasim_method_table(method):
    """`[integration]` keys for a method name of `svasim workprec` (euler, extrapolated-K, adaptive-TOL, dopri5)."""
    if method == "euler":
        return {"method": "euler", "estimate_every_n_steps": 0}  # no error estimate in the timing
    if method.startswith("extrapolated-"):
        return {"method": "extrapolated", "order": int(method.split("-", 1)[1])}
    if method.startswith("adaptive-"):
        return {"method": "adaptive", "tolerance_rad": float(method.split("-", 1)[1])}
    if method == "dopri5":
        return {"method": "dopri5"}
    sys.exit(f"unknown svasim method {method!r} (euler, extrapolated-K, adaptive-TOL, dopri5)")


def svasim_variant(scn, tmp, method, dt, log_every):
    """The scenario at step dt (and `method`, if not the scenario's own), writing only its
    CSV, one row per `log_every` steps; returns (path, run name)."""
    raw = copy.deepcopy(scn["raw"])
    tag = "" if method == scn["method"] else "_" + method.replace(".", "p")
    name = f"{scn['name']}{tag}_dt{dt:g}".replace("+", "")
    raw["name"] = name
    raw["robot"] = scn["robot"]
    integ = raw.setdefault("integration", {})
    integ["dt_s"] = dt
    # Always spelled out, so that the run is the labelled method whatever svasim's defaults.
    for key in ("method", "order", "tolerance_rad", "coupling", "estimate_every_n_steps"):
        integ.pop(key, None)
    integ.update(svasim_method_table(method))
    raw["output"] = {"log_every_n_steps": log_every, "rrd": False, "csv": True}
    path = os.path.join(tmp, name + ".toml")
    with open(path, "w") as f:
        f.write(f"# written by benches/mujoco_compare.py from {scn['path']}\n")
        f.write(toml_dumps(raw) + "\n")
    return path, name


def svasim_cmd(args, cmd, timeout=3600):
    try:
        proc = subprocess.run([args.svasim, "--quiet", *cmd], capture_output=True, text=True, timeout=timeout)
    except (OSError, subprocess.TimeoutExpired) as err:
        sys.exit(f"cannot run {args.svasim} ({err})")
    if proc.returncode != 0:
        sys.exit(f"`svasim {' '.join(cmd)}` failed:\n{proc.stderr.strip()}")
    return proc


def svasim_trajectory(args, path, name, engine, out, method):
    """`svasim run VARIANT --engine E --out DIR`: (t, theta2 by joint) from DIR/<name>.csv,
    after checking from DIR/<name>.summary.json that svasim ran `method`."""
    svasim_cmd(args, ["run", path, "--engine", engine, "--out", out])
    summary_path = os.path.join(out, name + ".summary.json")
    with open(summary_path) as f:
        stepping = json.load(f)["stepping"]
    os.remove(summary_path)
    ran = stepping["method"] + (f"-{stepping['order']}" if stepping["method"] == "extrapolated" else "")
    if stepping["method"] != "adaptive" and ran != method:
        sys.exit(f"{path}: svasim ran {ran}, not the labelled {method}")
    csv_path = os.path.join(out, name + ".csv")
    with open(csv_path, newline="") as f:
        header = next(csv.reader(f))
    data = np.loadtxt(csv_path, delimiter=",", skiprows=1, ndmin=2)
    os.remove(csv_path)
    cols = {h[:-len(".theta2_rad")]: i for i, h in enumerate(header) if h.endswith(".theta2_rad")}
    return data[:, 0], {j: data[:, i] for j, i in cols.items()}


def trajectory_error(t, theta, names, t_ref, q_ref, spacing, grid):
    """max |q − q_ref| over the joints in `names` and the run's rows on the common grid within
    the reference (a last step past the scenario's end, when dt does not divide it, is left out,
    as on MuJoCo's side)."""
    keep = (np.abs(t / grid - np.rint(t / grid)) < 1e-6) & (t <= t_ref[-1] + 1e-9)
    idx = np.rint(t[keep] / spacing).astype(int)
    if np.any(np.abs(idx * spacing - t[keep]) > 1e-9):
        sys.exit("svasim's logged times are not on the reference's grid")
    have = [k for k, n in enumerate(names) if n in theta]
    if not have:
        sys.exit(f"svasim's CSV has no theta2 column for any of {names}")
    if len(have) < len(names):
        print(f"> note: svasim logs no theta2 for {[n for n in names if n not in theta]}; "
              "its error is over the others", file=sys.stderr)
    q = np.column_stack([theta[names[k]][keep] for k in have])
    return float(np.max(np.abs(q - q_ref[idx][:, have]))), len(idx)


def svasim_bench(args, paths, engines, duration=None):
    """`svasim bench PATHS --engines E --off-only --json F`: {(run name, engine): (median s,
    steps)}, read from its typed JSON (`BenchReportJson`, docs/schema.md)."""
    with tempfile.TemporaryDirectory(prefix="svasim-bench-") as tmp:
        out = os.path.join(tmp, "bench.json")
        cmd = ["bench", *paths, "--engines", ",".join(engines), "--off-only",
               "--repeat", str(args.svasim_repeat), "--json", out]
        if duration is not None:
            cmd += ["--duration-s", repr(duration)]
        svasim_cmd(args, cmd)
        with open(out) as f:
            report = json.load(f)
    if report.get("schema_version") != 1:
        sys.exit(f"`svasim bench --json`: schema_version {report.get('schema_version')!r}, this script reads 1")
    return {(c["scenario"], c["engine"]): (c["median_s"], c["steps"])
            for c in report["cases"] if c["recording"] == "off"}


def svasim_variants(args, scn, tmp, spacing):
    """The scenario variants svasim runs: (method, dt, grid, path, run name) per method and step."""
    variants = []
    for method in [m.strip() for m in (args.svasim_methods or scn["method"]).split(",")]:
        for dt in [float(v) for v in args.svasim_dts.split(",")]:
            grid = common_grid(dt, spacing)
            path, name = svasim_variant(scn, tmp, method, dt, grid_ratio(grid, dt))
            variants.append((method, dt, grid, path, name))
    return variants


def svasim_error_rows(args, variants, tmp, names, t_ref, q_ref, spacing):
    """Per engine and variant, the error of `svasim run` against the reference on the common grid."""
    out = os.path.join(tmp, "svasim_runs")
    os.makedirs(out, exist_ok=True)
    rows = []
    for method, dt, grid, path, name in variants:
        for engine in [e.strip() for e in args.engines.split(",")]:
            print(f"> svasim run {os.path.basename(path)} --engine {engine}", file=sys.stderr)
            t, theta = svasim_trajectory(args, path, name, engine, out, method)
            err, n = trajectory_error(t, theta, names, t_ref, q_ref, spacing, grid)
            rows.append({"engine": f"svasim-{engine}", "method": method, "dt_s": dt, "max_error_rad": err,
                         "grid_s": grid, "grid_points": n, "scenario_variant": name, "wall_s_rounds": []})
    return rows


def svasim_time_round(args, variants, rows):
    """One round of `svasim bench VARIANTS --off-only`: each row's median this round, kept in
    wall_s_rounds; wall_s = the least of the rounds' medians."""
    engines = [e.strip() for e in args.engines.split(",")]
    print(f"> svasim bench ({len(variants)} variants × {len(engines)} engines, --off-only)", file=sys.stderr)
    times = svasim_bench(args, [v[3] for v in variants], engines)
    for r in rows:
        wall, steps = times[(r["scenario_variant"], r["engine"].split("-", 1)[1])]
        r["wall_s_rounds"].append(wall)
        r.update({"wall_s": min(r["wall_s_rounds"]), "steps": steps, "steps_per_s": steps / min(r["wall_s_rounds"]),
                  "timing": f"svasim bench --off-only: least over rounds of the median of {args.svasim_repeat} "
                            "(runner::run, engine set-up included)"})


def svasim_fixed_cost(args, variants):
    """The fixed cost in those medians: set-up and one step of the first variant, per engine."""
    engines = [e.strip() for e in args.engines.split(",")]
    first = variants[0]
    one = svasim_bench(args, [first[3]], engines, duration=first[1])
    return {e: one[(first[4], e)][0] for e in engines}


def merge_mujoco_round(rows, found):
    """Keep each MuJoCo point's least wall time over the rounds (the errors are the same)."""
    if not rows:
        for r in found:
            r["wall_s_rounds"] = [r["wall_s"]]
            r["wall_s_python_loop_rounds"] = [r["wall_s_python_loop"]] if "wall_s_python_loop" in r else []
        return found
    for r, f in zip(rows, found):
        assert (r["method"], r["dt_s"]) == (f["method"], f["dt_s"]) and r["max_error_rad"] == f["max_error_rad"]
        r["wall_s_rounds"].append(f["wall_s"])
        r["wall_s"] = min(r["wall_s_rounds"])
        r["steps_per_s"] = r["steps"] / r["wall_s"]
        r["timed_runs"] += f["timed_runs"]
        r["wall_s_best"] = min(r["wall_s_best"], f["wall_s_best"])
        if "wall_s_python_loop" in f:
            r["wall_s_python_loop_rounds"].append(f["wall_s_python_loop"])
            r["wall_s_python_loop"] = min(r["wall_s_python_loop_rounds"])
    return rows


def svasim_finest(args, scn, tmp, names, t_ref, q_ref, spacing):
    """svasim's finest run per engine against the reference: the model-difference check."""
    method = (args.svasim_methods or scn["method"]).split(",")[0].strip()
    dt = args.svasim_check_dt
    grid = common_grid(dt, spacing)
    path, name = svasim_variant(scn, tmp, method, dt, grid_ratio(grid, dt))
    out = os.path.join(tmp, "svasim_runs")
    os.makedirs(out, exist_ok=True)
    found = {}
    trajectories = {}
    for engine in [e.strip() for e in args.engines.split(",")]:
        print(f"> svasim run {os.path.basename(path)} --engine {engine} (the check)", file=sys.stderr)
        t, theta = svasim_trajectory(args, path, name, engine, out, method)
        found[engine], _ = trajectory_error(t, theta, names, t_ref, q_ref, spacing, grid)
        trajectories[engine] = np.column_stack([theta[n] for n in names if n in theta])
    if len(trajectories) == 2:
        a, b = trajectories.values()
        found["between_engines"] = float(np.max(np.abs(a - b)))
    return {"method": method, "dt_s": dt, "max_abs_diff_rad": found}


# --- the run

def compare_sva(ap, args, tmp):
    mujoco.set_mju_user_warning(lambda msg: None)
    scn = read_sva_scenario(args.scenario, args.motor)
    if args.urdf and os.path.realpath(args.urdf) != os.path.realpath(scn["robot"]):
        ap.error(f"--urdf {args.urdf} is not the scenario's robot {scn['robot']}")
    profiles = [(f"joints.{n}.command.vin_v", js["vin"]) for n, js in scn["joints"].items() if js["kind"] == "sva"]
    if not profiles:
        ap.error("--sva needs a scenario with at least one SVA joint")
    commands = VoltageCommands(profiles, tmp).compile()  # the reference needs it whatever --mujoco-ctrl
    model, spec, armature_before = build_sva_model(scn, args.motor, args.euler_damping)
    if args.save_mjcf:
        with open(args.save_mjcf, "w") as f:
            f.write(spec.to_xml())
    print(f"# MuJoCo {mujoco.__version__}: the SVA arm of {args.scenario} ({scn['robot']})\n")
    print(f"Machine: {cpu_name()}, {os.cpu_count()} cores; Python {platform.python_version()}, "
          f"numpy {np.__version__}; load average {os.getloadavg()[0]:.2f} at the start.\n")

    checks = model_checks(model, scn["robot"], np.array([armature_before.get(model.joint(i).name, 0.0)
                                                         for i in range(model.njnt)]))
    sva_checks = sva_model_checks(model, scn, commands, args.motor)
    notes = []
    duration = args.duration or scn["duration"]
    names = [n for n in (model.joint(i).name for i in range(model.njnt)) if not n.endswith("_rotor")]
    cols = qpos_columns(model, names, every_joint=False)
    q0, qd0 = sva_initial_state(model, scn)

    # The reference: MuJoCo RK4 at ref_dt with the voltage at every stage's time (callback).
    if args.reference:
        t_ref, ref_names, q_ref = read_reference(args.reference)
        if ref_names != names:
            sys.exit(f"{args.reference}: columns {ref_names}, expected {names}")
        reference_source = f"{args.reference}"
        ref_self = None
    else:
        commands.install()
        t_ref, q_ref = make_reference(model, cols, q0, qd0, duration, args.ref_dt, args.ref_every)
        _, q_half = make_reference(model, cols, q0, qd0, duration, 2 * args.ref_dt, args.ref_every)
        commands.remove()
        ref_self = float(np.max(np.abs(q_ref - q_half)))
        reference_source = (f"MuJoCo RK4 at {args.ref_dt:g} s on the MJCF SVA arm, voltages by the control "
                            f"callback, every {args.ref_every:g} s (against RK4 at {2 * args.ref_dt:g} s: "
                            f"{ref_self:.1e} rad)")
        if args.make_reference:
            write_reference(args.make_reference, t_ref, names, q_ref)
    spacing = float(np.median(np.diff(t_ref)))
    duration = t_ref[-1] - t_ref[0]
    print(f"Reference: {reference_source}, {duration:g} s.\n")
    # Every run covers the whole reference, so that wall times compare: steps must divide it.
    for key in ("dts", "svasim_dts"):
        given = [float(v) for v in getattr(args, key).split(",")]
        kept = [dt for dt in given if abs(duration / dt - round(duration / dt)) < 1e-6 * duration / dt]
        if len(kept) < len(given):
            notes.append(f"--{key.replace('_', '-')}: left out {[dt for dt in given if dt not in kept]} s, "
                         f"which do not divide the {duration:g} s run")
        setattr(args, key, ",".join(repr(dt) for dt in kept))

    # The rotor bodies' mass: the same reference at 10·ref_dt with them 1000× heavier.
    commands.install()
    heavy, _, _ = build_sva_model(scn, args.motor, args.euler_damping, rotor_scale=1000.0)
    check_dt = 10 * args.ref_dt
    _, q_light = make_reference(model, cols, q0, qd0, duration, check_dt, spacing)
    _, q_heavy = make_reference(heavy, cols, q0, qd0, duration, check_dt, spacing)
    commands.remove()
    rotor_effect = float(np.max(np.abs(q_heavy - q_light))) / 1000.0
    notes.append(f"rotor bodies' mass and inertia ({ROTOR_BODY_MASS_KG:g} kg, {ROTOR_BODY_INERTIA_KGM2:g} kg·m²): "
                 f"×1000 moves the trajectory by {rotor_effect * 1000:.1e} rad, so they account for "
                 f"≈ {rotor_effect:.1e} rad (RK4 at {check_dt:g} s, both)")
    for name, js in scn["joints"].items():
        if js.get("drive", {}).get("inductance_h"):
            notes.append(f"WARNING: {name}: L = {js['drive']['inductance_h']:g} H. MuJoCo 4.0.1 refuses a <dcmotor> "
                         "with actearly=false: the torque uses the current predicted one step ahead, so "
                         "MuJoCo's model depends on dt and converges at first order (the reference's "
                         "self-check above shows it); svasim integrates L·di/dt as a state")
        vmax = js.get("drive", {}).get("supply_voltage_v")
        if vmax is not None:
            notes.append(f"{name}: supply limit ±{vmax:g} V as ctrlrange (MuJoCo clamps ctrl; svasim clamps Vin)")
    checks["notes"] = [f"the URDF's moving joints {names} are the reference's columns; the rotor hinges "
                       "are MuJoCo's alone (svasim's θ1 is not compared)"]
    print_checks(checks)
    if sva_checks:
        print_sva_checks(sva_checks, notes)

    # svasim's errors (one run each), then the timing in rounds: MuJoCo's rows (voltages by
    # the callback and/or held over each step), then one `svasim bench`, --rounds times, each
    # point keeping its least median, so that both sides see the machine's load alike.
    setup, finest, sv_rows, variants = {}, None, [], []
    if args.svasim:
        variants = svasim_variants(args, scn, tmp, spacing)
        sv_rows = svasim_error_rows(args, variants, tmp, names, t_ref, q_ref, spacing)
    roller = mujoco.rollout.Rollout(nthread=0)
    mj_rows = []
    loads = []
    for k in range(args.rounds):
        print(f"> round {k + 1} of {args.rounds}: MuJoCo", file=sys.stderr)
        loads.append(os.getloadavg()[0])
        found = []
        if args.mujoco_ctrl in ("callback", "both"):
            commands.install()
            found += mujoco_rows(model, args, q0, qd0, q_ref, spacing, duration, cols, roller)
            commands.remove()
        if args.mujoco_ctrl in ("per-step", "both"):
            found += mujoco_rows(model, args, q0, qd0, q_ref, spacing, duration, cols, roller,
                                 control=commands.per_step, label=" (ctrl per step)")
        mj_rows = merge_mujoco_round(mj_rows, found)
        if args.svasim:
            svasim_time_round(args, variants, sv_rows)
    loads.append(os.getloadavg()[0])
    rows = mj_rows + sv_rows
    if args.svasim:
        setup = svasim_fixed_cost(args, variants)
        finest = svasim_finest(args, scn, tmp, names, t_ref, q_ref, spacing)

    targets = []
    for engine, method in dict.fromkeys((r["engine"], r["method"]) for r in rows):
        group = [r for r in rows if r["engine"] == engine and r["method"] == method]
        entry = {"engine": engine, "method": method,
                 "at": {f"{t:g}": at_target(group, t) for t in args.targets}}
        targets.append(entry)

    print(f"## Work-precision: {duration:g} s, reference every {spacing:g} s; wall = the least over "
          f"{args.rounds} rounds of: MuJoCo's {args.stat} of ≥ {args.repeat} runs (≥ {args.min_time:g} s "
          f"of runs), svasim's median of {args.svasim_repeat} `svasim bench --off-only` runs; load average "
          f"at the rounds' starts and end {', '.join(f'{v:.1f}' for v in loads)}\n")
    print_rows(rows)
    headline = print_sva_summary(rows, targets, args.targets, duration)
    fixed_step = print_fixed_step(rows, args.targets[0])
    if finest:
        d = finest["max_abs_diff_rad"]
        worst = max(v for e, v in d.items() if e != "between_engines")
        print(f"svasim's finest run ({finest['method']} at {finest['dt_s']:g} s) against the reference: "
              + ", ".join(f"{e} {v:.1e} rad" for e, v in d.items() if e != "between_engines")
              + (f"; the two engines differ by {d['between_engines']:.1e} rad" if "between_engines" in d else "")
              + ".")
        finest["void"] = worst > 0.01 * min(args.targets)
        if finest["void"]:
            print(f"WARNING: that is above 1 % of {min(args.targets):g} rad: the models differ at the level "
                  "compared, and the comparison is void")
    if setup:
        print("svasim's fixed cost in each median (set-up and one step, `bench --duration-s` one dt): "
              + ", ".join(f"{e} {v * 1e3:.2f} ms" for e, v in setup.items()) + ".")
    print("MuJoCo's wall is mujoco.rollout (C++ loop, the voltage callback in it; compilation not timed).")

    if args.json:
        report = {
            "mode": "sva",
            "scenario": os.path.abspath(args.scenario),
            "urdf": scn["robot"],
            "motor": args.motor,
            "mujoco_ctrl": args.mujoco_ctrl,
            "reference": reference_source,
            "reference_self_check_rad": ref_self,
            "rotor_body_effect_rad": rotor_effect,
            "svasim_finest": finest,
            "svasim_fixed_cost_s": setup,
            "duration_s": duration,
            "reference_spacing_s": spacing,
            "mujoco_version": mujoco.__version__,
            "timing": f"least over {args.rounds} rounds of: MuJoCo mujoco.rollout, {args.stat} of >= "
                      f"{args.repeat} runs and >= {args.min_time} s; svasim bench --off-only median of "
                      f"{args.svasim_repeat}",
            "loadavg_rounds": loads,
            "euler_damping": args.euler_damping,
            "machine": {"cpu": cpu_name(), "cores": os.cpu_count(), "python": platform.python_version(),
                        "loadavg_end": os.getloadavg()},
            "checks": checks,
            "sva_checks": sva_checks,
            "notes": notes,
            "rows": rows,
            "targets": targets,
            "headline": headline,
            "fixed_step": fixed_step,
        }
        with open(args.json, "w") as f:
            json.dump(report, f, indent=2, default=float)
        print(f"\nJSON: {args.json}")


def print_sva_summary(rows, targets, levels, duration):
    """The one table: error at each step, µs per step, and per error level the wall time,
    the step and the steps per second there, and the wall time over MuJoCo RK4's."""
    dts = sorted({r["dt_s"] for r in rows}, reverse=True)
    first = f"{levels[0]:g}"
    base = {lv: next((t["at"][f"{lv:g}"]["wall_s"] for t in targets
                      if t["engine"] == "mujoco" and t["method"] == "rk4"), None) for lv in levels}
    head = ["engine", "method", *(f"err @ {dt * 1e3:g} ms" for dt in dts), "µs/step (median over dt)"]
    for lv in levels:
        head += [f"wall to {lv:g} rad (s)", f"dt at {lv:g}", f"steps/s at {lv:g}", f"÷ MuJoCo RK4 at {lv:g}"]
    print("### Steps per second at equal accuracy (log-log between the runs bracketing each error level; "
          "'≤' a bound when every run is below it; '≈ … extrap.' the costliest two runs' slope carried "
          "on, not a measurement and in no ratio)\n")
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    headline = {}
    for t in targets:
        group = [r for r in rows if r["engine"] == t["engine"] and r["method"] == t["method"]]
        errs = {r["dt_s"]: ("div." if r.get("diverged") else f"{r['max_error_rad']:.1e}") for r in group}
        us = float(np.median([r["wall_s"] / r["steps"] * 1e6 for r in group]))
        cells = [t["engine"], t["method"], *(errs.get(dt, "") for dt in dts), f"{us:.3g}"]
        for lv in levels:
            a = t["at"][f"{lv:g}"]
            if a["wall_s"] is None:
                shown = f"≤ {a['upper_bound_s']:.3g}" if a["upper_bound_s"] else a["status"]
                if a.get("extrapolated_wall_s"):
                    shown += f" (≈ {a['extrapolated_wall_s']:.2g} extrap.)"
                    cells += [shown, f"(≈ {a['extrapolated_dt_s']:.1g})", "", ""]
                else:
                    cells += [shown, "", "", ""]
            else:
                ratio = a["wall_s"] / base[lv] if base[lv] else None
                cells += [f"{a['wall_s']:.3g}", f"{a['dt_s']:.2g}", f"{a['steps_per_s']:.3g}", fmt(ratio, ".3g")]
            if lv == levels[0]:
                headline[f"{t['engine']} {t['method']}"] = {**a, "ratio_to_mujoco_rk4":
                                                            a["wall_s"] / base[lv] if a["wall_s"] and base[lv] else None}
        print("| " + " | ".join(cells) + " |")
    print()
    arts = [k for k in headline if k.startswith("svasim-articulated")]
    hb = headline.get("mujoco rk4", {})
    for k in arts:
        h = headline[k]
        if h["ratio_to_mujoco_rk4"]:
            print(f"**{k} / MuJoCo RK4 at {first} rad: {h['ratio_to_mujoco_rk4']:.3g}× the wall time** "
                  f"({h['wall_s']:.3g} s against {base[levels[0]]:.3g} s for {duration:g} s simulated; "
                  f"{h['steps_per_s']:.3g} against {hb['steps_per_s']:.3g} steps/s there, at dt "
                  f"{h['dt_s']:.2g} against {hb['dt_s']:.2g} s).")
    print()
    return headline


def print_fixed_step(rows, tolerance):
    """At every step MuJoCo RK4 and a svasim variant both ran: each svasim variant's steps
    per second over MuJoCo RK4's at that step, with both errors. A variant whose error is
    above `tolerance` did not do the task at that step: its ratio is shown but marked, and
    it is no headline. Returns the table's rows (the JSON's `fixed_step`)."""
    rk4 = {r["dt_s"]: r for r in rows if r["engine"] == "mujoco" and r["method"] == "rk4"}
    out = []
    for r in rows:
        base = rk4.get(r["dt_s"])
        if not r["engine"].startswith("svasim") or base is None:
            continue
        sv, mj = r.get("steps_per_s"), base.get("steps_per_s")
        ok = not r.get("diverged") and r["max_error_rad"] <= tolerance
        out.append({"engine": r["engine"], "method": r["method"], "dt_s": r["dt_s"],
                    "max_error_rad": r["max_error_rad"], "within_tolerance": ok,
                    "steps_per_s": sv, "mujoco_rk4_max_error_rad": base["max_error_rad"],
                    "mujoco_rk4_steps_per_s": mj,
                    "ratio_to_mujoco_rk4": sv / mj if sv and mj else None})
    if not out:
        return out
    print(f"### At each step both ran: steps per second ÷ MuJoCo RK4's at the same step "
          f"(a run above {tolerance:g} rad did not do the task and is marked)\n")
    print("| engine | method | dt (s) | max error (rad) | steps/s | MuJoCo RK4 error (rad) | "
          "MuJoCo RK4 steps/s | ÷ MuJoCo RK4 steps/s |")
    print("|---|---|---|---|---|---|---|---|")
    for o in out:
        ratio = fmt(o["ratio_to_mujoco_rk4"], ".3g") + ("" if o["within_tolerance"] else
                                                         f" (above {tolerance:g} rad)")
        print(f"| {o['engine']} | {o['method']} | {o['dt_s']:g} | {o['max_error_rad']:.1e} | "
              f"{fmt(o['steps_per_s'], '.3g')} | {o['mujoco_rk4_max_error_rad']:.1e} | "
              f"{fmt(o['mujoco_rk4_steps_per_s'], '.3g')} | {ratio} |")
    print()
    for o in out:
        if o["within_tolerance"] and o["ratio_to_mujoco_rk4"] and abs(o["dt_s"] - 1e-3) < 1e-12:
            print(f"**{o['engine']} {o['method']} at dt = 1 ms: {o['ratio_to_mujoco_rk4']:.3g}× MuJoCo "
                  f"RK4's steps per second** ({o['steps_per_s']:.3g} against "
                  f"{o['mujoco_rk4_steps_per_s']:.3g}, with errors {o['max_error_rad']:.1e} and "
                  f"{o['mujoco_rk4_max_error_rad']:.1e} rad from the reference).")
    print()
    return out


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


FREE_DEFAULTS = {"dts": "0.004,0.002,0.001,0.0005,0.00025", "integrators": "euler,rk4", "stat": "best"}
SVA_DEFAULTS = {"dts": "0.016,0.008,0.004,0.002,0.001,0.0005,0.00025,0.000125,6.25e-05,3.125e-05",
                "integrators": "euler,implicitfast,rk4", "stat": "median",
                "svasim_dts": "0.016,0.008,0.004,0.002,0.001,0.0005,0.00025"}


def parse_args():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--urdf", help="robot URDF (the one the svasim scenario uses; with --sva, the "
                                   "scenario's robot by default)")
    ap.add_argument("--reference", help="reference CSV: t_s,<joint>... (rad), row 0 = initial state "
                                         "(default: the --make-reference CSV if given, else svasim's export; "
                                         "with --sva, MuJoCo RK4 at --ref-dt on the SVA arm)")
    ap.add_argument("--dts", help=f"MuJoCo's time steps (s) (default {FREE_DEFAULTS['dts']}; "
                                  f"with --sva {SVA_DEFAULTS['dts']})")
    ap.add_argument("--integrators", help="MuJoCo integrators by mjINT_ name (euler, rk4, implicit, "
                                          f"implicitfast, ...) (default {FREE_DEFAULTS['integrators']}; "
                                          f"with --sva {SVA_DEFAULTS['integrators']})")
    ap.add_argument("--euler-damping", choices=("implicit", "explicit"), default="implicit",
                    help="implicit is MuJoCo's default; explicit sets mjDSBL_EULERDAMP")
    ap.add_argument("--repeat", type=int, default=3, help="timed runs per point (at least)")
    ap.add_argument("--min-time", type=float, default=0.5,
                    help="keep timing a point until its runs add up to this many s")
    ap.add_argument("--stat", choices=("best", "median"),
                    help="MuJoCo's wall_s is the best or the median of the timed runs "
                         "(default best; with --sva median, as svasim bench reports)")
    ap.add_argument("--no-python-loop", action="store_true", help="skip the Python mj_step loop timing")
    ap.add_argument("--json", help="write the rows and the times to the error levels here")
    ap.add_argument("--svasim", help="svasim binary, to add its rows side by side (`workprec`; with --sva, "
                                     "`run` and `bench --off-only`)")
    ap.add_argument("--scenario", help="svasim scenario TOML (its damping, gravity, q0 apply to MuJoCo too)")
    sv = ap.add_argument_group("SVA mode: the scenario's SVA-driven arm in MuJoCo (see the docstring)")
    sv.add_argument("--sva", action="store_true",
                    help="build the scenario's SVAs in MuJoCo (rotor hinge, armature Jd, motor torque, "
                         "tendon damper B1) and compare svasim's engines on it")
    sv.add_argument("--motor", choices=("general", "dcmotor"), default="general",
                    help="the motor torque: a fixed-gain actuator (g·KT/R)·V with the back-EMF as rotor "
                         "damping (default), or MuJoCo's <dcmotor> (gear g, KT, R, L)")
    sv.add_argument("--mujoco-ctrl", choices=("callback", "per-step", "both"), default="callback",
                    help="the voltage in MuJoCo: V(d->time) by a C mjcb_control at every mj_forward, RK4 "
                         "stages included (default), or V(step start) held over each step, or both")
    sv.add_argument("--engines", default="articulated,rapier", help="svasim engines")
    sv.add_argument("--svasim-dts", default=SVA_DEFAULTS["svasim_dts"], help="svasim's time steps (s)")
    sv.add_argument("--svasim-methods", help="svasim methods (euler, extrapolated-K, adaptive-TOL, dopri5; "
                                             "default: the scenario's own)")
    sv.add_argument("--svasim-repeat", type=int, default=5, help="svasim bench --repeat")
    sv.add_argument("--rounds", type=int, default=3,
                    help="time both sides this many times, alternately, keeping each point's least "
                         "median (a loaded machine disturbs some rounds, rarely all)")
    sv.add_argument("--svasim-check-dt", type=float, default=1e-4,
                    help="step of svasim's finest run, checked against the reference")
    sv.add_argument("--targets", default=",".join(f"{t:g}" for t in SVA_TARGETS_RAD),
                    help="error levels (rad) of the summary; the first is the headline")
    sv.add_argument("--save-mjcf", metavar="XML", help="write the MJCF of the SVA arm here")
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
    for key, value in (SVA_DEFAULTS if args.sva else FREE_DEFAULTS).items():
        if getattr(args, key) is None:
            setattr(args, key, value)
    args.targets = [float(v) for v in args.targets.split(",")]
    if args.sva:
        if not args.scenario:
            ap.error("--sva needs --scenario")
        return ap, args
    if not args.urdf:
        ap.error("--urdf is required (without --sva)")
    if args.svasim and not args.scenario:
        ap.error("--svasim needs --scenario")
    if not (args.reference or args.make_reference or args.svasim):
        ap.error("give --reference, --make-reference (with --q0 and --duration) or --svasim")
    return ap, args


def main():
    ap, args = parse_args()
    tmp = tempfile.mkdtemp(prefix="mujoco_compare.")
    try:
        (compare_sva if args.sva else compare)(ap, args, tmp)
    finally:
        mujoco.set_mjcb_control(None)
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
    rows = mujoco_rows(model, args, q0, qd0, q_ref, spacing, duration, cols, roller)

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
