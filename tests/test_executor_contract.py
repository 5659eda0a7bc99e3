"""One contract suite over every executor (``execution.base.Executor``'s docstring), on the synthetic problem.

Jobs come back exactly once, a setup error is raised by ``start()`` in the caller's process, a worker that
dies returns its job as lost and is replaced, and ``close()`` drops what is still queued or running.
"""

from __future__ import annotations

import dataclasses
import os
import signal
import time

import numpy as np
import pytest

from walktune.errors import WalktuneError
from walktune.execution import EXECUTORS, EvaluationSpec, Job, make_executor
from walktune.execution.synthetic import SYNTHETIC_OPTIMUM
from walktune.gains import Gains

SPEC = EvaluationSpec(problem="synthetic")
# The serial executor walks in the caller's process: it has no worker of its own to lose.
WITH_WORKERS = tuple(name for name in EXECUTORS if name != "serial")
COMPLETE = tuple(Gains.from_normalised(SYNTHETIC_OPTIMUM).to_vector())  # walks the whole (synthetic) duration


def jobs(n: int) -> list[Job]:
    rng = np.random.default_rng(3)
    return [Job(i, tuple(Gains.from_normalised(rng.random(14)).to_vector())) for i in range(n)]


def drain(executor) -> list:
    outcomes = []
    deadline = time.monotonic() + 120
    while executor.n_pending and time.monotonic() < deadline:
        outcomes.extend(executor.wait(timeout=5.0))
    return outcomes


@pytest.mark.parametrize("name", EXECUTORS)
def test_every_job_is_returned_exactly_once_with_the_same_walk_everywhere(name: str) -> None:
    batch = jobs(9)
    with make_executor(name, SPEC, n_workers=2) as executor:
        executor.submit(batch)
        outcomes = drain(executor)
    assert sorted(o.eval_id for o in outcomes) == list(range(9)) and executor.n_pending == 0
    with make_executor("serial", SPEC) as reference:
        reference.submit(batch)
        expected = {o.eval_id: dataclasses.replace(o.walk, wall_time_s=0.0) for o in drain(reference)}
    assert {o.eval_id: dataclasses.replace(o.walk, wall_time_s=0.0) for o in outcomes} == expected


@pytest.mark.parametrize("name", EXECUTORS)
def test_a_setup_error_is_raised_by_start(name: str) -> None:
    executor = make_executor(name, EvaluationSpec(robot="no-such-robot"), n_workers=1)
    try:
        with pytest.raises(WalktuneError, match="no-such-robot"):
            executor.start()
    finally:
        executor.close()


@pytest.mark.parametrize("name", WITH_WORKERS)
def test_a_lost_worker_returns_its_job_as_lost_and_is_replaced(name: str) -> None:
    slow = dataclasses.replace(SPEC, synthetic_cost_s=60.0)
    with make_executor(name, slow, n_workers=1) as executor:
        executor.submit([Job(0, tuple(Gains.from_normalised(np.full(14, 0.02)).to_vector()))])  # falls at once
        (first,) = drain(executor)
        pid = int(first.worker.rsplit(":", 1)[1])
        executor.submit([Job(1, COMPLETE)])  # 60 s of work
        time.sleep(1.0)
        os.kill(pid, signal.SIGKILL)
        (lost,) = drain(executor)
        assert (lost.eval_id, lost.is_lost, lost.episode) == (1, True, None)
        executor.submit([Job(2, tuple(Gains.from_normalised(np.full(14, 0.02)).to_vector()))])
        (after,) = drain(executor)
    assert after.eval_id == 2 and after.walk.walked_time_s > 0 and after.worker != first.worker


@pytest.mark.parametrize("name", EXECUTORS)
def test_close_drops_the_queued_and_running_jobs(name: str) -> None:
    slow = dataclasses.replace(SPEC, synthetic_cost_s=60.0)
    executor = make_executor(name, slow, n_workers=1)
    executor.start()
    started = time.monotonic()
    executor.submit([Job(i, COMPLETE) for i in range(3)])  # one running (not serial: it walks inside wait)
    time.sleep(0.5)
    executor.close()
    assert executor.n_pending == 0 and time.monotonic() - started < 30  # not the 180 s of the three walks
