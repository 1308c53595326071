#!/bin/bash
# Old and new binaries alternated on the same inputs (BENCHMARKS.md, "The restructuring of
# issue 19"): prints case, binary, round, wall s, CPU s (user + system), peak RSS kB; then
# whether the outputs are byte-equal. Usage:
#   OLD=/tmp/old/target/release NEW=target/release SHARED=../shared/data \
#   TORUS=torus1m.ply OUT=/tmp/alt docs/bench/issue19-alternate.sh
# TORUS is any 1 M-point PLY (the bench used a noisy torus, R = 1, r = 0.35).
set -eu
: "${OLD:?old binaries' directory}" "${NEW:?new binaries' directory}" "${TORUS:?a PLY}"
SHARED=${SHARED:-../shared/data}; OUT=${OUT:-/tmp/issue19-alternate}; mkdir -p "$OUT"
t() { local l=$1 b=$2 r=$3; shift 3
  /usr/bin/time -f "%e %U %S %M" -o "$OUT/t.txt" "$@" >/dev/null 2>"$OUT/err.txt" \
    || { echo "FAIL $l $b $r"; tail -3 "$OUT/err.txt"; return; }
  read -r w u s m <"$OUT/t.txt"
  printf "%-36s %-4s %d %8.2f %8.2f %9d\n" "$l" "$b" "$r" "$w" "$(echo "$u+$s" | bc)" "$m"; }
TE="--eye 2.2,1.6,2.4 --target 0,0,0"
AE="--eye 636000,848700,1400 --target 636600,849210,440"
"$NEW/octabake" bake "$TORUS" -o "$OUT/torus.osplat" -q >/dev/null
"$NEW/octabake" bake "$SHARED/lidar/autzen_trim.laz" -o "$OUT/autzen.osplat" -q >/dev/null
for r in 1 2 3; do for b in old new; do
  if [ $b = old ]; then D=$OLD; else D=$NEW; fi
  rm -rf "$OUT/w-$b" "$OUT/wa-$b"
  t "bake torus in core" $b $r "$D/octabake" bake "$TORUS" -o "$OUT/t-$b.osplat" -q
  t "bake torus --memory 96M (fresh work)" $b $r "$D/octabake" bake "$TORUS" -o "$OUT/tt-$b.osplat" -q --memory 96M --work "$OUT/w-$b"
  t "bake igea" $b $r "$D/octabake" bake "$SHARED/igea/igea.ply" -o "$OUT/igea-$b.osplat" -q
  t "bake autzen --memory 32M (fresh work)" $b $r "$D/octabake" bake "$SHARED/lidar/autzen_trim.laz" -o "$OUT/autzen-$b.osplat" -q --memory 32M --work "$OUT/wa-$b"
  t "play torus, world eye" $b $r "$D/octaplay" "$OUT/torus.osplat" --png "$OUT/q-$b.png" --size 640x360 $TE
  t "play torus, world eye, --level 1" $b $r "$D/octaplay" "$OUT/torus.osplat" --png "$OUT/q1-$b.png" --size 640x360 $TE --level 1
  t "play autzen, world eye" $b $r "$D/octaplay" "$OUT/autzen.osplat" --png "$OUT/qa-$b.png" --size 640x360 $AE
done; done
for f in t tt igea autzen; do cmp "$OUT/$f-old.osplat" "$OUT/$f-new.osplat" && echo "$f: cmp-equal"; done
# PNG bytes may differ with the encoder; the pixels are what is compared.
for f in q q1 qa; do python3 "$(dirname "$0")/png_pixels_equal.py" "$OUT/$f-old.png" "$OUT/$f-new.png"; done
