"""Read a wingdyn structural run with h5py and check its layout (docs/output.md).

Usage: python3 tests/check_output.py out.h5
"""
import sys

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
        for name in ["qd", "joint_angles", "joint_rates", "constraint_position", "constraint_velocity"]:
            assert f["structure/" + name].shape[0] == n, name
        e = f["structure/energy/total"][:]
        # Undamped free vibration: the energy is conserved to the integration tolerance.
        assert np.max(np.abs(e - e[0])) <= 1e-6 * max(abs(e[0]), 1.0), "energy"
        assert np.max(f["structure/constraint_position"][:]) < 1e-8, "constraints"
        assert f["diagnostics"].attrs["steps"] > 0
    print(f"{path}: {n} records, layout and invariants OK")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
