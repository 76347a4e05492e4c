#!/bin/bash
# A short Embree sitting (BENCHMARKS.md, "mini.sh"): the knot only, 2 threads, ROUNDS rounds; per
# round Embree default and robust, then each given binary of ours with its default (watertight)
# and Moeller intersectors on the same rays. Same output format as run.sh; summarise with
# `python3 benches/sitting/table.py OUTPUT` (add --median for per-round ratio medians).
#
# Usage: EMBREE_REF=... KNOT=knot1m.obj bash benches/sitting/mini.sh ROUNDS [PRTRACER_BINARY...]
set -euo pipefail
: "${EMBREE_REF:?set EMBREE_REF to the embree_ref binary}"
: "${KNOT:?set KNOT to knot1m.obj}"
ROUNDS=${1:-3}
shift || true
BINS=("$@")
[ ${#BINS[@]} -gt 0 ] || BINS=(target/release/prtracer)
KCAM="--eye 7.31058,4.82046,12.0338 --target 0.0903095,0.00694156,0 --up 0,1,0 --fov 45 --size 1024x768"
KL=-4.92377,15.0492,5.01408
for round in $(seq 1 "$ROUNDS"); do
  echo "### round $round mesh knot T 2 load $(cut -d' ' -f1 /proc/loadavg)"
  "$EMBREE_REF" "$KNOT" $KCAM --shadow-light $KL --incoherent 1000000 --seed 1 --threads 2 --bench 2>&1 | grep "^RESULT"
  "$EMBREE_REF" "$KNOT" $KCAM --shadow-light $KL --incoherent 1000000 --seed 1 --threads 2 --bench --robust 2>&1 \
    | grep "^RESULT" | sed "s/^RESULT/ROBUST/"
  for b in "${BINS[@]}"; do
    "$b" bench "$KNOT" $KCAM --light $KL --accel bvh-wide --threads 2 --json | sed "s/^/JSON /"
    "$b" bench "$KNOT" $KCAM --light $KL --accel bvh-wide --intersector moller --threads 2 --json | sed "s/^/JSON /"
  done
done
