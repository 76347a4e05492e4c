#!/usr/bin/env python3
"""Write a synthetic equirectangular environment map (.exr, linear float RGB): a constant
background plus bright patches centred on known directions.

    make_envmap.py OUT.exr --size 64x32 --background 0.2,0.25,0.3 \
        --patch 0.5,0.7,-0.5:12:40,30,20 [--patch ...]

`--patch DX,DY,DZ:RADIUS_DEG:R,G,B` adds R,G,B times a raised-cosine profile
0.5 (1 + cos(pi a / RADIUS)) of the angle a between the texel's direction and DX,DY,DZ (0 beyond
RADIUS), so the patch is smooth over several texels and its centre is where the direction says.

Texel (x, y) of a W x H map has the direction of Mitsuba 3's `envmap` (src/emitters/envmap.cpp,
identity to_world): u = (x + 0.5) / W, v = y / (H - 1), theta = pi v, phi = 2 pi u,
d = (sin(phi) sin(theta), cos(theta), -cos(phi) sin(theta)): +Y up, column 0 just right of -Z,
u = 1/4 is +X, u = 1/2 is +Z, u = 3/4 is -X, and rows 0 and H-1 are the poles.
"""
import argparse
import math
import os
import sys


def vec(s, n, what):
    try:
        v = [float(x) for x in s.split(",")]
    except ValueError:
        v = []
    if len(v) != n:
        raise argparse.ArgumentTypeError(f"{what}: expected {n} comma-separated numbers, got {s!r}")
    return v


def patch(s):
    parts = s.split(":")
    if len(parts) != 3:
        raise argparse.ArgumentTypeError(f"--patch {s!r}: expected DX,DY,DZ:RADIUS_DEG:R,G,B")
    d = vec(parts[0], 3, "--patch direction")
    n = math.sqrt(sum(c * c for c in d))
    if n == 0:
        raise argparse.ArgumentTypeError(f"--patch {s!r}: zero direction")
    return [c / n for c in d], float(parts[1]), vec(parts[2], 3, "--patch radiance")


def texel_direction(x, y, w, h):
    theta = math.pi * y / (h - 1)
    phi = 2 * math.pi * (x + 0.5) / w
    return (math.sin(phi) * math.sin(theta), math.cos(theta), -math.cos(phi) * math.sin(theta))


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("out", help="output .exr")
    p.add_argument("--size", default="64x32", help="WxH (default 64x32)")
    p.add_argument("--background", type=lambda s: vec(s, 3, "--background"), default=[0.0, 0.0, 0.0])
    p.add_argument("--patch", type=patch, action="append", default=[])
    a = p.parse_args()
    try:
        w, h = (int(v) for v in a.size.lower().split("x"))
    except ValueError:
        p.error("--size must look like 64x32")
    if w < 2 or h < 3:
        p.error("--size: Mitsuba needs at least 2x3 texels")

    import numpy as np
    import mitsuba as mi

    mi.set_variant("scalar_rgb")
    img = np.zeros((h, w, 3), dtype=np.float32)
    for y in range(h):
        for x in range(w):
            d = texel_direction(x, y, w, h)
            value = list(a.background)
            for centre, radius, rgb in a.patch:
                cos_a = max(-1.0, min(1.0, sum(u * v for u, v in zip(d, centre))))
                angle = math.degrees(math.acos(cos_a))
                if angle < radius:
                    k = 0.5 * (1 + math.cos(math.pi * angle / radius))
                    value = [v + k * c for v, c in zip(value, rgb)]
            img[y, x] = value
    tmp = a.out + ".tmp.exr"
    mi.Bitmap(img, pixel_format=mi.Bitmap.PixelFormat.RGB).write(tmp)
    os.replace(tmp, a.out)
    print(f"wrote {a.out}: {w}x{h}, max {img.max():.6g}")


if __name__ == "__main__":
    sys.exit(main())
