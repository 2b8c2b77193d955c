"""`batch --address` on a real two-node Ray cluster on this machine: a head node (`ray start
--head`, resource nodeA) and a second raylet (`ray start --address`, resource nodeB); the
manifest records which node ran each motion, and a crashed worker fails only its motion."""

import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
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


def _ray_node(args: list[str], env: dict) -> subprocess.Popen:
    """A Ray node in the foreground (`ray start --block`): its raylet and services end with
    this process, so stopping it touches no other Ray on the machine (`ray stop` would)."""
    return subprocess.Popen(
        [*RAY, "start", "--block", *args], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE
    )


def _wait_for_nodes(address: str, count: int, env: dict, nodes: list[subprocess.Popen]) -> None:
    status = [*RAY, "status", f"--address={address}"]
    for _ in range(120):
        for node in nodes:
            if node.poll() is not None:
                raise RuntimeError(f"ray start exited with {node.returncode}: {node.stderr.read().decode()[-2000:]}")
        shown = subprocess.run(status, env=env, capture_output=True, text=True)
        if shown.returncode == 0 and shown.stdout.count("node_") >= count:
            return
        time.sleep(0.5)
    raise RuntimeError(f"{count} Ray node(s) at {address} did not come up within 60 s")


@pytest.fixture
def two_node_cluster():
    """The address of a head node (1 CPU, nodeA) joined by a second raylet (1 CPU, nodeB),
    each a `ray start --block` process ended afterwards; their session files in a short
    temporary directory."""
    port = _free_port()
    address = f"127.0.0.1:{port}"
    temp = tempfile.mkdtemp(prefix="gt-ray-", dir="/tmp")  # Unix socket paths must stay short
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO_ROOT), os.environ.get("PYTHONPATH", "")]))
    common = ["--num-cpus=1", "--node-ip-address=127.0.0.1", "--disable-usage-stats"]
    nodes: list[subprocess.Popen] = []
    try:
        head = ["--head", f"--port={port}", "--resources", '{"nodeA": 1}', f"--temp-dir={temp}"]
        head += ["--system-config", '{"worker_niceness": 0}']  # as the README's cluster command
        nodes.append(_ray_node([*head, "--include-dashboard=false", *common], env))
        _wait_for_nodes(address, 1, env, nodes)
        nodes.append(_ray_node([f"--address={address}", "--resources", '{"nodeB": 1}', *common], env))
        _wait_for_nodes(address, 2, env, nodes)
        yield address
    finally:
        for node in reversed(nodes):
            node.terminate()
            try:
                node.wait(timeout=30)
            except subprocess.TimeoutExpired:
                node.kill()
                node.wait()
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
    # without --address, batch starts a Ray of its own beside the running cluster (not joining it)
    local = tmp_path / "local"
    assert main(["--quiet", "batch", str(inputs), "--out", str(local), "--workers", "1", *FAST]) == EXIT_OK
    nodes = {r["node"] for r in read_manifest(local).values()}
    assert len(nodes) == 1 and not any(n.endswith(("nodeA", "nodeB")) for n in nodes), nodes
