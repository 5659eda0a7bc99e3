"""Ray executor: one actor per CPU, each keeping a warm evaluation context.

``address=None`` starts a local Ray instance with ``n_workers`` CPUs (no dashboard);
``address="auto"`` or ``"ray://host:10001"`` joins a cluster, where walktune must be installed on
every node. Ray is imported only here, with an install hint when it is missing.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from walktune.errors import ConfigurationError
from walktune.errors import WalktuneError
from walktune.execution.base import Executor, Job, WorkerSetupError, build_worker_context, single_thread_env
from walktune.execution.evaluation import EvaluationOutcome, EvaluationSpec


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

    def evaluate(self, eval_id: int, gains: tuple[float, ...]) -> EvaluationOutcome:
        assert self._context is not None
        return self._context.evaluate(eval_id, gains)


def _local_runtime_env() -> dict[str, Any]:
    # Local workers must import the same walktune as the driver, installed or not.
    package_root = str(Path(__file__).resolve().parents[2])
    python_path = os.pathsep.join(p for p in (package_root, os.environ.get("PYTHONPATH")) if p)
    return {"env_vars": {**single_thread_env(), "PYTHONPATH": python_path}}


class RayExecutor(Executor):
    name = "ray"

    def __init__(
        self, spec: EvaluationSpec, n_workers: int | None = None, address: str | None = None,
        setup_timeout_s: float = 300.0,
    ) -> None:
        super().__init__(spec, n_workers or 0)
        self.address = address
        self.setup_timeout_s = setup_timeout_s  # actors that cannot be placed (no free CPU) never start
        self._owns_ray = False
        self._actors: list[Any] = []
        self._idle: list[Any] = []
        self._running: dict[Any, tuple[Any, Job]] = {}  # ObjectRef -> (actor, job)

    def _start(self) -> None:
        ray = import_ray()
        if not ray.is_initialized():
            if self.address:
                ray.init(address=self.address, runtime_env={"env_vars": single_thread_env()},
                         log_to_driver=False, configure_logging=False)
            else:
                ray.init(num_cpus=self.n_workers or os.cpu_count() or 1, include_dashboard=False,
                         runtime_env=_local_runtime_env(), log_to_driver=False, configure_logging=False)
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

    def _close(self) -> None:
        ray = import_ray()
        for actor in self._actors:
            try:
                ray.kill(actor)
            except Exception:  # noqa: BLE001 - already gone
                pass
        self._actors, self._idle, self._running = [], [], {}
        if self._owns_ray:
            ray.shutdown()
            self._owns_ray = False

    def _n_running(self) -> int:
        return len(self._running)

    def _dispatch(self) -> None:
        while self._queue and self._idle:
            actor = self._idle.pop()
            job = self._queue.popleft()
            self._running[actor.evaluate.remote(job.eval_id, job.gains)] = (actor, job)

    def wait(self, timeout: float | None = None) -> list[EvaluationOutcome]:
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
                outcomes.append(EvaluationOutcome.lost(job.eval_id, self.spec, "ray-actor", "worker_lost", str(exc)[:500]))
                index = self._actors.index(actor)
                self._actors[index] = self._actor_cls.remote(self.spec)
                self._idle.append(self._actors[index])
        self._dispatch()
        return outcomes
