"""The executor contract: run evaluations of one EvaluationSpec on a set of warm workers."""

from __future__ import annotations

import abc
import contextlib
import os
from collections import deque
from collections.abc import Iterable, Iterator
from typing import Any

from walktune.errors import WalktuneError
from walktune.execution.evaluation import EvaluationContext, EvaluationOutcome, EvaluationSpec, Job, worker_context

SETUP_TIMEOUT_S = 300.0  # how long a worker may take to build its context (load a robot, compile kernels)
# Thread pools a worker's numerical libraries may start; one thread per worker process, since
# the parallelism is across workers (the paper's code set these to 100 with 100 workers).
THREAD_ENV_VARS = (
    "OMP_NUM_THREADS",
    "OPENBLAS_NUM_THREADS",
    "MKL_NUM_THREADS",
    "VECLIB_MAXIMUM_THREADS",
    "NUMEXPR_NUM_THREADS",
    "BLIS_NUM_THREADS",
)


class WorkerSetupError(WalktuneError, RuntimeError):
    """A worker could not build its evaluation context (robot model, trajectory...)."""


class WorkersLost(WalktuneError, RuntimeError):
    """The executor's workers are gone with the machine that held them (a Ray cluster's head died):
    the run is interrupted, not failed; every finished evaluation is saved and it resumes."""


def build_worker_context(spec: EvaluationSpec) -> tuple[EvaluationContext | None, WalktuneError | None]:
    """Build this worker's context; a failure is returned (to be sent to the driver), not raised."""
    try:
        return worker_context(spec), None
    except WalktuneError as exc:
        return None, exc
    except Exception as exc:  # noqa: BLE001 - reported to the driver, which raises it
        return None, WorkerSetupError(f"worker setup failed: {type(exc).__name__}: {exc}")


def single_thread_env() -> dict[str, str]:
    return {name: "1" for name in THREAD_ENV_VARS}


@contextlib.contextmanager
def environment(values: dict[str, str]) -> Iterator[None]:
    """Set environment variables while workers are started (they inherit them), then restore."""
    saved = {name: os.environ.get(name) for name in values}
    os.environ.update(values)
    try:
        yield
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


class Executor(abc.ABC):
    """Runs jobs on ``n_workers`` workers, each holding a warm evaluation context.

    Contract:
      * ``start()`` brings every worker up and builds its context once (robot model, trajectory);
        a setup error (unknown robot...) is raised here, in the caller's process.
      * ``submit(jobs)`` queues jobs; a worker takes the next one as soon as it is free, so a walk
        that falls at 2 s frees its core at 2 s.
      * ``wait(timeout)`` blocks until at least one job has finished (or ``timeout`` seconds
        passed, or nothing is pending) and returns every finished outcome, in completion order.
      * a job is returned exactly once; a worker that dies returns its job as a lost evaluation
        (``lost_reason == "worker_lost"``, no ``episode``) and is replaced.
      * ``close()`` stops the workers; jobs still queued or running are dropped.
    """

    name: str = ""

    def __init__(self, spec: EvaluationSpec, n_workers: int) -> None:
        self.spec = spec
        self.n_workers = int(n_workers)
        self._queue: deque[Job] = deque()
        self._started = False

    @property
    def n_pending(self) -> int:
        """Jobs submitted and not yet returned by ``wait``."""
        return len(self._queue) + self._n_running()

    def submit(self, jobs: Iterable[Job]) -> None:
        if not self._started:
            self.start()
        self._queue.extend(jobs)
        self._dispatch()

    def start(self) -> None:
        if not self._started:
            self._start()
            self._started = True

    def close(self) -> None:
        if self._started:
            self._started = False
            self._queue.clear()
            self._close()

    def __enter__(self) -> Executor:
        self.start()
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    @abc.abstractmethod
    def wait(self, timeout: float | None = None) -> list[EvaluationOutcome]: ...

    @abc.abstractmethod
    def _start(self) -> None: ...

    @abc.abstractmethod
    def _close(self) -> None: ...

    @abc.abstractmethod
    def _dispatch(self) -> None:
        """Hand queued jobs to idle workers."""

    @abc.abstractmethod
    def _n_running(self) -> int: ...
