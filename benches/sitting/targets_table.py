#!/usr/bin/env python3
"""Summarises benches/sitting/targets.sh's OUT_DIR as the Markdown tables of BENCHMARKS.md
("Targets sitting"). Usage: targets_table.py OUT_DIR

1. Against Mitsuba 3, per scene (OUT_DIR/tte-*/converge.csv, written by `converge --compare`):
   each prtracer N×N beside Mitsuba at N² spp — median seconds of the rounds, their ratio, both
   RMSEs against Mitsuba's reference, and whether prtracer's error is equal or lower (the target:
   time ratio ≤ 1.0 with equal or lower error); and prtracer's time at Mitsuba's error (its curve
   interpolated log-log) over Mitsuba's time.
2. Against Embree (OUT_DIR/embree.txt): benches/sitting/table.py --median of it.
"""
import csv
import glob
import math
import os
import subprocess
import sys


def time_at_error(curve, rmse):
    """prtracer's seconds at `rmse`, interpolated log-log between the two settings of `curve`
    ((rmse, seconds) pairs) that bracket it; None outside the curve."""
    pts = sorted(curve, key=lambda p: -p[0])
    for (e0, t0), (e1, t1) in zip(pts, pts[1:]):
        if e1 <= rmse <= e0 and e0 > e1:
            f = (math.log(rmse) - math.log(e0)) / (math.log(e1) - math.log(e0))
            return math.exp(math.log(t0) + f * (math.log(t1) - math.log(t0)))
    return None


def mitsuba_tables(out):
    for path in sorted(glob.glob(os.path.join(out, "tte-*", "converge.csv"))):
        scene = os.path.basename(os.path.dirname(path))[len("tte-"):]
        with open(path) as f:
            rows = list(csv.DictReader(f))
        ours = {float(r["samples_per_pixel"]): r for r in rows if r["method"] == "uniform"}
        theirs = {float(r["samples_per_pixel"]): r for r in rows if r["method"] == "external"}
        print(f"\n**{scene}** ({os.path.relpath(path, out)})\n")
        curve = [(float(r["rmse"]), float(r["seconds"])) for r in ours.values()]
        print("| spp | prtracer s | Mitsuba s | time ratio | prtracer RMSE | Mitsuba RMSE | error equal or lower "
              "| target met | at Mitsuba's error: time ratio |")
        print("|---:|---:|---:|---:|---:|---:|---|---|---:|")
        for spp in sorted(set(ours) & set(theirs)):
            o, t = ours[spp], theirs[spp]
            so, st = float(o["seconds"]), float(t["seconds"])
            eo, et = float(o["rmse"]), float(t["rmse"])
            lower = eo <= et
            at = time_at_error(curve, et)
            equal_error = f"{at / st:.2f}" if at is not None else "outside"
            print(f"| {spp:.0f} | {so:.3f} | {st:.3f} | {so / st:.2f} | {eo:.3e} | {et:.3e} | "
                  f"{'yes' if lower else 'no'} | {'yes' if lower and so <= st else 'no'} | {equal_error} |")


def main():
    out = sys.argv[1]
    mitsuba_tables(out)
    embree = os.path.join(out, "embree.txt")
    if os.path.exists(embree):
        print("\n**Against Embree 3.13** (2 threads, medians of the rounds, ratio per round)\n")
        table = os.path.join(os.path.dirname(os.path.abspath(__file__)), "table.py")
        sys.stdout.flush()
        subprocess.run([sys.executable, table, "--median", embree], check=True)


if __name__ == "__main__":
    main()
