#!/usr/bin/env bash
# The cluster bake on a real (one-node) Slurm, against the single-process bake:
#
#   deploy/slurm/test-local-slurm.sh [OCTABAKE]
#
# Starts a private munged + slurmctld + slurmd (local-cluster.sh), bakes the
# embedded bunny once with `octabake bake` and once with submit.sh (plan here, the
# tiles as a job array, the merge with afterok), and compares the two files byte
# for byte. Array task 1 fails on purpose on its first attempt
# (OCTASPLAT_TEST_FAIL_TASK) after one of its tiles: it requeues itself, its second
# attempt finishes, and only then does the merge run. Then a second array whose
# failed task does NOT requeue itself (OCTABAKE_MAX_REQUEUE=0) leaves the merge at
# DependencyNeverSatisfied, and requeue-failed.sh recovers it. Needs root and the
# Debian packages slurm-wlm and munge. Stops the daemons and deletes its files at
# the end (OCTASPLAT_TEST_KEEP=1 keeps the files).
#
# Knobs: OCTABAKE (the binary, or the first argument; default: octabake on PATH),
# OCTASPLAT_TEST_INPUT (default: assets/bunny.ply), OCTASPLAT_TEST_MEMORY (the bake's
# --memory; default 2M, small enough for many tiles of the bunny),
# OCTASPLAT_TEST_TIMEOUT (seconds to wait for each cluster bake; default 120).
set -euo pipefail

here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
# shellcheck source=deploy/slurm/local-cluster.sh
source "$here/local-cluster.sh"

fail() {
  echo "test-local-slurm: FAILED: $*" >&2
  exit 1
}
now() { date +%s.%N; }
secs() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.1f", b - a }'; }

octabake=${1:-${OCTABAKE:-octabake}}
case $octabake in */*) octabake=$(cd "$(dirname "$octabake")" && pwd)/$(basename "$octabake") ;; esac
command -v "$octabake" >/dev/null 2>&1 || fail "octabake not found: $octabake (pass its path or set OCTABAKE)"
input=${OCTASPLAT_TEST_INPUT:-$root/assets/bunny.ply}
[ -f "$input" ] || fail "no input $input"
memory=${OCTASPLAT_TEST_MEMORY:-2M}
timeout=${OCTASPLAT_TEST_TIMEOUT:-120}
local_slurm_check || fail "slurm-wlm and munge are needed (see above)"
# A job or shell of another Slurm must not leak into this one.
unset SLURM_JOB_ID SLURM_ARRAY_JOB_ID SLURM_ARRAY_TASK_ID SLURM_RESTART_COUNT SBATCH_PARTITION || true

t_start=$(now)
tmp=$(mktemp -d /tmp/octasplat-slurm.XXXXXX)
ok=0
cleanup() {
  local_slurm_stop || true
  if [ "$ok" != 1 ]; then
    echo "--- logs (the run failed; files in $tmp)" >&2
    tail -n 20 "$tmp"/work*/logs/*.out "$tmp"/work*/plan.log 2>/dev/null >&2 || true
    tail -n 20 "$tmp/slurm/log/slurmctld.log" >&2 2>/dev/null || true
  fi
  if [ "${OCTASPLAT_TEST_KEEP:-0}" = 1 ] || [ "$ok" != 1 ]; then
    echo "kept $tmp" >&2
  else
    rm -rf "$tmp"
  fi
}
trap cleanup EXIT
# A killed test still stops its daemons (the EXIT trap runs on the way out).
trap 'exit 130' INT
trap 'exit 143' TERM HUP

# 1. The single-process bake (plan + every tile in-process + merge).
t0=$(now)
"$octabake" bake "$input" -o "$tmp/single.osplat" --memory "$memory" --quiet >"$tmp/single.log" 2>&1 ||
  fail "octabake bake failed: $(tail -5 "$tmp/single.log")"
t_single=$(secs "$t0" "$(now)")

# 2. The one-node cluster.
t0=$(now)
local_slurm_start "$tmp/slurm" || fail "could not start the one-node Slurm"
t_cluster_up=$(secs "$t0" "$(now)")

# Field $2 of `scontrol show job -o JOB`: JobState=..., Reason=...
job_field() { scontrol show job -o "$1" 2>/dev/null | tr ' ' '\n' | sed -n "s/^$2=//p" | head -n 1; }

# Wait until the merge job ends; fail on anything but COMPLETED.
wait_merge() {
  local merge=$1 deadline state reason
  deadline=$(($(date +%s) + timeout))
  while :; do
    state=$(job_field "$merge" JobState)
    reason=$(job_field "$merge" Reason)
    case $state in
      COMPLETED) return 0 ;;
      FAILED | CANCELLED | TIMEOUT | OUT_OF_MEMORY | NODE_FAIL) fail "merge job $merge ended $state" ;;
    esac
    [ "${2:-}" = never-ok ] && [ "$reason" = DependencyNeverSatisfied ] && return 0
    [ "$reason" != DependencyNeverSatisfied ] || fail "merge job $merge: DependencyNeverSatisfied ($(job_field "$merge" Dependency))"
    [ "$(date +%s)" -lt "$deadline" ] || fail "merge job $merge still $state ($reason) after ${timeout}s: $(squeue -a 2>&1)"
    sleep 0.5
  done
}

# submit.sh with the test's knobs; sets n, tasks, array, merge.
submit() {
  local work=$1 out=$2
  shift 2
  TILES_PER_TASK=2 OCTABAKE_CPUS_PER_TASK=1 OCTABAKE_MEM_PER_TASK=1G OCTABAKE_MERGE_MEM=1G \
    OCTABAKE="$octabake" "$@" "$here/submit.sh" "$work" "$out" "$input" -- --memory "$memory" \
    >"$tmp/submit.out" 2>"$tmp/submit.err" || fail "submit.sh failed: $(tail -5 "$tmp/submit.err")"
  n=$(awk '$1 == "tiles" { print $2 }' "$tmp/submit.out")
  tasks=$(awk '$1 == "tasks" { print $2 }' "$tmp/submit.out")
  array=$(awk '$1 == "array" { print $2 }' "$tmp/submit.out")
  merge=$(awk '$1 == "merge" { print $2 }' "$tmp/submit.out")
  [ "$n" -ge 6 ] || fail "only $n tiles with --memory $memory; the test needs at least 6"
}

# 3. Plan + array + merge, task 1 failing once and requeueing itself.
t0=$(now)
submit "$tmp/work" "$tmp/cluster.osplat" env OCTASPLAT_TEST_FAIL_TASK=1
echo "cluster bake: $n tiles, $tasks tasks, array job $array, merge job $merge"
wait_merge "$merge"
t_cluster=$(secs "$t0" "$(now)")
log1="$tmp/work/logs/tiles-${array}_1.out"
grep -q "failing on purpose" "$log1" || fail "task 1 did not fail on purpose: $(cat "$log1")"
grep -q "requeueing" "$log1" || fail "task 1 did not requeue itself: $(cat "$log1")"
[ "$(job_field "${array}_1" Restarts)" = 1 ] || fail "task 1: Restarts=$(job_field "${array}_1" Restarts), expected 1"
for ((t = 0; t < tasks; t++)); do
  [ "$(job_field "${array}_$t" JobState)" = COMPLETED ] || fail "task $t: $(job_field "${array}_$t" JobState)"
done
cmp "$tmp/single.osplat" "$tmp/cluster.osplat" || fail "the cluster bake differs from the single-process bake"
echo "ok: task 1 failed, requeued itself (Restarts=1), the merge ran; same bytes as octabake bake"

# 4. A failure that is not requeued by the task: the merge is stuck until requeue-failed.sh.
t0=$(now)
submit "$tmp/work2" "$tmp/cluster2.osplat" env OCTASPLAT_TEST_FAIL_TASK=2 OCTABAKE_MAX_REQUEUE=0
wait_merge "$merge" never-ok
[ "$(job_field "${array}_2" JobState)" = FAILED ] || fail "task 2 of $array: $(job_field "${array}_2" JobState), expected FAILED"
echo "ok: task 2 of array $array FAILED; merge $merge: DependencyNeverSatisfied ($(job_field "$merge" Dependency))"
"$here/requeue-failed.sh" "$tmp/work2" >"$tmp/requeue.out" 2>&1 || fail "requeue-failed.sh: $(cat "$tmp/requeue.out")"
sed 's/^/  requeue-failed.sh: /' "$tmp/requeue.out"
wait_merge "$merge"
t_recover=$(secs "$t0" "$(now)")
cmp "$tmp/single.osplat" "$tmp/cluster2.osplat" || fail "the recovered cluster bake differs from the single-process bake"
echo "ok: after requeue-failed.sh the merge ran; same bytes as octabake bake"

ok=1
echo "timings: single-process bake ${t_single}s; cluster start ${t_cluster_up}s;" \
  "plan + array + merge with one self-requeue ${t_cluster}s; failed task + requeue-failed.sh ${t_recover}s;" \
  "total $(secs "$t_start" "$(now)")s ($n tiles, $tasks tasks, 2 tiles per task)"
