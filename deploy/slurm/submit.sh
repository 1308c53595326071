#!/usr/bin/env bash
# Bake on a Slurm cluster: plan here, the tiles as a job array, the merge as a job
# that waits for the array (afterok). WORK must be on a file system that every node
# sees at the same path.
#
#   deploy/slurm/submit.sh WORK OUT.osplat INPUT... [-- PLAN_OPTIONS...]
#
# PLAN_OPTIONS go to `octabake plan` (for example --memory 16G --k 24). Prints
# `tiles N`, `tasks T`, `array JOBID` and `merge JOBID`, one per line, on stdout.
# Knobs (environment; README.md beside this file says more):
#   OCTABAKE                 the octabake binary, as the nodes see it (default: octabake on PATH)
#   TILES_PER_TASK           tiles per array task (default 1)
#   OCTABAKE_PARALLEL        most array tasks running at once (the %P of --array; default: all)
#   OCTABAKE_MEM_PER_TASK    --mem of each array task (default: the script's #SBATCH, 8G)
#   OCTABAKE_CPUS_PER_TASK   --cpus-per-task of each array task (default 4); also its --threads
#   OCTABAKE_TIME            --time of each array task (default 02:00:00)
#   OCTABAKE_MERGE_MEM       --mem of the merge (default 4G)
#   OCTABAKE_MERGE_TIME      --time of the merge (default 01:00:00)
#   OCTABAKE_MAX_REQUEUE     how often a failing task requeues itself (default 2)
#   OCTABAKE_SBATCH_ARGS     more sbatch options for both jobs, split on spaces (e.g. "-p big -A proj")
#   OCTABAKE_LOGS            where the jobs' logs go (default WORK/logs)
set -euo pipefail

usage() {
  echo "usage: $0 WORK OUT.osplat INPUT... [-- PLAN_OPTIONS...]" >&2
  exit 2
}
[ "$#" -ge 3 ] || usage
here=$(cd "$(dirname "$0")" && pwd)
abs() { case $1 in /*) printf '%s\n' "$1" ;; *) printf '%s\n' "$PWD/$1" ;; esac; }

work=$(abs "$1")
out=$(abs "$2")
shift 2
inputs=()
while [ "$#" -gt 0 ] && [ "$1" != "--" ]; do
  inputs+=("$(abs "$1")")
  shift
done
[ "${#inputs[@]}" -gt 0 ] || usage
[ "$#" -eq 0 ] || shift # the --
plan_options=("$@")

octabake=${OCTABAKE:-octabake}
case $octabake in */*) octabake=$(abs "$octabake") ;; esac
command -v "$octabake" >/dev/null 2>&1 || { echo "submit.sh: octabake not found: $octabake (set OCTABAKE)" >&2; exit 1; }
command -v sbatch >/dev/null 2>&1 || { echo "submit.sh: sbatch not found (is this a Slurm login node?)" >&2; exit 1; }
tpt=${TILES_PER_TASK:-1}
case $tpt in '' | *[!0-9]* | 0) echo "submit.sh: TILES_PER_TASK must be a positive integer, not '$tpt'" >&2; exit 2 ;; esac

# 1. The counting pass, here (it streams the inputs once; its memory is the histogram).
mkdir -p "$work"
plan_log="$work/plan.log"
"$octabake" plan "${inputs[@]}" --work "$work" "${plan_options[@]}" | tee "$plan_log" >&2
n=$(awk '$1 == "tiles" { n = $2 } END { print n }' "$plan_log")
case $n in '' | *[!0-9]* | 0) echo "submit.sh: octabake plan printed no 'tiles N' line (see $plan_log)" >&2; exit 1 ;; esac
tasks=$(((n + tpt - 1) / tpt))
parallel=${OCTABAKE_PARALLEL:-$tasks}

logs=${OCTABAKE_LOGS:-$work/logs}
mkdir -p "$logs"
extra=()
# shellcheck disable=SC2206 # split on purpose: a list of options
[ -z "${OCTABAKE_SBATCH_ARGS:-}" ] || extra=($OCTABAKE_SBATCH_ARGS)
array_opts=()
[ -z "${OCTABAKE_MEM_PER_TASK:-}" ] || array_opts+=("--mem=$OCTABAKE_MEM_PER_TASK")
[ -z "${OCTABAKE_CPUS_PER_TASK:-}" ] || array_opts+=("--cpus-per-task=$OCTABAKE_CPUS_PER_TASK")
[ -z "${OCTABAKE_TIME:-}" ] || array_opts+=("--time=$OCTABAKE_TIME")
merge_opts=()
[ -z "${OCTABAKE_MERGE_MEM:-}" ] || merge_opts+=("--mem=$OCTABAKE_MERGE_MEM")
[ -z "${OCTABAKE_MERGE_TIME:-}" ] || merge_opts+=("--time=$OCTABAKE_MERGE_TIME")

# The jobs get submit.sh's environment (sbatch's default --export=ALL).
export OCTABAKE="$octabake" OCTABAKE_WORK="$work" OCTABAKE_OUT="$out" OCTABAKE_TILES="$n" TILES_PER_TASK="$tpt"

# 2. The tiles: one array task per TILES_PER_TASK tiles, at most OCTABAKE_PARALLEL at once.
array=$(sbatch --parsable "${extra[@]}" "${array_opts[@]}" \
  --array="0-$((tasks - 1))%$parallel" \
  --output="$logs/tiles-%A_%a.out" \
  "$here/octabake-array.sbatch")
array=${array%%;*} # --parsable prints "id" or "id;cluster"

# 3. The merge, once every task of the array has ended with exit 0.
merge=$(sbatch --parsable "${extra[@]}" "${merge_opts[@]}" \
  --dependency="afterok:$array" \
  --output="$logs/merge-%j.out" \
  "$here/octabake-merge.sbatch")
merge=${merge%%;*}

# For requeue-failed.sh (written by rename, like every artefact in WORK).
printf 'tiles %s\ntasks %s\narray %s\nmerge %s\nout %s\noctabake %s\n' \
  "$n" "$tasks" "$array" "$merge" "$out" "$octabake" >"$work/slurm-jobs.tmp"
mv "$work/slurm-jobs.tmp" "$work/slurm-jobs"

echo "tiles $n"
echo "tasks $tasks"
echo "array $array"
echo "merge $merge"
