#!/usr/bin/env bash
# Proves tests/slurm/cluster.sh gives a working Slurm: start a cluster, run a job
# array (4 tasks, at most 2 at once, zero-padded log names) and a job that depends on
# it, check the logs and the order, stop; then start and stop once more, as a developer
# rerunning it would.
#
#   tests/slurm/demo.sh            # exit 0 pass, 1 fail, 2 Slurm cannot run here
#
# DEMO_DIR (default: a fresh temporary dir) holds the cluster state and job logs.
set -euo pipefail

here=$(cd "$(dirname "$0")" && pwd)
DIR=${DEMO_DIR:-$(mktemp -d /tmp/slurm-demo.XXXXXX)}
STATE=$DIR/state
JOBS=$DIR/jobs
WAIT=${DEMO_WAIT:-60}
passed=0
failed=0

say() { printf 'demo: %s\n' "$*" >&2; }
ok() { say "ok: $*"; passed=$((passed + 1)); }
bad() { say "FAIL: $*"; failed=$((failed + 1)); }
# same WHAT GOT WANT
same() {
  if [ "$2" = "$3" ]; then ok "$1: '$2'"; else bad "$1: got '$2', want '$3'"; fi
}

# Always stop what we started, however the demo ends.
trap '"$here/cluster.sh" stop "$STATE" || true' EXIT

start_cluster() {
  local out rc=0 t0=$SECONDS
  out=$("$here/cluster.sh" start "$STATE") || rc=$?
  if [ $rc = 2 ]; then
    say "skipped: Slurm cannot run on this machine"
    exit 2
  fi
  [ $rc = 0 ] || { say "FAIL: cluster.sh start exited $rc"; exit 1; }
  eval "$out"
  [ -n "${SLURM_CONF:-}" ] || { say "FAIL: start printed no SLURM_CONF"; exit 1; }
  ok "cluster started in $((SECONDS - t0)) s"
}

# wait_empty SECONDS: until squeue lists no job (pending, running or completing).
# squeue without -t shows only unfinished jobs; finished ones stay known to
# `squeue -t all` / scontrol for MinJobAge (300 s) since there is no accounting.
wait_empty() {
  local deadline=$((SECONDS + $1)) q
  while [ $SECONDS -lt "$deadline" ]; do
    # A failing squeue (controller gone) must not look like an empty queue.
    q=$(squeue -h -o '%i %T %r') || { bad "squeue failed"; return 1; }
    [ -z "$q" ] && return 0
    sleep 1
  done
  bad "jobs still queued after $1 s: $q"
  return 1
}

# field JOBID NAME: one field of `scontrol show job -o` for each job (array: per task).
field() {
  scontrol show job -o "$1" | tr ' ' '\n' | sed -n "s/^$2=//p"
}

run_jobs() {
  rm -rf "$JOBS"
  mkdir -p "$JOBS"
  local array dep
  # shellcheck disable=SC2016 # $SLURM_ARRAY_TASK_ID is for the job's shell
  array=$(sbatch --parsable --chdir="$JOBS" --array=0-3%2 --output="$JOBS/%3a.log" \
    --wrap 'echo task $SLURM_ARRAY_TASK_ID')
  # The dependent job records what it saw: all four logs must already be there.
  dep=$(sbatch --parsable --chdir="$JOBS" --dependency="afterany:$array" \
    --output="$JOBS/after.log" --wrap 'ls 00?.log | tr "\n" " "; echo; cat 00?.log')
  say "array job $array, dependent job $dep"
  wait_empty "$WAIT" || return 0

  local i
  for i in 0 1 2 3; do
    same "00$i.log" "$(cat "$JOBS/00$i.log" 2>/dev/null || echo "<missing>")" "task $i"
  done
  same "array task states" "$(field "$array" JobState | sort -u | tr '\n' ' ')" "COMPLETED "
  same "dependent job state" "$(field "$dep" JobState)" COMPLETED

  # Order, two ways: the dependent job saw all four logs with their contents, and it
  # started no earlier than the last task ended (scontrol times are whole seconds).
  same "what the dependent job saw" "$(cat "$JOBS/after.log" 2>/dev/null || echo "<missing>")" \
    "$(printf '000.log 001.log 002.log 003.log \ntask 0\ntask 1\ntask 2\ntask 3')"
  local last_end dep_start
  last_end=$(field "$array" EndTime | sort | tail -n 1)
  dep_start=$(field "$dep" StartTime)
  # ISO times compare as strings.
  if [ -n "$last_end" ] && ! [[ $dep_start < $last_end ]]; then
    ok "dependent job started $dep_start, last task ended $last_end"
  else
    bad "dependent job started $dep_start, before last task end $last_end"
  fi
}

# stop_cluster: stop twice (idempotent) and check that the daemons it started are gone.
stop_cluster() {
  local pids="" f p left=""
  for f in "$STATE"/slurmctld.pid "$STATE"/slurmd.pid "$STATE"/munged.pid; do
    if [ -s "$f" ]; then pids="$pids $(cat "$f")"; fi
  done
  "$here/cluster.sh" stop "$STATE"
  "$here/cluster.sh" stop "$STATE"
  for p in $pids; do
    if [ -d "/proc/$p" ]; then left="$left $p"; fi
  done
  same "daemons left after stop (of$pids)" "$left" ""
}

start_cluster
run_jobs
stop_cluster

# Again, as a developer rerunning it would: same STATE_DIR, packages already there.
start_cluster
"$here/cluster.sh" start "$STATE" >/dev/null # while running: says so, exits 0
ok "start while running is harmless"
run_jobs
stop_cluster

printf 'slurm demo: %d passed, %d failed\n' "$passed" "$failed"
[ "$failed" = 0 ]
