"""Open the XDMF that `wingdyn run` writes beside an aerodynamic HDF5 file with VTK's
XDMF reader (vtkXdmfReader; Debian: python3-paraview) and check it against the HDF5
file: the time steps, the cell count of the last step (lattice panels + wake rings) and
the node positions and circulations of every grid of the last step.

Usage: python3 tests/check_xdmf.py out.xdmf out.h5
"""
import re
import sys

import h5py
import numpy as np
from vtkmodules.util.numpy_support import vtk_to_numpy
from vtkmodules.vtkCommonDataModel import vtkCompositeDataSet, vtkDataObjectTreeIterator
from vtkmodules.vtkCommonExecutionModel import vtkStreamingDemandDrivenPipeline
from vtkmodules.vtkIOXdmf2 import vtkXdmfReader


def leaves(data):
    """(name, data set) of the leaves of a composite data set."""
    it = vtkDataObjectTreeIterator()
    it.SetDataSet(data)
    it.VisitOnlyLeavesOn()
    it.InitTraversal()
    out = []
    while not it.IsDoneWithTraversal():
        md = it.GetCurrentMetaData()
        name = md.Get(vtkCompositeDataSet.NAME()) if md and md.Has(vtkCompositeDataSet.NAME()) else ""
        # The reader appends the block's index: "lattice 0[83]".
        out.append((re.sub(r"\[\d+\]$", "", name), it.GetCurrentDataObject()))
        it.GoToNextItem()
    return out


def main(xdmf, h5):
    with h5py.File(h5, "r") as f:
        time = f["time"][:]
        shape = f["aero/lattice/shape"][:]
        nodes = f["aero/lattice/nodes"][-1]
        circ = f["aero/circulation"][-1]
        w = f["wake"]
        wt, rows_ns = w["time"][:], w["rows_ns"][:].astype(int)
        no, ro = w["node_offsets"][:].astype(int), w["ring_offsets"][:].astype(int)
        surf = w["surface"][:] if "surface" in w else np.zeros(wt.size, dtype=int)
        wnodes, wgamma = w["nodes"][:], w["gamma"][:]
    panels = int(np.sum(shape[:, 0] * shape[:, 1]))
    last = np.flatnonzero(np.abs(wt - time[-1]) <= 1e-9 * (1 + abs(time[-1])))
    rings = int(np.sum(rows_ns[last, 0] * rows_ns[last, 1]))
    expect = {}
    n0 = p0 = 0
    for s, (nc, ns) in enumerate(shape.astype(int)):
        nn, npan = (nc + 1) * (ns + 1), nc * ns
        expect[f"lattice {s}"] = (nodes[n0:n0 + nn], circ[p0:p0 + npan])
        n0, p0 = n0 + nn, p0 + npan
    for m in last:
        if rows_ns[m, 0] > 0:
            expect[f"wake {surf[m]}"] = (wnodes[no[m]:no[m + 1]], wgamma[ro[m]:ro[m + 1]])

    r = vtkXdmfReader()
    r.SetFileName(xdmf)
    r.UpdateInformation()
    steps = r.GetOutputInformation(0).Get(vtkStreamingDemandDrivenPipeline.TIME_STEPS())
    assert steps is not None and len(steps) == time.size, (steps and len(steps), time.size)
    assert np.allclose(steps, time, rtol=1e-12, atol=0), "time values"
    r.UpdateTimeStep(steps[-1])
    grids = leaves(r.GetOutputDataObject(0))
    n = sum(g.GetNumberOfCells() for _, g in grids)
    assert n == panels + rings, f"last step: {n} cells, expected {panels} panels + {rings} wake rings"
    assert sorted(name for name, _ in grids) == sorted(expect), ([x for x, _ in grids], list(expect))
    for name, g in grids:
        xyz, cell = expect[name]
        pts = vtk_to_numpy(g.GetPoints().GetData())
        assert np.array_equal(pts, xyz), f"{name}: node positions differ"
        arr = g.GetCellData().GetArray(0)
        assert arr is not None, f"{name}: no cell attribute"
        assert np.array_equal(vtk_to_numpy(arr).ravel(), cell), f"{name}: cell values differ"
    print(f"{xdmf}: {len(steps)} time steps; last step {len(grids)} grids, {n} cells "
          f"({panels} panels + {rings} wake rings), nodes and circulations match: OK")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], sys.argv[2]))
