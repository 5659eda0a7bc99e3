"""Ray is safe by default: a local instance listens on 127.0.0.1 only; --address joins a cluster.

The listening sockets are read from /proc (every TCP socket in LISTEN state whose inode is held by
a process of the tune's process tree), while the tune runs, so every Ray service is seen up.
"""

from __future__ import annotations

import os
import socket
import sqlite3
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

SRC = str(Path(__file__).resolve().parents[1] / "src")
TUNE = [sys.executable, "-c", "from walktune.cli.main import app; app()", "tune"]
SMALL_TUNE = ["--executor", "ray", "--workers", "1", "--algo", "random", "--budget", "4", "--popsize", "2", "--nominal",
              "--verdict-trials", "0",
              "--duration", "2", "--seed", "0"]
LISTEN = "0A"
LOOPBACK = {"127.0.0.1", "::1", "::ffff:127.0.0.1"}


def env(**extra: str) -> dict[str, str]:
    path = os.pathsep.join(p for p in (SRC, os.environ.get("PYTHONPATH")) if p)
    return {**os.environ, "PYTHONPATH": path, **extra}


def _address(hex_address: str) -> str:
    raw = bytes.fromhex(hex_address)
    if len(raw) == 4:
        return socket.inet_ntop(socket.AF_INET, raw[::-1])
    words = b"".join(raw[i:i + 4][::-1] for i in range(0, 16, 4))  # /proc prints 4 host-order words
    return socket.inet_ntop(socket.AF_INET6, words)


def listening_sockets() -> dict[int, tuple[str, int]]:
    """inode -> (address, port) of every listening TCP socket of the machine."""
    sockets = {}
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        for line in Path(table).read_text().splitlines()[1:]:
            fields = line.split()
            local, state, inode = fields[1], fields[3], int(fields[9])
            if state == LISTEN:
                host, port = local.split(":")
                sockets[inode] = (_address(host), int(port, 16))
    return sockets


def process_tree(root: int) -> set[int]:
    parents = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            parents[int(entry.name)] = int(stat.rsplit(")", 1)[1].split()[1])
    tree, grew = {root}, True
    while grew:
        grew = False
        for pid, parent in parents.items():
            if parent in tree and pid not in tree:
                tree.add(pid)
                grew = True
    return tree


def socket_inodes(pid: int) -> set[int]:
    inodes = set()
    try:
        for fd in Path(f"/proc/{pid}/fd").iterdir():
            try:
                target = os.readlink(fd)
            except OSError:
                continue
            if target.startswith("socket:["):
                inodes.add(int(target[8:-1]))
    except OSError:
        pass
    return inodes


def listening_of_tree(root: int) -> set[tuple[str, int]]:
    listening = listening_sockets()
    return {listening[i] for pid in process_tree(root) for i in socket_inodes(pid) if i in listening}


def evaluations(study: Path) -> list[tuple[int, str]]:
    db = sqlite3.connect(f"{study.as_uri()}?mode=ro", uri=True)
    try:
        return db.execute("SELECT eval_id, worker FROM evaluations ORDER BY eval_id").fetchall()
    finally:
        db.close()


def test_a_local_ray_tune_listens_on_loopback_only(tmp_path: Path) -> None:
    study = tmp_path / "ray.sqlite"
    process = subprocess.Popen([*TUNE, *SMALL_TUNE, "--study", str(study)], env=env(), stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
    seen: set[tuple[str, int]] = set()
    deadline = time.monotonic() + 180
    while process.poll() is None:
        assert time.monotonic() < deadline, "the Ray tune did not finish in 180 s"
        seen |= listening_of_tree(process.pid)
        time.sleep(0.2)
    out, err = process.communicate()
    assert process.returncode == 0, err
    assert len(evaluations(study)) == 4
    ports = {port for _, port in seen}
    assert len(ports) >= 5, f"expected the driver, GCS, raylet and agents to listen, saw {sorted(seen)}"
    exposed = sorted(s for s in seen if s[0] not in LOOPBACK)
    assert not exposed, f"walktune's local Ray listens beyond 127.0.0.1: {exposed}"


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


@pytest.fixture()
def ray_cluster():
    """`ray start --head` on 127.0.0.1 in the foreground (--block); stopped by killing its process
    tree only (``ray stop`` would stop every Ray of the machine)."""
    port = _free_port()
    temp_dir = tempfile.mkdtemp(prefix="wtray-", dir="/tmp")  # short: Ray's socket paths must fit 107 bytes
    ray_cli = Path(sys.executable).with_name("ray")
    head = subprocess.Popen(
        [str(ray_cli), "start", "--head", "--block", "--node-ip-address", "127.0.0.1", "--port", str(port),
         "--num-cpus", "1", "--include-dashboard", "false", "--disable-usage-stats", "--temp-dir", temp_dir],
        env=env(RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER="0"), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        deadline = time.monotonic() + 90
        while True:
            assert head.poll() is None, "ray start --head exited"
            with socket.socket() as probe:
                if probe.connect_ex(("127.0.0.1", port)) == 0:
                    break
            assert time.monotonic() < deadline, "the Ray head did not open its port in 90 s"
            time.sleep(0.3)
        yield f"127.0.0.1:{port}", head.pid
    finally:
        tree = process_tree(head.pid)
        for signal_number in (15, 9):
            for pid in tree:
                try:
                    os.kill(pid, signal_number)
                except ProcessLookupError:
                    pass
            try:
                head.wait(timeout=3)
            except subprocess.TimeoutExpired:
                pass


def _name(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/comm").read_text().strip()
    except OSError:
        return ""


def test_a_tune_joins_a_ray_cluster_through_address(tmp_path: Path, ray_cluster: tuple[str, int]) -> None:
    address, head_pid = ray_cluster
    study = tmp_path / "cluster.sqlite"
    process = subprocess.Popen([*TUNE, *SMALL_TUNE, "--address", address, "--study", str(study)], env=env(),
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    cluster: set[int] = set()
    own: set[str] = set()
    deadline = time.monotonic() + 180
    while process.poll() is None:
        assert time.monotonic() < deadline, "the tune on the cluster did not finish in 180 s"
        cluster |= process_tree(head_pid)
        own |= {_name(pid) for pid in process_tree(process.pid)}
        time.sleep(0.2)
    _, err = process.communicate()
    assert process.returncode == 0, err
    rows = evaluations(study)
    assert [eval_id for eval_id, _ in rows] == [0, 1, 2, 3]
    assert {int(worker.rsplit(":", 1)[1]) for _, worker in rows} <= cluster  # walked in the cluster's worker
    assert not own & {"gcs_server", "raylet"}  # and the tune started no Ray of its own
