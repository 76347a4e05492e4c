#!/usr/bin/env python3
"""Converts a Wavefront OBJ mesh into glTF 2.0, so that a load measured on an OBJ can be
measured on the same triangles as glTF.

    make_gltf.py IN.obj OUT.gltf|OUT.glb [--primitives N]

Reads `v`, `vt`, `vn` and `f` (polygons fan-triangulated as (a, b, c), (a, c, d), ... — what
the OBJ loader does with convex polygons; negative indices are relative), one glTF vertex per
distinct (v, vt, vn) triple in order of first use. Writes POSITION (with the min/max glTF 2.0
§5.1.1 requires), NORMAL when every corner has one, TEXCOORD_0 when every corner has one (v
flipped: glTF's origin is the top left, OBJ's the bottom left), and u32 indices; materials,
groups and smoothing are ignored. `.gltf` gets an external OUT.bin beside it, `.glb` one
binary chunk (glTF 2.0 §4.4). `--primitives N` splits the triangles into N primitives of one
mesh (consecutive runs, each with its own vertices), which exercises per-primitive decoding.

python3 standard library only.
"""
import argparse
import json
import os
import struct
import sys
from array import array


def parse_obj(path):
    pos, uv, nrm, faces = [], [], [], []
    with open(path, "rb") as f:
        for line in f:
            if line.startswith(b"v "):
                pos.append(tuple(float(x) for x in line.split()[1:4]))
            elif line.startswith(b"vt "):
                uv.append(tuple(float(x) for x in line.split()[1:3]))
            elif line.startswith(b"vn "):
                nrm.append(tuple(float(x) for x in line.split()[1:4]))
            elif line.startswith(b"f "):
                corners = []
                for c in line.split()[1:]:
                    parts = c.split(b"/")
                    idx = []
                    for k, count in enumerate((len(pos), len(uv), len(nrm))):
                        s = parts[k] if k < len(parts) else b""
                        if not s:
                            idx.append(None)
                            continue
                        i = int(s)
                        idx.append(i - 1 if i > 0 else count + i)
                    corners.append(tuple(idx))
                for k in range(1, len(corners) - 1):
                    faces.append((corners[0], corners[k], corners[k + 1]))
    return pos, uv, nrm, faces


def pad4(b, fill=b"\0"):
    return b + fill * (-len(b) % 4)


def build(pos, uv, nrm, faces, n_prims):
    has_uv = all(c[1] is not None for t in faces for c in t)
    has_n = all(c[2] is not None for t in faces for c in t)
    bin_ = bytearray()
    views, accessors, prims = [], [], []

    def add(data, comp, type_, count, target, minmax=None):
        views.append({"buffer": 0, "byteOffset": len(bin_), "byteLength": len(data), "target": target})
        bin_.extend(pad4(data))
        a = {"bufferView": len(views) - 1, "componentType": comp, "count": count, "type": type_}
        if minmax:
            a["min"], a["max"] = minmax
        accessors.append(a)
        return len(accessors) - 1

    per = -(-len(faces) // n_prims)
    for p in range(n_prims):
        tris = faces[p * per:(p + 1) * per]
        if not tris:
            break
        remap, order, idx = {}, [], array("I")
        for t in tris:
            for c in t:
                k = remap.get(c)
                if k is None:
                    k = remap[c] = len(order)
                    order.append(c)
                idx.append(k)
        P = array("f", (x for c in order for x in pos[c[0]]))
        lo = [min(P[i::3]) for i in range(3)]
        hi = [max(P[i::3]) for i in range(3)]
        attrs = {"POSITION": add(P.tobytes(), 5126, "VEC3", len(order), 34962, (lo, hi))}
        if has_n:
            attrs["NORMAL"] = add(array("f", (x for c in order for x in nrm[c[2]])).tobytes(), 5126, "VEC3",
                                  len(order), 34962)
        if has_uv:
            T = array("f")
            for c in order:
                u, v = uv[c[1]]
                T.extend((u, 1.0 - v))
            attrs["TEXCOORD_0"] = add(T.tobytes(), 5126, "VEC2", len(order), 34962)
        prims.append({"attributes": attrs, "indices": add(idx.tobytes(), 5125, "SCALAR", len(idx), 34963)})
    doc = {
        "asset": {"version": "2.0", "generator": "prtracer tools/make_gltf.py"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": prims}],
        "buffers": [{"byteLength": len(bin_)}],
        "bufferViews": views,
        "accessors": accessors,
    }
    if sys.byteorder != "little":
        raise SystemExit("make_gltf.py writes the machine's floats: run it on a little-endian machine")
    return doc, bytes(bin_)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("obj")
    ap.add_argument("out")
    ap.add_argument("--primitives", type=int, default=1)
    a = ap.parse_args()
    pos, uv, nrm, faces = parse_obj(a.obj)
    if not faces:
        raise SystemExit(f"{a.obj}: no faces")
    doc, bin_ = build(pos, uv, nrm, faces, max(1, a.primitives))
    if a.out.lower().endswith(".glb"):
        js = pad4(json.dumps(doc, separators=(",", ":")).encode(), b" ")
        body = struct.pack("<II", len(js), 0x4E4F534A) + js + struct.pack("<II", len(bin_), 0x004E4942) + bin_
        with open(a.out, "wb") as f:
            f.write(struct.pack("<III", 0x46546C67, 2, 12 + len(body)) + body)
    else:
        bin_name = os.path.splitext(os.path.basename(a.out))[0] + ".bin"
        doc["buffers"][0]["uri"] = bin_name
        with open(os.path.join(os.path.dirname(a.out) or ".", bin_name), "wb") as f:
            f.write(bin_)
        with open(a.out, "w") as f:
            json.dump(doc, f, indent=1)
    n = sum(p_["indices"] is not None for p_ in doc["meshes"][0]["primitives"])
    print(f"wrote {a.out}: {len(faces)} triangles in {n} primitive(s)")


if __name__ == "__main__":
    main()
