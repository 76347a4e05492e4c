#!/usr/bin/env python3
"""Writes the small test models in assets/ (run from the repository root: python3 assets/make_assets.py).

- quadrants.png      32x32 texture: top-left red, top-right green, bottom-left blue, bottom-right white.
- materials.obj/.mtl six objects, one per MTL mapping (textured floor, Blinn-Phong box, mirror,
                     glass, emitter, PBR L-shaped concave polygon).
- hierarchy.gltf/.bin a node hierarchy (non-unit quaternion, TRS, matrix), a textured quad (u16
                     indices), an emissive triangle strip (no indices), a glass cube (u8 indices), a
                     floor, a perspective camera, a point and a spot light (KHR_lights_punctual).
- hierarchy.glb      the same in one binary file (buffer and image embedded).

Only the standard library is used, so the files can be regenerated anywhere.
"""
import json
import math
import struct
import zlib
from pathlib import Path

HERE = Path(__file__).resolve().parent


def png(width, height, pixel):
    """An 8-bit RGB PNG; pixel(x, y) gives (r, g, b) with y = 0 the top row."""
    raw = b"".join(b"\x00" + b"".join(bytes(pixel(x, y)) for x in range(width)) for y in range(height))

    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b"")


def quadrant(x, y, n=32):
    top, left = y < n // 2, x < n // 2
    if top:
        return (255, 0, 0) if left else (0, 255, 0)
    return (0, 0, 255) if left else (255, 255, 255)


QUADRANTS = png(32, 32, quadrant)

def newell(pts):
    n = [0.0, 0.0, 0.0]
    for i, a in enumerate(pts):
        b = pts[(i + 1) % len(pts)]
        n[0] += (a[1] - b[1]) * (a[2] + b[2])
        n[1] += (a[2] - b[2]) * (a[0] + b[0])
        n[2] += (a[0] - b[0]) * (a[1] + b[1])
    return n


def outward(corners, direction):
    """Orders a face's corners counter-clockwise seen from `direction`, keeping the first corner."""
    n = newell(corners)
    if sum(n[i] * direction[i] for i in range(3)) < 0:
        return [corners[0]] + corners[1:][::-1]
    return corners


def box_faces(lo, hi):
    """Six outward-wound quads of an axis-aligned box, as lists of corner points."""
    faces = []
    for axis in range(3):
        for side in (0, 1):
            fixed = (lo, hi)[side][axis]
            a, b = [k for k in range(3) if k != axis]
            corners = []
            for ua, ub in ((0, 0), (1, 0), (1, 1), (0, 1)):
                p = [0.0, 0.0, 0.0]
                p[axis] = fixed
                p[a] = (lo, hi)[ua][a]
                p[b] = (lo, hi)[ub][b]
                corners.append(tuple(p))
            d = [0, 0, 0]
            d[axis] = 1 if side else -1
            faces.append(outward(corners, d))
    return faces


def obj_text():
    lines = ["# prtracer test model: one object per MTL mapping. Made by assets/make_assets.py.", "mtllib materials.mtl", ""]
    count = [0]

    def obj(name, material, faces, extra=None):
        lines.append(f"o {name}")
        index = {}
        for face in faces:
            for p in face:
                if p not in index:
                    count[0] += 1
                    index[p] = count[0]
                    lines.append("v {:g} {:g} {:g}".format(*p))
        if extra:
            lines.extend(extra)
        lines.append(f"usemtl {material}")
        for face in faces:
            lines.append("f " + " ".join(str(index[p]) for p in face))
        lines.append("")

    # Floor: a textured square with uvs and one normal; its own vertex block.
    count[0] += 4
    lines += ["o floor", "v -2 0 -2", "v 2 0 -2", "v 2 0 2", "v -2 0 2",
              "vt 0 1", "vt 1 1", "vt 1 0", "vt 0 0", "vn 0 1 0", "usemtl textured",
              "f 4/4/1 3/3/1 2/2/1 1/1/1", ""]
    obj("red_box", "blinn_phong", box_faces((-1.5, 0.0, -0.5), (-0.5, 1.0, 0.5)))
    obj("mirror", "mirror", [outward([(0.5, 0.0, -1.8), (1.8, 0.0, -1.8), (1.8, 1.3, -1.8), (0.5, 1.3, -1.8)], (0, 0, 1))])
    obj("glass", "glass", box_faces((0.6, 0.0, 0.6), (1.4, 0.8, 1.4)))
    obj("lamp", "emitter", [outward([(-0.4, 2.5, -0.4), (0.4, 2.5, -0.4), (0.4, 2.5, 0.4), (-0.4, 2.5, 0.4)], (0, -1, 0))])
    # An L-shape (concave hexagon) written from a corner whose fan would cover the notch.
    l_shape = [(-1.3, 0.01, 0.8), (-1.8, 0.01, 0.8), (-1.8, 0.01, 1.8), (-0.8, 0.01, 1.8), (-0.8, 0.01, 1.3), (-1.3, 0.01, 1.3)]
    obj("l_shape", "pbr", [outward(l_shape, (0, 1, 0))])
    return "\n".join(lines)


OBJ = obj_text()

MTL = """# prtracer test materials. Made by assets/make_assets.py.
newmtl textured
Kd 1 1 1
illum 1
map_Kd quadrants.png

newmtl blinn_phong
Kd 0.8 0.1 0.1
Ks 0.5 0.5 0.5
Ns 64
illum 2

newmtl mirror
Kd 0.05 0.05 0.05
Ks 0.9 0.9 0.9
illum 3

newmtl glass
Kd 0 0 0
Ks 1 1 1
Ni 1.5
illum 7

newmtl emitter
Kd 0 0 0
Ke 4 4 3.5
illum 1

newmtl pbr
Kd 0.9 0.6 0.1
Pr 0.4
Pm 0
"""


class Buffer:
    def __init__(self):
        self.data = bytearray()
        self.views = []
        self.accessors = []

    def view(self, blob):
        while len(self.data) % 4:
            self.data += b"\x00"
        self.views.append({"buffer": 0, "byteOffset": len(self.data), "byteLength": len(blob)})
        self.data += blob
        return len(self.views) - 1

    def accessor(self, fmt, values, ctype, atype, minmax=False):
        blob = b"".join(struct.pack("<" + fmt, *v) if isinstance(v, tuple) else struct.pack("<" + fmt, v) for v in values)
        a = {"bufferView": self.view(blob), "componentType": ctype, "count": len(values), "type": atype}
        if minmax:
            n = len(values[0])
            a["min"] = [min(v[i] for v in values) for i in range(n)]
            a["max"] = [max(v[i] for v in values) for i in range(n)]
        self.accessors.append(a)
        return len(self.accessors) - 1


FLOAT, U8, U16 = 5126, 5121, 5123


def cube(b, half):
    pos, nor, idx = [], [], []
    faces = [((1, 0, 0), (0, 1, 0)), ((-1, 0, 0), (0, 1, 0)), ((0, 1, 0), (0, 0, 1)),
             ((0, -1, 0), (0, 0, 1)), ((0, 0, 1), (0, 1, 0)), ((0, 0, -1), (0, 1, 0))]
    for n, u in faces:
        # v = n x u, so (u, v, n) is right-handed and the corners below wind counter-clockwise seen from outside.
        v = (n[1] * u[2] - n[2] * u[1], n[2] * u[0] - n[0] * u[2], n[0] * u[1] - n[1] * u[0])
        base = len(pos)
        for su, sv in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
            pos.append(tuple(half * (n[i] + su * u[i] + sv * v[i]) for i in range(3)))
            nor.append(tuple(float(c) for c in n))
        idx += [base, base + 1, base + 2, base, base + 2, base + 3]
    return (b.accessor("3f", pos, FLOAT, "VEC3", True), b.accessor("3f", nor, FLOAT, "VEC3"),
            b.accessor("B", idx, U8, "SCALAR"))


def gltf_document(image_source):
    b = Buffer()
    # Textured quad in the XY plane, normal +Z. glTF uvs: (0, 0) is the image's top-left.
    quad_pos = [(-1.0, -1.0, 0.0), (1.0, -1.0, 0.0), (1.0, 1.0, 0.0), (-1.0, 1.0, 0.0)]
    quad_uv = [(0.0, 1.0), (1.0, 1.0), (1.0, 0.0), (0.0, 0.0)]
    q_pos = b.accessor("3f", quad_pos, FLOAT, "VEC3", True)
    q_nor = b.accessor("3f", [(0.0, 0.0, 1.0)] * 4, FLOAT, "VEC3")
    q_uv = b.accessor("2f", quad_uv, FLOAT, "VEC2")
    q_idx = b.accessor("H", [0, 1, 2, 0, 2, 3], U16, "SCALAR")
    # Emissive bar as a triangle strip without indices.
    s_pos = b.accessor("3f", [(-1.0, -0.25, 0.0), (1.0, -0.25, 0.0), (-1.0, 0.25, 0.0), (1.0, 0.25, 0.0)], FLOAT, "VEC3", True)
    c_pos, c_nor, c_idx = cube(b, 0.5)
    f_pos = b.accessor("3f", [(-6.0, 0.0, 6.0), (6.0, 0.0, 6.0), (6.0, 0.0, -6.0), (-6.0, 0.0, -6.0)], FLOAT, "VEC3", True)
    f_idx = b.accessor("H", [0, 1, 2, 0, 2, 3], U16, "SCALAR")
    image = {"mimeType": "image/png"}
    if image_source == "uri":
        image = {"uri": "quadrants.png"}
    else:
        image["bufferView"] = b.view(QUADRANTS)
    s45 = math.sqrt(0.5)
    doc = {
        "asset": {"version": "2.0", "generator": "prtracer assets/make_assets.py"},
        "extensionsUsed": ["KHR_lights_punctual", "KHR_materials_emissive_strength", "KHR_materials_transmission", "KHR_materials_ior"],
        "scene": 0,
        "scenes": [{"name": "hierarchy", "nodes": [0, 4, 5, 6, 7, 8]}],
        "nodes": [
            # A 90° turn about +Y written as a quaternion of length 2 (real files carry such).
            {"name": "root", "rotation": [0.0, 2 * s45, 0.0, 2 * s45], "children": [1, 2]},
            {"name": "quad_node", "mesh": 0, "translation": [0.0, 1.0, 0.0], "scale": [2.0, 2.0, 2.0]},
            {"name": "arm", "matrix": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 3, 0, 0, 1], "children": [3]},
            {"name": "cube_node", "mesh": 2, "translation": [0.0, 0.0, 1.0]},
            {"name": "strip_node", "mesh": 1, "translation": [1.0, -1.6, 2.0], "rotation": [0.0, s45, 0.0, s45]},
            {"name": "camera_node", "camera": 0, "translation": [10.0, 1.0, 0.0], "rotation": [0.0, s45, 0.0, s45]},
            {"name": "light_node", "translation": [6.0, 6.0, 4.0], "extensions": {"KHR_lights_punctual": {"light": 0}}},
            # Pointing straight down: -Z turned to -Y by -90° about X.
            {"name": "spot_node", "translation": [2.0, 7.0, 0.0], "rotation": [-s45, 0.0, 0.0, s45],
             "extensions": {"KHR_lights_punctual": {"light": 1}}},
            {"name": "floor_node", "mesh": 3, "translation": [0.0, -2.0, 0.0]},
        ],
        "meshes": [
            {"name": "quad", "primitives": [{"attributes": {"POSITION": q_pos, "NORMAL": q_nor, "TEXCOORD_0": q_uv}, "indices": q_idx, "material": 0}]},
            {"name": "strip", "primitives": [{"attributes": {"POSITION": s_pos}, "mode": 5, "material": 1}]},
            {"name": "cube", "primitives": [{"attributes": {"POSITION": c_pos, "NORMAL": c_nor}, "indices": c_idx, "material": 2}]},
            {"name": "floor", "primitives": [{"attributes": {"POSITION": f_pos}, "indices": f_idx, "material": 3}]},
        ],
        "materials": [
            {"name": "textured", "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}, "metallicFactor": 0.0, "roughnessFactor": 0.5}},
            {"name": "emitter", "pbrMetallicRoughness": {"baseColorFactor": [0, 0, 0, 1], "metallicFactor": 0.0},
             "emissiveFactor": [1.0, 0.5, 0.25], "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 4.0}}},
            {"name": "glass", "pbrMetallicRoughness": {"baseColorFactor": [1, 1, 1, 1], "metallicFactor": 0.0, "roughnessFactor": 0.0},
             "extensions": {"KHR_materials_transmission": {"transmissionFactor": 1.0}, "KHR_materials_ior": {"ior": 1.45}}},
            {"name": "floor", "pbrMetallicRoughness": {"baseColorFactor": [0.6, 0.6, 0.6, 1], "metallicFactor": 0.0, "roughnessFactor": 0.9},
             "doubleSided": True},
        ],
        "textures": [{"source": 0, "sampler": 0}],
        "samplers": [{"wrapS": 33071, "wrapT": 33648}],
        "images": [image],
        "cameras": [{"type": "perspective", "perspective": {"yfov": 0.8, "aspectRatio": 1.0, "znear": 0.1}}],
        "extensions": {"KHR_lights_punctual": {"lights": [
            {"name": "key", "type": "point", "color": [1.0, 1.0, 1.0], "intensity": 683.0 * 120.0},
            {"name": "spot", "type": "spot", "color": [1.0, 0.9, 0.8], "intensity": 683.0 * 30.0,
             "spot": {"innerConeAngle": 0.4, "outerConeAngle": 0.7}},
        ]}},
        "bufferViews": b.views,
        "accessors": b.accessors,
    }
    return doc, bytes(b.data)


def glb(doc, blob):
    js = json.dumps(doc, separators=(",", ":")).encode()
    js += b" " * (-len(js) % 4)
    blob += b"\x00" * (-len(blob) % 4)
    total = 12 + 8 + len(js) + 8 + len(blob)
    return (struct.pack("<4sII", b"glTF", 2, total) + struct.pack("<I4s", len(js), b"JSON") + js
            + struct.pack("<I4s", len(blob), b"BIN\x00") + blob)


def main():
    (HERE / "quadrants.png").write_bytes(QUADRANTS)
    (HERE / "materials.obj").write_text(OBJ)
    (HERE / "materials.mtl").write_text(MTL)
    doc, blob = gltf_document("uri")
    doc["buffers"] = [{"uri": "hierarchy.bin", "byteLength": len(blob)}]
    (HERE / "hierarchy.gltf").write_text(json.dumps(doc, indent=1) + "\n")
    (HERE / "hierarchy.bin").write_bytes(blob)
    doc, blob = gltf_document("embedded")
    doc["buffers"] = [{"byteLength": len(blob)}]
    (HERE / "hierarchy.glb").write_bytes(glb(doc, blob))


if __name__ == "__main__":
    main()
