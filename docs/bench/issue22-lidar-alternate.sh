#!/bin/bash
# Issue 22, real lidar tiled: old and new octabake binaries alternated on a replicated
# lidar tile and a torus of the same size, at the same --memory, CPU seconds.
#   docs/bench/issue22-lidar-alternate.sh DIR ROUNDS BIN...   (each BIN as name=path)
# DIR must hold autzen5x4.laz (octabake-replicate ../shared/data/lidar/autzen_trim.laz
# autzen5x4.laz 5 4) and torus2m.ply (docs/bench/torus-ply.py 2200000 torus2m.ply).
# Prints one line per run: input binary wall user sys maxrss_kB tiles halo.
set -euo pipefail
dir=$1; rounds=$2; shift 2
memory=${MEMORY:-256M}
cd "$dir"
for r in $(seq 1 "$rounds"); do
  for input in autzen5x4.laz torus2m.ply; do
    for b in "$@"; do
      name=${b%%=*}; bin=${b#*=}
      out=out-$name-${input%%.*}.osplat
      /usr/bin/time -f "%e %U %S %M" -o time.txt "$bin" bake "$input" -o "$out" --memory "$memory" > log.txt 2>&1
      halo=$(grep -o "[0-9]* tiles ([0-9]* already baked), halo [0-9.]* %" log.txt | sed 's/ (0 already baked)//' || true)
      echo "round $r $input $name $(cat time.txt) $halo"
    done
  done
done
