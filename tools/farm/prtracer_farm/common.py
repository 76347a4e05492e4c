"""What every command shares: finding the prtracer binary, connecting to Ray, getting the scene
and the binary to the workers, running prtracer in a task, atomic writes and run manifests."""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

#: Options of `prtracer render` that the farm sets itself, per tile or per frame.
FARM_OWNED = {"--crop", "--tile", "-o", "--output", "--adaptive-map"}


class FarmError(Exception):
    """A problem with the command line, the files or a run, reported without a traceback."""


class TransientError(FarmError):
    """prtracer killed by a signal (out of memory, a node shutting down): worth retrying, unlike
    its own errors (bad options, a bad scene), which a retry repeats."""


#: What Ray retries (`retry_exceptions`), besides worker and node deaths (`max_retries`).
RETRY_EXCEPTIONS = [TransientError]


def task_options(opts) -> dict:
    """Ray options of every tile, frame and bench task: its CPUs, its retries, and the SPREAD
    strategy (best effort: tasks spread over the cluster's nodes rather than packed onto the
    driver's, Ray's default hybrid policy)."""
    return {
        "num_cpus": opts.cpus_per_task,
        "max_retries": opts.retries,
        "retry_exceptions": RETRY_EXCEPTIONS,
        "scheduling_strategy": "SPREAD",
    }


# --- the binary -------------------------------------------------------------------------------


def repo_binary() -> Path | None:
    """target/release/prtracer of the source checkout this package sits in, if built."""
    here = Path(__file__).resolve()
    for up in here.parents:
        if (up / "Cargo.toml").is_file() and (up / "src").is_dir():
            target = Path(os.environ.get("CARGO_TARGET_DIR", up / "target"))
            if not target.is_absolute():
                target = up / target
            exe = target / "release" / "prtracer"
            return exe if exe.is_file() else None
    return None


def driver_binary(explicit: str | None, remote_ok: bool = False) -> str:
    """The prtracer the driver runs (for `info`, `assemble` and version checks): `--binary`,
    else `prtracer` on PATH, else target/release/prtracer of this source checkout. With
    `remote_ok` (a cluster with --address), a `--binary` missing here is taken for a path on
    the workers and the driver falls back to the others."""
    if explicit:
        found = shutil.which(explicit) if os.sep not in explicit else explicit
        if found and os.access(found, os.X_OK):
            return os.path.abspath(found)
        if not remote_ok:
            raise FarmError(f"--binary {explicit}: not an executable file on this machine")
        # A path valid on the workers only (a runtime_env working_dir, a node-local install):
        # this machine runs its own prtracer for `info` and `assemble`.
    found = shutil.which("prtracer")
    if found:
        return os.path.abspath(found)
    built = repo_binary()
    if built:
        return str(built)
    raise FarmError("no prtracer binary: put it on PATH, pass --binary PATH, or build it (cargo build --release)")


def binary_version(binary: str) -> str:
    """`prtracer --version`, e.g. "prtracer 0.1.0"."""
    try:
        out = subprocess.run([binary, "--version"], capture_output=True, text=True, check=True)
    except (OSError, subprocess.CalledProcessError) as e:
        raise FarmError(f"{binary} --version failed: {e}") from e
    return out.stdout.strip()


def file_sha256(path: str | os.PathLike) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


# --- Ray --------------------------------------------------------------------------------------


def connect(address: str | None, num_cpus: int | None = None, runtime_env: str | None = None):
    """Connects to the cluster at `address` ("auto": the one `ray start` runs on this machine;
    "ray://host:10001": Ray Client), or starts a local one (all cores, or `num_cpus`) when None.
    Returns the ray module."""
    try:
        import ray
    except ImportError as e:
        raise FarmError("Ray is not installed: pip install 'ray[default]' (or pip install ./tools/farm)") from e
    if ray.is_initialized():
        return ray
    # Inside a Ray job (`ray job submit`, a KubeRay RayJob) RAY_ADDRESS names the cluster.
    address = address or os.environ.get("RAY_ADDRESS") or None
    kwargs = {"log_to_driver": True, "include_dashboard": False} if address is None else {}
    if address is None and num_cpus is not None:
        kwargs["num_cpus"] = num_cpus
    if runtime_env:
        try:
            kwargs["runtime_env"] = json.loads(runtime_env)
        except ValueError as e:
            raise FarmError(f"--runtime-env {runtime_env!r}: not JSON ({e})") from e
    try:
        ray.init(address=address, **kwargs)
    except ConnectionError as e:
        raise FarmError(f"could not connect to the Ray cluster at {address}: {e}") from e
    return ray


def worker_node() -> str:
    """Inside a task: the machine and the Ray node that ran it ("host/node-id"), for the run logs
    (several Ray nodes may share one machine)."""
    import ray

    return f"{socket.gethostname()}/{ray.get_runtime_context().get_node_id()[:12]}"


def start(opts, exe: str):
    """Connects to the cluster of `opts` and makes what every command's tasks need:
    `(ray, binary spec, scene(path, exclude) -> scene spec)`, the binary and scenes shipped
    through the object store when `opts` (or a remote cluster) asks for it."""
    ray = connect(opts.address, opts.num_cpus, opts.runtime_env)
    remote = cluster_is_remote(ray)
    ship = ship_mode(ray, opts.ship)
    binary = binary_spec(ray, exe, opts.binary, opts.ship_binary, remote)

    def scene(path, exclude: list[Path]):
        return scene_spec(ray, path, ship, opts.ship_dir, exclude, opts.ship_limit_mib)

    return ray, binary, scene


def cluster_is_remote(ray) -> bool:
    """Whether some alive node of the cluster is another machine than the driver's."""
    me = ray.util.get_node_ip_address()
    nodes = [n for n in ray.nodes() if n.get("Alive")]
    return any(n.get("NodeManagerAddress") != me for n in nodes)


def ship_mode(ray, choice: str) -> bool:
    """--ship auto|always|never: whether to send the scene (and --ship-binary's binary) through
    the object store; auto = when the cluster has a node that is not this machine."""
    if choice == "always":
        return True
    if choice == "never":
        return False
    return cluster_is_remote(ray)


def bundle_dir(root: Path, exclude: list[Path], limit_bytes: int) -> dict[str, bytes]:
    """Every file under `root` (recursively, following no symlinked folders), as relative path →
    bytes, leaving out the `exclude` paths (the farm's own outputs); refuses more than
    `limit_bytes` in all."""
    files: dict[str, bytes] = {}
    total = 0
    excl = [e.resolve() for e in exclude]
    for dirpath, dirnames, filenames in os.walk(root):
        d = Path(dirpath)
        dirnames[:] = [n for n in dirnames if not any((d / n).resolve() == e for e in excl)]
        for name in filenames:
            p = d / name
            if any(p.resolve() == e for e in excl) or not p.is_file():
                continue
            total += p.stat().st_size
            if total > limit_bytes:
                raise FarmError(
                    f"--ship-dir {root}: more than {limit_bytes >> 20} MiB of files; pass a smaller "
                    f"--ship-dir (the folder the scene's files are in) or raise --ship-limit-mib"
                )
            files[str(p.relative_to(root))] = p.read_bytes()
    return files


def scene_spec(ray, scene: str | None, ship: bool, ship_dir: str | None, exclude: list[Path], limit_mib: int):
    """How a task finds the scene: None (the built-in scene), {"path": absolute path} (a
    cluster that shares this machine's files), or {"bundle": ObjectRef of bundle_dir(ship_dir),
    "sha": ..., "name": the scene relative to ship_dir} sent through the object store."""
    if scene is None:
        return None
    p = Path(scene).resolve()
    if not p.is_file():
        raise FarmError(f"{scene}: no such scene file")
    if not ship:
        return {"path": str(p)}
    root = Path(ship_dir).resolve() if ship_dir else p.parent
    try:
        name = str(p.relative_to(root))
    except ValueError:
        raise FarmError(f"--ship-dir {ship_dir}: the scene {scene} is not inside it") from None
    files = bundle_dir(root, exclude, limit_mib << 20)
    h = hashlib.sha256()
    for rel in sorted(files):
        h.update(rel.encode() + b"\0" + hashlib.sha256(files[rel]).digest())
    return {"bundle": [ray.put(files)], "sha": h.hexdigest(), "name": name, "cache": cache_root()}


def binary_spec(ray, driver_exe: str, explicit: str | None, ship_binary: bool, remote: bool):
    """How a task finds prtracer: {"bytes": [ObjectRef], "sha": ...} (--ship-binary: the driver's
    binary through the object store), {"path": ...} (the driver's binary on a local cluster, or
    --binary as given: a path valid on every worker), or {"path": "prtracer"} (the workers' PATH)."""
    if ship_binary:
        data = Path(driver_exe).read_bytes()
        return {"bytes": [ray.put(data)], "sha": hashlib.sha256(data).hexdigest(), "cache": cache_root()}
    if not remote:
        return {"path": driver_exe}
    return {"path": explicit or "prtracer"}


# --- in the task ------------------------------------------------------------------------------


def cache_root() -> str | None:
    """PRTRACER_FARM_CACHE on the driver: where the workers keep shipped scenes and binaries
    (default: prtracer-farm-UID in their temporary folder)."""
    return os.environ.get("PRTRACER_FARM_CACHE") or None


def _cache_dir(root: str | None = None) -> Path:
    d = Path(root) if root else Path(tempfile.gettempdir()) / f"prtracer-farm-{os.getuid()}"
    d.mkdir(parents=True, exist_ok=True)
    return d


def materialize_binary(spec) -> str:
    """The path of the prtracer to run on this worker (writing a shipped one once per node)."""
    import ray

    if "path" in spec:
        p = spec["path"]
        # A relative path is the worker's: its working directory is a runtime_env working_dir.
        found = os.path.abspath(p) if os.sep in p else shutil.which(p)
        if not found or not os.access(found, os.X_OK):
            raise FarmError(
                f"node {socket.gethostname()}: no prtracer binary at {p!r} (put prtracer on the "
                f"workers' PATH, pass --binary with a path valid there, or --ship-binary)"
            )
        return found
    exe = _cache_dir(spec["cache"]) / spec["sha"] / "prtracer"
    if not exe.is_file():
        exe.parent.mkdir(parents=True, exist_ok=True)
        data = ray.get(spec["bytes"][0])
        tmp = exe.with_name(f"prtracer.{os.getpid()}.tmp")
        tmp.write_bytes(data)
        tmp.chmod(0o755)
        os.replace(tmp, exe)
    return str(exe)


def materialize_scene(spec) -> str | None:
    """The scene path on this worker (unpacking a shipped bundle once per node)."""
    import ray

    if spec is None:
        return None
    if "path" in spec:
        if not os.path.isfile(spec["path"]):
            raise FarmError(
                f"node {socket.gethostname()}: no scene file {spec['path']} (a cluster whose nodes "
                f"do not share this file system needs --ship always)"
            )
        return spec["path"]
    root = _cache_dir(spec["cache"]) / ("scene-" + spec["sha"])
    if not (root / ".complete").is_file():
        tmp = Path(tempfile.mkdtemp(dir=_cache_dir(spec["cache"]), prefix="scene-tmp-"))
        for rel, data in ray.get(spec["bundle"][0]).items():
            f = tmp / rel
            f.parent.mkdir(parents=True, exist_ok=True)
            f.write_bytes(data)
        (tmp / ".complete").write_text("")
        try:
            os.rename(tmp, root)
        except OSError:  # another task on this node unpacked it first
            shutil.rmtree(tmp, ignore_errors=True)
    return str(root / spec["name"])


def _die_with_parent():
    """Linux: the child gets SIGKILL when the worker that started it dies (prctl
    PR_SET_PDEATHSIG), so a killed task leaves no orphan render behind."""
    if sys.platform.startswith("linux"):
        import ctypes

        try:
            ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)
        except OSError:
            pass


def run_prtracer(cmd: list[str], what: str, fault: dict | None = None, cwd: str | None = None) -> float:
    """Runs `cmd` to completion and returns its wall time; raises FarmError with the end of its
    stderr when it fails. `fault` (tests only): {"marker": path} — the first time (no marker
    file yet), create the marker and SIGKILL this worker process while prtracer runs."""
    t0 = time.monotonic()
    proc = subprocess.Popen(
        cmd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=_die_with_parent,
        cwd=cwd if cwd and os.path.isdir(cwd) else None,
    )
    if fault is not None and not os.path.exists(fault["marker"]):
        Path(fault["marker"]).write_text(f"{os.getpid()}\n")
        time.sleep(fault.get("delay", 0.05))
        os.kill(os.getpid(), signal.SIGKILL)
    out, err = proc.communicate()
    if proc.returncode != 0:
        tail = "\n".join(err.strip().splitlines()[-15:])
        raise (TransientError if proc.returncode < 0 else FarmError)(
            f"{what} on {socket.gethostname()}: prtracer exited with {proc.returncode}:\n  {' '.join(cmd)}\n{tail}"
        )
    return time.monotonic() - t0


def test_fault(index: int) -> dict | None:
    """PRTRACER_FARM_TEST_KILL=I:MARKER (read on the driver, for the fault test): kill the worker
    of task I once."""
    v = os.environ.get("PRTRACER_FARM_TEST_KILL")
    if not v:
        return None
    i, marker = v.split(":", 1)
    return {"marker": marker} if int(i) == index else None


# --- files ------------------------------------------------------------------------------------


def write_atomic(path: Path, data: bytes):
    """Writes `data` to `path` through a temporary file in the same folder and a rename, so a
    file that exists is whole."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def check_manifest(path: Path, want: dict, restart: bool, what: str) -> bool:
    """Compares the run description `want` with the one saved at `path`. Returns True when the
    saved run is the same (resume), False when there is none (or --restart: the caller clears
    the old results); raises FarmError on a mismatch, naming the differing fields."""
    if not path.exists() or restart:
        return False
    try:
        have = json.loads(path.read_text())
    except (OSError, ValueError) as e:
        raise FarmError(f"{path}: unreadable run manifest ({e}); pass --restart to start over") from e
    diffs = [k for k in sorted(set(want) | set(have)) if k != "created" and want.get(k) != have.get(k)]
    if not diffs:
        return True
    lines = "\n".join(f"  {k}: was {have.get(k)!r}, now {want.get(k)!r}" for k in diffs)
    raise FarmError(
        f"{path}: the {what} there come from another run:\n{lines}\n"
        f"pass --restart to discard them, or choose another output"
    )


def split_farm_args(extra: list[str]) -> list[str]:
    """Refuses the prtracer options the farm sets itself."""
    for a in extra:
        name = a.split("=", 1)[0]
        if name in FARM_OWNED:
            raise FarmError(f"{name}: the farm sets this itself; leave it out")
    return extra


def option_value(args: list[str], name: str) -> str | None:
    """The value of `--name V` / `--name=V` in a pass-through list (the last one)."""
    value = None
    for i, a in enumerate(args):
        if a == name and i + 1 < len(args):
            value = args[i + 1]
        elif a.startswith(name + "="):
            value = a.split("=", 1)[1]
    return value


def without_option(args: list[str], name: str, takes_value: bool = True) -> list[str]:
    out, skip = [], False
    for a in args:
        if skip:
            skip = False
            continue
        if a == name:
            skip = takes_value
            continue
        if a.startswith(name + "="):
            continue
        out.append(a)
    return out


# --- collecting the tasks' results ------------------------------------------------------------


def short_error(e: Exception) -> str:
    """The line of a task's failure worth showing: prtracer's own message, or the exception's last line."""
    cause = getattr(e, "cause", None)
    if isinstance(cause, FarmError):
        return str(cause)
    return str(e).strip().splitlines()[-1] if str(e).strip() else type(e).__name__


def collect(ray, pending: dict, bar, on_result, describe) -> list:
    """Waits for the tasks of `pending` (object ref -> key) in the order they finish: each result
    goes to `on_result(key, result)` and advances `bar` (tqdm); a task that failed after its
    retries is reported on the bar as `describe(key)` and returned with its error as
    `[(key, message), ...]`. On KeyboardInterrupt (or one raised by `on_result`) the tasks still
    pending are cancelled and the interrupt is raised on, for the caller's "run again" message."""
    failed = []
    try:
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            for ref in ready:
                key = pending.pop(ref)
                try:
                    result = ray.get(ref)
                except Exception as e:  # the task failed after its retries
                    failed.append((key, short_error(e)))
                    bar.write(f"{describe(key)} failed: {short_error(e)}")
                    continue
                on_result(key, result)
                bar.update(1)
    except KeyboardInterrupt:
        for ref in pending:
            ray.cancel(ref, force=True)
        bar.close()
        raise
    return failed
