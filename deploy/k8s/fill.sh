#!/usr/bin/env bash
# Print octabake-tiles-job.yaml with the plan's tile count filled in:
#
#   deploy/k8s/fill.sh N [TILES_PER_TASK [PARALLELISM]] | kubectl apply -f -
#
# N: the last line of the plan Job's log (`tiles N`). completions becomes
# ceil(N / TILES_PER_TASK) (default 1 tile per task); parallelism defaults to all.
set -euo pipefail
if [ "$#" -lt 1 ] || [ "$#" -gt 3 ]; then
  echo "usage: $0 N [TILES_PER_TASK [PARALLELISM]]" >&2
  exit 2
fi
n=$1 tpt=${2:-1}
for v in "$n" "$tpt"; do
  case $v in '' | *[!0-9]* | 0) echo "fill.sh: '$v' is not a positive integer" >&2; exit 2 ;; esac
done
tasks=$(((n + tpt - 1) / tpt))
par=${3:-$tasks}
awk -v n="$n" -v tpt="$tpt" -v tasks="$tasks" -v par="$par" '
  /# fill: tasks/        { sub(/completions: [0-9]+/, "completions: " tasks) }
  /# fill: parallelism/  { sub(/parallelism: [0-9]+/, "parallelism: " par) }
  next_value != ""       { sub(/value: "[0-9]+"/, "value: \"" next_value "\""); next_value = "" }
  /name: OCTABAKE_TILES # fill/ { next_value = n }
  /name: TILES_PER_TASK # fill/ { next_value = tpt }
  { print }
' "$(dirname "$0")/octabake-tiles-job.yaml"
