#!/usr/bin/env bash
# Side by side with PteraSoftware 5.1.0 (docs/performance-aero.md, "Against
# PteraSoftware"): cases/aero-ar4-impulsive.toml (AR 4, 4 x 16 panels, free wake,
# 160 steps of c / (4 U)) as whole processes, the two in turn, N pairs after one
# warm-up each; user + sys CPU and wall of each, and the CPU ratio of each pair.
# Not part of CI. Needs a venv with the peer:
#
#   python3 -m venv /tmp/pts && /tmp/pts/bin/pip install pterasoftware==5.1.0
#   cargo build --release
#   benches/pterasoftware_ar4.sh /tmp/pts/bin/python [PAIRS] [TOLERANCE]
#
# TOLERANCE, if given, is wingdyn's treecode tolerance ([aero.summation], default
# 1e-3; docs/aero.md), written into a copy of the case.
set -euo pipefail
cd "$(dirname "$0")/.."
python=${1:?usage: benches/pterasoftware_ar4.sh VENV_PYTHON [PAIRS] [TOLERANCE]}
pairs=${2:-3}
out=$(mktemp -d /tmp/wingdyn-pts-bench.XXXXXX)
case_file=cases/aero-ar4-impulsive.toml
if [ -n "${3:-}" ]; then
  case_file="$out/ar4.toml"
  { cat cases/aero-ar4-impulsive.toml; printf '\n[aero.summation]\nkind = "tree"\ntolerance = %s\n' "$3"; } > "$case_file"
fi
ours=(target/release/wingdyn run "$case_file" -o "$out/ar4.h5" --force --quiet)
peer=("$python" benches/pterasoftware_ar4.py 160)
# "cpu wall" of one run, from GNU time.
timed() { /usr/bin/time -f "%U %S %e" -o "$out/t" "$@" > "$out/log" 2>&1; awk '{ printf "%.2f %.2f", $1 + $2, $3 }' "$out/t"; }
timed "${ours[@]}" > /dev/null
timed "${peer[@]}" > /dev/null
tail -n 1 "$out/log"
echo "pair, wingdyn cpu (s), wingdyn wall (s), pterasoftware cpu (s), pterasoftware wall (s), cpu ratio"
for p in $(seq "$pairs"); do
  read -r wc ww <<< "$(timed "${ours[@]}")"
  read -r pc pw <<< "$(timed "${peer[@]}")"
  echo "$p, $wc, $ww, $pc, $pw, $(awk -v a="$pc" -v b="$wc" 'BEGIN { printf "%.1f", a / b }')"
done
rm -rf "$out"
