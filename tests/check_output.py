"""Read a wingdyn structural or coupled run with h5py and check its layout
(docs/output.md).

Usage: python3 tests/check_output.py out.h5
"""
import sys
import tomllib

import h5py
import numpy as np


def main(path):
    with h5py.File(path, "r") as f:
        assert f.attrs["status"] == "completed", f.attrs["status"]
        assert "toml" in f["case"].attrs and f["case"].attrs["formulation"]
        t = f["time"][:]
        n = t.size
        assert n >= 2 and t[0] == 0.0 and np.all(np.diff(t) > 0), "time"
        q = f["structure/q"]
        assert q.shape[0] == n and q.shape[1] % 3 == 0, q.shape
        for name in ["qd", "joint_angles", "joint_rates", "constraint_position", "constraint_velocity",
                     "energy/prescribed_work"]:
            assert f["structure/" + name].shape[0] == n, name
        e = f["structure/energy/total"][:]
        toml = f["case"].attrs["toml"]
        case = tomllib.loads(toml.decode() if isinstance(toml, bytes) else toml)
        moving = case.get("motion", {}).get("kind", "fixed") != "fixed" or bool(
            case.get("system", {}).get("drives")
        )
        if "aero" not in f:
            if not moving:
                # Undamped free vibration: energy conserved to the integration
                # tolerance.
                assert np.max(np.abs(e - e[0])) <= 1e-6 * max(abs(e[0]), 1.0), "energy"
            else:
                # A prescribed root motion or a drive does work, which the total
                # subtracts: balanced to the trapezoidal rule's error over the
                # outputs (about 1e-3 of the work at 100 outputs per second).
                w = np.max(np.abs(f["structure/energy/prescribed_work"][:]))
                assert w > 0 and np.max(np.abs(e - e[0])) <= 3e-3 * w, "energy balance"
        else:
            check_coupled(f, n)
        assert np.max(f["structure/constraint_position"][:]) < 1e-8, "constraints"
        assert f["diagnostics"].attrs["steps"] > 0
        if "drives" in case.get("system", {}):
            labels = f["structure"].attrs["drive_labels"]
            labels = (labels.decode() if isinstance(labels, bytes) else labels).split(",")
            assert f["structure/drive_forces"].shape == (n, len(labels)), "drive forces"
            assert np.all(np.isfinite(f["structure/drive_forces"][:])), "drive forces"
            assert "modes" not in f, "modes of a driven system"

        if "modal" in f:
            m = f["modal/frequencies_hz"].size
            assert f["modal/amplitudes"].shape == (n, m)
            assert np.all(np.diff(f["modal/frequencies_hz"][:]) > 0)
    print(f"{path}: {n} records, layout and invariants OK")


def check_coupled(f, n):
    """The /aero, /wake and coupling datasets of a coupled run."""
    nc, ns = (int(v) for v in f["aero/lattice/shape"][0])
    assert f["aero/lattice/nodes"].shape == (n, (nc + 1) * (ns + 1), 3)
    for name in ["circulation", "delta_p"]:
        assert f["aero/" + name].shape == (n, nc * ns), name
    lift = f["aero/lift"][:]
    assert lift.shape == (n,) and np.all(np.isfinite(lift)) and lift.mean() > 0, "lift"
    nb = f["aero/body_forces"].shape[1]
    # The per-body forces add up to the lift of the modelled half (the total is
    # doubled under symmetry).
    fz = f["aero/body_forces"][:, :, 2].sum(axis=1)
    assert np.allclose(2 * fz, lift, rtol=1e-6) or np.allclose(fz, lift, rtol=1e-6), "body loads"
    assert nb >= 1
    assert np.all(f["diagnostics/coupling_iterations"][:] >= 1)
    no = f["wake/node_offsets"][:]
    ro = f["wake/ring_offsets"][:]
    rows_ns = f["wake/rows_ns"][:]
    k = f["wake/time"].size
    assert no.size == k + 1 and ro.size == k + 1 and no[0] == 0 and ro[0] == 0
    assert np.all(np.diff(no) == (rows_ns[:, 0] + 1) * (rows_ns[:, 1] + 1)), "wake nodes"
    assert np.all(np.diff(ro) == rows_ns[:, 0] * rows_ns[:, 1]), "wake rings"
    assert f["wake/nodes"].shape == (no[-1], 3) and f["wake/gamma"].shape == (ro[-1],)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
