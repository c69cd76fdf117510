#!/usr/bin/env bash
# Sweep throughput (docs/performance.md, "Sweeps"): the 16 points of the bundled gust
# envelope run one after another as separate `wingdyn run` processes, against
# `wingdyn sweep --jobs 1` and `--jobs 2` (whole processes, wall time, N rounds).
#
#   benches/sweep_throughput.sh [ROUNDS]      # after cargo build --release
set -euo pipefail
cd "$(dirname "$0")/.."
bin=target/release/wingdyn
rounds=${1:-3}
work=$(mktemp -d /tmp/wingdyn-sweep-bench.XXXXXX)
case=cases/paper-wing-gust-envelope.toml
# The points' cases, written by a sweep that runs nothing (--slurm only writes).
"$bin" sweep "$case" -o "$work/points" --slurm --quiet > /dev/null
wall() { local t0=$EPOCHREALTIME; "$@" > /dev/null; awk -v a="$t0" -v b="$EPOCHREALTIME" "BEGIN { printf \"%.2f\", b - a }"; }
sequential() {
  rm -rf "$work/seq"; mkdir -p "$work/seq"
  for f in "$work"/points/points/*.toml; do
    "$bin" run "$f" -o "$work/seq/$(basename "$f" .toml).h5" --quiet
  done
}
swept() { rm -rf "$work/sweep"; "$bin" sweep "$case" -o "$work/sweep" --quiet --jobs "$1"; }
echo "round, one after another (s), sweep --jobs 1 (s), sweep --jobs 2 (s)"
for r in $(seq "$rounds"); do
  echo "$r, $(wall sequential), $(wall swept 1), $(wall swept 2)"
done
rm -rf "$work"
