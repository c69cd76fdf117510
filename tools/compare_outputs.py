#!/usr/bin/env python3
"""Compare two wingdyn HDF5 output files dataset by dataset, bit for bit.

Usage: compare_outputs.py A.h5 B.h5 [--ignore PATH ...]

Every dataset and attribute present in either file is compared for exact equality
(NaN equal to NaN at the same place). Wall-clock datasets differ between any two runs
and are skipped: /diagnostics/wall_time and any attribute or dataset whose name
contains "wall". Exits 0 when the files agree, 1 otherwise, listing each difference
with the largest absolute and relative deviation.
"""
import sys

import h5py
import numpy as np

WALL = ("wall",)


def walk(f):
    items = {}

    def visit(name, obj):
        items[name] = obj

    f.visititems(visit)
    items["/"] = f
    return items


def same(a, b):
    a, b = np.asarray(a), np.asarray(b)
    if a.shape != b.shape or a.dtype.kind != b.dtype.kind:
        return False, f"shape/type {a.shape} {a.dtype} vs {b.shape} {b.dtype}"
    if a.dtype.kind in "fc":
        eq = (a == b) | (np.isnan(a) & np.isnan(b))
        if eq.all():
            return True, ""
        d = np.abs(a - b)[~eq]
        scale = np.max(np.abs(a)) if a.size else 0.0
        return False, f"{(~eq).sum()} of {a.size} differ, max |d| {np.nanmax(d):.3e} (scale {scale:.3e})"
    ok = np.array_equal(a, b)
    return ok, "" if ok else f"{a!r:.80} vs {b!r:.80}"


def main():
    args = sys.argv[1:]
    ignore = set()
    while "--ignore" in args:
        i = args.index("--ignore")
        ignore.add(args[i + 1].strip("/"))
        del args[i : i + 2]
    pa, pb = args
    diffs = []
    with h5py.File(pa, "r") as fa, h5py.File(pb, "r") as fb:
        ia, ib = walk(fa), walk(fb)
        for name in sorted(set(ia) | set(ib)):
            if any(w in name for w in WALL) or name.strip("/") in ignore:
                continue
            if name not in ia or name not in ib:
                diffs.append(f"{name}: only in {'A' if name in ia else 'B'}")
                continue
            oa, ob = ia[name], ib[name]
            if isinstance(oa, h5py.Dataset):
                ok, why = same(oa[()], ob[()])
                if not ok:
                    diffs.append(f"{name}: {why}")
            for k in sorted(set(oa.attrs) | set(ob.attrs)):
                if any(w in k for w in WALL) or f"{name.strip('/')}@{k}" in ignore:
                    continue
                if k not in oa.attrs or k not in ob.attrs:
                    diffs.append(f"{name}@{k}: only in {'A' if k in oa.attrs else 'B'}")
                    continue
                ok, why = same(oa.attrs[k], ob.attrs[k])
                if not ok:
                    diffs.append(f"{name}@{k}: {why}")
    for d in diffs:
        print(d)
    print(f"{pa} vs {pb}: {'equal' if not diffs else f'{len(diffs)} differences'}")
    return 1 if diffs else 0


if __name__ == "__main__":
    sys.exit(main())
