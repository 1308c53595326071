#!/usr/bin/env bash
# After a task of the tile array failed for good (it used up OCTABAKE_MAX_REQUEUE, or
# was killed for time or memory): requeue the failed tasks and let the waiting merge
# run once they succeed.
#
#   deploy/slurm/requeue-failed.sh WORK
#
# WORK is the work directory given to submit.sh (it recorded the job ids in
# WORK/slurm-jobs). Raise the task's --mem or --time first if that is why it failed:
#   scontrol update JobId=ARRAY_TASK TimeLimit=04:00:00 MinMemoryNode=16G
# Why the dependency is re-set: in Slurm 22.05, once a task of the array ends FAILED,
# the merge's `afterok:ARRAY` shows DependencyNeverSatisfied and stays so even after
# the task is requeued and succeeds; re-setting it to `afterok:ARRAY_0:ARRAY_1:...`
# (every task by its own id) is evaluated afresh.
set -euo pipefail
[ "$#" -eq 1 ] || { echo "usage: $0 WORK" >&2; exit 2; }
work=$1
jobs_file="$work/slurm-jobs"
[ -f "$jobs_file" ] || { echo "requeue-failed.sh: no $jobs_file (was WORK submitted with submit.sh?)" >&2; exit 1; }
array=$(awk '$1 == "array" { print $2 }' "$jobs_file")
merge=$(awk '$1 == "merge" { print $2 }' "$jobs_file")
tasks=$(awk '$1 == "tasks" { print $2 }' "$jobs_file")

# The tasks that ended without success, as slurmctld still remembers them (finished
# jobs are kept for MinJobAge, 300 s by default; after that, resubmit with submit.sh:
# finished tiles are skipped).
failed=$(scontrol show job "$array" -o 2>/dev/null | awk '
  /JobState=(FAILED|TIMEOUT|NODE_FAIL|OUT_OF_MEMORY|CANCELLED|BOOT_FAIL|DEADLINE)/ {
    for (i = 1; i <= NF; i++) if ($i ~ /^ArrayTaskId=/) { sub(/^ArrayTaskId=/, "", $i); print $i }
  }')
if [ -z "$failed" ]; then
  echo "requeue-failed.sh: no failed task of array $array" >&2
else
  for t in $failed; do
    echo "requeue ${array}_$t"
    scontrol requeue "${array}_$t"
  done
fi

deps="afterok"
for ((t = 0; t < tasks; t++)); do deps+=":${array}_$t"; done
state=$(scontrol show job "$merge" -o 2>/dev/null | sed -n 's/.*JobState=\([A-Z_]*\).*/\1/p')
if [ "$state" = PENDING ]; then
  echo "merge $merge: dependency $deps"
  scontrol update JobId="$merge" Dependency="$deps"
else
  # The merge is gone (cancelled, or forgotten by slurmctld): submit a new one.
  here=$(cd "$(dirname "$0")" && pwd)
  OCTABAKE_OUT=$(awk '$1 == "out" { sub(/^out /, ""); print }' "$jobs_file")
  OCTABAKE=$(awk '$1 == "octabake" { sub(/^octabake /, ""); print }' "$jobs_file")
  OCTABAKE_WORK=$(cd "$work" && pwd)
  export OCTABAKE OCTABAKE_OUT OCTABAKE_WORK
  merge=$(sbatch --parsable --dependency="$deps" --output="$work/logs/merge-%j.out" \
    "$here/octabake-merge.sbatch")
  merge=${merge%%;*}
  echo "merge $merge (new)"
  sed -i "s/^merge .*/merge $merge/" "$jobs_file"
fi
