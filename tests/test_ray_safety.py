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


def _start_head(port: int | None = None) -> tuple[subprocess.Popen, int]:
    """`ray start --head` on 127.0.0.1 in the foreground (--block), 1 CPU, no dashboard; returns
    once its port answers."""
    port = port or _free_port()
    temp_dir = tempfile.mkdtemp(prefix="wtray-", dir="/tmp")  # short: Ray's socket paths must fit 107 bytes
    ray_cli = Path(sys.executable).with_name("ray")
    head = subprocess.Popen(
        [str(ray_cli), "start", "--head", "--block", "--node-ip-address", "127.0.0.1", "--port", str(port),
         "--num-cpus", "1", "--include-dashboard", "false", "--disable-usage-stats", "--temp-dir", temp_dir],
        env=env(RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER="0"), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    deadline = time.monotonic() + 90
    while True:
        if head.poll() is not None:
            _kill_tree(head)
            raise AssertionError("ray start --head exited")
        with socket.socket() as probe:
            if probe.connect_ex(("127.0.0.1", port)) == 0:
                return head, port
        if time.monotonic() > deadline:
            _kill_tree(head)
            raise AssertionError("the Ray head did not open its port in 90 s")
        time.sleep(0.3)


def _kill_tree(head: subprocess.Popen, signals: tuple[int, ...] = (15, 9)) -> None:
    """Ends the head's process tree only (``ray stop`` would stop every Ray of the machine)."""
    tree = process_tree(head.pid)
    for signal_number in signals:
        for pid in tree:
            try:
                os.kill(pid, signal_number)
            except ProcessLookupError:
                pass
        try:
            head.wait(timeout=3)
        except subprocess.TimeoutExpired:
            pass


@pytest.fixture()
def ray_cluster():
    """A head on 127.0.0.1 for one test: ``(address, pid)``."""
    head, port = _start_head()
    try:
        yield f"127.0.0.1:{port}", head.pid
    finally:
        _kill_tree(head)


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


# --- the head of a cluster dies ------------------------------------------------------------------
HEAD_DEATH_TUNE = ["--problem", "synthetic", "--synthetic-cost", "2", "--executor", "ray", "--workers", "1",
                   "--algo", "random", "--budget", "24", "--popsize", "2", "--seed", "0"]
ESTABLISHED = "01"


def _connected_to(root: int, port: int) -> bool:
    """Whether a process of ``root``'s tree holds an established TCP connection to ``port``."""
    inodes = {i for pid in process_tree(root) for i in socket_inodes(pid)}
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        for line in Path(table).read_text().splitlines()[1:]:
            fields = line.split()
            if fields[3] == ESTABLISHED and int(fields[2].split(":")[1], 16) == port and int(fields[9]) in inodes:
                return True
    return False


def _count(study: Path) -> int:
    try:
        return len(evaluations(study))
    except sqlite3.Error:
        return 0


def _tune_on(port: int, study: Path, *extra: str) -> subprocess.Popen:
    return subprocess.Popen([*TUNE, *extra, "--address", f"127.0.0.1:{port}", "--study", str(study)], env=env(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)


def _our_line_only(err: str) -> str:
    """The last line of ``err``, after checking every other one is tune's own progress."""
    lines = err.strip().splitlines()
    assert "Traceback" not in err and lines, err
    assert all(line.startswith("random on ") or "/24 evaluations" in line for line in lines[:-1]), err
    return lines[-1]


def _tune_until_its_head_dies(study: Path, ready, what: str) -> float:
    """A tune on a fresh head, whose tree is SIGKILLed once ``ready(tune, port)`` holds; checks that
    the tune ends with exit 2 and our one line, and returns the seconds it lasted after the kill."""
    head, port = _start_head()
    try:
        process = _tune_on(port, study, *HEAD_DEATH_TUNE)
        deadline = time.monotonic() + 180
        while not ready(process, port):
            assert process.poll() is None, process.communicate()
            assert time.monotonic() < deadline, f"the tune did not {what} in 180 s"
            time.sleep(0.1)
        _kill_tree(head, (9,))
        killed = time.monotonic()
        _, err = process.communicate(timeout=90)
        elapsed = time.monotonic() - killed
    finally:
        _kill_tree(head)
    assert process.returncode == 2, err
    line = _our_line_only(err)
    assert line.startswith("walktune: error: the Ray cluster at --address") and "is gone" in line, line
    return elapsed


def _intact(study: Path) -> bool:
    db = sqlite3.connect(study)
    try:
        return db.execute("PRAGMA integrity_check").fetchone() == ("ok",)
    finally:
        db.close()


@pytest.mark.slow
def test_a_tune_survives_its_clusters_head_dying_and_resumes_to_exactly_its_budget(tmp_path: Path) -> None:
    """The head (and the actor on it) is SIGKILLed mid-tune: one line in seconds (Ray's own wait is
    60 s, then its line and exit 1), the study is intact and interrupted; resumed on a new head it
    ends with exactly its budget, every point asked once."""
    from walktune.storage import StudyStore

    study = tmp_path / "s.sqlite"
    elapsed = _tune_until_its_head_dies(study, lambda tune, port: _count(study) >= 3, "reach 3 evaluations")
    print(f"head killed mid-tune: one line after {elapsed:.1f} s")
    assert elapsed < 15, f"the tune took {elapsed:.1f} s to end after its head died"
    assert _intact(study)
    with StudyStore.open(study, readonly=True) as store:
        done = store.count()
        assert 3 <= done < 24 and store.status().value == "interrupted"
    head, port = _start_head()  # the cluster is back, on another port
    try:
        resumed = _tune_on(port, study, "--resume", "--executor", "ray", "--workers", "1")
        _, err = resumed.communicate(timeout=300)
    finally:
        _kill_tree(head)
    assert resumed.returncode == 0, err
    assert [eval_id for eval_id, _ in evaluations(study)] == list(range(24))
    with StudyStore.open(study, readonly=True) as store:
        assert store.status().value == "finished"


@pytest.mark.slow
def test_a_head_that_dies_while_a_tune_connects_is_one_line_within_10_s(tmp_path: Path) -> None:
    study = tmp_path / "s.sqlite"
    seen: list[bool] = []  # twice in a row: the driver's own connection, not the address check's probe

    def connected(tune: subprocess.Popen, port: int) -> bool:
        seen[:] = [*seen, _connected_to(tune.pid, port)][-2:]
        return seen == [True, True]

    elapsed = _tune_until_its_head_dies(study, connected, "connect")
    print(f"head killed while connecting: one line after {elapsed:.1f} s (study written: {study.exists()})")
    assert elapsed < 10, f"the tune took {elapsed:.1f} s to end after its head died while it connected"
    assert not study.exists() or _intact(study)  # the actors may have been up already: an interrupted run
