"""`prtracer-farm render`: one Ray task per tile (`prtracer render --tile I/N`), tiles written to
OUT.tiles/ as they finish, resumable, then `prtracer assemble`."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from . import common
from .common import FarmError

#: Options of `prtracer render` that change no pixel: they are left out of the run manifest.
NOT_PIXELS = {"--threads": True, "--quiet": False, "-q": False, "--stats": True}


def tile_name(i: int, n: int) -> str:
    return f"tile-{i:04d}-of-{n:04d}.exr"


def tiles_dir(out: Path) -> Path:
    """OUT.tiles beside OUT (design22.md, "Farm conventions")."""
    return out.with_name(out.name + ".tiles")


def pixel_args(extra: list[str]) -> list[str]:
    """The pass-through options without those that change no pixel (for the manifest)."""
    args = list(extra)
    for name, takes_value in NOT_PIXELS.items():
        args = common.without_option(args, name, takes_value)
    return args


def _tile_task(job: dict, index: int) -> dict:
    """The body of one tile's Ray task: render tile `index` of `job["tiles"]` into a scratch
    folder on the worker and return its bytes (the driver writes them, so a worker needs no
    access to the driver's disk)."""
    exe = common.materialize_binary(job["binary"])
    scene = common.materialize_scene(job["scene"])
    n = job["tiles"]
    with tempfile.TemporaryDirectory(prefix="prtracer-farm-tile-") as d:
        out = os.path.join(d, tile_name(index, n))
        cmd = [exe, "render"] + ([scene] if scene else []) + job["args"]
        cmd += ["--tile", f"{index}/{n}", "-o", out, "--quiet"]
        stats = os.path.join(d, "stats.json")
        if job["stats"]:
            cmd += ["--stats", stats]
        cwd = job["cwd"] if scene is None or "path" in job["scene"] else str(Path(scene).parent)
        seconds = common.run_prtracer(cmd, f"tile {index}/{n}", job["faults"].get(index), cwd=cwd)
        data = Path(out).read_bytes()
        stats = Path(stats).read_bytes() if job["stats"] else None
    return {"index": index, "bytes": data, "stats": stats, "seconds": seconds, "node": common.worker_node()}


def stats_name(i: int, n: int) -> str:
    return f"tile-{i:04d}-of-{n:04d}.stats.json"


def sum_stats(tdir: Path, n: int) -> dict:
    """The tiles' `--stats`: every tile's summary, and their ray counts summed (a tile's rays
    are those of its pixels, so the sums are the whole image's)."""
    tiles, rays, missing = [], {}, []
    for i in range(n):
        p = tdir / stats_name(i, n)
        if not p.is_file():
            missing.append(i)
            continue
        s = json.loads(p.read_text())
        tiles.append({"tile": i, **s})
        for k, v in s.get("rays", {}).items():
            rays[k] = rays.get(k, 0) + v
    out = {
        "tiles": n,
        "rays": rays,
        "tile_seconds": sum(t.get("seconds", 0) for t in tiles),
        "per_tile": tiles,
    }
    if missing:
        out["tiles_without_stats"] = missing
    return out


def run(opts, extra: list[str]) -> int:
    extra = common.split_farm_args(extra)
    if "--auto-exposure" in extra:
        raise FarmError("--auto-exposure picks the EV from the whole image, which no tile sees; give --exposure EV")
    out = Path(opts.output)
    if out.suffix.lower() not in (".exr", ".pfm", ".png"):
        raise FarmError(f"-o {opts.output}: the output must be .exr, .pfm or .png")
    if opts.tiles < 1:
        raise FarmError("--tiles must be at least 1")
    exe = common.driver_binary(opts.binary, remote_ok=opts.address is not None)
    version = common.binary_version(exe)
    tdir = tiles_dir(out)

    manifest = {
        "tool": "prtracer-farm render",
        "scene": str(Path(opts.scene).resolve()) if opts.scene else None,
        "scene_sha256": common.file_sha256(opts.scene) if opts.scene else None,
        "options": pixel_args(extra),
        "tiles": opts.tiles,
        "prtracer": version,
    }
    mpath = tdir / "manifest.json"
    resuming = common.check_manifest(mpath, manifest, opts.restart, "tiles")
    if not resuming:
        if tdir.exists() and not mpath.exists() and any(tdir.iterdir()) and not opts.restart:
            raise FarmError(
                f"{tdir}: exists without a manifest.json (not a prtracer-farm tile folder?); "
                f"pass --restart to empty it, or choose another output"
            )
        if tdir.exists():
            for p in tdir.iterdir():
                if p.is_file():
                    p.unlink()
        tdir.mkdir(parents=True, exist_ok=True)
        common.write_atomic(mpath, (json.dumps(manifest, indent=1) + "\n").encode())
    for p in tdir.glob(".tile-*.tmp"):  # a driver stopped in the middle of a write
        p.unlink()

    n = opts.tiles
    missing = [i for i in range(n) if not (tdir / tile_name(i, n)).is_file()]
    done = n - len(missing)
    if done:
        print(
            f"{tdir}: {done} of {n} tiles already rendered; rendering the other {len(missing)}",
            file=sys.stderr,
        )

    if missing:
        _render_missing(opts, extra, exe, version, tdir, missing, manifest)

    tiles = [str(tdir / tile_name(i, n)) for i in range(n)]
    stats = common.option_value(extra, "--stats")
    if stats is not None:
        summary = sum_stats(tdir, n)
        common.write_atomic(Path(stats), (json.dumps(summary, indent=1) + "\n").encode())
        if "tiles_without_stats" in summary:
            print(
                f"{stats}: tiles {summary['tiles_without_stats']} were rendered without --stats",
                file=sys.stderr,
            )
    if opts.no_assemble:
        print(f"{tdir}: all {n} tiles rendered (--no-assemble)", file=sys.stderr)
        return 0
    # A PNG goes through the render's --exposure and --tonemap, which the tiles record.
    cmd = [exe, "assemble", "-o", str(out), "--quiet"] + tiles
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise FarmError(f"prtracer assemble failed ({r.returncode}):\n{r.stderr.strip()}")
    print(f"{out}: assembled from {n} tiles in {tdir}", file=sys.stderr)
    return 0


def _render_missing(opts, extra, exe, version, tdir: Path, missing: list[int], manifest: dict):
    from tqdm import tqdm

    ray, binary, scene = common.start(opts, exe)
    out = Path(opts.output)
    job = {
        "binary": binary,
        "scene": scene(opts.scene, [tdir, out]),
        "args": _with_threads(common.without_option(extra, "--stats"), opts.cpus_per_task),
        "stats": common.option_value(extra, "--stats") is not None,
        "tiles": opts.tiles,
        "cwd": os.getcwd(),
        "faults": {i: f for i in missing if (f := common.test_fault(i)) is not None},
    }
    task = ray.remote(_tile_task).options(**common.task_options(opts))
    stop_after = int(os.environ.get("PRTRACER_FARM_TEST_STOP_AFTER", "0"))  # the resume test
    pending = {task.remote(job, i): i for i in missing}
    n = opts.tiles
    rendered: list[int] = []
    t0 = time.monotonic()
    bar = tqdm(total=n, initial=n - len(missing), unit="tile", desc=out.name, disable=opts.quiet)

    def done(i: int, res: dict):
        if res["stats"] is not None:  # before the tile: a tile that exists has its stats
            common.write_atomic(tdir / stats_name(i, n), res["stats"])
        common.write_atomic(tdir / tile_name(i, n), res["bytes"])
        rendered.append(i)
        _log(tdir, {"tile": i, "node": res["node"], "seconds": round(res["seconds"], 3)})
        if stop_after and len(rendered) >= stop_after:
            bar.update(1)
            raise KeyboardInterrupt

    try:
        failed = common.collect(ray, pending, bar, done, lambda i: f"tile {i}/{n}")
    except KeyboardInterrupt:
        have = sum((tdir / tile_name(i, n)).is_file() for i in range(n))
        raise FarmError(
            f"interrupted: {have} of {n} tiles are in {tdir}; run the same command again to render the rest"
        ) from None
    bar.close()
    print(
        f"rendered {len(rendered)} tiles in {time.monotonic() - t0:.1f} s on {len(ray.nodes())} node(s)",
        file=sys.stderr,
    )
    if failed:
        lines = "\n".join(f"  tile {i}: {e}" for i, e in failed)
        raise FarmError(
            f"{len(failed)} of {n} tiles failed after {opts.retries} retries:\n{lines}\n"
            f"the other tiles are kept in {tdir}; fix the cause and run the same command again"
        )


def _with_threads(extra: list[str], cpus: int) -> list[str]:
    """Each task's prtracer uses the CPUs its task holds unless --threads is given."""
    if common.option_value(extra, "--threads") is not None:
        return list(extra)
    return list(extra) + ["--threads", str(cpus)]


def _log(tdir: Path, record: dict):
    """runs.jsonl: one line per tile rendered (which node, how long) — which tiles each run did."""
    record["time"] = time.strftime("%Y-%m-%dT%H:%M:%S")
    with open(tdir / "runs.jsonl", "a") as f:
        f.write(json.dumps(record) + "\n")
