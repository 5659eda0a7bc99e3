"""Local worker processes (the default executor): one warm evaluation context per process.

Each worker is a ``spawn``ed process, started with one BLAS/OpenMP thread (the variables are in
its environment before it imports numpy), that builds its context once and then evaluates jobs
sent over its own pipe. The driver keeps the queue and hands a job to a worker as soon as it is
free, so it always knows which worker runs what; a worker that dies (a simulator segfault) is
detected through its process sentinel, its job is returned as lost and the worker is replaced.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import warnings
from multiprocessing.connection import Connection, wait
from typing import Any

from walktune.execution.base import SETUP_TIMEOUT_S, Executor, WorkerSetupError, build_worker_context
from walktune.execution.base import environment, single_thread_env
from walktune.execution.evaluation import EvaluationOutcome, EvaluationSpec, Job



def _die_with_driver(driver_pid: int) -> None:
    """Linux: the kernel kills this worker the moment its driver dies, by any means (SIGKILL too),
    not at its next message (a walk takes seconds); elsewhere the closed pipe ends it then."""
    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL, 0, 0, 0)  # 1: PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass
    if os.getppid() != driver_pid:  # the driver died before the line above
        os._exit(0)


def _worker_main(conn: Connection, spec: EvaluationSpec, driver_pid: int = 0) -> None:
    # The driver decides what an interrupt means; workers must not die mid-episode on Ctrl-C.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if driver_pid:
        _die_with_driver(driver_pid)
    warnings.simplefilter("ignore")  # a library's warning is no line for the user's terminal
    context, error = build_worker_context(spec)
    if context is None:
        conn.send(("setup_error", error))
        return
    try:
        conn.send(("ready", context.worker))
        while True:
            message = conn.recv()
            if message is None:
                return
            conn.send(("done", context.run(message)))
    except (EOFError, BrokenPipeError, ConnectionResetError):  # the driver is gone
        return


class _Worker:
    def __init__(self, ctx: Any, spec: EvaluationSpec, index: int) -> None:
        self.conn, child_conn = ctx.Pipe(duplex=True)
        self.process = ctx.Process(
            target=_worker_main, args=(child_conn, spec, os.getpid()), name=f"walktune-worker-{index}", daemon=True
        )
        self.process.start()
        child_conn.close()
        self.job: Job | None = None
        self.name = f"pid{self.process.pid}"

    def await_ready(self) -> None:
        ready = wait([self.conn, self.process.sentinel], timeout=SETUP_TIMEOUT_S)
        if self.conn in ready:
            try:
                kind, payload = self.conn.recv()
            except EOFError:
                kind, payload = "died", None
            if kind == "ready":
                self.name = payload
                return
            if kind == "setup_error":
                raise payload
        code = self.process.exitcode
        raise WorkerSetupError(f"a worker process exited during setup (exit code {code})")

    def stop(self) -> None:
        try:
            self.conn.send(None)
        except (BrokenPipeError, OSError):
            pass
        self.process.join(timeout=1.0)
        if self.process.is_alive():
            self.process.terminate()
            self.process.join(timeout=1.0)
        self.conn.close()


class ProcessExecutor(Executor):
    """``n_workers`` local processes (default: all cores)."""

    name = "process"

    def __init__(self, spec: EvaluationSpec, n_workers: int | None = None) -> None:
        super().__init__(spec, n_workers or os.cpu_count() or 1)
        self._ctx = multiprocessing.get_context("spawn")
        self._workers: list[_Worker] = []

    def _spawn(self, index: int) -> _Worker:
        with environment(single_thread_env()):
            return _Worker(self._ctx, self.spec, index)

    def _start(self) -> None:
        try:
            self._workers = [self._spawn(i) for i in range(self.n_workers)]
            for worker in self._workers:  # contexts build in parallel; wait for all
                worker.await_ready()
        except BaseException:
            self._close()
            raise

    def _close(self) -> None:
        for worker in self._workers:
            worker.stop()
        self._workers = []

    def _n_running(self) -> int:
        return sum(worker.job is not None for worker in self._workers)

    def _dispatch(self) -> None:
        for worker in self._workers:
            if not self._queue:
                return
            if worker.job is None:
                job = self._queue.popleft()
                worker.job = job
                worker.conn.send(job)

    def wait(self, timeout: float | None = None) -> list[EvaluationOutcome]:
        busy = [w for w in self._workers if w.job is not None]
        if not busy:
            return []
        handles = {w.conn: w for w in busy} | {w.process.sentinel: w for w in busy}
        outcomes: list[EvaluationOutcome] = []
        for handle in wait(list(handles), timeout=timeout):
            worker = handles[handle]
            if worker.job is None:  # both its pipe and its sentinel were ready
                continue
            outcome = self._receive(worker)
            outcomes.append(outcome)
        self._dispatch()
        return outcomes

    def _receive(self, worker: _Worker) -> EvaluationOutcome:
        job = worker.job
        assert job is not None
        try:
            if worker.conn.poll():
                kind, outcome = worker.conn.recv()
                if kind == "done":
                    worker.job = None
                    return outcome
        except (EOFError, OSError):
            pass
        # The process died with the job: report it lost and replace the worker.
        worker.job = None
        worker.process.join(timeout=1.0)
        code = worker.process.exitcode
        index = self._workers.index(worker)
        worker.stop()
        replacement = self._spawn(index)
        self._workers[index] = replacement
        replacement.await_ready()
        return EvaluationOutcome.lost(
            job.eval_id, worker.name, "worker_lost", f"worker process died (exit code {code})"
        )
