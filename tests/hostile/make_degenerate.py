#!/usr/bin/env python3
"""Degenerate GLB meshes for the BVH build measurements in BENCHMARKS.md ("Degenerate inputs"):
make_degenerate.py MODE N FILE, MODE one of copies (one tiny triangle N times), box (N distinct
triangles with one bounding box), jitter (N tiny triangles shifted by random amounts < 1e-7).
Each file also holds one ordinary triangle at z = -1."""
import struct, sys, json, random
def glb(n, mode):
    e=1e-6
    random.seed(1)
    pos=[]
    for i in range(n):
        if mode=='copies':
            pos += [(0,0,0),(e,0,0),(0,e,0)]
        elif mode=='jitter':
            d=random.random()*1e-7
            pos += [(d,0,0),(e+d,0,0),(d,e,0)]
        else:  # box: every triangle spans the cube's diagonal, its third vertex inside
            r=random.random()*e; pos += [(0,0,0),(e,e,e),(r,e-r,r)]
    good=[(-1,-1,-1),(1,-1,-1),(0,1,-1)]
    b=b''.join(struct.pack('<3f',*p) for p in pos+good)
    j={"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],"nodes":[{"mesh":0}],
       "meshes":[{"primitives":[{"attributes":{"POSITION":0}},{"attributes":{"POSITION":1}}]}],
       "buffers":[{"byteLength":len(b)}],
       "bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":36*n},{"buffer":0,"byteOffset":36*n,"byteLength":36}],
       "accessors":[{"bufferView":0,"componentType":5126,"count":3*n,"type":"VEC3"},{"bufferView":1,"componentType":5126,"count":3,"type":"VEC3"}]}
    js=json.dumps(j).encode(); js+=b' '*((-len(js))%4); b+=b'\0'*((-len(b))%4)
    tot=12+8+len(js)+8+len(b)
    return b'glTF'+struct.pack('<II',2,tot)+struct.pack('<I',len(js))+b'JSON'+js+struct.pack('<I',len(b))+b'BIN\0'+b
open(sys.argv[3], 'wb').write(glb(int(sys.argv[2]), sys.argv[1]))
