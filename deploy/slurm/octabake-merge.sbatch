#!/bin/bash
# The merge job: writes the .osplat file from the finished tiles. submit.sh submits it
# with --dependency=afterok:<the array job>. `octabake merge` names any missing tile
# and refuses to write a partial file (non-zero exit).
#SBATCH --job-name=octabake-merge
#SBATCH --cpus-per-task=1
#SBATCH --mem=4G
#SBATCH --time=01:00:00
#SBATCH --requeue
#SBATCH --open-mode=append
#
# Environment: OCTABAKE_WORK (the work directory), OCTABAKE_OUT (the .osplat to write),
# OCTABAKE (the binary; default: octabake on PATH).
set -euo pipefail
: "${OCTABAKE_WORK:?OCTABAKE_WORK (the work directory) is not set; submit with submit.sh}"
: "${OCTABAKE_OUT:?OCTABAKE_OUT (the output .osplat) is not set; submit with submit.sh}"
echo "$(date +%T) merge $OCTABAKE_WORK -> $OCTABAKE_OUT"
"${OCTABAKE:-octabake}" merge --work "$OCTABAKE_WORK" -o "$OCTABAKE_OUT"
echo "$(date +%T) merge done"
