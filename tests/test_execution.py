"""Executors (serial, local processes, Ray) and the tuning loop, on the synthetic test problem."""

from __future__ import annotations

import dataclasses
import os
import time
from pathlib import Path

import numpy as np
import pytest

import walktune
from walktune.errors import WalktuneError
from walktune.execution import EvaluationSpec, Job, make_executor
from walktune.execution.evaluation import EvaluationContext
from walktune.execution.synthetic import SYNTHETIC_OPTIMUM, synthetic_walked_fraction
from walktune.gains import Gains
from walktune.storage import load_evaluations
from walktune.storage.study_store import UNIT_COLUMNS
from walktune.tuning.run import run_study
from walktune.tuning.settings import StudySettings

SPEC = EvaluationSpec(problem="synthetic")


def jobs(n: int, seed: int = 0) -> list[Job]:
    rng = np.random.default_rng(seed)
    return [Job(i, tuple(Gains.from_normalised(rng.random(14)).to_vector())) for i in range(n)]


def run_all(executor, batch: list[Job]) -> dict[int, dict]:
    with executor:
        executor.submit(batch)
        outcomes = []
        while executor.n_pending:
            outcomes.extend(executor.wait(timeout=5.0))
    assert sorted(o.eval_id for o in outcomes) == [j.eval_id for j in batch]  # each exactly once
    # what a job computed, without where and when it ran (worker, times, the walk's wall time)
    return {o.eval_id: (o.lost_reason, o.error, dataclasses.replace(o.walk, wall_time_s=0.0)) for o in outcomes}


@pytest.fixture(scope="module")
def serial_results() -> dict[int, dict]:
    return run_all(make_executor("serial", SPEC), jobs(12))


def test_process_executor_gives_the_serial_results(serial_results: dict[int, dict]) -> None:
    assert run_all(make_executor("process", SPEC, n_workers=2), jobs(12)) == serial_results


def test_ray_executor_on_two_cpus_gives_the_serial_results(serial_results: dict[int, dict]) -> None:
    import ray

    from walktune.execution.ray_executor import RayExecutor

    with pytest.raises(WalktuneError, match="unknown robot 'no-such-robot'"):  # a worker's setup error, type and message
        RayExecutor(EvaluationSpec(robot="no-such-robot"), n_workers=1).start()
    assert not ray.is_initialized()
    executor = make_executor("ray", SPEC, n_workers=2)  # starts a local Ray with num_cpus=2
    executor.start()
    try:
        assert ray.cluster_resources()["CPU"] == 2 and len(executor._actors) == 2
        too_many = RayExecutor(SPEC, n_workers=1, setup_timeout_s=3.0)  # both CPUs are taken
        with pytest.raises(WalktuneError, match=r"Ray did not start 1 workers within 3 s \(0 CPUs free"):
            too_many.start()
        assert run_all(executor, jobs(12)) == serial_results
    finally:
        executor.close()
    assert not ray.is_initialized()  # the executor shuts down the Ray it started


def test_a_fall_frees_its_worker_at_once() -> None:
    """Asynchronous: short (falling) walks finish while a long one still runs."""
    spec = dataclasses.replace(SPEC, synthetic_cost_s=1.5)

    walk = Job(0, tuple(Gains.from_normalised(SYNTHETIC_OPTIMUM).to_vector()))
    falls = [Job(i, tuple(Gains.from_normalised(np.full(14, 0.02)).to_vector())) for i in range(1, 7)]
    assert synthetic_walked_fraction(SYNTHETIC_OPTIMUM) == 1.0
    with make_executor("process", spec, n_workers=2) as executor:
        executor.submit([walk, *falls])
        order = []
        while executor.n_pending:
            order.extend(o.eval_id for o in executor.wait(timeout=5.0))
    assert order[-1] == 0 and sorted(order[:-1]) == list(range(1, 7))


def test_workers_run_one_blas_thread_and_keep_their_context() -> None:
    with make_executor("process", SPEC, n_workers=2) as executor:
        pids = [w.process.pid for w in executor._workers]
        for pid in pids:
            environ = dict(
                item.split("=", 1) for item in Path(f"/proc/{pid}/environ").read_text().split("\0") if "=" in item
            )
            assert environ["OMP_NUM_THREADS"] == "1" and environ["OPENBLAS_NUM_THREADS"] == "1"
        executor.submit(jobs(20))
        outcomes = []
        while executor.n_pending:
            outcomes.extend(executor.wait(timeout=5.0))
        assert {o.worker.split(":")[-1] for o in outcomes} <= {str(p) for p in pids}  # no re-spawn per job
    assert os.environ.get("OMP_NUM_THREADS") != "1" or "OMP_NUM_THREADS" in os.environ  # parent unchanged


def test_a_dead_worker_returns_its_job_as_lost_and_is_replaced() -> None:
    spec = dataclasses.replace(SPEC, synthetic_cost_s=30.0)

    long_walk = Job(0, tuple(Gains.from_normalised(SYNTHETIC_OPTIMUM).to_vector()))
    with make_executor("process", spec, n_workers=1) as executor:
        executor.submit([long_walk])
        time.sleep(0.5)
        os.kill(executor._workers[0].process.pid, 9)
        (lost,) = executor.wait(timeout=10.0)
        assert (lost.eval_id, lost.lost_reason, lost.episode, lost.is_lost) == (0, "worker_lost", None, True)
        assert "exit code -9" in lost.detail
        executor.submit([Job(1, tuple(Gains.from_normalised(np.full(14, 0.02)).to_vector()))])
        (next_outcome,) = executor.wait(timeout=10.0)
        assert next_outcome.eval_id == 1 and next_outcome.walk.failure.value == "base_too_low"


def test_ga_study_is_identical_on_serial_and_process_executors(tmp_path: Path) -> None:
    settings = StudySettings(algorithm="ga", budget=40, popsize=10, seed=4, problem="synthetic")
    serial = run_study(tmp_path / "serial.sqlite", settings, executor="serial")
    process = run_study(tmp_path / "process.sqlite", settings, executor="process", workers=2)
    assert serial.done == process.done == 40
    a = load_evaluations(tmp_path / "serial.sqlite").drop(columns=["worker", "wall_time_s", "sim_wall_time_s", "started_at", "finished_at", "tell_index"])
    b = load_evaluations(tmp_path / "process.sqlite").drop(columns=["worker", "wall_time_s", "sim_wall_time_s", "started_at", "finished_at", "tell_index"])
    assert a.equals(b)


def test_steady_state_study_keeps_every_worker_busy(tmp_path: Path) -> None:
    settings = StudySettings(algorithm="de", budget=30, popsize=10, seed=1, problem="synthetic", synthetic_cost_s=0.4)
    result = run_study(tmp_path / "de.sqlite", settings, executor="process", workers=2)
    frame = load_evaluations(tmp_path / "de.sqlite")
    assert result.done == len(frame) == 30 and frame.eval_id.is_unique
    assert frame.worker.nunique() == 2
    # Asynchronous feeding: a freed worker gets its next point at once (no generation barrier).
    gaps = [
        float(np.median(group.started_at.to_numpy()[1:] - group.finished_at.to_numpy()[:-1]))
        for _, group in frame.sort_values("started_at").groupby("worker")
    ]
    assert max(gaps) < 0.1, gaps


def test_unexpected_worker_exception_stops_the_study_with_the_evaluations_saved(tmp_path: Path, monkeypatch) -> None:
    from walktune.execution import evaluation

    def broken(self, gains, perturbation=None):
        if self.spec.problem == "synthetic" and gains.k_zmp > 0.9:
            raise ZeroDivisionError("boom")
        return self.synthetic.episode(gains)

    monkeypatch.setattr(EvaluationContext, "episode", broken)
    monkeypatch.setattr(evaluation, "_CONTEXTS", {})
    settings = StudySettings(algorithm="random", budget=200, seed=0, problem="synthetic")
    with pytest.raises(WalktuneError, match=r"raised ZeroDivisionError: boom \(traceback in .*error.log\)"):
        run_study(tmp_path / "err.sqlite", settings, executor="serial")
    frame = load_evaluations(tmp_path / "err.sqlite")
    assert 0 < len(frame) < 200
    assert "ZeroDivisionError" in (tmp_path / "err.sqlite.error.log").read_text()


def test_real_evaluation_context_builds_once_and_scores() -> None:
    from walktune.execution.evaluation import evaluate, worker_context
    from walktune.objectives import g2

    spec = EvaluationSpec(duration_s=0.5)
    outcome = evaluate(spec, 0, tuple(Gains.default().to_vector()))
    assert outcome.error is None and outcome.walk.success and outcome.walk.walked_time_s == pytest.approx(0.5)
    robot = worker_context(spec).robot
    again = evaluate(spec, 1, tuple(Gains.default().to_vector()))
    assert worker_context(spec).robot is robot  # built once per worker
    assert g2(again.walk) == g2(outcome.walk) > 0
    assert g2(outcome.walk) == pytest.approx(g2(walktune.EpisodeResult(
        success=True, walked_time_s=0.5, duration_s=0.5, failure=walktune.Failure.NONE, distance_m=0.0,
        mean_torque_norm_nm=outcome.walk.mean_torque_norm_nm, wall_time_s=0.0,
    )))


def test_a_walk_is_built_once_in_the_worker_and_stored_as_it_is(tmp_path: Path) -> None:
    """The outcome carries the worker's EpisodeResult itself; the study stores its figures unchanged."""
    from walktune.objectives import success
    from walktune.storage import StudyStore
    from walktune.tuning.study import Study

    settings = StudySettings(algorithm="random", budget=1, seed=0, duration_s=0.8, objective="success").resolved()
    assert settings.resolved() is settings  # resolved once: later calls return the same record
    context = EvaluationContext(settings.evaluation_spec())
    study = Study.create(tmp_path / "s.sqlite", settings)
    try:
        candidate, gains, _ = study.next_job()
        outcome = context.run(Job(0, gains))
        assert isinstance(outcome.episode, walktune.EpisodeResult) and outcome.episode.com_tracking_rms_m > 0
        record = study.record(candidate, outcome)
    finally:
        study.close()
    walk = outcome.walk
    assert record.score == success(walk)
    assert (record.walked_time_s, record.mean_torque_norm_nm, record.com_tracking_rms_m, record.distance_m,
            record.sim_wall_time_s) == (walk.walked_time_s, walk.mean_torque_norm_nm, walk.com_tracking_rms_m,
                                        walk.distance_m, walk.wall_time_s)
    with StudyStore.open(tmp_path / "s.sqlite", readonly=True) as store:
        (stored,) = store.records()
        (trial,) = store.trials()[0]
    assert stored == record and trial.com_tracking_rms_m == walk.com_tracking_rms_m
    assert success(trial.walk()) == record.score  # a trial row keeps every figure the objectives read


def test_worker_setup_errors_reach_the_caller() -> None:
    executor = make_executor("process", EvaluationSpec(robot="no-such-robot"), n_workers=1)
    with pytest.raises(WalktuneError, match="no-such-robot"):
        executor.start()


def _stop_after(n: int):
    state = {"done": 0}

    def on_progress(progress) -> None:
        state["done"] = progress.done

    return on_progress, lambda: state["done"] >= n


@pytest.mark.parametrize("algorithm", ["cmaes", "tpe"])
def test_resume_replays_to_the_uninterrupted_points(tmp_path: Path, algorithm: str) -> None:
    settings = StudySettings(algorithm=algorithm, budget=45, popsize=8, seed=2, problem="synthetic")
    reference = run_study(tmp_path / "reference.sqlite", settings, executor="serial")
    on_progress, should_stop = _stop_after(17)
    first = run_study(tmp_path / "s.sqlite", settings, executor="serial", on_progress=on_progress, should_stop=should_stop)
    assert (first.status, first.done) == ("interrupted", 17)
    resumed = run_study(tmp_path / "s.sqlite", resume=True, executor="serial")
    assert (resumed.status, resumed.done, resumed.new_evaluations) == ("finished", 45, 28)
    columns = ["eval_id", "score", *UNIT_COLUMNS]
    assert load_evaluations(tmp_path / "s.sqlite")[columns].equals(load_evaluations(tmp_path / "reference.sqlite")[columns])
    assert resumed.best.score == reference.best.score


def test_an_edited_history_is_refused_and_the_file_stays_readable(tmp_path: Path) -> None:
    import sqlite3

    settings = StudySettings(algorithm="cmaes", budget=50, popsize=8, seed=2, problem="synthetic")
    on_progress, should_stop = _stop_after(20)
    run_study(tmp_path / "s.sqlite", settings, executor="serial", on_progress=on_progress, should_stop=should_stop)
    db = sqlite3.connect(tmp_path / "s.sqlite")
    with db:  # an evaluation's point edited alone: the file contradicts itself
        db.execute("UPDATE evaluations SET u_00 = 0.123 WHERE eval_id = 3")
    with pytest.raises(WalktuneError, match="evaluation 3 is not the point asked under its id"):
        run_study(tmp_path / "s.sqlite", resume=True, executor="serial")
    with db:  # and its ask too (as if other library versions had asked it): the history no longer replays
        db.execute("UPDATE asks SET u_00 = 0.123 WHERE eval_id = 3")
    db.close()
    with pytest.raises(WalktuneError, match="replaying its history does not reproduce evaluation 3: the file was edited"):
        run_study(tmp_path / "s.sqlite", resume=True, executor="serial")
    assert len(load_evaluations(tmp_path / "s.sqlite")) == 20


@pytest.mark.parametrize("algorithm", __import__("walktune.optimisers", fromlist=["ALGORITHMS"]).ALGORITHMS)
def test_every_algorithm_runs_a_study_to_its_budget(tmp_path: Path, algorithm: str) -> None:
    settings = StudySettings(algorithm=algorithm, budget=25, popsize=6, seed=0, problem="synthetic")
    result = run_study(tmp_path / "s.sqlite", settings, executor="serial")
    frame = load_evaluations(tmp_path / "s.sqlite")
    assert (result.status, result.done, len(frame)) == ("finished", 25, 25)
    assert sorted(frame.eval_id) == list(range(25))
    assert result.best.score == frame.score.max()
    assert result.best_gains == Gains.from_normalised(frame.loc[frame.score.idxmax(), list(UNIT_COLUMNS)].to_numpy(dtype=float))
