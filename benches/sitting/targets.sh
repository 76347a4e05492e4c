#!/bin/bash
# The targets sitting of issue 21 (BENCHMARKS.md, "Targets sitting"): whole renders against
# Mitsuba 3 (llvm variant, `direct` integrator) at equal spp and error on three scenes — a small
# diffuse one, a 1 M-triangle mesh and an interior of Sponza — and `prtracer bench` against
# Intel Embree 3.13 on the same rays of Sponza's interior and the knot. Everything is set up here:
# the release build, Mitsuba's venv (tools/mitsuba/setup.sh), the scenes (written to OUT_DIR).
# Then: python3 benches/sitting/targets_table.py OUT_DIR > OUT_DIR/table.md
#
# Usage: bash benches/sitting/targets.sh OUT_DIR
#   EMBREE_REF  the embree_ref binary; unset: built from EMBREE_SRC (default ../shared/tools/embree_ref,
#               its build.sh installs libembree-dev 3.13) into <target>/embree_ref/; without either
#               the Embree half is skipped, with a message
#   KNOT        knot1m.obj (default OUT_DIR/knot1m.obj, written by GEN_KNOT when missing)
#   GEN_KNOT    default ../shared/tools/embree_ref/gen_knot.py
#   SPONZA      default ../shared/models/sponza-dabrovic/sponza.obj
#   ROUNDS      interleaved rounds (default 3); SIZE (default 256x256); REF_SPP Mitsuba's reference
#               spp (default 4096); UNIFORM prtracer's N of N×N (default 1,2,4,8) against Mitsuba's
#               N² spp
#   ONLY        a subset of "small knot sponza embree" (default all)
set -euo pipefail
OUT=${1:?usage: targets.sh OUT_DIR}
mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)
ROUNDS=${ROUNDS:-3}
SIZE=${SIZE:-256x256}
REF_SPP=${REF_SPP:-4096}
UNIFORM=${UNIFORM:-1,2,4,8}
ONLY=${ONLY:-small knot sponza embree}
SPONZA=${SPONZA:-../shared/models/sponza-dabrovic/sponza.obj}
GEN_KNOT=${GEN_KNOT:-../shared/tools/embree_ref/gen_knot.py}
KNOT=${KNOT:-$OUT/knot1m.obj}
want() { case " $ONLY " in *" $1 "*) return 0 ;; *) return 1 ;; esac; }

cargo build --release --quiet
TARGET=${CARGO_TARGET_DIR:-target}
B=$TARGET/release/prtracer
MITSUBA_SPP=$(python3 -c "import sys; print(','.join(str(int(n)**2) for n in sys.argv[1].split(',')))" "$UNIFORM")

# Cameras and lights: the knot's is the Embree sittings' (run.sh); Sponza's the interior of ab.sh.
KNOT_EYE=7.31058,4.82046,12.0338 KNOT_TARGET=0.0903095,0.00694156,0 KNOT_FOV=45 KNOT_LIGHT=-4.92377,15.0492,5.01408
SP_EYE=0,3,0 SP_TARGET=5,3,0 SP_FOV=60 SP_LIGHT=0,8,0

if [ ! -f "$KNOT" ] && { want knot || want embree; }; then
  python3 "$GEN_KNOT" "$KNOT"
fi

if want small || want knot || want sponza; then
  bash tools/mitsuba/setup.sh
  PY=${PRTRACER_MITSUBA_PYTHON:-$TARGET/mitsuba-venv/bin/python}
  [ -x "$PY" ] || PY=$PWD/$PY
  # A scene description for tools/mitsuba (its README): the OBJ flat-shaded (its normals dropped)
  # with one grey Lambertian material (Mitsuba's reader needs a usemtl; the vertices and faces are
  # the file's own).
  describe() { # NAME OBJ EYE TARGET FOV LIGHT INTENSITY
    python3 - "$OUT/scenes/$1" "$2" "$3" "$4" "$5" "$6" "$7" "$SIZE" <<'EOF'
import json, os, sys
d, obj, eye, target, fov, light, intensity, size = sys.argv[1:]
os.makedirs(d, exist_ok=True)
with open(os.path.join(d, "grey.mtl"), "w") as f:
    f.write("newmtl grey\nKd 0.5 0.5 0.5\nKs 0 0 0\nillum 1\n")
with open(os.path.join(d, "scene.obj"), "w") as f, open(obj) as src:
    f.write("mtllib grey.mtl\nusemtl grey\n")
    for line in src:
        if line.startswith(("mtllib", "usemtl", "vn")):
            continue
        if line.startswith("f "):  # flat faces: Sponza's normals include zero vectors Mitsuba refuses
            line = "f " + " ".join(c.split("/")[0] + ("/" + c.split("/")[1] if c.count("/") and c.split("/")[1] else "")
                                  for c in line.split()[1:]) + "\n"
        f.write(line)
v = lambda s: [float(x) for x in s.split(",")]  # noqa: E731
w, h = (int(x) for x in size.split("x"))
desc = {"camera": {"eye": v(eye), "target": v(target), "up": [0, 1, 0], "fov": float(fov), "width": w, "height": h},
        "obj": "scene.obj", "point_lights": [{"position": v(light), "intensity": [float(intensity)] * 3}]}
with open(os.path.join(d, "scene.json"), "w") as f:
    json.dump(desc, f, indent=1)
EOF
  }
  if want small; then
    # The point-light case of tests/mitsuba.rs: a flat-shaded diffuse sphere (2,304 triangles) on a square.
    PRTRACER_MITSUBA_KEEP="$OUT/scenes" cargo test --release --quiet --test mitsuba point_light >/dev/null
    mkdir -p "$OUT/scenes/small" && cp "$OUT/scenes/point/"* "$OUT/scenes/small/"
  fi
  want knot && describe knot "$KNOT" $KNOT_EYE $KNOT_TARGET $KNOT_FOV $KNOT_LIGHT 300
  want sponza && describe sponza "$SPONZA" $SP_EYE $SP_TARGET $SP_FOV $SP_LIGHT 100
  for s in small knot sponza; do
    want $s || continue
    "$PY" tools/mitsuba/time_to_error.py "$OUT/scenes/$s/scene.json" --out-dir "$OUT/tte-$s" --python "$PY" \
      --prtracer "$B" --size "$SIZE" --rounds "$ROUNDS" --reference-spp "$REF_SPP" \
      --mitsuba-spp "$MITSUBA_SPP" --uniform "$UNIFORM" --title "$s"
  done
fi

EMBREE_SRC=${EMBREE_SRC:-../shared/tools/embree_ref}
if want embree && [ -z "${EMBREE_REF:-}" ] && [ -f "$EMBREE_SRC/build.sh" ]; then
  EMBREE_REF_OUT=$(cd "$TARGET" && pwd)/embree_ref
  EMBREE_REF_OUT=$EMBREE_REF_OUT bash "$EMBREE_SRC/build.sh" >/dev/null && EMBREE_REF=$EMBREE_REF_OUT/embree_ref
fi
if want embree; then
  if [ -z "${EMBREE_REF:-}" ]; then
    echo "targets.sh: no EMBREE_REF and no $EMBREE_SRC/build.sh: the Embree half is skipped" >&2
  else
    {
      for round in $(seq 1 "$ROUNDS"); do
        for mesh in sponza knot; do
          case $mesh in
            sponza) M=$SPONZA; CAM="--eye $SP_EYE --target $SP_TARGET --fov $SP_FOV"; L=$SP_LIGHT ;;
            knot) M=$KNOT; CAM="--eye $KNOT_EYE --target $KNOT_TARGET --fov $KNOT_FOV"; L=$KNOT_LIGHT ;;
          esac
          CAM="$CAM --up 0,1,0 --size 1024x768"
          echo "### round $round mesh $mesh T 2 load $(cut -d' ' -f1 /proc/loadavg)"
          "$EMBREE_REF" "$M" $CAM --shadow-light $L --incoherent 1000000 --seed 1 --threads 2 --bench 2>&1 | grep "^RESULT"
          "$B" bench "$M" $CAM --light $L --threads 2 --json | sed "s/^/JSON /"
        done
      done
    } > "$OUT/embree.txt"
  fi
fi
echo "targets.sh: done; python3 benches/sitting/targets_table.py $OUT" >&2
