# shellcheck shell=bash
# A throw-away one-node Slurm on this machine, for tests: a private munged and
# slurmctld + slurmd from Debian's slurm-wlm (22.05), every state, spool, log,
# socket and pid file under one directory, nothing system-wide touched (no
# /etc/slurm, no /etc/munge, no systemd). Source it, then:
#
#   local_slurm_start DIR     # starts munged, slurmctld and slurmd; exports SLURM_CONF
#   local_slurm_stop          # stops what local_slurm_start started (safe to call twice)
#
# Needs root (slurmd runs jobs as their user) and the packages slurm-wlm and munge.
# Knobs (environment): LOCAL_SLURM_PORT (slurmctld's port, slurmd uses the next one;
# default: the first free pair from 16817), LOCAL_SLURM_CPUS (default: nproc),
# LOCAL_SLURM_MEM_MB (the node's RealMemory; default: 80 % of MemTotal).

local_slurm_die() {
  echo "local-cluster: $*" >&2
  return 1
}

# The packages' binaries, or a clear message naming what is missing.
local_slurm_check() {
  local missing=() b
  for b in munged mungekey slurmctld slurmd sbatch squeue scontrol sinfo; do
    command -v "$b" >/dev/null 2>&1 || [ -x "/usr/sbin/$b" ] || missing+=("$b")
  done
  if [ "${#missing[@]}" -gt 0 ]; then
    local_slurm_die "missing ${missing[*]}: install the Debian packages with
  apt-get install -y slurm-wlm munge
(the test starts a private one-node Slurm from them; nothing needs to be configured)"
    return 1
  fi
  [ "$(id -u)" = 0 ] || { local_slurm_die "must run as root (slurmd starts the jobs as their user)"; return 1; }
}

# True when nothing listens on TCP port $1 of 127.0.0.1.
local_slurm_port_free() {
  ! (exec 3<>"/dev/tcp/127.0.0.1/$1") 2>/dev/null
}

local_slurm_start() {
  local dir=$1
  local_slurm_check || return 1
  PATH="/usr/sbin:$PATH"
  mkdir -p "$dir"
  dir=$(cd "$dir" && pwd)
  LOCAL_SLURM_DIR=$dir
  local host port cpus mem
  host=$(hostname -s)
  port=${LOCAL_SLURM_PORT:-}
  if [ -z "$port" ]; then
    port=16817
    while ! local_slurm_port_free "$port" || ! local_slurm_port_free $((port + 1)); do
      port=$((port + 2))
      [ "$port" -lt 16917 ] || { local_slurm_die "no free port pair in 16817..16916"; return 1; }
    done
  fi
  cpus=${LOCAL_SLURM_CPUS:-$(nproc)}
  mem=${LOCAL_SLURM_MEM_MB:-$(awk '/^MemTotal:/ { printf "%d", $2 / 1024 * 0.8 }' /proc/meminfo)}

  mkdir -p "$dir/munge" "$dir/state" "$dir/spool" "$dir/log" "$dir/run"
  chmod 700 "$dir/munge"
  # munged refuses a key or socket directory that others can write; this one is private.
  mungekey --create --keyfile "$dir/munge/munge.key" --force >/dev/null 2>&1 ||
    { dd if=/dev/urandom of="$dir/munge/munge.key" bs=1 count=1024 2>/dev/null; chmod 600 "$dir/munge/munge.key"; }
  munged --force --socket "$dir/munge/munge.socket" --key-file "$dir/munge/munge.key" \
    --pid-file "$dir/munge/munged.pid" --log-file "$dir/munge/munged.log" \
    --seed-file "$dir/munge/munged.seed" ||
    { local_slurm_die "munged did not start; see $dir/munge/munged.log"; return 1; }

  cat >"$dir/slurm.conf" <<EOF
ClusterName=octasplat-test
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$port
SlurmdPort=$((port + 1))
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
# cred_expire also sets how long a requeued job waits before it may start again
# (default 120 s); short here so that the requeue test is quick.
AuthInfo=socket=$dir/munge/munge.socket,cred_expire=${LOCAL_SLURM_CRED_EXPIRE:-10}
CredType=cred/munge
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool/%n
SlurmctldPidFile=$dir/run/slurmctld.pid
SlurmdPidFile=$dir/run/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
MpiDefault=none
SwitchType=switch/none
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
ReturnToService=2
# Quick turnaround for a test cluster: schedule at once, forget finished jobs late.
SchedulerParameters=sched_interval=1,bf_interval=1
MinJobAge=600
KillWait=5
InactiveLimit=0
# Requeue allowed (the default), never kill a job whose dependency failed, so that
# requeueing the failed task can still satisfy it (see deploy/slurm/README.md).
JobRequeue=1
DefMemPerCPU=512
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=test Nodes=$host Default=YES MaxTime=INFINITE State=UP OverSubscribe=NO
EOF
  export SLURM_CONF="$dir/slurm.conf"
  slurmctld -f "$SLURM_CONF" ||
    { local_slurm_die "slurmctld did not start; see $dir/log/slurmctld.log"; return 1; }
  slurmd -f "$SLURM_CONF" ||
    { local_slurm_die "slurmd did not start; see $dir/log/slurmd.log"; return 1; }

  for _ in $(seq 1 60); do
    if sinfo -h -N -o '%T' 2>/dev/null | grep -qxE '(idle|mixed|allocated)'; then
      return 0
    fi
    sleep 0.5
  done
  local_slurm_die "the node did not come up in 30 s: $(sinfo -N 2>&1 | tail -3)
slurmctld log: $(tail -5 "$dir/log/slurmctld.log" 2>/dev/null)
slurmd log: $(tail -5 "$dir/log/slurmd.log" 2>/dev/null)"
  return 1
}

# Kill the daemon whose pid file is $1 and wait for it to go.
local_slurm_kill_pidfile() {
  local f=$1 pid
  [ -s "$f" ] || return 0
  pid=$(cat "$f")
  kill "$pid" 2>/dev/null || return 0
  for _ in $(seq 1 50); do
    kill -0 "$pid" 2>/dev/null || return 0
    sleep 0.1
  done
  kill -9 "$pid" 2>/dev/null || true
}

local_slurm_stop() {
  [ -n "${LOCAL_SLURM_DIR:-}" ] || return 0
  local dir=$LOCAL_SLURM_DIR
  # Jobs first, so that slurmd does not leave their steps behind.
  scancel --quiet --user="$(id -un)" 2>/dev/null || true
  local_slurm_kill_pidfile "$dir/run/slurmd.pid"
  local_slurm_kill_pidfile "$dir/run/slurmctld.pid"
  local_slurm_kill_pidfile "$dir/munge/munged.pid"
  LOCAL_SLURM_DIR=
}
