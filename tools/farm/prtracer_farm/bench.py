"""`prtracer-farm bench`: `prtracer bench --json` over models × accelerators × intersectors, one
Ray task per combination, collected in one JSON-lines file (one line per ray set and run)."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

from . import common
from .common import FarmError

#: The options the sweep sets for each task.
SWEPT = ("--accel", "--intersector", "--json")


def _bench_task(job: dict, model_index: int, accel: str, intersector: str) -> list[dict]:
    exe = common.materialize_binary(job["binary"])
    spec = job["models"][model_index]
    scene = common.materialize_scene(spec)
    cmd = [exe, "bench"] + ([scene] if scene else []) + job["args"]
    cmd += ["--accel", accel, "--intersector", intersector, "--json"]
    cwd = job["cwd"] if spec is None or "path" in spec else str(Path(scene).parent)
    t0 = time.monotonic()
    r = subprocess.run(cmd, capture_output=True, text=True, cwd=cwd if os.path.isdir(cwd) else None)
    if r.returncode != 0:
        tail = "\n".join(r.stderr.strip().splitlines()[-15:])
        raise (common.TransientError if r.returncode < 0 else FarmError)(
            f"bench on {socket.gethostname()}: prtracer exited with {r.returncode}:\n  {' '.join(cmd)}\n{tail}"
        )
    rows = []
    for line in r.stdout.splitlines():
        line = line.strip()
        if line.startswith("{"):
            rows.append(json.loads(line))
    if not rows:
        raise FarmError(f"bench on {socket.gethostname()}: prtracer printed no JSON line:\n  {' '.join(cmd)}")
    return [{"node": common.worker_node(), "task_seconds": round(time.monotonic() - t0, 3), **row} for row in rows]


def run(opts, extra: list[str]) -> int:
    from tqdm import tqdm

    for name in SWEPT:
        if name in extra or any(a.startswith(name + "=") for a in extra):
            raise FarmError(f"{name}: the sweep sets this itself; leave it out")
    accels = [a for a in opts.accel.split(",") if a]
    isects = [x for x in opts.intersector.split(",") if x]
    models = opts.models or [None]
    for m in models:
        if m is not None and not Path(m).is_file():
            raise FarmError(f"{m}: no such model file")
    out = Path(opts.output)
    exe = common.driver_binary(opts.binary, remote_ok=opts.address is not None)
    version = common.binary_version(exe)
    args = extra if common.option_value(extra, "--threads") else extra + ["--threads", str(opts.cpus_per_task)]

    # A row names its combination (model, sha256, accel and intersector as asked, the options and
    # the binary): kept rows of the same combination are not run again.
    def key(m, a, x):
        return {
            "model": str(Path(m).resolve()) if m else None,
            "model_sha256": common.file_sha256(m) if m else None,
            "farm_accel": a,
            "farm_intersector": x,
            "farm_options": args,
            "prtracer": version,
        }

    keys = {(i, a, x): key(m, a, x) for i, m in enumerate(models) for a in accels for x in isects}
    done = set()
    if out.exists() and not opts.restart:
        for n, line in enumerate(out.read_text().splitlines(), 1):
            if not line.strip():
                continue
            try:
                row = json.loads(line)
            except ValueError as e:
                raise FarmError(f"{out}:{n}: not a JSON line ({e}); pass --restart to start it again") from e
            for k, want in keys.items():
                if all(row.get(f) == v for f, v in want.items()):
                    done.add(k)
    elif out.exists():
        out.unlink()
    todo = [k for k in keys if k not in done]
    if done:
        print(
            f"{out}: {len(done)} of {len(keys)} runs already there; running the other {len(todo)}",
            file=sys.stderr,
        )
    if not todo:
        return 0

    ray, binary, scene = common.start(opts, exe)
    job = {
        "binary": binary,
        "models": [scene(m, [out]) for m in models],
        "args": args,
        "cwd": os.getcwd(),
    }
    task = ray.remote(_bench_task).options(**common.task_options(opts))
    pending = {task.remote(job, i, a, x): (i, a, x) for (i, a, x) in todo}
    out.parent.mkdir(parents=True, exist_ok=True)

    def write_rows(k, rows):
        # Whole lines appended at once: a run is in the file completely or not at all
        # (up to a torn last line after a crash, which the next run reports).
        text = "".join(json.dumps({**keys[k], **row}, sort_keys=True) + "\n" for row in rows)
        with open(out, "a") as f:
            f.write(text)

    def describe(k):
        return f"{models[k[0]] or 'built-in'} {k[1]} {k[2]}"

    with tqdm(total=len(keys), initial=len(done), unit="run", disable=opts.quiet) as bar:
        failed = common.collect(ray, pending, bar, write_rows, describe)
    if failed:
        lines = "\n".join(f"  {models[i] or 'built-in'} --accel {a} --intersector {x}: {e}" for (i, a, x), e in failed)
        raise FarmError(f"{len(failed)} of {len(keys)} runs failed:\n{lines}")
    print(f"{out}: {len(todo)} runs added", file=sys.stderr)
    return 0
