"""Lost work is retried: a worker process or Ray actor killed mid-tune costs no evaluation and no fall."""

from __future__ import annotations

import dataclasses
import os
import signal
from pathlib import Path

import pytest

from walktune.execution.process import ProcessExecutor
from walktune.storage import StudyStore, load_evaluations
from walktune.tuning.run import run_study
from walktune.tuning.settings import StudySettings

# Random search: its points do not depend on the order of the scores, so the reference run is exact.
SETTINGS = StudySettings(algorithm="random", budget=14, seed=4, problem="synthetic", synthetic_cost_s=0.8)
COLUMNS = ["eval_id", "score", "success", "walked_time_s", "failure"]


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory):
    path = tmp_path_factory.mktemp("reference") / "r.sqlite"
    run_study(path, dataclasses.replace(SETTINGS, synthetic_cost_s=0.0), executor="serial")
    return load_evaluations(path)[COLUMNS]


def assert_killed_evaluation_was_rerun(study: Path, reference, result) -> None:
    frame = load_evaluations(study)
    assert (result.status, result.done, len(frame)) == ("finished", SETTINGS.budget, SETTINGS.budget)
    assert sorted(frame.eval_id) == list(range(SETTINGS.budget))  # exactly the budget, none repeated
    with StudyStore.open(study, readonly=True) as store:
        lost = store.lost_attempts()
    assert len(lost) == 1 and not lost[0].final and result.lost_attempts == 1
    assert (frame.failure != "worker_lost").all()
    # the killed evaluation was run again: its stored walk is the one it has, not a fall of length 0
    assert frame[COLUMNS].equals(reference), (lost, frame[COLUMNS].compare(reference))


def run_killing_once(study: Path, pool, kill, after: int = 3):
    """Run the study on ``pool``, calling ``kill()`` (True once it killed) from the 3rd evaluation on."""
    state = {"killed": False}

    def on_progress(progress) -> None:
        if progress.done >= after and not state["killed"]:
            state["killed"] = kill()

    try:
        return run_study(study, SETTINGS, executor=pool, on_progress=on_progress)
    finally:
        pool.close()


def test_a_killed_worker_process_is_replaced_and_its_evaluation_rerun(tmp_path: Path, reference) -> None:
    pool = ProcessExecutor(SETTINGS.evaluation_spec(), n_workers=2)

    def kill() -> bool:
        busy = [w for w in pool._workers if w.job is not None]
        if not busy:
            return False
        os.kill(busy[0].process.pid, signal.SIGKILL)
        return True

    result = run_killing_once(tmp_path / "s.sqlite", pool, kill)
    assert_killed_evaluation_was_rerun(tmp_path / "s.sqlite", reference, result)


def test_a_killed_ray_actor_is_replaced_and_its_evaluation_rerun(tmp_path: Path, reference) -> None:
    import ray

    from walktune.execution.ray_executor import RayExecutor

    pool = RayExecutor(SETTINGS.evaluation_spec(), n_workers=2)

    def kill() -> bool:
        if not pool._running:
            return False
        actor, _ = next(iter(pool._running.values()))
        ray.kill(actor)
        return True

    result = run_killing_once(tmp_path / "s.sqlite", pool, kill)
    assert_killed_evaluation_was_rerun(tmp_path / "s.sqlite", reference, result)


def test_a_point_lost_on_every_attempt_fails_its_study_and_resumes_later(tmp_path: Path, reference) -> None:
    """After the last attempt the study stops (status failed, never a fall); resume re-runs the point."""
    pool = ProcessExecutor(SETTINGS.evaluation_spec(), n_workers=1)
    kills = {"n": 0}

    original_wait = pool.wait

    def wait(timeout=None):
        for worker in pool._workers:  # kill the worker of evaluation 2 (job ids 2, 3, 4: its attempts)
            if worker.job is not None and worker.job.eval_id in (2, 3, 4) and kills["n"] < 3:
                os.kill(worker.process.pid, signal.SIGKILL)
                kills["n"] += 1
        return original_wait(timeout)

    pool.wait = wait
    try:
        result = run_study(tmp_path / "s.sqlite", SETTINGS, executor=pool, max_attempts=3)
    finally:
        pool.close()
    assert (result.status, result.done, result.lost_attempts) == ("failed", 2, 3)
    with StudyStore.open(tmp_path / "s.sqlite", readonly=True) as store:
        assert [(a.eval_id, a.attempt, a.final) for a in store.lost_attempts()] == [(2, 1, False), (2, 2, False), (2, 3, True)]
        assert store.status() == "failed"
    resumed = run_study(tmp_path / "s.sqlite", resume=True, executor="serial")
    assert (resumed.status, resumed.done) == ("finished", SETTINGS.budget)
    assert load_evaluations(tmp_path / "s.sqlite")[COLUMNS].equals(reference)


def test_a_killed_worker_in_a_campaign_costs_no_evaluation(tmp_path: Path) -> None:
    """The campaign runs on the same scheduler: the lost evaluation is re-run in its own study."""
    from walktune.tuning.campaign import run_campaign
    from walktune.tuning.campaign_settings import CampaignSettings

    settings = CampaignSettings.build(algorithms=("random", "de"), objectives=("g1",), runs=1, budget=8, popsize=4,
                                      problem="synthetic", synthetic_cost_s=0.8)
    pool = ProcessExecutor(settings.study_settings(settings.studies()[0]).evaluation_spec(), n_workers=2)
    state = {"killed": False}

    def on_progress(progress) -> None:
        busy = [w for w in pool._workers if w.job is not None]
        if progress.done >= 3 and busy and not state["killed"]:
            os.kill(busy[0].process.pid, signal.SIGKILL)
            state["killed"] = True

    try:
        result = run_campaign(tmp_path / "c", settings, executor=pool, on_progress=on_progress)
    finally:
        pool.close()
    assert state["killed"] and (result.status, result.done) == ("finished", 16)
    lost = []
    for entry in settings.studies():
        frame = load_evaluations(tmp_path / "c" / entry.path)
        assert sorted(frame.eval_id) == list(range(8)) and (frame.failure != "worker_lost").all()
        with StudyStore.open(tmp_path / "c" / entry.path, readonly=True) as store:
            lost += store.lost_attempts()
    assert len(lost) == 1 and not lost[0].final
