"""`batch --address` on a real two-node Ray cluster on this machine: a head node (`ray start
--head`, resource nodeA) and a second raylet (`ray start --address`, resource nodeB); the
manifest records which node ran each motion, and a crashed worker fails only its motion."""

import os
import shutil
import socket
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest
import ray

from geodesic_transfer.cli import main
from geodesic_transfer.errors import EXIT_OK
from geodesic_transfer.pipeline.batch import Job, _result, read_manifest
from geodesic_transfer.pipeline.batch_inputs import BatchItem

from .test_batch import FAST, MOTIONS, kit_subset

REPO_ROOT = Path(__file__).resolve().parents[2]
RAY = [sys.executable, "-m", "ray.scripts.scripts"]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def two_node_cluster():
    """The address of a head node (1 CPU, nodeA) joined by a second raylet (1 CPU, nodeB);
    both stopped afterwards (`ray stop`), their session files in a short temporary directory."""
    port = _free_port()
    temp = tempfile.mkdtemp(prefix="gt-ray-", dir="/tmp")  # Unix socket paths must stay short
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO_ROOT), os.environ.get("PYTHONPATH", "")]))
    common = ["--num-cpus=1", "--node-ip-address=127.0.0.1", "--disable-usage-stats"]
    try:
        head = [*RAY, "start", "--head", f"--port={port}", "--resources", '{"nodeA": 1}', f"--temp-dir={temp}"]
        head += ["--system-config", '{"worker_niceness": 0}']  # as the README's cluster command
        subprocess.run([*head, "--include-dashboard=false", *common], env=env, check=True, capture_output=True)
        second = [*RAY, "start", f"--address=127.0.0.1:{port}", "--resources", '{"nodeB": 1}', *common]
        subprocess.run(second, env=env, check=True, capture_output=True)
        yield f"127.0.0.1:{port}"
    finally:
        subprocess.run([*RAY, "stop"], env=env, capture_output=True)
        shutil.rmtree(temp, ignore_errors=True)


def _crash():
    os._exit(1)  # the worker process dies, as in a segfault or an out-of-memory kill


@pytest.mark.slow
@pytest.mark.realdata
def test_batch_on_a_two_node_cluster_uses_both_nodes(shared_data, tmp_path, two_node_cluster):
    ray.init(address=two_node_cluster, log_to_driver=False, logging_level="WARNING")
    try:
        assert sorted(r for n in ray.nodes() for r in n["Resources"] if r.startswith("node") and ":" not in r) == [
            "nodeA",
            "nodeB",
        ]
        job = Job(BatchItem(Path("x.xml"), "x"), "right", {}, "h")
        crashed = _result(ray.remote(max_retries=0)(_crash).remote(), job, 1.0)
        assert crashed["status"] == "failed" and crashed["error"].startswith("worker crashed: ")
    finally:
        ray.shutdown()
    inputs = kit_subset(shared_data, tmp_path / "kit", broken=False)
    out = tmp_path / "out"
    args = ["--quiet", "batch", str(inputs), "--out", str(out), "--address", two_node_cluster, "--workers", "2"]
    assert main([*args, *FAST]) == EXIT_OK
    records = read_manifest(out)
    assert sorted(records) == sorted(MOTIONS) and all(r["status"] == "done" for r in records.values())
    assert sorted(r["node"].split()[-1] for r in records.values()) == ["nodeA", "nodeB"]
    assert len({r["node_id"] for r in records.values()}) == 2
    assert [r["worker_niceness"] for r in records.values()] == [0, 0]  # the head's system config, on both nodes
