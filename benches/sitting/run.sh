#!/bin/bash
# One Embree sitting (BENCHMARKS.md, "Wide BVH, second sitting"): for each mesh and thread count,
# Embree first, then every accelerator of ours on the same rays; $ROUNDS rounds (default 2). Output: embree_ref's
# RESULT lines (ROBUST for its robust mode) and `prtracer bench --json` lines, headed by "### round R mesh M T N load L".
# Summarise with: python3 benches/sitting/table.py OUTPUT
#
# Needs: EMBREE_REF = the embree_ref binary (../shared/tools/embree_ref/build.sh),
#        KNOT = knot1m.obj (../shared/tools/embree_ref/gen_knot.py KNOT),
#        BUNNY = stanford-bunny.obj (default: ../shared/models/stanford-bunny/stanford-bunny.obj),
#        PRTRACER = our binary (default: target/release/prtracer),
#        ROUNDS = rounds (default 2).
set -euo pipefail
: "${EMBREE_REF:?set EMBREE_REF to the embree_ref binary}"
: "${KNOT:?set KNOT to knot1m.obj}"
BUNNY=${BUNNY:-../shared/models/stanford-bunny/stanford-bunny.obj}
B=${PRTRACER:-target/release/prtracer}
KCAM="--eye 7.31058,4.82046,12.0338 --target 0.0903095,0.00694156,0 --up 0,1,0 --fov 45 --size 1024x768"
KL=-4.92377,15.0492,5.01408
BCAM="--eye 0.163337,0.230272,0.298759 --target -0.0168405,0.110154,-0.001537 --up 0,1,0 --fov 45 --size 1024x768"
BL=-0.141964,0.485524,0.123586
for round in $(seq 1 "${ROUNDS:-2}"); do
  for mesh in knot bunny; do
    if [ $mesh = knot ]; then M=$KNOT; CAM=$KCAM; L=$KL; else M=$BUNNY; CAM=$BCAM; L=$BL; fi
    for T in 1 2; do
      echo "### round $round mesh $mesh T $T load $(cut -d' ' -f1 /proc/loadavg)"
      "$EMBREE_REF" "$M" $CAM --shadow-light $L --incoherent 1000000 --seed 1 --threads $T --bench 2>&1 | grep "^RESULT"
      # Embree's robust mode (watertight Pluecker triangle test, robust node test): the like-for-like
      # reference for our default watertight intersector.
      "$EMBREE_REF" "$M" $CAM --shadow-light $L --incoherent 1000000 --seed 1 --threads $T --bench --robust 2>&1 \
        | grep "^RESULT" | sed "s/^RESULT/ROBUST/"
      for a in bvh bvh-obvhs bvh-wide; do
        "$B" bench "$M" $CAM --light $L --accel $a --threads $T --json | sed "s/^/JSON /"
      done
      # Moeller-Trumbore, the like-for-like match of Embree's default (non-robust) mode.
      "$B" bench "$M" $CAM --light $L --accel bvh-wide --intersector moller --threads $T --json | sed "s/^/JSON /"
      # Leaf clusters forced off and on (the default builds over clusters of 16 from 10^6 primitives).
      "$B" bench "$M" $CAM --light $L --accel bvh-wide --bvh-leaf-cluster 1 --threads $T --json | sed "s/^/JSON /"
      "$B" bench "$M" $CAM --light $L --accel bvh-wide --bvh-leaf-cluster 16 --threads $T --json | sed "s/^/JSON /"
      PRT_WIDE_ISA=sse4 "$B" bench "$M" $CAM --light $L --accel bvh-wide --threads $T --json | sed "s/^/JSON /"
    done
  done
done
