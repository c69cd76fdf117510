"""Peer benchmark: wingdyn against Exudyn 1.13.6 on two structural cases.

Run on demand, never in CI. Needs the release binary (`cargo build --release`) and a
venv with Exudyn:

    python3 -m venv /work/venv-exu
    /work/venv-exu/bin/pip install exudyn==1.13.6 numpy h5py scipy
    /work/venv-exu/bin/python benches/exudyn_peer.py [--cases paper-wing,chain6]
        [--repeat N] [--exudyn-module both|default|fast] [--keep DIR]

(scipy is what Exudyn's ComputeODE2Eigenvalues uses.) The whole benchmark takes about
a minute on one core; the runs are one after another, never in parallel. Timings on
a shared machine vary: the load average is printed at the start and the end.

The cases, 10 s of free vibration each, released from the static deflection under a
tip load (gravity as in the case):

- `paper-wing`: cases/paper-wing.toml, six boxes, the first welded to the fuselage,
  five universal joints with bending and torsion springs (10 degrees of freedom).
- `chain6`: cases/cantilever.toml with `wing.bodies = 6`: a uniform chain of six
  bodies on universal joints clamped to the ground, no gravity (12 degrees of freedom).

What it does, in order:

1. Reads the case and rebuilds wingdyn's model data in Python, exactly as the
   generator src/model/wing.rs does (body lengths, masses, inertias, centres of mass,
   joint points and axes, spring stiffnesses). Checks the springs against the
   `/structure/joint_loads` / `/structure/joint_angles` of the reference run and the
   joint points against its `/structure/q`.
2. Runs the wingdyn reference: joint coordinates, Dopri5, rtol 1e-11, atol 1e-13,
   output every 0.01 s. Its t = 0 joint angles (the static deflection under gravity
   and the tip load, computed by wingdyn) are the initial state of every Exudyn run.
3. Verifies that the Exudyn models are wingdyn's model: natural frequencies of both
   Exudyn formulations (ComputeODE2Eigenvalues) against `wingdyn modes` (straight and
   without gravity; and for the tree about the static equilibrium under gravity, as
   `wingdyn modes` does - Exudyn's constrained eigenvalue solver leaves out the
   geometric stiffness of the constraint forces, so that line of the redundant model
   is printed for information only), Exudyn's own static deflection under gravity and
   the tip load against wingdyn's, and the convergence of both Exudyn formulations to
   the wingdyn reference over the first second (dt 1e-3 and 1e-4: second order, so
   what is left at 1 ms is integration error).
4. Times the runs, each as a whole process under /usr/bin/time: Exudyn with its
   generalized-alpha solver (defaults: spectral radius 0.9, index 3, modified Newton)
   at a fixed 1 ms step in two formulations (redundant coordinates; kinematic tree),
   each with Exudyn's default compiled module and with exudynCPPfast; wingdyn with
   joint coordinates + generalized-alpha 1 ms (its default rho_inf 0.5, and 0.9 as
   Exudyn's), index-3 natural coordinates + generalized-alpha 1 ms (0.5 and 0.9) and
   ALI3-P 1 ms, joint coordinates + Dopri5 rtol 1e-6, 1e-3 and 1e-2 and RK4 at 5 ms
   and 2.5 ms (all but the first for the comparison at matched accuracy), all with
   --quiet. Exudyn's solver time is also taken in the
   process (time.process_time and perf_counter around SolveDynamic only); its whole
   process includes starting Python, importing Exudyn and numpy and building the
   model. wingdyn's in-process wall time is its /diagnostics attribute
   `wall_time_written`: from the start of the integration to its last record written
   to the file.
   Each run's tip error is the largest distance, over the output times 0, 0.01, ...,
   10 s, between its tip point and the reference's. A wingdyn run that fails is a
   row with its error message.
5. Prints a markdown table; the ratios are to Exudyn's redundant generalized-alpha
   run with its default module.

The Exudyn models (see `build_redundant` and `build_tree` for the details):

- Universal joint with bending and torsion springs, as in wingdyn (docs/structure.md):
  two rotational degrees of freedom per joint, the child's rotation relative to the
  parent is Rx(bending) Ry(torsion): bending about the parent's chord axis, then
  torsion about the child's span axis; the joint coordinates are these two Cardan
  angles, with a linear spring on each.
- Redundant coordinates: one ObjectRigidBody per flexible body (Euler parameters,
  Exudyn's default node), reference point at the centre of mass. Each joint is an
  ObjectJointGeneric with constrainedAxes [1,1,1, 0,0,1]: the three positions and
  Exudyn's universal-joint row x_parent . y_child = 0 (parent chord normal to child
  span), the same constraint as wingdyn's. The springs are one
  ObjectConnectorRigidBodySpringDamper per joint (Tait-Bryan formulation, not the
  intrinsic one) acting from the child (marker 0) to the parent, both markers turned
  so that the joint frame's x axis is the body's span and y its chord: then Exudyn's
  angles of the relative rotation are exactly (-torsion, -bending, 0) and the
  rotational stiffness diag(k_torsion, k_bending, 0) gives the joint springs. The
  torque it applies is exact for the torsion spring and, for the bending spring, off
  by a factor cos(torsion) (it acts about the child's chord instead of the parent's):
  exact to first order about any state without torsion, so the frequencies about any
  deflected, untwisted state and the whole runs here (the loads and gravity are in
  the span-normal plane, the torsion stays zero) are those of wingdyn's springs.
  (A TorsionalSpringDamper per axis cannot do as well: it measures the last
  Tait-Bryan angle of the relative rotation but applies its torque about marker 0's
  z axis, so on a universal joint either the torsion angle or its torque axis is off
  by cos(bending), which changes the torsion frequencies about a bent state.)
- Kinematic tree: ObjectKinematicTree with two links per joint, a massless link on a
  RevoluteX joint (bending) and the body on a RevoluteY joint (torsion) at the same
  point; the springs are the tree's joint P control (jointPControlVector = k, offset
  0), which is exactly k theta on each joint coordinate.
- The welded root body of the paper wing does not move: it is the ground. Gravity:
  CreateRigidBody's gravity load; the tree's own gravity vector.
- The tip point (what wingdyn writes to /structure/tip: the outboard point of the
  last body on the elastic axis) is measured by a SensorBody / SensorKinematicTree at
  that material point, stored in memory every 0.01 s; no solution file is written.
"""

import argparse
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
import tomllib

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
WINGDYN = os.path.join(ROOT, "target", "release", "wingdyn")
TIME = "/usr/bin/time"

T_END = 10.0  # s of free vibration
OUTPUT_DT = 0.01  # s between output times (and Exudyn sensor samples)
GA_DT = 1e-3  # s, the fixed step of every generalized-alpha run (Exudyn's default 1 ms)

# The benchmark cases: a bundled case file and the fields changed in it.
CASES = {
    "paper-wing": ("cases/paper-wing.toml", {}),
    "chain6": ("cases/cantilever.toml", {"wing.bodies": 6}),
}

# The wingdyn runs besides the reference: (formulation, method, step/tol, [solver] fields).
WINGDYN_RUNS = [
    (
        "joint coordinates",
        "generalized-alpha (rho_inf 0.5)",
        "dt 1e-3",
        {"formulation": {"kind": "joint-coordinates"},
         "backend": {"kind": "generalized-alpha", "dt": GA_DT}},
    ),
    (
        "joint coordinates",
        "generalized-alpha (rho_inf 0.9, as Exudyn's default)",
        "dt 1e-3",
        {"formulation": {"kind": "joint-coordinates"},
         "backend": {"kind": "generalized-alpha", "dt": GA_DT, "rho_inf": 0.9}},
    ),
    (
        "natural coordinates, index-3",
        "generalized-alpha (rho_inf 0.5)",
        "dt 1e-3",
        {"formulation": {"kind": "index-3"},
         "backend": {"kind": "generalized-alpha", "dt": GA_DT}},
    ),
    (
        "natural coordinates, index-3",
        "generalized-alpha (rho_inf 0.9, as Exudyn's default)",
        "dt 1e-3",
        {"formulation": {"kind": "index-3"},
         "backend": {"kind": "generalized-alpha", "dt": GA_DT, "rho_inf": 0.9}},
    ),
    (
        "natural coordinates, index-3",
        "ALI3-P (every constraint level held)",
        "dt 1e-3",
        {"formulation": {"kind": "index-3"},
         "backend": {"kind": "ali3p", "dt": GA_DT}},
    ),
    (
        "joint coordinates",
        "Dopri5",
        "rtol 1e-6",
        {"formulation": {"kind": "joint-coordinates"},
         "backend": {"kind": "dopri5", "rtol": 1e-6, "atol": 1e-8}},
    ),
    # Loose tolerances, for the comparison at matched accuracy: the loosest run whose
    # tip error is within Exudyn's at its default 1 ms step.
    (
        "joint coordinates",
        "Dopri5",
        "rtol 1e-3",
        {"formulation": {"kind": "joint-coordinates"},
         "backend": {"kind": "dopri5", "rtol": 1e-3, "atol": 1e-5}},
    ),
    (
        "joint coordinates",
        "Dopri5",
        "rtol 1e-2",
        {"formulation": {"kind": "joint-coordinates"},
         "backend": {"kind": "dopri5", "rtol": 1e-2, "atol": 1e-4}},
    ),
    # A fixed-step explicit method near its stability limit on the highest mode
    # (RK4's 2.83 on the imaginary axis; 5 ms is two steps per output): the fewest
    # evaluations that keep the tip within Exudyn's error.
    (
        "joint coordinates",
        "RK4",
        "dt 5e-3",
        {"formulation": {"kind": "joint-coordinates"},
         "backend": {"kind": "rk4", "dt": 5e-3}},
    ),
    (
        "joint coordinates",
        "RK4",
        "dt 2.5e-3",
        {"formulation": {"kind": "joint-coordinates"},
         "backend": {"kind": "rk4", "dt": 2.5e-3}},
    ),
]
REFERENCE_SOLVER = {
    "formulation": {"kind": "joint-coordinates"},
    "backend": {"kind": "dopri5", "rtol": 1e-11, "atol": 1e-13},
}


# ---------------------------------------------------------------------------------
# Case files: read, change, write back (a small TOML writer for wingdyn's [wing] cases)
# ---------------------------------------------------------------------------------


def toml_value(v):
    """One TOML value: numbers, booleans, strings and (nested) arrays of them."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ValueError(f"cannot write {v} to TOML")
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)  # JSON's escapes are valid in a TOML basic string
    if isinstance(v, list):
        if any(isinstance(x, dict) for x in v):
            raise ValueError("arrays of tables are not needed for [wing] cases")
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    raise TypeError(f"no TOML form for {type(v)}")


def toml_dump(d, prefix=""):
    """A case dictionary as TOML text: a table's own keys first, then its sub-tables."""
    lines = []
    for k, v in d.items():
        if not isinstance(v, dict):
            lines.append(f"{k} = {toml_value(v)}")
    for k, v in d.items():
        if isinstance(v, dict):
            name = f"{prefix}{k}"
            lines.append("")
            lines.append(f"[{name}]")
            lines.append(toml_dump(v, name + "."))
    return "\n".join(lines)


def load_case(name):
    """The benchmark case as a dictionary: the bundled file with its changes applied."""
    path, changes = CASES[name]
    with open(os.path.join(ROOT, path), "rb") as f:
        case = tomllib.load(f)
    for dotted, value in changes.items():
        table = case
        *parents, last = dotted.split(".")
        for p in parents:
            table = table[p]
        table[last] = value
    case["name"] = name
    if "wing" not in case:
        raise ValueError(f"{path}: this benchmark handles [wing] cases only")
    return case


def with_solver(case, solver, t_end=T_END, gravity=None):
    """A copy of the case with the given [solver] formulation and backend."""
    c = json.loads(json.dumps(case))  # deep copy
    c["solver"] = dict(solver, t_end=t_end, output_dt=OUTPUT_DT)
    if gravity is not None:
        c["gravity"] = list(gravity)
    return c


def write_case(case, path):
    with open(path, "w") as f:
        f.write(toml_dump(case) + "\n")
    return path


# ---------------------------------------------------------------------------------
# wingdyn's model data, rebuilt from the case as src/model/wing.rs builds it
# ---------------------------------------------------------------------------------


def spring_over(a, b, s):
    """k = 1 / integral_a^b dy / S(y), 16-interval composite Simpson (as wing.rs)."""
    n = 16
    h = (b - a) / n
    total = 1.0 / s(a) + 1.0 / s(b)
    for i in range(1, n):
        total += (4.0 if i % 2 == 1 else 2.0) / s(a + i * h)
    return 1.0 / (total * h / 3.0)


def section_stiffness(w):
    """(EI(y), GJ(y)) functions of the span station for [wing.stiffness]."""
    st = w["stiffness"]
    if st["kind"] == "uniform":
        return (lambda y: st["ei"]), (lambda y: st["gj"])
    if st["kind"] != "box":
        raise ValueError(f"wing.stiffness.kind = {st['kind']!r} not handled")
    span = w["semi_span"]

    def eta(y):
        return min(max(y / span, 0.0), 1.0)

    def at(y):
        chord = st["root_chord"] * (1.0 - (1.0 - st["taper"]) * eta(y))
        b = st["box_width_fraction"] * chord
        t = st["thickness_root"] + (st["thickness_tip"] - st["thickness_root"]) * eta(y)
        ts = st["skin"]
        i = 2.0 * b * ts * (0.5 * t) ** 2 + 2.0 * ts * t**3 / 12.0  # flanges + webs
        j = 4.0 * (b * t) ** 2 * ts / (2.0 * (b + t))  # Bredt-Batho, one cell
        return st["young"] * i, st["shear"] * j

    return (lambda y: at(y)[0]), (lambda y: at(y)[1])


def chain_model(case):
    """Bodies and joints of a [wing] chain, in wingdyn's global axes (x chord aft,
    y span, z up; elastic axis on y at height z0).

    Bodies are numbered from the root; `first` is the first one that moves (1 when
    the root body is welded to the fuselage, 0 on a ground clamp). Joint c joins body
    c to its parent (c - 1, or the fixed root) at the span station y[c]."""
    w = case["wing"]
    nb = int(w["bodies"])
    h = w["semi_span"] / nb
    lengths = [h] * nb
    y = [i * h for i in range(nb + 1)]
    mass = w["mass"]
    if mass["kind"] == "table":
        masses = [float(m) for m in mass["mass"]]
        inertias = [[float(v) for v in i] for i in mass["inertia"]]
        cg_offset = float(mass.get("cg_offset", 0.0))
    elif mass["kind"] == "uniform":
        own = mass["per_length"] * h**3 / 12.0  # the segment's own bending inertia
        ip = mass["polar_per_length"] * h
        masses = [mass["per_length"] * h] * nb
        inertias = [[own, ip, own + ip]] * nb
        cg_offset = 0.0
    else:
        raise ValueError(f"wing.mass.kind = {mass['kind']!r} not handled")
    first = 0 if w.get("root", "welded") == "ground" else 1
    ei, gj = section_stiffness(w)
    joints = []
    for c in range(first, nb):
        h_in = 0.0 if c == first else 0.5 * lengths[c - 1]
        h_out = 0.5 * lengths[c]
        joints.append({
            "child": c,
            "parent": c - 1 if c > first else None,  # None: the fixed root
            "y": y[c],
            "k_bending": spring_over(y[c] - h_in, y[c] + h_out, ei),
            "k_torsion": spring_over(y[c] - h_in, y[c] + h_out, gj),
        })
    if float(w.get("stiffness_damping", 0.0)) != 0.0:
        raise ValueError("joint damping is not modelled here (stiffness_damping = 0 only)")
    if case.get("motion", {"kind": "fixed"}).get("kind", "fixed") != "fixed":
        raise ValueError("a moving root is not modelled here")
    init = case.get("initial", {"kind": "rest"})
    return {
        "name": case["name"],
        "lengths": lengths,
        "y": y,
        "z0": float(w.get("height", 0.0)),
        "masses": masses,
        "inertias": inertias,
        "cg_offset": cg_offset,
        "first": first,
        "joints": joints,
        "gravity": [float(g) for g in case.get("gravity", [0.0, 0.0, -9.81])],
        "tip_force": [float(f) for f in init.get("force", [0.0, 0.0, 0.0])],
    }


def rot_x(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def body_poses(model, angles):
    """Pose of every moving body for the joint angles [bending, torsion] per joint:
    (rotation R: columns chord, span, normal; inboard joint point P; centre of mass).
    The child's rotation is the parent's times Rx(bending) Ry(torsion)."""
    R = np.eye(3)
    poses = []
    for j, joint in enumerate(model["joints"]):
        c = joint["child"]
        if j == 0:
            P = np.array([0.0, joint["y"], model["z0"]])
        else:
            P = poses[-1]["P"] + poses[-1]["R"] @ np.array([0.0, model["lengths"][c - 1], 0.0])
        R = R @ rot_x(angles[2 * j]) @ rot_y(angles[2 * j + 1])
        com = P + R @ np.array([model["cg_offset"], 0.5 * model["lengths"][c], 0.0])
        poses.append({"R": R, "P": P, "com": com})
    return poses


def tip_of(model, poses):
    return poses[-1]["P"] + poses[-1]["R"] @ np.array([0.0, model["lengths"][-1], 0.0])


# ---------------------------------------------------------------------------------
# Running things as whole processes
# ---------------------------------------------------------------------------------


def timed(cmd, log):
    """Run cmd as a whole process under /usr/bin/time: (wall s, user + system CPU s)."""
    tfile = log + ".time"
    full = [TIME, "-f", "%e %U %S", "-o", tfile] + cmd
    with open(log, "w") as out:
        r = subprocess.run(full, stdout=out, stderr=subprocess.STDOUT)
    if r.returncode != 0:
        with open(log) as f:
            raise RuntimeError(f"{' '.join(cmd)} failed ({r.returncode}):\n{f.read()[-3000:]}")
    with open(tfile) as f:
        wall, user, system = (float(x) for x in f.read().split()[-3:])
    return wall, user + system


def wait_for_binary():
    """The binary may be rebuilt under us: wait (up to 10 min) until it is there."""
    for _ in range(120):
        if os.path.isfile(WINGDYN) and os.access(WINGDYN, os.X_OK):
            return
        time.sleep(5)
    raise RuntimeError(f"{WINGDYN} is missing")


def wingdyn_run(case, tmp, tag, repeat=1):
    """Run a case file with wingdyn; return the output and the best of `repeat` times."""
    import h5py

    path = write_case(case, os.path.join(tmp, f"{tag}.toml"))
    out = os.path.join(tmp, f"{tag}.h5")
    best, solve_wall = None, math.inf
    for _ in range(repeat):
        wait_for_binary()
        t = timed([WINGDYN, "run", path, "-o", out, "--quiet", "--force"],
                  os.path.join(tmp, f"{tag}.log"))
        best = t if best is None or t[0] < best[0] else best
        with h5py.File(out, "r") as f:
            # From the start of the integration to the last record in the file.
            solve_wall = min(solve_wall, float(f["diagnostics"].attrs["wall_time_written"]))
    with h5py.File(out, "r") as f:
        status = f.attrs["status"]
        status = status.decode() if isinstance(status, bytes) else str(status)
        if status != "completed":
            raise RuntimeError(f"{tag}: wingdyn run ended {status}: {f.attrs['stop_reason']}")
        res = {
            "t": f["time"][:],
            "tip": f["structure/tip"][:],
            "angles": f["structure/joint_angles"][:],
            "rates": f["structure/joint_rates"][:],
            "loads": f["structure/joint_loads"][:],
            "q": f["structure/q"][:],
            "solve_wall": solve_wall,
            "steps": int(f["diagnostics"].attrs["steps"]),
        }
    res["wall"], res["cpu"] = best
    return res


def wingdyn_modes(case, tmp, tag, count):
    wait_for_binary()
    path = write_case(case, os.path.join(tmp, f"{tag}.toml"))
    r = subprocess.run([WINGDYN, "modes", path, "--count", str(count), "--json"],
                       capture_output=True, text=True, check=True)
    return np.array(json.loads(r.stdout)["frequencies_hz"])


# ---------------------------------------------------------------------------------
# The Exudyn models
# ---------------------------------------------------------------------------------


def import_exudyn(module="default"):
    """Import Exudyn; module "fast" loads exudynCPPfast (no range checks, AVX2)."""
    if module == "fast":
        sys.exudynFast = True
    import exudyn

    return exudyn


def build_redundant(exu, mbs, model, angles, gravity, tip_force=None):
    """Redundant coordinates: rigid bodies (Euler parameters), generic joints as
    universal joints, a rigid-body spring-damper per joint for its two springs.
    Returns the object number of the tip body and the tip point in its frame."""
    from exudyn.itemInterface import (LoadForceVector, MarkerBodyPosition,
                                      MarkerBodyRigid, ObjectConnectorRigidBodySpringDamper,
                                      ObjectGround, ObjectJointGeneric)
    from exudyn.utilities import RigidBodyInertia

    poses = body_poses(model, angles)
    ground = mbs.AddObject(ObjectGround())
    body = {}  # body index -> Exudyn object
    for pose, joint in zip(poses, model["joints"]):
        c = joint["child"]
        inertia = RigidBodyInertia(mass=model["masses"][c],
                                   inertiaTensor=np.diag(model["inertias"][c]),
                                   com=[0.0, 0.0, 0.0], inertiaTensorAtCOM=True)
        # Reference configuration = initial configuration; body frame axes = the
        # body's chord, span and normal; reference point = centre of mass.
        body[c] = mbs.CreateRigidBody(referencePosition=pose["com"].tolist(),
                                      referenceRotationMatrix=pose["R"].tolist(),
                                      inertia=inertia, gravity=list(gravity),
                                      nodeType=exu.NodeType.RotationEulerParameters)

    # Joint frame of the springs, in body axes: x = span, y = chord, z = -normal.
    spring_frame = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
    for joint in model["joints"]:
        c, p = joint["child"], joint["parent"]
        half_c = 0.5 * model["lengths"][c]
        at_child = [-model["cg_offset"], -half_c, 0.0]  # joint point from the child's COM
        if p is None:  # the fixed root: the ground, global axes
            parent, at_parent = ground, [0.0, joint["y"], model["z0"]]
        else:
            parent = body[p]
            at_parent = [-model["cg_offset"], 0.5 * model["lengths"][p], 0.0]
        # Universal joint: point coincident, x_parent (chord) . y_child (span) = 0.
        m0 = mbs.AddMarker(MarkerBodyRigid(bodyNumber=parent, localPosition=at_parent))
        m1 = mbs.AddMarker(MarkerBodyRigid(bodyNumber=body[c], localPosition=at_child))
        mbs.AddObject(ObjectJointGeneric(markerNumbers=[m0, m1],
                                         constrainedAxes=[1, 1, 1, 0, 0, 1]))
        # Springs: relative rotation child -> parent in the spring frames is
        # Rx(-torsion) Ry(-bending); its Tait-Bryan angles are (-torsion, -bending, 0).
        ms0 = mbs.AddMarker(MarkerBodyRigid(bodyNumber=body[c], localHT=exu.HT(
            rotation=spring_frame.tolist(), translation=at_child)))
        ms1 = mbs.AddMarker(MarkerBodyRigid(bodyNumber=parent, localHT=exu.HT(
            rotation=spring_frame.tolist(), translation=at_parent)))
        k = np.diag([0.0, 0.0, 0.0, joint["k_torsion"], joint["k_bending"], 0.0])
        mbs.AddObject(ObjectConnectorRigidBodySpringDamper(
            markerNumbers=[ms0, ms1], stiffness=k.tolist(),
            damping=np.zeros((6, 6)).tolist(), useIntrinsicFormulation=False))
    tip_body = body[model["joints"][-1]["child"]]
    tip_local = [-model["cg_offset"], 0.5 * model["lengths"][-1], 0.0]  # outboard end
    if tip_force is not None:
        mt = mbs.AddMarker(MarkerBodyPosition(bodyNumber=tip_body, localPosition=tip_local))
        mbs.AddLoad(LoadForceVector(markerNumber=mt, loadVector=list(tip_force)))
    return tip_body, tip_local


def build_tree(exu, mbs, model, angles, gravity, tip_force=None):
    """Kinematic tree: per joint a massless RevoluteX link (bending) and the body on a
    RevoluteY link (torsion); joint springs through the tree's P control.
    Returns the tree object, the tip link and the tip point in that link's frame."""
    from exudyn.itemInterface import (LoadForceVector, MarkerKinematicTreeRigid,
                                      NodeGenericODE2, ObjectKinematicTree)

    joint_types, parents, offsets, rotations = [], [], [], []
    masses, coms, inertias, stiffness = [], [], [], []
    for j, joint in enumerate(model["joints"]):
        c, p = joint["child"], joint["parent"]
        # Link 2j: bending about the parent's chord (x), at the joint point.
        joint_types.append(exu.JointType.RevoluteX)
        parents.append(2 * j - 1)  # the previous joint's torsion link, -1 at the root
        offsets.append([0.0, 0.0, 0.0] if p is None else [0.0, model["lengths"][p], 0.0])
        rotations.append(np.eye(3).tolist())
        masses.append(0.0)
        coms.append([0.0, 0.0, 0.0])
        inertias.append(np.zeros((3, 3)).tolist())
        stiffness.append(joint["k_bending"])
        # Link 2j + 1: torsion about the (bent) span (y), same point; carries the body.
        joint_types.append(exu.JointType.RevoluteY)
        parents.append(2 * j)
        offsets.append([0.0, 0.0, 0.0])
        rotations.append(np.eye(3).tolist())
        masses.append(model["masses"][c])
        coms.append([model["cg_offset"], 0.5 * model["lengths"][c], 0.0])
        inertias.append(np.diag(model["inertias"][c]).tolist())
        stiffness.append(joint["k_torsion"])
    n = len(joint_types)
    base = [0.0, model["joints"][0]["y"], model["z0"]]
    node = mbs.AddNode(NodeGenericODE2(referenceCoordinates=[0.0] * n,
                                       initialCoordinates=list(angles),
                                       initialCoordinates_t=[0.0] * n,
                                       numberOfODE2Coordinates=n))
    tree = mbs.AddObject(ObjectKinematicTree(
        nodeNumber=node, gravity=list(gravity), baseOffset=base,
        jointTypes=joint_types, linkParents=parents,
        jointTransformations=exu.Matrix3DList(rotations),
        jointOffsets=exu.Vector3DList(offsets),
        linkInertiasCOM=exu.Matrix3DList(inertias), linkCOMs=exu.Vector3DList(coms),
        linkMasses=masses,
        # springs: f = k (0 - theta) on each joint coordinate; no damping terms at all
        jointPositionOffsetVector=[0.0] * n, jointPControlVector=stiffness))
    tip_link, tip_local = n - 1, [0.0, model["lengths"][-1], 0.0]
    if tip_force is not None:
        mt = mbs.AddMarker(MarkerKinematicTreeRigid(objectNumber=tree, linkNumber=tip_link,
                                                    localPosition=tip_local))
        mbs.AddLoad(LoadForceVector(markerNumber=mt, loadVector=list(tip_force)))
    return tree, tip_link, tip_local


def add_tip_sensor(exu, mbs, formulation, built):
    from exudyn.itemInterface import SensorBody, SensorKinematicTree

    if formulation == "redundant":
        b, local = built
        return mbs.AddSensor(SensorBody(bodyNumber=b, localPosition=local, writeToFile=False,
                                        storeInternal=True,
                                        outputVariableType=exu.OutputVariableType.Position))
    tree, link, local = built
    return mbs.AddSensor(SensorKinematicTree(objectNumber=tree, linkNumber=link,
                                             localPosition=local, writeToFile=False,
                                             storeInternal=True,
                                             outputVariableType=exu.OutputVariableType.Position))


def build(exu, formulation, model, angles, gravity, tip_force=None):
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    if formulation == "redundant":
        built = build_redundant(exu, mbs, model, angles, gravity, tip_force)
    else:
        built = build_tree(exu, mbs, model, angles, gravity, tip_force)
    return sc, mbs, built


def quiet_settings(exu):
    s = exu.SimulationSettings()
    s.solution.file.write = False  # formerly solutionSettings.writeSolutionToFile
    s.solution.sensors.writePeriod = OUTPUT_DT
    s.timeIntegration.verboseMode = 0
    s.staticSolver.verboseMode = 0
    s.show.computationTime = False
    s.show.statistics = False
    return s


def exudyn_frequencies(exu, formulation, model, angles, gravity, static=False):
    """Natural frequencies (Hz) of an Exudyn model linearized about `angles` (or,
    with static=True, about Exudyn's own static equilibrium reached from them)."""
    sc, mbs, _ = build(exu, formulation, model, angles, gravity)  # sc owns mbs
    mbs.Assemble()
    s = quiet_settings(exu)
    if static:
        if not mbs.SolveStatic(s):
            raise RuntimeError("Exudyn static solve failed")
        # the eigenvalue solver linearizes about the initial state: make it the static one
        mbs.systemData.SetODE2Coordinates(
            mbs.systemData.GetODE2Coordinates(exu.ConfigurationType.Current),
            exu.ConfigurationType.Initial)
    f, _ = mbs.ComputeODE2Eigenvalues(simulationSettings=s, convert2Frequencies=True)
    return np.sort(np.asarray(f))


def exudyn_static_tip(exu, formulation, model, gravity):
    """Exudyn's static deflection under gravity and the tip force: tip position."""
    zero = [0.0] * (2 * len(model["joints"]))
    sc, mbs, built = build(exu, formulation, model, zero, gravity, model["tip_force"])
    sensor = add_tip_sensor(exu, mbs, formulation, built)
    mbs.Assemble()
    s = quiet_settings(exu)
    s.staticSolver.numberOfLoadSteps = 10
    if not mbs.SolveStatic(s):
        raise RuntimeError("Exudyn static solve failed")
    return np.array(mbs.GetSensorValues(sensor))


def exudyn_child(spec_path):
    """One timed Exudyn run (in its own process): build, solve, save the tip history."""
    with open(spec_path) as f:
        spec = json.load(f)
    exu = import_exudyn(spec["module"])
    model = spec["model"]
    sc, mbs, built = build(exu, spec["formulation"], model, spec["angles"], model["gravity"])
    sensor = add_tip_sensor(exu, mbs, spec["formulation"], built)
    mbs.Assemble()
    s = quiet_settings(exu)
    s.timeIntegration.endTime = spec["t_end"]
    s.timeIntegration.numberOfSteps = int(round(spec["t_end"] / spec["dt"]))
    # Everything else is Exudyn's default: generalized-alpha with spectral radius 0.9,
    # index-3 constraints, modified Newton (relative tolerance 1e-8), dense LU, 1 thread.
    c0, w0 = time.process_time(), time.perf_counter()
    ok = mbs.SolveDynamic(s, solverType=exu.DynamicSolverType.GeneralizedAlpha)
    cpu, wall = time.process_time() - c0, time.perf_counter() - w0
    if not ok:
        raise RuntimeError("Exudyn SolveDynamic failed")
    data = np.asarray(mbs.GetSensorStoredData(sensor))
    it = mbs.sys["dynamicSolver"].it
    np.savez(spec["out"], t=data[:, 0], tip=data[:, 1:4], cpu=cpu, wall=wall,
             rho=s.timeIntegration.generalizedAlpha.spectralRadius,
             newton=it.newtonStepsCount, jacobians=it.newtonJacobiCount,
             module=exu._compiledModuleName)


def exudyn_run(model, angles, formulation, module, tmp, tag, repeat=1, t_end=T_END, dt=GA_DT):
    """One Exudyn run as a whole process (the best of `repeat`): tip history, times."""
    spec = {"model": model, "angles": [float(a) for a in angles], "formulation": formulation,
            "module": module, "t_end": t_end, "dt": dt,
            "out": os.path.join(tmp, f"{tag}.npz")}
    spec_path = os.path.join(tmp, f"{tag}.json")
    with open(spec_path, "w") as f:
        json.dump(spec, f)
    best = None
    for _ in range(repeat):
        t = timed([sys.executable, os.path.abspath(__file__), "--child", spec_path],
                  os.path.join(tmp, f"{tag}.log"))
        d = dict(np.load(spec["out"]))
        run = {"t": d["t"], "tip": d["tip"], "solve_cpu": float(d["cpu"]),
               "solve_wall": float(d["wall"]), "wall": t[0], "cpu": t[1],
               "rho": float(d["rho"]), "newton": int(d["newton"]),
               "jacobians": int(d["jacobians"]), "module": str(d["module"])}
        best = run if best is None or run["wall"] < best["wall"] else best
    return best


# ---------------------------------------------------------------------------------
# Comparison and the benchmark
# ---------------------------------------------------------------------------------


def tip_error(run, ref, t_end=T_END):
    """Largest distance (m) between a run's tip and the reference's over the output
    times 0, 0.01, ..., t_end (the run must have exactly these)."""
    n = int(round(t_end / OUTPUT_DT)) + 1
    grid = np.arange(n) * OUTPUT_DT
    t = np.asarray(run["t"])
    if len(t) != n or np.max(np.abs(t - grid)) > 1e-9 or np.max(np.abs(ref["t"][:n] - grid)) > 1e-9:
        raise RuntimeError(f"output times are not 0, {OUTPUT_DT}, ..., {t_end} s")
    d = np.asarray(run["tip"]) - ref["tip"][:n]
    return float(np.max(np.linalg.norm(d, axis=1)))


def check_model(model, ref):
    """The rebuilt model against wingdyn's own output at t = 0."""
    a0, loads0 = ref["angles"][0], ref["loads"][0]
    worst_k = 0.0
    for j, joint in enumerate(model["joints"]):
        for col, key in ((2 * j, "k_bending"), (2 * j + 1, "k_torsion")):
            if abs(a0[col]) > 1e-9:
                worst_k = max(worst_k, abs(loads0[col] / a0[col] / joint[key] - 1.0))
    poses = body_poses(model, a0)
    q = ref["q"][0].reshape(-1, 3)
    points = [pose["P"] for pose in poses] + [tip_of(model, poses)]
    first = model["first"]
    worst_p = max(np.max(np.abs(q[first + i] - p)) for i, p in enumerate(points))
    worst_tip = float(np.max(np.abs(ref["tip"][0] - tip_of(model, poses))))
    return worst_k, worst_p, worst_tip


def fmt(x, spec=".3g"):
    return "-" if x is None else format(x, spec)


def benchmark(names, repeat, modules, tmp):
    exu = import_exudyn("default")  # for the checks, in this process
    rows, checks = [], []
    for name in names:
        case = load_case(name)
        model = chain_model(case)
        ndof = 2 * len(model["joints"])
        print(f"\n## {name}: {len(model['masses'])} bodies, {len(model['joints'])} "
              f"universal joints, {ndof} degrees of freedom, gravity {model['gravity']}, "
              f"tip load {model['tip_force']} N", flush=True)

        # 1-2. The reference and the model data.
        ref = wingdyn_run(with_solver(case, REFERENCE_SOLVER), tmp, f"{name}-ref")
        angles0 = ref["angles"][0]
        if np.max(np.abs(ref["rates"][0])) != 0.0:
            raise RuntimeError("the reference does not start at rest")
        worst_k, worst_p, worst_tip = check_model(model, ref)
        swing = np.max(np.linalg.norm(ref["tip"] - ref["tip"][0], axis=1))
        print(f"reference: tip deflection at t = 0 {ref['tip'][0][2] - model['z0']:.6f} m, "
              f"largest tip displacement from it {swing:.6f} m, {ref['steps']} steps")
        print(f"model data vs wingdyn's output at t = 0: springs {worst_k:.1e} rel, "
              f"joint points {worst_p:.1e} m, tip {worst_tip:.1e} m")
        if worst_k > 1e-12 or worst_p > 1e-12 or worst_tip > 1e-12:
            raise RuntimeError("the rebuilt model differs from wingdyn's")

        # 3. Frequencies: straight and without gravity (Exudyn's constrained
        # eigenvalue solver leaves out the constraint forces' geometric stiffness, so
        # the redundant model is compared where those forces vanish); then the tree
        # about its static equilibrium under the case's gravity, as `wingdyn modes`.
        free = wingdyn_modes(with_solver(case, REFERENCE_SOLVER, gravity=[0, 0, 0]),
                             tmp, f"{name}-modes-free", ndof)
        zero = [0.0] * ndof
        for form in ("redundant", "tree"):
            f = exudyn_frequencies(exu, form, model, zero, [0.0, 0.0, 0.0])[:ndof]
            rel = np.abs(f / free - 1.0)
            checks.append((name, form, "straight, no gravity", free, f, rel))
        if any(g != 0.0 for g in model["gravity"]):
            grav = wingdyn_modes(with_solver(case, REFERENCE_SOLVER), tmp,
                                 f"{name}-modes", ndof)
            for form in ("tree", "redundant"):
                f = exudyn_frequencies(exu, form, model, zero, model["gravity"],
                                       static=True)[:ndof]
                what = "static equilibrium under gravity"
                if form == "redundant":
                    what += "; not a model check: Exudyn drops the constraint forces' terms"
                checks.append((name, form, what, grav, f, np.abs(f / grav - 1.0)))
        for c in checks:
            if c[0] == name and "not a model check" not in c[2] and np.max(c[5]) > 1e-6:
                raise RuntimeError(f"{name}: Exudyn {c[1]} frequencies differ: {c[5]}")
            if c[0] == name:
                print(f"frequencies, Exudyn {c[1]} ({c[2]}) vs wingdyn modes: largest "
                      f"relative difference {np.max(c[5]):.1e} over {ndof} modes "
                      f"(lowest {c[4][0]:.6f} / {c[3][0]:.6f} Hz)")
        for form in ("redundant", "tree"):
            tip = exudyn_static_tip(exu, form, model, model["gravity"])
            print(f"static tip under gravity and the tip load, Exudyn {form} - wingdyn: "
                  f"{np.linalg.norm(tip - ref['tip'][0]):.1e} m", flush=True)

        # Time domain: over the first second, the Exudyn runs converge to the
        # reference at second order in the step (so what is left at 1 ms is the
        # integrator's error, not a difference of the models).
        for form in ("redundant", "tree"):
            errs = [tip_error(exudyn_run(model, angles0, form, "default", tmp,
                                         f"{name}-conv-{form}", t_end=1.0, dt=dt),
                              ref, t_end=1.0) for dt in (1e-3, 1e-4)]
            print(f"Exudyn {form}, generalized-alpha over 1 s: tip error {errs[0]:.2e} m at "
                  f"dt 1e-3, {errs[1]:.2e} m at dt 1e-4 (order "
                  f"{math.log10(errs[0] / errs[1]):.2f})", flush=True)

        # 4. The timed runs.
        base = None
        for module in modules:
            for form, label in (("redundant", "redundant (rigid bodies, Euler parameters, "
                                 "generic joints + RBSD springs)"),
                                ("tree", "kinematic tree (2 revolute joints per universal "
                                 "joint, P-control springs)")):
                r = exudyn_run(model, angles0, form, module, tmp, f"{name}-exu-{form}-{module}",
                               repeat)
                err = tip_error(r, ref)
                row = {"case": name, "tool": f"Exudyn 1.13.6 ({r['module']})",
                       "formulation": label,
                       "method": f"generalized-alpha (rho_inf {r['rho']:g})",
                       "step": "dt 1e-3", "err": err, "solve_cpu": r["solve_cpu"],
                       "solve_wall": r["solve_wall"], "wall": r["wall"], "cpu": r["cpu"]}
                rows.append(row)
                if form == "redundant" and base is None:
                    base = row
                print(f"Exudyn {form} ({r['module']}): tip error {err:.2e} m, solve CPU "
                      f"{r['solve_cpu']:.3f} s, process wall {r['wall']:.2f} s, "
                      f"{r['newton']} Newton iterations, {r['jacobians']} Jacobians",
                      flush=True)
        for i, (form, method, step, solver) in enumerate(WINGDYN_RUNS):
            tag = f"{name}-wd{i}-{solver['formulation']['kind']}-{solver['backend']['kind']}"
            row = {"case": name, "tool": "wingdyn", "formulation": form, "method": method,
                   "step": step, "solve_cpu": None}
            try:
                r = wingdyn_run(with_solver(case, solver), tmp, tag, repeat)
            except RuntimeError as e:  # a failed run is a result too: report it
                why = str(e).strip().splitlines()[-1].removeprefix("error: ")
                why = why.split(" (records up to")[0]
                row.update(err=None, solve_wall=None, wall=None, cpu=None, failed=why)
                rows.append(row)
                print(f"wingdyn {form} / {method} {step}: FAILED: {why}", flush=True)
                continue
            err = tip_error(r, ref)
            row.update(err=err, solve_wall=r["solve_wall"], wall=r["wall"], cpu=r["cpu"])
            rows.append(row)
            print(f"wingdyn {form} / {method} {step}: tip error {err:.2e} m, process "
                  f"wall {r['wall']:.2f} s, {r['steps']} steps", flush=True)
        rows.append({"case": name, "tool": "wingdyn (reference)", "formulation":
                     "joint coordinates", "method": "Dopri5", "step": "rtol 1e-11",
                     "err": 0.0, "solve_cpu": None, "solve_wall": ref["solve_wall"],
                     "wall": ref["wall"], "cpu": ref["cpu"]})
        for row in rows:
            if row["case"] == name and row["cpu"] is not None:
                row["ratio"] = row["cpu"] / base["cpu"]
                row["ratio_wall"] = row["wall"] / base["wall"]
    return rows, checks


def print_table(rows):
    print("\n| case | tool | formulation | method | step / tol | max tip error (m) | "
          "solve CPU, in-process (s) | solve wall, in-process (s) | process wall (s) | "
          "process CPU (s) | process CPU / Exudyn redundant GA | process wall / Exudyn "
          "redundant GA |")
    print("| --- " * 12 + "|")
    for r in rows:
        head = f"| {r['case']} | {r['tool']} | {r['formulation']} | {r['method']} | {r['step']} |"
        if r.get("failed"):
            print(f"{head} failed: {r['failed']} |" + " - |" * 6)
            continue
        print(f"{head} {fmt(r['err'], '.2e')} | {fmt(r['solve_cpu'])} | {fmt(r['solve_wall'])} | "
              f"{r['wall']:.2f} | {r['cpu']:.2f} | {r['ratio']:.3f} | {r['ratio_wall']:.3f} |")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", default="paper-wing,chain6",
                    help="comma-separated: " + ", ".join(CASES))
    ap.add_argument("--repeat", type=int, default=1,
                    help="runs per timed configuration; the fastest is reported")
    ap.add_argument("--exudyn-module", choices=["both", "default", "fast"], default="both",
                    help="Exudyn's compiled module: default exudynCPP, or exudynCPPfast "
                         "(sys.exudynFast: no range checks, AVX2)")
    ap.add_argument("--keep", metavar="DIR", help="keep the cases, outputs and logs in DIR")
    ap.add_argument("--child", metavar="SPEC", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        exudyn_child(args.child)
        return
    names = [n.strip() for n in args.cases.split(",") if n.strip()]
    for n in names:
        if n not in CASES:
            ap.error(f"unknown case {n!r} (known: {', '.join(CASES)})")
    modules = ["default", "fast"] if args.exudyn_module == "both" else [args.exudyn_module]
    tmp = args.keep or tempfile.mkdtemp(prefix="wingdyn-exudyn-")
    os.makedirs(tmp, exist_ok=True)
    wait_for_binary()
    version = subprocess.run([WINGDYN, "--version"], capture_output=True, text=True).stdout
    print(f"# wingdyn vs Exudyn: {version.strip()}, binary of "
          f"{time.ctime(os.path.getmtime(WINGDYN))}; files in {tmp}")
    print("load average at the start: %.2f %.2f %.2f" % os.getloadavg())
    try:
        rows, _ = benchmark(names, args.repeat, modules, tmp)
        print("\nload average at the end: %.2f %.2f %.2f" % os.getloadavg())
        print_table(rows)
    finally:
        if not args.keep:
            shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
