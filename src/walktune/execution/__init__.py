"""Transport: run a ``Job`` on some worker and get its ``EvaluationOutcome`` back (the worker-side
evaluation, the executors and the scheduler's one loop); studies and campaigns are ``walktune.tuning``.

``make_executor("process", spec, n_workers=2)``; ``EXECUTORS`` lists the names.
"""

from __future__ import annotations

from walktune.errors import ConfigurationError
from walktune.execution.base import Executor
from walktune.execution.evaluation import EvaluationOutcome, EvaluationSpec, Job, evaluate

EXECUTORS: tuple[str, ...] = ("process", "serial", "ray")


def check_executor(executor: str | Executor, workers: int | None) -> None:
    """A named executor must exist and a worker count be >= 1 (checked before any file is touched)."""
    if isinstance(executor, str) and executor not in EXECUTORS:
        raise ConfigurationError(f"unknown executor {executor!r}; choose one of {', '.join(EXECUTORS)}")
    if workers is not None and workers < 1:
        raise ConfigurationError(f"workers must be >= 1, got {workers}")


def make_executor(name: str, spec: EvaluationSpec, n_workers: int | None = None, address: str | None = None) -> Executor:
    """Build an executor by name (not started: ``start()`` or ``with`` brings the workers up)."""
    if n_workers is not None and n_workers < 1:
        raise ConfigurationError(f"workers must be >= 1, got {n_workers}")
    if address is not None and name != "ray":
        raise ConfigurationError(f"--address is for the ray executor, not {name!r}")
    if name == "serial":
        from walktune.execution.serial import SerialExecutor

        return SerialExecutor(spec)
    if name == "process":
        from walktune.execution.process import ProcessExecutor

        return ProcessExecutor(spec, n_workers)
    if name == "ray":
        from walktune.execution.ray_executor import RayExecutor

        return RayExecutor(spec, n_workers, address)
    raise ConfigurationError(f"unknown executor {name!r}; choose one of {', '.join(EXECUTORS)}")


__all__ = ["EXECUTORS", "EvaluationOutcome", "EvaluationSpec", "Executor", "Job", "check_executor", "evaluate", "make_executor"]
