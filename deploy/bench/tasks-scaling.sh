#!/usr/bin/env bash
# Tile-phase scaling from 1 to 2 concurrent tasks on one machine, and the merge's
# share of the total: the numbers behind BENCHMARKS.md "Cluster bake".
# Usage: deploy/bench/tasks-scaling.sh [POINTS] [MEMORY]   (default 4000000, 256M)
# Needs python3 with numpy (to write the input) and a release build of octabake.
set -euo pipefail
cd "$(dirname "$0")/../.."
N=${1:-4000000}
MEM=${2:-256M}
B=${OCTABAKE:-target/release/octabake}
[ -x "$B" ] || { echo "build first: cargo build --release -p octasplat-bake" >&2; exit 1; }
D=$(mktemp -d)
trap 'rm -rf "$D"' EXIT
python3 - "$D/in.ply" "$N" <<'PY'
import sys, numpy as np
path, n = sys.argv[1], int(sys.argv[2])
rng = np.random.default_rng(7)
R, r = 1.0, 0.35
out = []
got = 0
while got < n:
    m = 2 * (n - got)
    u = rng.random(m) * 2 * np.pi
    v = rng.random(m) * 2 * np.pi
    keep = rng.random(m) * (R + r) <= R + r * np.cos(v)
    u, v = u[keep][: n - got], v[keep][: n - got]
    out.append(np.stack([(R + r * np.cos(v)) * np.cos(u), (R + r * np.cos(v)) * np.sin(u), r * np.sin(v)], 1))
    got += len(u)
pts = np.concatenate(out).astype("<f4")
with open(path, "wb") as f:
    f.write(f"ply\nformat binary_little_endian 1.0\nelement vertex {n}\nproperty float x\nproperty float y\nproperty float z\nend_header\n".encode())
    f.write(pts.tobytes())
PY
now() { date +%s.%N; }
t0=$(now); "$B" plan "$D/in.ply" --work "$D/w1" --memory "$MEM" -q > "$D/plan.txt"; t1=$(now)
TILES=$(tail -1 "$D/plan.txt" | awk '{print $2}')
cp -r "$D/w1" "$D/w2"
echo "points $N, --memory $MEM: $TILES tiles; plan $(echo "$t1 - $t0" | bc) s"
t0=$(now); seq 0 $((TILES - 1)) | xargs -P 1 -I{} "$B" tile --work "$D/w1" --index {} --threads 1 -q > /dev/null; t1=$(now)
one=$(echo "$t1 - $t0" | bc)
t0=$(now); seq 0 $((TILES - 1)) | xargs -P 2 -I{} "$B" tile --work "$D/w2" --index {} --threads 1 -q > /dev/null; t1=$(now)
two=$(echo "$t1 - $t0" | bc)
t0=$(now); "$B" merge --work "$D/w1" -o "$D/a.osplat" -q > /dev/null; t1=$(now)
merge=$(echo "$t1 - $t0" | bc)
"$B" merge --work "$D/w2" -o "$D/b.osplat" -q > /dev/null
cmp "$D/a.osplat" "$D/b.osplat"
echo "tile phase: 1 task $one s, 2 tasks $two s, speed-up $(echo "scale=2; $one / $two" | bc)x"
echo "merge $merge s; share of the 2-task total: $(echo "scale=3; $merge / ($two + $merge)" | bc)"
echo "outputs of the 1- and 2-task runs: identical"
