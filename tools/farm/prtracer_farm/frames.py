"""`prtracer-farm frames`: a turntable or a camera path, one Ray task per frame, each a whole
`prtracer render` with `--eye/--target` (and `--up/--fov`) set for its frame."""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from . import common
from .common import FarmError
from .render import _with_threads, pixel_args

#: `prtracer info` options that change what is loaded (the rest of the pass-through is render's).
SCENE_OPTIONS = {
    "--scene-index": True,
    "--allow-external-files": False,
    "--max-texture-pixels": True,
    "--max-triangles": True,
}
_VEC = r"\[([-+0-9.eE]+), ([-+0-9.eE]+), ([-+0-9.eE]+)\]"


def parse_vec(s: str, what: str) -> tuple[float, float, float]:
    try:
        v = tuple(float(x) for x in s.split(","))
    except ValueError:
        v = ()
    if len(v) != 3:
        raise FarmError(f"{what} {s!r}: expected X,Y,Z")
    return v  # type: ignore[return-value]


def info_camera(exe: str, scene: str | None, extra: list[str]):
    """The render's base camera and the scene bounds' centre, from `prtracer info`: the file's
    camera (`--camera-index`, default the first), else the camera render frames the bounds with.
    Returns (eye, forward, centre)."""
    cmd = [exe, "info"] + ([scene] if scene else [])
    for name, takes_value in SCENE_OPTIONS.items():
        if takes_value:
            v = common.option_value(extra, name)
            if v is not None:
                cmd += [name, v]
        elif name in extra:
            cmd.append(name)
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise FarmError(f"{' '.join(cmd)} failed:\n{r.stderr.strip()}")
    text = r.stdout
    b = re.search(r"^bounds: " + _VEC + r" \.\. " + _VEC, text, re.M)
    if not b:
        raise FarmError(f"prtracer info printed no bounds for {scene or 'the built-in scene'}")
    lo, hi = [float(x) for x in b.groups()[:3]], [float(x) for x in b.groups()[3:]]
    centre = tuple((a + c) / 2 for a, c in zip(lo, hi))
    index = int(common.option_value(extra, "--camera-index") or 0)
    cams = re.findall(r"^\s+\[(\d+)\] \w+ camera at " + _VEC + " looking " + _VEC, text, re.M)
    framed = re.search(r"\(none: render frames the bounds with a \w+ camera at " + _VEC + " looking " + _VEC, text)
    if cams:
        chosen = [c for c in cams if int(c[0]) == index]
        if not chosen:
            raise FarmError(f"--camera-index {index}: the scene has {len(cams)} camera(s)")
        nums = [float(x) for x in chosen[0][1:]]
    elif framed:
        nums = [float(x) for x in framed.groups()]
    else:
        raise FarmError(f"prtracer info printed no camera for {scene or 'the built-in scene'}")
    return tuple(nums[:3]), tuple(nums[3:]), centre


def turntable(eye, target, degrees: float, frames: int, start: float):
    """Frame k's camera: `eye` turned about the vertical (+Y) axis through `target` by
    start + degrees·k/frames (360° over F frames is a loop without a repeated frame)."""
    cams = []
    for k in range(frames):
        a = math.radians(start + degrees * k / frames)
        # Exact zeros at quarter turns (cos 90° is 6e-17 in floating point), so a quarter turn
        # gives the same camera as the same numbers typed on prtracer's command line.
        c, s = (0.0 if abs(v) < 1e-12 else v for v in (math.cos(a), math.sin(a)))
        dx, dz = eye[0] - target[0], eye[2] - target[2]
        # A right-handed rotation about +Y: x' = x cos a + z sin a, z' = −x sin a + z cos a.
        e = (target[0] + dx * c + dz * s, eye[1], target[2] - dx * s + dz * c)
        cams.append({"eye": list(e), "target": list(target)})
    return cams


def orbit_target(eye, forward, centre):
    """The point the turntable turns about: on the camera's line of sight, nearest the centre
    of the bounds (so frame 0 looks exactly where the base camera looks); the centre itself
    when the camera looks away from it."""
    t = sum((c - e) * f for c, e, f in zip(centre, eye, forward)) / max(sum(f * f for f in forward), 1e-30)
    if t <= 0:
        return tuple(centre)
    return tuple(e + t * f for e, f in zip(eye, forward))


def read_camera_path(path: str):
    text = Path(path).read_text()
    try:
        data = json.loads(text)
    except ValueError:
        try:
            data = [json.loads(line) for line in text.splitlines() if line.strip()]
        except ValueError as e:
            raise FarmError(f"{path}: neither a JSON list nor JSON lines ({e})") from e
    if not isinstance(data, list) or not data:
        raise FarmError(f"{path}: expected a non-empty list of cameras")
    cams = []
    for k, c in enumerate(data):
        if not isinstance(c, dict) or "eye" not in c or "target" not in c:
            raise FarmError(f'{path}: camera {k} needs "eye" and "target" ([x, y, z] each)')
        cam = {}
        for key in ("eye", "target", "up"):
            if key in c:
                v = c[key]
                if not (isinstance(v, list) and len(v) == 3 and all(isinstance(x, (int, float)) for x in v)):
                    raise FarmError(f'{path}: camera {k}: "{key}" must be [x, y, z]')
                cam[key] = [float(x) for x in v]
        if "fov" in c:
            cam["fov"] = float(c["fov"])
        unknown = set(c) - {"eye", "target", "up", "fov"}
        if unknown:
            raise FarmError(f"{path}: camera {k}: unknown keys {sorted(unknown)} (eye, target, up, fov)")
        cams.append(cam)
    return cams


def camera_args(cam: dict) -> list[str]:
    def vec(v):
        return ",".join(repr(float(x)) for x in v)

    out = ["--eye", vec(cam["eye"]), "--target", vec(cam["target"])]
    if "up" in cam:
        out += ["--up", vec(cam["up"])]
    if "fov" in cam:
        out += ["--fov", repr(cam["fov"])]
    return out


def _frame_task(job: dict, index: int) -> dict:
    exe = common.materialize_binary(job["binary"])
    scene = common.materialize_scene(job["scene"])
    ext = job["ext"]
    with tempfile.TemporaryDirectory(prefix="prtracer-farm-frame-") as d:
        out = os.path.join(d, f"frame{ext}")
        cmd = [exe, "render"] + ([scene] if scene else []) + job["args"] + camera_args(job["cameras"][index])
        cmd += ["-o", out, "--quiet"]
        cwd = job["cwd"] if scene is None or "path" in job["scene"] else str(Path(scene).parent)
        seconds = common.run_prtracer(cmd, f"frame {index}", job["faults"].get(index), cwd=cwd)
        data = Path(out).read_bytes()
    return {"index": index, "bytes": data, "seconds": seconds, "node": common.worker_node()}


def run(opts, extra: list[str]) -> int:
    from tqdm import tqdm

    extra = common.split_farm_args(extra)
    for name in ("--eye", "--target", "--up", "--fov"):
        if opts.camera_path and common.option_value(extra, name) is not None:
            raise FarmError(f"{name}: --camera-path sets the camera of each frame; leave {name} out")
    pattern = opts.output
    try:
        if pattern % 0 == pattern % 1:
            raise TypeError
    except TypeError:
        raise FarmError(f"-o {pattern}: needs one %d-style field for the frame number, e.g. frame-%04d.png") from None
    ext = Path(pattern % 0).suffix.lower()
    if ext not in (".png", ".exr", ".pfm"):
        raise FarmError(f"-o {pattern}: frames must be .png, .exr or .pfm")
    exe = common.driver_binary(opts.binary, remote_ok=opts.address is not None)

    if opts.camera_path:
        cams = read_camera_path(opts.camera_path)
        if opts.frames is not None:
            if opts.frames > len(cams):
                raise FarmError(f"--frames {opts.frames}: {opts.camera_path} has {len(cams)} cameras")
            cams = cams[: opts.frames]
    else:
        if not opts.frames or opts.frames < 1:
            raise FarmError("--turntable needs --frames F (at least 1)")
        eye, forward, centre = info_camera(exe, opts.scene, extra)
        given_eye, given_target = common.option_value(extra, "--eye"), common.option_value(extra, "--target")
        if given_eye:
            eye = parse_vec(given_eye, "--eye")
        target = parse_vec(given_target, "--target") if given_target else None
        if target is None:
            target = orbit_target(eye, forward, centre) if not given_eye else tuple(centre)
        cams = turntable(eye, target, opts.turntable, opts.frames, opts.start_angle)
        extra = common.without_option(common.without_option(extra, "--eye"), "--target")

    first = Path(pattern % 0)
    mpath = first.parent / (Path(pattern).name + ".farm.json")
    manifest = {
        "tool": "prtracer-farm frames",
        "scene": str(Path(opts.scene).resolve()) if opts.scene else None,
        "scene_sha256": common.file_sha256(opts.scene) if opts.scene else None,
        "options": pixel_args(extra),
        "cameras": cams,
        "prtracer": common.binary_version(exe),
    }
    resuming = common.check_manifest(mpath, manifest, opts.restart, "frames")
    n = len(cams)
    paths = [Path(pattern % k) for k in range(n)]
    if not resuming:
        for p in paths:
            if p.exists() and not opts.restart:
                raise FarmError(
                    f"{p}: exists and is not from a prtracer-farm run of this command; pass --restart to overwrite"
                )
            p.unlink(missing_ok=True)
        first.parent.mkdir(parents=True, exist_ok=True)
        common.write_atomic(mpath, (json.dumps(manifest, indent=1) + "\n").encode())
    missing = [k for k in range(n) if not paths[k].is_file()]
    if n - len(missing):
        print(
            f"{n - len(missing)} of {n} frames already rendered; rendering the other {len(missing)}",
            file=sys.stderr,
        )
    if not missing:
        return 0

    ray, binary, scene = common.start(opts, exe)
    job = {
        "binary": binary,
        "scene": scene(opts.scene, paths + [mpath]),
        "args": _with_threads(extra, opts.cpus_per_task),
        "cameras": cams,
        "ext": ext,
        "cwd": os.getcwd(),
        "faults": {k: f for k in missing if (f := common.test_fault(k)) is not None},
    }
    task = ray.remote(_frame_task).options(**common.task_options(opts))
    pending = {task.remote(job, k): k for k in missing}
    t0 = time.monotonic()
    bar = tqdm(total=n, initial=n - len(missing), unit="frame", disable=opts.quiet)
    try:
        failed = common.collect(
            ray, pending, bar, lambda k, res: common.write_atomic(paths[k], res["bytes"]), lambda k: f"frame {k}"
        )
    except KeyboardInterrupt:
        raise FarmError("interrupted; run the same command again to render the missing frames") from None
    bar.close()
    print(
        f"rendered {n - len(failed) - (n - len(missing))} frames in {time.monotonic() - t0:.1f} s",
        file=sys.stderr,
    )
    if failed:
        lines = "\n".join(f"  frame {k}: {e}" for k, e in failed)
        raise FarmError(f"{len(failed)} of {n} frames failed after {opts.retries} retries:\n{lines}")
    return 0
