#!/usr/bin/env bash
# `wingdyn sweep --slurm --submit` end to end on a single-node Slurm cluster on
# localhost (tests/slurm/cluster.sh): a 3-point gust sweep submitted as a job array
# with its merge job must give a merged file equal to the same sweep run locally
# (same statuses, parameters and summaries, exactly: the same program on the same
# cases is deterministic).
#
#   tests/slurm/sweep.sh target/release/wingdyn
#
# Exit 0 pass (or skipped, with a SKIPPED line saying why, where the machine cannot
# run the Slurm daemons), 1 fail.
set -euo pipefail

here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
wingdyn=$(cd "$(dirname "$1")" && pwd)/$(basename "$1")
work=$(mktemp -d /tmp/wingdyn-slurm-sweep.XXXXXX)
state=$work/cluster
wait_s=${SWEEP_WAIT:-300}

say() { printf 'slurm sweep: %s\n' "$*" >&2; }
trap '"$here/cluster.sh" stop "$state" >/dev/null 2>&1 || true' EXIT

rc=0
out=$("$here/cluster.sh" start "$state") || rc=$?
if [ $rc = 2 ]; then
  say "SKIPPED: the Slurm daemons cannot run on this machine (see the lines above)"
  exit 0
fi
[ $rc = 0 ] || { say "FAIL: cluster.sh start exited $rc"; exit 1; }
eval "$out"

sweep=("$root/cases/paper-wing-gust.toml" --set aero.gust.gradient=9,30,60 --set solver.t_end=1.2)
"$wingdyn" sweep "${sweep[@]}" -o "$work/local" --quiet
"$wingdyn" sweep "${sweep[@]}" -o "$work/slurm" --slurm --submit --max-running 2 --time 00:10:00

deadline=$((SECONDS + wait_s))
while :; do
  # A failing squeue (controller gone) must not look like an empty queue.
  q=$(squeue -h -o '%i %T %r') || { say "FAIL: squeue failed"; exit 1; }
  [ -z "$q" ] && break
  [ $SECONDS -lt $deadline ] || { say "FAIL: jobs still queued after $wait_s s: $q"; exit 1; }
  sleep 1
done
[ -f "$work/slurm/sweep.h5" ] || {
  say "FAIL: the merge job wrote no sweep.h5"
  tail -n 20 "$work/slurm/slurm/merge.log" "$work"/slurm/points/*.log >&2 || true
  exit 1
}

/usr/bin/python3 - "$work/local/sweep.h5" "$work/slurm/sweep.h5" <<'PY'
import sys
import h5py
import numpy as np

local, slurm = (h5py.File(p, "r") for p in sys.argv[1:])
status = [s.decode() for s in slurm["sweep/status"][:]]
assert status == ["completed"] * 3, status
names = []
local["sweep"].visititems(lambda n, o: names.append(n) if isinstance(o, h5py.Dataset) else None)
compared = 0
for n in names:
    if n.startswith("points/") or n == "summary/wall_time":
        continue  # the links' targets differ by folder; wall times differ by run
    a, b = local["sweep/" + n][()], slurm["sweep/" + n][()]
    assert np.array_equal(a, b, equal_nan=a.dtype.kind == "f"), (n, a, b)
    compared += 1
assert compared >= 20, compared
for k in range(3):
    lift = slurm[f"sweep/points/{k:03d}/aero/lift"][:]
    assert lift.size > 0
print(f"slurm sweep: merged files equal in {compared} datasets; 3 points linked")
PY
say "pass"
