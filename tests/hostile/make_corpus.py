#!/usr/bin/env python3
"""Writes the hostile-asset corpus used by tests/hostile.rs (run from anywhere: files go next to
this script). Every file is tiny and made for one attack; README.md lists them."""
import base64, json, os, struct, zlib

HERE = os.path.dirname(os.path.abspath(__file__))

def write(name, data):
    with open(os.path.join(HERE, name), "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode())

# One triangle: 3 × VEC3 f32 positions (36 bytes).
TRI = struct.pack("<9f", 0, 0, 0, 1, 0, 0, 0, 1, 0)
TRI_URI = "data:application/octet-stream;base64," + base64.b64encode(TRI).decode()

def gltf(buffer_uri=TRI_URI, byte_length=36, count=3, image_uri=None, indices=None):
    doc = {
        "asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
        "buffers": [{"uri": buffer_uri, "byteLength": byte_length}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 36}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": count, "type": "VEC3",
                       "min": [0, 0, 0], "max": [1, 1, 0]}],
    }
    if indices is not None:
        doc["bufferViews"].append({"buffer": 0, "byteOffset": 0, "byteLength": 12})
        doc["accessors"].append({"bufferView": 1, "componentType": 5125, "count": indices, "type": "SCALAR"})
        doc["meshes"][0]["primitives"][0]["indices"] = 1
    if image_uri is not None:
        doc["images"] = [{"uri": image_uri}]
        doc["textures"] = [{"source": 0}]
        doc["materials"] = [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}]
        doc["meshes"][0]["primitives"][0]["material"] = 0
    return json.dumps(doc, indent=1)

OBJ = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\n{}usemtl m\nf 1/1 2/2 3/3\n"

def png(w, h, idat, depth=8, colour=2):
    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
    ihdr = struct.pack(">IIBBBBB", w, h, depth, colour, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", idat) + chunk(b"IEND", b"")

# Path escapes, absolute paths, encoded escapes (glTF buffers and images).
write("escape-buffer.gltf", gltf(buffer_uri="../secret.bin"))
write("escape-image.gltf", gltf(image_uri="../../etc/passwd"))
write("absolute-buffer.gltf", gltf(buffer_uri="/etc/passwd"))
write("absolute-windows-image.gltf", gltf(image_uri="C:\\Windows\\win.ini"))
write("file-uri-buffer.gltf", gltf(buffer_uri="file:///etc/passwd"))
write("encoded-dots-buffer.gltf", gltf(buffer_uri="%2e%2e/secret.bin"))
write("encoded-slash-buffer.gltf", gltf(buffer_uri="..%2Fsecret.bin"))
# A reference to a file inside the folder that the tests replace by a symbolic link leading out.
write("symlink-buffer.gltf", gltf(buffer_uri="link.bin"))
# Network URIs: refused even with --allow-external-files.
write("http-buffer.gltf", gltf(buffer_uri="http://example.com/secret.bin"))
write("https-image.gltf", gltf(image_uri="https://example.com/t.png"))
write("ftp-buffer.gltf", gltf(buffer_uri="ftp://example.com/secret.bin"))
# OBJ: mtllib and map_Kd escapes and absolute paths.
write("escape-mtllib.obj", OBJ.format("mtllib ../x.mtl\n"))
write("escape-map-kd.obj", OBJ.format("mtllib escape-map-kd.mtl\n"))
write("escape-map-kd.mtl", "newmtl m\nKd 1 1 1\nmap_Kd ../t.png\n")
write("absolute-mtllib.obj", OBJ.format("mtllib /etc/passwd\n"))
write("absolute-map-kd.obj", OBJ.format("mtllib absolute-map-kd.mtl\n"))
write("absolute-map-kd.mtl", "newmtl m\nKd 1 1 1\nmap_Kd /etc/passwd\n")
# Size bombs.
write("accessor-count-bomb.gltf", gltf(count=2**31, indices=3))  # POSITION: 2³¹ elements in 36 bytes
write("bytelength-bomb.bin", TRI)
write("bytelength-bomb.gltf", gltf(buffer_uri="bytelength-bomb.bin", byte_length=10**12))
write("index-count-bomb.gltf", gltf(indices=3 * 10**9))  # 10⁹ triangles declared, 12 index bytes
# GLB whose BIN chunk declares 1 GiB in a file of a few hundred bytes.
doc = json.loads(gltf())
del doc["buffers"][0]["uri"]
j = json.dumps(doc).encode()
j += b" " * (-len(j) % 4)
body = struct.pack("<I", len(j)) + b"JSON" + j + struct.pack("<I", 1 << 30) + b"BIN\0" + TRI
write("glb-chunk-length-lie.glb", b"glTF" + struct.pack("<II", 2, 12 + len(body)) + body)
# Decompression bombs: a header declaring 100 000 × 100 000 RGB pixels (10¹⁰ px, 30 GB decoded)...
write("png-header-bomb.png", png(100_000, 100_000, zlib.compress(b"\0" * 1000)))
write("png-header-bomb.gltf", gltf(image_uri="png-header-bomb.png"))
write("png-header-bomb.obj", OBJ.format("mtllib png-header-bomb.mtl\n"))
write("png-header-bomb.mtl", "newmtl m\nKd 1 1 1\nmap_Kd png-header-bomb.png\n")
# ... and one inside the pixel cap whose IDAT inflates: 2048 × 2048 RGBA 16-bit = 32 MiB of
# zeros in a ~32 KiB file (refused by the decoder's allocation cap when it is below 32 MiB).
row = b"\0" + b"\0" * (2048 * 8)
write("zlib-bomb.png", png(2048, 2048, zlib.compress(row * 2048, 9), depth=16, colour=6))
write("zlib-bomb.gltf", gltf(image_uri="zlib-bomb.png"))
