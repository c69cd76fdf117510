#!/usr/bin/env bash
# Run every bundled case into DIR (one HDF5 file per case, named after it), with the
# wingdyn binary BIN (default target/release/wingdyn). Structural cases over 2 s run
# to t_end = 2 s to keep the set quick. Compare two such directories with
# tools/compare_outputs.py.
set -euo pipefail
dir="$1"; bin="${2:-target/release/wingdyn}"
mkdir -p "$dir"
cd "$(dirname "$0")/.."
for c in cases/*.toml; do
  n="$(basename "$c" .toml)"
  extra=()
  case "$n" in
    paper-wing|cantilever|double-pendulum|driven-cart-pendulum|shaken-pendulum|slider-spring|spherical-pendulum) extra=(--t-end 2) ;;
  esac
  "$bin" run "$c" -o "$dir/$n.h5" --quiet --force "${extra[@]}" || echo "FAILED: $n"
done
"$bin" run cases/paper-wing-gust.toml --free-air -o "$dir/paper-wing-gust-free-air.h5" --quiet --force
