"""`prtracer-farm render --address` on a Ray cluster of two nodes (both on this machine, one CPU
each, started with ray.cluster_utils.Cluster as Ray's own tests do): the tiles run on both nodes,
the binary reaches them through the object store (--ship-binary, into a fresh cache), and the
assembled image equals one `prtracer render` byte for byte."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest
from conftest import render_single

# Tiles of about half a second: long enough that the second node, whose worker starts later, gets some.
VIEW = ["--size", "512x384", "--samples", "8", "--seed", "3"]


@pytest.fixture()
def two_nodes(prtracer):
    try:
        from ray.cluster_utils import Cluster
    except ImportError:
        pytest.skip("ray is not installed")
    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 1, "include_dashboard": False})
    cluster.add_node(num_cpus=1)
    cluster.wait_for_nodes()
    yield cluster
    cluster.shutdown()


def test_tiles_spread_over_two_nodes_equal_the_single_render(tiled_prtracer, two_nodes, tmp_path):
    want = render_single(tiled_prtracer, tmp_path / "single.exr", *VIEW)
    out = tmp_path / "farm.exr"
    env = dict(os.environ, PRTRACER_FARM_CACHE=str(tmp_path / "cache"))
    # Its own process: this one may already be connected to the session's local Ray.
    cmd = [sys.executable, "-m", "prtracer_farm", "render", "--address", two_nodes.address, "--tiles", "8"]
    cmd += ["-o", str(out), "--binary", tiled_prtracer, "--ship-binary", "-q", *VIEW]
    r = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert "on 2 node(s)" in r.stderr, r.stderr
    assert out.read_bytes() == want
    nodes = {json.loads(line)["node"] for line in (tmp_path / "farm.exr.tiles" / "runs.jsonl").read_text().splitlines()}
    assert len(nodes) == 2, f"all 8 tiles ran on {nodes}"
    # The shipped binary, not the one on this machine's disk, is what the workers ran.
    assert any((tmp_path / "cache").rglob("*")), "nothing was shipped into the workers' cache"
