#!/usr/bin/env bash
# A throw-away single-node Slurm cluster on localhost, for CI and for developers.
#
#   tests/slurm/cluster.sh start STATE_DIR   # prints `export SLURM_CONF=...`
#   tests/slurm/cluster.sh stop  STATE_DIR
#
# `start` installs Debian's slurm-wlm and munge if missing, creates a munge key if
# there is none, starts munged, writes STATE_DIR/slurm.conf and starts slurmctld and
# slurmd from it, then waits until the node is idle. Its only line on stdout is
#   export SLURM_CONF=STATE_DIR/slurm.conf
# so callers can `eval "$(tests/slurm/cluster.sh start DIR)"`; everything else goes to
# stderr. Slurm's client commands (sbatch, squeue, ...) need that variable: the config
# lives in STATE_DIR, not in /etc/slurm.
#
# Exit codes: 0 running; 1 usage or install error; 2 the daemons cannot run on this
# machine (the last stderr line says why, after the tail of the daemon logs), so CI
# can skip Slurm tests with that message.
#
# `stop` kills what `start` started (pid files in STATE_DIR) and is idempotent. A munged
# that was already running before `start` is left alone.
#
# Environment: SLURM_TEST_CTLD_PORT / SLURM_TEST_SLURMD_PORT (default 6817 / 6818) if
# those ports are taken; SLURM_TEST_TIMEOUT seconds to wait for the node (default 30).
set -euo pipefail

log() { printf 'cluster.sh: %s\n' "$*" >&2; }
die() { log "$*"; exit 1; }

usage() {
  echo "usage: $0 start|stop STATE_DIR" >&2
  exit 1
}

[ $# -eq 2 ] || usage
cmd=$1
mkdir -p "$2"
# Absolute, because slurm.conf paths and SLURM_CONF must not depend on the caller's cwd.
STATE_DIR=$(cd "$2" && pwd)
CONF=$STATE_DIR/slurm.conf
TIMEOUT=${SLURM_TEST_TIMEOUT:-30}

SUDO=()
[ "$(id -u)" = 0 ] || SUDO=(sudo)

# pid_alive FILE NAME: the pid recorded in FILE is a live process called NAME (the
# name check keeps a stale pid file, whose pid was reused, from naming a stranger).
pid_alive() {
  local pid
  [ -s "$1" ] || return 1
  pid=$(cat "$1")
  [ -n "$pid" ] && [ "$(cat "/proc/$pid/comm" 2>/dev/null)" = "$2" ]
}

# kill_pidfile FILE NAME: TERM the process, wait up to 10 s, then KILL; remove FILE.
kill_pidfile() {
  local file=$1 name=$2 pid
  if pid_alive "$file" "$name"; then
    pid=$(cat "$file")
    log "stopping $name (pid $pid)"
    "${SUDO[@]}" kill "$pid" 2>/dev/null || true
    for _ in $(seq 1 100); do
      kill -0 "$pid" 2>/dev/null || break
      sleep 0.1
    done
    if kill -0 "$pid" 2>/dev/null; then
      log "$name did not stop on TERM, killing it"
      "${SUDO[@]}" kill -9 "$pid" 2>/dev/null || true
    fi
  fi
  rm -f "$file"
}

# The daemons failed: show why, and exit 2 so CI can skip with the reason.
cannot_run() {
  local f
  for f in "$STATE_DIR"/munged.log "$STATE_DIR"/slurmctld.log "$STATE_DIR"/slurmd.log; do
    [ -s "$f" ] || continue
    echo "---- tail of $f" >&2
    tail -n 20 "$f" >&2
  done
  stop_all
  log "Slurm cannot run on this machine: $*"
  exit 2
}

stop_all() {
  # Cancel jobs while the daemons are still up: a job step (slurmstepd) whose slurmd
  # is gone lingers, retrying to report its end.
  if pid_alive "$STATE_DIR/slurmctld.pid" slurmctld && pid_alive "$STATE_DIR/slurmd.pid" slurmd; then
    local jobs _
    jobs=$(SLURM_CONF=$CONF squeue -h -o %A 2>/dev/null || true)
    if [ -n "$jobs" ]; then
      log "cancelling jobs: $(echo "$jobs" | tr '\n' ' ')"
      # shellcheck disable=SC2086 # one word per job id
      SLURM_CONF=$CONF scancel $jobs 2>/dev/null || true
      for _ in $(seq 1 40); do
        [ -z "$(SLURM_CONF=$CONF squeue -h -o %A 2>/dev/null)" ] && break
        sleep 0.5
      done
    fi
  fi
  # slurmd first: it reports to slurmctld, and both need munged while they shut down.
  kill_pidfile "$STATE_DIR/slurmd.pid" slurmd
  kill_pidfile "$STATE_DIR/slurmctld.pid" slurmctld
  kill_pidfile "$STATE_DIR/munged.pid" munged
}

install_packages() {
  local missing=() p t0
  for p in slurm-wlm munge; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" ||
      missing+=("$p")
  done
  [ ${#missing[@]} -eq 0 ] && return 0
  t0=$SECONDS
  log "installing ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  # policy-rc.d exit 101 keeps the packages' init scripts from starting daemons with
  # the stock /etc/slurm config (they would fail, or grab the ports we need).
  local policy=/usr/sbin/policy-rc.d made_policy=0
  if [ ! -e "$policy" ]; then
    printf '#!/bin/sh\nexit 101\n' | "${SUDO[@]}" tee "$policy" >/dev/null
    "${SUDO[@]}" chmod 755 "$policy"
    made_policy=1
  fi
  local rc=0
  { "${SUDO[@]}" apt-get update -qq &&
    "${SUDO[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}" >&2; } || rc=$?
  [ $made_policy = 1 ] && "${SUDO[@]}" rm -f "$policy"
  [ $rc = 0 ] || die "apt-get install ${missing[*]} failed (exit $rc)"
  log "installed ${missing[*]} in $((SECONDS - t0)) s"
}

# munge authenticates every Slurm RPC, so it must be up before the Slurm daemons.
start_munge() {
  local key=/etc/munge/munge.key
  if ! "${SUDO[@]}" test -s "$key"; then
    log "creating $key"
    "${SUDO[@]}" mkdir -p /etc/munge
    if command -v mungekey >/dev/null; then
      "${SUDO[@]}" mungekey --create --keyfile="$key"
    else
      "${SUDO[@]}" dd if=/dev/urandom of="$key" bs=1 count=1024 status=none
    fi
  fi
  # munged refuses a key that others can read or that someone else owns.
  "${SUDO[@]}" chown munge:munge "$key"
  "${SUDO[@]}" chmod 0400 "$key"

  # An already working munged (ours from an earlier start, or the system's) is reused;
  # only one we start here gets a pid file, so `stop` leaves a foreign one alone.
  if munge -n </dev/null 2>/dev/null | unmunge >/dev/null 2>&1; then
    log "munged already running"
    return 0
  fi
  # Without systemd nobody creates the runtime dir (systemd-tmpfiles does, normally).
  "${SUDO[@]}" mkdir -p /run/munge /var/lib/munge /var/log/munge
  "${SUDO[@]}" chown munge:munge /run/munge /var/lib/munge /var/log/munge
  "${SUDO[@]}" chmod 0755 /run/munge
  # As the munge user, as the package intends; the pid file goes to munge's own
  # runtime dir (it cannot write STATE_DIR) and is copied to STATE_DIR below.
  local runpid=/run/munge/munged.pid
  "${SUDO[@]}" rm -f "$runpid"
  if ! "${SUDO[@]}" runuser -u munge -- munged --pid-file="$runpid" \
    --log-file=/var/log/munge/munged.log 2>"$STATE_DIR/munged.log"; then
    cannot_run "munged did not start"
  fi
  local _
  for _ in $(seq 1 50); do
    munge -n </dev/null 2>/dev/null | unmunge >/dev/null 2>&1 && break
    sleep 0.1
  done
  [ -s "$runpid" ] && cp "$runpid" "$STATE_DIR/munged.pid"
  munge -n </dev/null 2>/dev/null | unmunge >/dev/null 2>&1 ||
    cannot_run "munged started but munge/unmunge fails"
  log "munged running (pid $(cat "$STATE_DIR/munged.pid" 2>/dev/null || echo '?'))"
}

write_conf() {
  local host cpus mem_total mem
  # Slurm matches the controller and node names against the short hostname; the
  # explicit addresses below mean neither name needs to resolve.
  host=$(hostname -s 2>/dev/null || true)
  [ -n "$host" ] || host=localhost
  cpus=$(nproc)
  mem_total=$(free -m | awk '/^Mem:/ {print $2}')
  # Leave a margin: slurmd drains a node that has less memory than RealMemory says.
  mem=$((mem_total - mem_total / 20 - 256))
  [ "$mem" -ge 256 ] || mem=$((mem_total / 2))
  cat >"$CONF" <<EOF
# Written by tests/slurm/cluster.sh: a one-node test cluster, no cgroups, no accounting.
ClusterName=wingdyn-test
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=${SLURM_TEST_CTLD_PORT:-6817}
SlurmdPort=${SLURM_TEST_SLURMD_PORT:-6818}
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation=$STATE_DIR/ctld
SlurmdSpoolDir=$STATE_DIR/spool
SlurmctldPidFile=$STATE_DIR/slurmctld.pid
SlurmdPidFile=$STATE_DIR/slurmd.pid
SlurmctldLogFile=$STATE_DIR/slurmctld.log
SlurmdLogFile=$STATE_DIR/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
# Containers often forbid cgroups: track processes by parent pid, bind nothing.
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
MailProg=/bin/true
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
# Without a default, a job that asks for no memory is given the whole node's and
# jobs then run one at a time.
DefMemPerCPU=$((mem / cpus))
# A node that went down (e.g. slurmd restarted) comes back as soon as it registers.
ReturnToService=2
# Finished jobs stay visible to scontrol for 5 minutes (no accounting, no sacct).
MinJobAge=300
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
  # Read by slurmd/slurmstepd if present; make sure nothing asks for cgroups.
  cat >"$STATE_DIR/cgroup.conf" <<EOF
ConstrainCores=no
ConstrainRAMSpace=no
ConstrainSwapSpace=no
ConstrainDevices=no
EOF
  NODE=$host
}

node_state() {
  sinfo -h -N -n "$NODE" -o '%T' 2>/dev/null | head -n 1
}

start_all() {
  export SLURM_CONF=$CONF
  if pid_alive "$STATE_DIR/slurmctld.pid" slurmctld &&
    pid_alive "$STATE_DIR/slurmd.pid" slurmd; then
    log "already running in $STATE_DIR"
    echo "export SLURM_CONF=$CONF"
    return 0
  fi
  stop_all # half a cluster from a crashed start: begin again
  install_packages
  start_munge
  write_conf
  # A fresh cluster each time: no jobs, logs or job ids from an earlier run in this
  # STATE_DIR (-c alone forgets the jobs but not the next job id).
  rm -rf "$STATE_DIR/slurmctld.log" "$STATE_DIR/slurmd.log" "$STATE_DIR/ctld" "$STATE_DIR/spool"
  mkdir -p "$STATE_DIR/ctld" "$STATE_DIR/spool"
  local t0=$SECONDS
  # -c: cold start (clear saved state); both daemonize and write their pid files.
  "${SUDO[@]}" slurmctld -c -f "$CONF" 2>>"$STATE_DIR/slurmctld.log" ||
    cannot_run "slurmctld did not start"
  "${SUDO[@]}" slurmd -c -f "$CONF" -N "$NODE" 2>>"$STATE_DIR/slurmd.log" ||
    cannot_run "slurmd did not start"

  local state="" deadline=$((SECONDS + TIMEOUT))
  while [ $SECONDS -lt $deadline ]; do
    state=$(node_state || true)
    # Exactly "idle": "idle*" means slurmctld knows the node but slurmd is not
    # responding (yet).
    [ "$state" = idle ] && break
    # A daemon that exits right away (bad config, port in use) never comes up: stop
    # waiting instead of sitting out the timeout (after a grace period in which the
    # daemonized child may not have written its pid file yet).
    sleep 0.5
    [ $((SECONDS - t0)) -ge 3 ] || continue
    pid_alive "$STATE_DIR/slurmctld.pid" slurmctld || cannot_run "slurmctld exited (see its log above)"
    pid_alive "$STATE_DIR/slurmd.pid" slurmd || cannot_run "slurmd exited (see its log above)"
  done
  [ "$state" = idle ] ||
    cannot_run "node $NODE not idle after ${TIMEOUT} s (state: ${state:-unknown})"
  log "node $NODE idle after $((SECONDS - t0)) s ($(sinfo -V 2>/dev/null))"
  echo "export SLURM_CONF=$CONF"
}

case $cmd in
  start) start_all ;;
  stop) stop_all ;;
  *) usage ;;
esac
