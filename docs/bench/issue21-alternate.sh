#!/bin/bash
# Issue 21's throughput check (BENCHMARKS.md): the bake bench's 10 M noisy torus, old and new
# bench binaries alternated twice; the bench's own line gives the bake's CPU seconds.
#   OLD=/tmp/bench-old NEW=/tmp/bench-new docs/bench/issue21-alternate.sh   (run from the repo root)
# Each binary: `cargo bench --workspace --bench bake --no-run`, then target/release/deps/bake-* copied.
set -u
: "${OLD:?old bench binary}" "${NEW:?new bench binary}"
cd bake
for r in 1 2; do for b in old new; do
  if [ $b = old ]; then B=$OLD; else B=$NEW; fi
  OCTABAKE_BENCH_10M=1 OCTABAKE_BENCH_OPEN3D=0 /usr/bin/time -f "%e %U %S %M" -o /tmp/issue21-bt.txt $B --bench torus-10000000 > /tmp/issue21-bo.txt 2>&1
  echo "$b round $r: $(grep '== noisy torus 10000000' /tmp/issue21-bo.txt | cut -c1-260) | time: $(cat /tmp/issue21-bt.txt)"
done; done
