#!/bin/bash
# One task of the tile array: bakes tiles task*TILES_PER_TASK .. min(N, (task+1)*TILES_PER_TASK)-1
# of the work directory that `octabake plan` made. Submitted by submit.sh, which sets
# the environment below; see README.md beside this file for every knob.
#
# Defaults, overridden by submit.sh's environment (OCTABAKE_MEM_PER_TASK,
# OCTABAKE_TIME, OCTABAKE_CPUS_PER_TASK) or by any sbatch option on the command line:
#SBATCH --job-name=octabake-tiles
#SBATCH --cpus-per-task=4
#SBATCH --mem=8G
#SBATCH --time=02:00:00
#SBATCH --requeue
#SBATCH --open-mode=append
#
# Environment:
#   OCTABAKE_WORK        the work directory (shared file system), required
#   OCTABAKE_TILES       N, the plan's tile count, required
#   TILES_PER_TASK       tiles baked one after the other by each task (default 1)
#   OCTABAKE             the octabake binary (default: octabake on PATH)
#   OCTABAKE_THREADS     --threads per tile (default: the task's CPUs)
#   OCTABAKE_MAX_REQUEUE how often a failing task requeues itself (default 2; 0: never)
#   OCTASPLAT_TEST_FAIL_TASK  tests only: the array index that fails on its first attempt
set -euo pipefail

: "${OCTABAKE_WORK:?OCTABAKE_WORK (the work directory) is not set; submit with submit.sh}"
: "${OCTABAKE_TILES:?OCTABAKE_TILES (the plan tile count) is not set; submit with submit.sh}"
: "${SLURM_ARRAY_TASK_ID:?not an array task: submit with sbatch --array (see submit.sh)}"
octabake=${OCTABAKE:-octabake}
tpt=${TILES_PER_TASK:-1}
task=$SLURM_ARRAY_TASK_ID
restarts=${SLURM_RESTART_COUNT:-0}
max_requeue=${OCTABAKE_MAX_REQUEUE:-2}
threads=${OCTABAKE_THREADS:-${SLURM_CPUS_PER_TASK:-1}}

first=$((task * tpt))
end=$(((task + 1) * tpt))
[ "$end" -le "$OCTABAKE_TILES" ] || end=$OCTABAKE_TILES
if [ "$first" -ge "$end" ]; then
  echo "task $task: no tiles (N=$OCTABAKE_TILES, $tpt per task); nothing to do"
  exit 0
fi

# The tiles of this task, one after the other. `octabake tile` skips a finished tile
# and writes each result atomically, so a requeued task redoes only what is missing.
bake_tiles() {
  local i
  for ((i = first; i < end; i++)); do
    echo "$(date +%T) task $task (attempt $((restarts + 1))): tile $i"
    "$octabake" tile --work "$OCTABAKE_WORK" --index "$i" --threads "$threads" || return
    # The test's fault switch: fail after the task's first tile, on the first attempt only.
    if [ "${OCTASPLAT_TEST_FAIL_TASK:-}" = "$task" ] && [ "$restarts" = 0 ]; then
      echo "task $task: failing on purpose (OCTASPLAT_TEST_FAIL_TASK=$task, first attempt)" >&2
      return 75
    fi
  done
}

status=0
bake_tiles || status=$?
if [ "$status" = 0 ]; then
  echo "$(date +%T) task $task: tiles $first..$((end - 1)) done"
  exit 0
fi

# A failed task requeues ITSELF while it still runs. Slurm 22.05 marks an afterok
# dependency on an array as never satisfiable as soon as one task ends FAILED, and a
# later `scontrol requeue` of that task does not undo it: the merge would wait forever.
# A task requeued before it ends is never FAILED, so the merge still runs once the
# requeued attempt succeeds. (Requeued jobs wait about AuthInfo cred_expire, 2 min by
# default, before they may start again.)
if [ "$restarts" -lt "$max_requeue" ]; then
  job="${SLURM_ARRAY_JOB_ID:-$SLURM_JOB_ID}_$task"
  echo "task $task: exit $status on attempt $((restarts + 1)); requeueing $job" >&2
  if scontrol requeue "$job"; then
    # Slurm ends this attempt; the state is REQUEUED, not FAILED.
    exit "$status"
  fi
  echo "task $task: scontrol requeue $job failed" >&2
fi
echo "task $task: exit $status after $((restarts + 1)) attempts; giving up (see README.md: resubmitting failed tasks)" >&2
exit "$status"
