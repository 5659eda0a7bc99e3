"""Ray executor: one actor per CPU, each keeping a warm evaluation context.

``address=None`` starts a local Ray instance with ``n_workers`` CPUs that listens on 127.0.0.1
only, with the dashboard off (see ``start_local_ray``); ``address="auto"``, ``"HOST:PORT"`` or
``"ray://host:10001"`` joins a cluster, where walktune must be installed on every node. Ray has
no access control of its own worth the name: any process that reaches a cluster's ports can run
code on it, so Ray's advice is to run a cluster on a private network only. Ray is imported only
here, with an install hint when it is missing.
"""

from __future__ import annotations

import contextlib
import os
import socket
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from walktune.errors import ConfigurationError, WalktuneError
from walktune.execution.base import (
    SETUP_TIMEOUT_S,
    Executor,
    WorkerSetupError,
    WorkersLost,
    build_worker_context,
    environment,
    single_thread_env,
)
from walktune.execution.evaluation import EvaluationOutcome, EvaluationSpec, Job
from walktune.execution.ray_head import HeadWatch, reachable


def import_ray() -> Any:
    try:
        import ray
    except ImportError:
        raise ConfigurationError(
            "the ray executor needs Ray: pip install 'ray[default]' (or use --executor process)"
        ) from None
    return ray


class EvaluationActor:
    """Body of a Ray actor: builds the context once, then evaluates jobs."""

    def __init__(self, spec: EvaluationSpec) -> None:
        import signal

        signal.signal(signal.SIGINT, signal.SIG_IGN)
        # A setup error is kept and returned by ready(): raised in __init__, Ray would only report
        # "the actor died", without the error's type and message.
        self._context, self._setup_error = build_worker_context(spec)

    def ready(self) -> tuple[str | None, WalktuneError | None]:
        return (self._context.worker if self._context else None), self._setup_error

    def run(self, job: Job) -> EvaluationOutcome:
        assert self._context is not None
        return self._context.run(job)


def _local_runtime_env() -> dict[str, Any]:
    # Local workers must import the same walktune as the driver, installed or not.
    package_root = str(Path(__file__).resolve().parents[2])
    python_path = os.pathsep.join(p for p in (package_root, os.environ.get("PYTHONPATH")) if p)
    return {"env_vars": {**single_thread_env(), "PYTHONPATH": python_path}}


LOOPBACK = "127.0.0.1"
_CONNECT_TIMEOUT_S = 5.0
# Ray turns a node address of 127.0.0.1 into the machine's routable IP, and binds its servers to
# that address, unless multi-node clusters are disabled (its single-machine mode, the default on
# Windows and macOS). The variable reaches the processes ray.init starts; the constant is what the
# driver itself read when Ray was first imported.
_SINGLE_MACHINE_ENV = {"RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0", "RAY_USAGE_STATS_ENABLED": "0"}


@contextlib.contextmanager
def _single_machine(ray: Any) -> Iterator[None]:
    constants = ray._private.ray_constants
    saved = constants.ENABLE_RAY_CLUSTER
    constants.ENABLE_RAY_CLUSTER = False
    try:
        with environment(_SINGLE_MACHINE_ENV):
            yield
    finally:
        constants.ENABLE_RAY_CLUSTER = saved


def start_local_ray(ray: Any, n_cpus: int) -> None:
    """Start a Ray instance on this machine that listens on 127.0.0.1 only, with no dashboard.

    Raises ConfigurationError (after shutting it down) if Ray placed the node on another address:
    a Ray version where the single-machine switch no longer works is refused, not exposed.
    """
    with _single_machine(ray):
        ray.init(num_cpus=n_cpus, include_dashboard=False, dashboard_host=LOOPBACK, _node_ip_address=LOOPBACK,
                 runtime_env=_local_runtime_env(), log_to_driver=False, configure_logging=False)
    node_address = ray.util.get_node_ip_address()
    if node_address != LOOPBACK:
        ray.shutdown()
        raise ConfigurationError(
            f"the local Ray instance bound to {node_address}, not {LOOPBACK} (Ray {ray.__version__}); "
            "refusing to run it: use --executor process, or --address of a cluster on a private network"
        )


def check_address(address: str) -> tuple[str, int] | None:
    """The head's ``(host, port)`` of ``HOST:PORT`` or ``ray://HOST:PORT`` (its client port there),
    checked reachable: Ray itself retries an unreachable address for minutes. None for ``auto``."""
    if address == "auto":
        return None
    client = address.startswith("ray://")  # Ray Client: its server's port, 10001 unless given
    target = address[len("ray://"):] if client else address
    if client and target and not target.rpartition(":")[2].isdigit():
        target += ":10001"
    host, sep, port = target.rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ConfigurationError(f"--address must be auto, HOST:PORT or ray://HOST:PORT, got {address!r}")
    host = host.strip("[]")
    try:
        socket.create_connection((host, int(port)), timeout=_CONNECT_TIMEOUT_S).close()
    except OSError as exc:
        raise ConfigurationError(f"cannot reach a Ray cluster at --address {address!r}: {exc.strerror or exc}") from None
    return host, int(port)


def join_ray(ray: Any, address: str) -> HeadWatch:
    """Connect to a running cluster (``auto``, ``HOST:PORT`` or ``ray://HOST:PORT``).

    A cluster on this machine's loopback address (``ray start --head --node-ip-address 127.0.0.1``,
    with RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0) is joined in Ray's single-machine mode, else Ray
    would rewrite 127.0.0.1 into the machine's routable IP, where that cluster does not listen.

    Returns the started watch on the cluster's head (``ray_head``): a head that dies from here on,
    while connecting included, is one line within seconds, not Ray's after 60 s.
    """
    head = check_address(address)
    local = head is not None and head[0] in ("localhost", "::1", LOOPBACK) and not address.startswith("ray://")
    watch = HeadWatch(address, head).start() if head is not None else None
    try:
        with _single_machine(ray) if local else contextlib.nullcontext():
            ray.init(address=address, runtime_env={"env_vars": single_thread_env()},
                     log_to_driver=False, configure_logging=False)
    except (ConnectionError, RuntimeError, ValueError) as exc:
        if watch is not None:
            watch.stop()
        message = " ".join(str(exc).split())[:300]
        raise ConfigurationError(f"cannot join the Ray cluster at --address {address!r}: {message}") from None
    if watch is None:  # auto: the head is known once joined
        host, _, port = ray.get_runtime_context().gcs_address.rpartition(":")
        watch = HeadWatch(address, (host, int(port))).start()
    return watch


class RayExecutor(Executor):
    name = "ray"

    def __init__(
        self, spec: EvaluationSpec, n_workers: int | None = None, address: str | None = None,
        setup_timeout_s: float = SETUP_TIMEOUT_S,
    ) -> None:
        super().__init__(spec, n_workers or 0)
        self.address = address
        self.setup_timeout_s = setup_timeout_s  # actors that cannot be placed (no free CPU) never start
        self._owns_ray = False
        self._actors: list[Any] = []
        self._idle: list[Any] = []
        self._running: dict[Any, tuple[Any, Job]] = {}  # ObjectRef -> (actor, job)
        self._watch: HeadWatch | None = None  # the head of a cluster joined with --address
        self._stalled: list[Job] = []  # jobs whose actor died with the head

    def _start(self) -> None:
        ray = import_ray()
        if not ray.is_initialized():
            if self.address:
                self._watch = join_ray(ray, self.address)
            else:
                start_local_ray(ray, self.n_workers or os.cpu_count() or 1)
            self._owns_ray = True
        if not self.n_workers:
            self.n_workers = max(1, int(ray.cluster_resources().get("CPU", 1)))
        self._actor_cls = ray.remote(num_cpus=1, max_restarts=0)(EvaluationActor)
        self._actors = [self._actor_cls.remote(self.spec) for _ in range(self.n_workers)]
        try:
            ready = ray.get([actor.ready.remote() for actor in self._actors], timeout=self.setup_timeout_s)
        except ray.exceptions.GetTimeoutError:
            free = ray.available_resources().get("CPU", 0)
            self._close()
            raise WorkerSetupError(
                f"Ray did not start {self.n_workers} workers within {self.setup_timeout_s:g} s "
                f"({free:g} CPUs free in the cluster); ask for fewer --workers"
            ) from None
        except BaseException:
            self._close()
            raise
        errors = [error for _, error in ready if error]
        if errors:
            self._close()
            raise errors[0]
        self._idle = list(self._actors)
        if self._watch is not None:
            self._watch.connecting = False  # from here on a lost head is WorkersLost, raised by wait()

    def _close(self) -> None:
        ray = import_ray()
        if self._watch is not None:
            self._watch.stop()
            self._watch = None
        for actor in self._actors:
            try:
                ray.kill(actor)
            except Exception:  # noqa: BLE001 - already gone
                pass
        self._actors, self._idle, self._running, self._stalled = [], [], {}, []
        if self._owns_ray:
            ray.shutdown()
            self._owns_ray = False

    def _n_running(self) -> int:
        return len(self._running) + len(self._stalled)

    def _dispatch(self) -> None:
        while self._queue and self._idle:
            actor = self._idle.pop()
            job = self._queue.popleft()
            self._running[actor.run.remote(job)] = (actor, job)

    def wait(self, timeout: float | None = None) -> list[EvaluationOutcome]:
        if self._watch is not None:
            if self._stalled:  # the finished outcomes went out first; the stalled jobs are asked again on resume
                raise WorkersLost(self._watch.message)
            self._watch.check()
        if not self._running:
            return []
        ray = import_ray()
        refs = list(self._running)
        ready, _ = ray.wait(refs, num_returns=1, timeout=timeout)
        if ready:
            ready, _ = ray.wait(refs, num_returns=len(refs), timeout=0)
        outcomes = []
        for ref in ready:
            actor, job = self._running.pop(ref)
            try:
                outcomes.append(ray.get(ref))
                self._idle.append(actor)
            except ray.exceptions.RayActorError as exc:
                if self._watch is not None and not reachable(self._watch.head):
                    self._stalled.append(job)  # died with the head: no replacement would start
                    continue
                outcomes.append(EvaluationOutcome.lost(job.eval_id, "ray-actor", "worker_lost", str(exc)[:500]))
                index = self._actors.index(actor)
                self._actors[index] = self._actor_cls.remote(self.spec)
                self._idle.append(self._actors[index])
        self._dispatch()
        return outcomes
