"""Multi-fidelity search (ASHA over the robust trials): rungs, promotion, resume, workers, real walks."""

from __future__ import annotations

import dataclasses
import sqlite3
from pathlib import Path

import numpy as np
import pytest

from walktune.errors import ConfigurationError, StudyError
from walktune.execution.evaluation import EvaluationContext, EvaluationSpec, RobustTrial
from walktune.execution.synthetic import SYNTHETIC_OPTIMUM, SYNTHETIC_SCALES
from walktune.gains import LOWER_BOUNDS, UPPER_BOUNDS, Gains
from walktune.simulation.result import combine_results
from walktune.storage import StudyStore
from walktune.tuning.fidelity import FidelitySpec
from walktune.tuning.fidelity_study import FidelityStudy, best_walk_count, fidelity_summary
from walktune.tuning.run import run_study
from walktune.tuning.settings import StudySettings
from walktune.tuning.studies import create_study, resume_study, study_class
from walktune.tuning.study import Study, StudyCore

K = 8


def near_optimum(half_width: float) -> dict[str, tuple[float, ...]]:
    """A box around the synthetic problem's known optimum, where random vectors differ (no floor)."""
    u_low, u_high = np.clip(SYNTHETIC_OPTIMUM - half_width, 0, 1), np.clip(SYNTHETIC_OPTIMUM + half_width, 0, 1)
    span = UPPER_BOUNDS - LOWER_BOUNDS
    return {"lower": tuple(LOWER_BOUNDS + u_low * span), "upper": tuple(LOWER_BOUNDS + u_high * span)}


def synthetic(**changes) -> StudySettings:
    values = dict(problem="synthetic", algorithm="random", budget=32, trials=K, fidelity="asha:eta=2",
                  seed=3, **near_optimum(0.25))
    return StudySettings(**{**values, **changes})


def stored(path: Path) -> tuple[list, list, list]:
    """What a study computed (asks, evaluations, episodes), without where and when it ran."""
    with StudyStore.open(path, readonly=True) as store:
        asks = [(a.eval_id, a.tells_before, a.unit_vector) for a in store.asks()]
        evaluations = [(r.eval_id, r.tell_index, r.score, r.walked_time_s) for r in store.records()]
        trials = [(t.eval_id, t.trial, t.walked_time_s, t.mean_torque_norm_nm)
                  for walked in store.trials().values() for t in walked]
    return asks, evaluations, trials


def test_fidelity_spec_rungs_and_refusals() -> None:
    assert FidelitySpec.parse("asha:eta=2").rungs(8) == (1, 2, 4, 8)
    assert FidelitySpec.parse("asha").rungs(10) == (1, 3, 10)  # not 1, 3, 9, 10: a rung doubles the trials
    assert FidelitySpec.parse("asha").rungs(8) == (1, 3, 8)
    assert FidelitySpec.parse(" asha : eta = 2 , min = 2 ").rungs(9) == (2, 4, 9)
    assert FidelitySpec.parse("full").rungs(8) == (8,)
    assert str(FidelitySpec.parse("asha:min=1")) == "asha:eta=3,min=1"
    rotating = FidelitySpec.parse("asha:eta=3,min=1,rotate=1")
    assert str(rotating) == "asha:eta=3,min=1,rotate=1" and FidelitySpec.parse(str(rotating)) == rotating
    assert rotating.order(8, 0) == tuple(range(8)) and rotating.order(8, 11) == (3, 4, 5, 6, 7, 0, 1, 2)
    assert FidelitySpec.parse("asha").order(8, 11) == tuple(range(8))  # without rotate: every vector trial 0 first
    for bad in ["", "hyperband", "asha:", "asha:eta", "asha:eta=1", "asha:eta=x", "asha:min=0", "asha:k=2",
                "asha:eta=2,eta=3", "full:eta=2", "asha:eta=101", "asha:rotate=2", "full:rotate=1", "asha:end=2"]:
        with pytest.raises(ConfigurationError):
            FidelitySpec.parse(bad)
    with pytest.raises(ConfigurationError, match="of more trials than its first rung"):
        synthetic(trials=0).resolved()
    with pytest.raises(ConfigurationError, match="of more trials than its first rung"):
        synthetic(fidelity="asha:min=8").resolved()


def test_multi_fidelity_promotes_the_best_of_a_synthetic_problem(tmp_path: Path) -> None:
    """Random search asks the same vectors at both fidelities: successive halving must carry the best of
    them (by its full K-trial score) to the top rung, report it as the study's best with the score full
    fidelity gives it, and pay well under half the episodes."""
    multi = run_study(tmp_path / "asha.sqlite", synthetic(), executor="serial")
    full = run_study(tmp_path / "full.sqlite", synthetic(fidelity="full"), executor="serial")
    assert multi.status == full.status == "finished" and multi.done == full.done == 32
    with StudyStore.open(tmp_path / "full.sqlite", readonly=True) as store:
        full_scores = {r.eval_id: r.score for r in store.records()}
    best = max(full_scores, key=full_scores.get)
    assert multi.best.eval_id == full.best.eval_id == best
    assert multi.best.score == pytest.approx(full_scores[best], rel=1e-12)  # the same K draws: the same score
    # the known optimum: the promoted best lies nearer to it than most of the vectors asked
    with StudyStore.open(tmp_path / "asha.sqlite", readonly=True) as store:
        distance = {r.eval_id: float(np.linalg.norm((Gains.from_vector(r.gains).to_normalised() - SYNTHETIC_OPTIMUM)
                                                    * SYNTHETIC_SCALES)) for r in store.records()}
    assert distance[best] < np.median(list(distance.values()))
    summary = fidelity_summary(tmp_path / "asha.sqlite")
    assert summary.rungs == (1, 2, 4, 8) and summary.vectors_per_rung[0] == 32
    assert [n >= 32 // 2**r for r, n in enumerate(summary.vectors_per_rung)] == [True] * 4  # at least halving's
    assert summary.episodes < summary.full_fidelity_episodes / 2
    assert fidelity_summary(tmp_path / "full.sqlite") is None
    # the best's score is the mean of its top-rung trials (all K), in both studies
    assert best_walk_count(tmp_path / "asha.sqlite", multi.best) == best_walk_count(tmp_path / "full.sqlite", full.best) == 8
    with StudyStore.open(tmp_path / "asha.sqlite", readonly=True) as store:
        first_rung_only = [i for i, trials in store.trials().items() if len(trials) == 1]  # halving left them
        record = next(r for r in store.records() if r.eval_id == first_rung_only[0])
    assert best_walk_count(tmp_path / "asha.sqlite", record) == 1


def _terminal_asha(path: Path, eta: int) -> None:
    """At the end, every vector among the best 1/eta of a rung completed the next rung."""
    with StudyStore.open(path, readonly=True) as store:
        walked = {i: {t.trial: t for t in trials} for i, trials in store.trials().items()}
        generation = {a.eval_id: a.generation for a in store.asks()}
        settings = store.settings()
    fidelity = FidelitySpec.parse(settings["fidelity"])
    rungs = fidelity.rungs(settings["trials"])
    order = {i: fidelity.order(settings["trials"], generation[i]) for i in walked}
    from walktune.objectives import g2

    for i, vector in walked.items():  # whole rungs, the first trials of the vector's order
        assert sorted(vector) == sorted(order[i][: len(vector)]) and len(vector) in rungs
    for r, k in enumerate(rungs[:-1]):
        at = {i: g2(combine_results([v[j].walk() for j in sorted(order[i][:k])])) for i, v in walked.items()
              if len(v) >= k}
        top = sorted(at, key=lambda i: (-at[i], i))[: len(at) // eta]
        assert all(len(walked[i]) >= rungs[r + 1] for i in top)


@pytest.mark.parametrize(("algorithm", "fidelity"), [("cma-ipop", "asha:eta=2"), ("random", "asha:eta=2"),
                                                    ("cma-ipop", "asha:eta=2,rotate=1"),
                                                    ("cma-ipop", "asha:eta=2,rotate=1,end=1")])
def test_resumed_multi_fidelity_study_ends_with_the_same_evaluations(tmp_path: Path, algorithm: str,
                                                                     fidelity: str) -> None:
    """Interrupted twice (mid-rung), resumed: the same asks, told scores and episodes as one uninterrupted run."""
    settings = synthetic(algorithm=algorithm, budget=24, popsize=6, fidelity=fidelity)
    reference = run_study(tmp_path / "reference.sqlite", settings, executor="serial")
    assert reference.status == "finished"
    path = tmp_path / "s.sqlite"
    for stop_at in (7, 23):  # episodes recorded in this session before the stop
        count = {"n": 0}

        def on_progress(_progress, count=count) -> None:
            count["n"] += 1

        first = run_study(path, settings, resume=path.exists(), executor="serial", on_progress=on_progress,
                          should_stop=lambda count=count, stop_at=stop_at: count["n"] >= stop_at)
        assert first.status == "interrupted"
    resumed = run_study(path, resume=True, executor="serial")
    assert resumed.status == "finished" and resumed.done == 24
    assert stored(path) == stored(tmp_path / "reference.sqlite")
    assert resumed.best.eval_id == reference.best.eval_id and resumed.best.score == reference.best.score
    _terminal_asha(path, 2)


@pytest.mark.parametrize("executor", ["process", pytest.param("ray", marks=pytest.mark.slow)])
def test_asynchronous_promotion_on_two_workers(tmp_path: Path, executor: str) -> None:
    """Two workers, episodes of unequal length: every vector is told once, promotions end as ASHA's rule says."""
    settings = synthetic(budget=20, popsize=4, fidelity="asha:eta=3", synthetic_cost_s=0.02, algorithm="cma-ipop")
    result = run_study(tmp_path / "p.sqlite", settings, executor=executor, workers=2)
    assert result.status == "finished" and result.done == 20
    with StudyStore.open(tmp_path / "p.sqlite", readonly=True) as store:
        assert [r.tell_index for r in store.records()] == list(range(20))
        assert len({r.worker for r in store.records()}) == 2
    _terminal_asha(tmp_path / "p.sqlite", 3)
    assert result.best.eval_id in {t[0] for t in stored(tmp_path / "p.sqlite")[2] if t[1] == K - 1}


def test_promotions_at_the_end_halve_synchronously(tmp_path: Path) -> None:
    """``end=1``: no vector climbs before the last ask, then each rung's best 1/eta of all its vectors do: 24, 12, 6
    and 3 vectors on rungs of 1, 2, 4 and 8 trials, 60 episodes, and the best is the best of the top rung."""
    run_study(tmp_path / "end.sqlite", synthetic(budget=24, popsize=6, fidelity="asha:eta=2,end=1"), executor="serial")
    summary = fidelity_summary(tmp_path / "end.sqlite")
    assert summary.rungs == (1, 2, 4, 8) and summary.vectors_per_rung == (24, 12, 6, 3) and summary.episodes == 60
    _terminal_asha(tmp_path / "end.sqlite", 2)  # (asynchronous promotion climbs more: 24, 15, 8, 4 or so)


def test_a_study_file_with_a_foreign_episode_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "s.sqlite"
    run_study(path, synthetic(budget=6), executor="serial")
    with sqlite3.connect(path) as db:  # an episode beyond the task's K trials
        db.execute("UPDATE trials SET trial = 99 WHERE eval_id = 0 AND trial = 0")
    with pytest.raises(StudyError, match="trial 99 of evaluation 0 was never asked"):
        resume_study(path)


def test_a_trial_job_walks_the_robust_objectives_trial() -> None:
    """Real walks: the K trials walked one by one (multi-fidelity jobs) combine into the full robust walk."""
    spec = EvaluationSpec(duration_s=2.5, trials=2, trials_perturb="push=150,mass=0.1")
    context = EvaluationContext(spec)
    gains = Gains.default()
    whole = context.episode(gains)
    one_by_one = combine_results([context.episode(gains, RobustTrial(j)) for j in range(2)])
    assert dataclasses.replace(one_by_one, wall_time_s=0.0) == dataclasses.replace(whole, wall_time_s=0.0)
    assert one_by_one.walked_time_s > 0


def test_the_report_scores_a_multi_fidelity_study_on_all_its_trials(tmp_path: Path) -> None:
    """The report reads a multi-fidelity study on the K-trial scale: its best is the study's top-rung best
    (what full fidelity gives that vector), a vector stopped early never scores above its K-trial
    score's lower bound, and a vector's share of trials walked is out of K, not out of what it walked."""
    from walktune.reports.data import load_study

    run_study(tmp_path / "asha.sqlite", synthetic(), executor="serial")
    run_study(tmp_path / "full.sqlite", synthetic(fidelity="full"), executor="serial")
    multi, full = load_study(tmp_path / "asha.sqlite"), load_study(tmp_path / "full.sqlite")
    full_scores = dict(zip(full.evaluations["eval_id"], full.evaluations["score"]))
    assert multi.best_score == pytest.approx(max(full_scores.values()), rel=1e-12)
    for e, score in zip(multi.evaluations["eval_id"], multi.evaluations["score"]):
        assert score <= full_scores[e] + 1e-12
    with StudyStore.open(tmp_path / "asha.sqlite", readonly=True) as store:
        walked = {e: len(t) for e, t in store.trials().items()}
    stopped = [e for e, n in walked.items() if n < K]
    assert stopped
    shares = dict(zip(multi.evaluations["eval_id"], multi.evaluations["trial_share"]))
    assert all(shares[e] <= walked[e] / K for e in stopped)


def test_the_two_study_kinds_are_siblings_over_one_core(tmp_path: Path) -> None:
    """Full fidelity and rungs are two Schedulables over StudyCore; neither subclasses the other."""
    assert issubclass(FidelityStudy, StudyCore) and issubclass(Study, StudyCore)
    assert not issubclass(FidelityStudy, Study) and not issubclass(Study, FidelityStudy)
    assert study_class(synthetic(fidelity="full").resolved()) is Study
    assert study_class(synthetic().resolved()) is FidelityStudy
    path = tmp_path / "rungs.sqlite"
    run_study(path, synthetic(budget=6), executor="serial")
    with pytest.raises(StudyError, match="already exists"):
        create_study(path, synthetic(budget=6))
    study = resume_study(path)  # the kind comes from the stored settings
    try:
        assert type(study) is FidelityStudy and study.finished and study.pending == []
    finally:
        study.close()


def test_the_report_counts_a_multi_trajectory_tasks_trials_per_vector(tmp_path: Path) -> None:
    """K draws of each of two trajectories are 2K walks per vector: the report's share of trials walked and its
    K-trial lower bound are out of 2K (they were out of K, which overstated a vector stopped at a low rung)."""
    from walktune.reports.data import load_study

    settings = synthetic(trials=K // 2, extra_trajectories=("walk-0.2",), **near_optimum(0.05))  # some walks succeed
    assert len(settings.trial_plan()) == settings.walks_per_vector == K
    run_study(tmp_path / "two.sqlite", settings, executor="serial")
    study = load_study(tmp_path / "two.sqlite")
    with StudyStore.open(tmp_path / "two.sqlite", readonly=True) as store:
        trials = store.trials()
    shares = dict(zip(study.evaluations["eval_id"], study.evaluations["trial_share"]))
    stopped = [e for e, t in trials.items() if len(t) < K]
    assert stopped and all(shares[e] == sum(t.success for t in trials[e]) / K for e in stopped)
    assert any(0 < shares[e] for e in stopped)


@pytest.mark.parametrize("trials, extra", [(0, ()), (3, ()), (0, ("walk-0.2",)), (2, ("walk-0.2", "forward"))])
def test_walks_per_vector_counts_the_trial_plan(trials, extra) -> None:
    """The count the rungs and the report use is the length of the plan the workers walk, without drawing it."""
    spec = synthetic(trials=trials, extra_trajectories=extra, fidelity="full")
    assert spec.walks_per_vector == len(spec.trial_plan()) == max(trials, 1) * (1 + len(extra))
