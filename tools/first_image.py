#!/usr/bin/env python3
"""Time to first image: `prtracer render` of each scene by each binary, interleaved, with the
phases `--stats` reports, as a Markdown table of medians.

    first_image.py --bin before=OLD/prtracer --bin after=target/release/prtracer \
        --runs 5 knot1m.obj knot1m.gltf [-- extra render arguments]

Per run: `render SCENE --size 256x256 --samples 1 -o TMP.png --stats TMP.json --quiet` (plus
the extra arguments). Columns: the wall time of the process (what a user waits for the image),
`load_ms` and `prepare_ms` where the binary reports them (older ones do not: "—"), `build_ms`
(the accelerator build, part of the preparation), `seconds` (tracing and writing), and the
rest: wall − load − prepare − render (process start, exit, the camera and light setup), or
wall − build − render for binaries without the phases. python3 standard library only.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time


def run(binary, scene, extra, tmp):
    png, stats = os.path.join(tmp, "x.png"), os.path.join(tmp, "s.json")
    cmd = [binary, "render", scene, "--size", "256x256", "--samples", "1", "-o", png, "--stats", stats, "--quiet"]
    t = time.perf_counter()
    subprocess.run(cmd + extra, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wall = (time.perf_counter() - t) * 1e3
    with open(stats) as f:
        s = json.load(f)
    return {"wall": wall, "load": s.get("load_ms"), "prepare": s.get("prepare_ms"), "build": s["build_ms"],
            "render": s["seconds"] * 1e3}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--bin", action="append", required=True, help="NAME=PATH")
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("scenes", nargs="+")
    argv = sys.argv[1:]
    extra = []
    if "--" in argv:
        k = argv.index("--")
        argv, extra = argv[:k], argv[k + 1:]
    a = ap.parse_args(argv)
    bins = [b.split("=", 1) for b in a.bin]
    results = {(n, s): [] for n, _ in bins for s in a.scenes}
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(a.runs):
            for scene in a.scenes:
                for name, path in bins:
                    results[(name, scene)].append(run(path, scene, extra, tmp))
    med = lambda xs: statistics.median(xs) if xs and None not in xs else None
    fmt = lambda v: "—" if v is None else f"{v:.0f}"
    print(f"medians of {a.runs} interleaved runs, ms")
    print()
    print("| scene | binary | wall (first image) | load | prepare | of which build | render | rest |")
    print("|---|---|---:|---:|---:|---:|---:|---:|")
    for scene in a.scenes:
        for name, _ in bins:
            r = results[(name, scene)]
            m = {k: med([x[k] for x in r]) for k in r[0]}
            if m["load"] is not None:
                rest = med([x["wall"] - x["load"] - x["prepare"] - x["render"] for x in r])
            else:
                rest = med([x["wall"] - x["build"] - x["render"] for x in r])
            print(f"| {os.path.basename(scene)} | {name} | {fmt(m['wall'])} | {fmt(m['load'])} | {fmt(m['prepare'])} "
                  f"| {fmt(m['build'])} | {fmt(m['render'])} | {fmt(rest)} |")


if __name__ == "__main__":
    main()
