"""Evaluate in the calling process, one job at a time: deterministic, for debugging and tests."""

from __future__ import annotations

from walktune.execution.base import Executor
from walktune.execution.evaluation import EvaluationOutcome, EvaluationSpec, worker_context


class SerialExecutor(Executor):
    name = "serial"

    def __init__(self, spec: EvaluationSpec, n_workers: int = 1) -> None:
        super().__init__(spec, 1)

    def _start(self) -> None:
        worker_context(self.spec)

    def _close(self) -> None:
        pass

    def _dispatch(self) -> None:
        pass

    def _n_running(self) -> int:
        return 0

    def wait(self, timeout: float | None = None) -> list[EvaluationOutcome]:
        if not self._queue:
            return []
        job = self._queue.popleft()
        return [worker_context(self.spec).run(job)]
