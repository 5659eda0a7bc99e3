"""Tasks as data: files round-trip, bad ones are refused, a study stores its task, every gain vector of a
study meets the same perturbation draws, and ``--task paper`` is today's default tune."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from walktune.cli.main import app
from walktune.errors import ConfigurationError
from walktune.execution.evaluation import EvaluationContext, EvaluationSpec
from walktune.gains import Gains
from walktune.storage import StudyStore
from walktune.tasks import Task, TaskError, builtin_task_names, load_task, plan_trials
from walktune.tuning.settings import StudySettings, apply_task

runner = CliRunner()


def cli(*args: str):  # noqa: ANN201
    return runner.invoke(app, list(args))


def test_builtin_tasks_exist_and_round_trip(tmp_path: Path) -> None:
    assert {"paper", "fast", "robust", "fast-robust"} <= set(builtin_task_names())
    for name in builtin_task_names():
        task = load_task(name)
        path = tmp_path / f"{name}.yaml"
        task.dump(path)
        assert load_task(path) == task
        assert Task.from_dict(yaml.safe_load(path.read_text())) == task


def test_a_custom_task_with_two_trajectories_round_trips_and_plans_draw_major(tmp_path: Path) -> None:
    path = tmp_path / "two.yaml"
    path.write_text("name: two\ntrajectories: [forward, walk-0.1]\nperturb: push=50\ntrials: 3\nseed: 7\n")
    task = load_task(path)
    assert task.duration_s == 20.0 and task.objective == "g2" and task.n_trials == 6
    task.dump(tmp_path / "again.yaml")
    assert load_task(tmp_path / "again.yaml") == task
    trials = plan_trials(task.trajectories, task.trials, task.seed)
    assert [(t.trajectory, t.draw) for t in trials] == [("forward", 0), ("walk-0.1", 0), ("forward", 1),
                                                         ("walk-0.1", 1), ("forward", 2), ("walk-0.1", 2)]
    assert trials[0].seed == trials[1].seed != trials[2].seed  # draw j is the same on every trajectory


@pytest.mark.parametrize("text, phrase", [
    ("name: t\nspeed: 1\n", "unknown key"),
    ("name: t\ntrials: 4\n", "without a perturbation"),
    ("name: t\nperturb: push=40\n", "needs trials"),
    ("name: t\nperturb: push=40\ntrials: 101\n", "trials must be an integer in [0, 100]"),
    ("name: t\ntrajectories: [moonwalk]\n", "unknown trajectory"),
    ("name: t\nperturb: bogus=1\ntrials: 2\n", "unknown perturbation"),
    ("name: t\nobjective: g3\n", "unknown objective"),
    ("name: t\nduration_s: '20'\n", "duration_s must be a number"),
    ("trials: 0\n", "has no 'name'"),
    ("[1, 2]\n", "must be a mapping"),
])
def test_bad_task_files_exit_2_with_one_line(tmp_path: Path, text: str, phrase: str) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(TaskError, match=phrase.replace("[", r"\[").replace("]", r"\]")):
        load_task(path)
    result = cli("tune", "--task", str(path), "--study", str(tmp_path / "s.sqlite"), "--executor", "serial")
    assert result.exit_code == 2
    assert len(result.stderr.strip().splitlines()) == 1 and phrase in result.stderr
    assert not (tmp_path / "s.sqlite").exists()


def test_paper_task_is_the_default_study() -> None:
    """Same walk settings (so the same worker spec and the same scores) as ``walktune tune`` alone."""
    with_task = StudySettings(**apply_task(load_task("paper"), {})).resolved()
    default = StudySettings().resolved()
    assert with_task.evaluation_spec() == default.evaluation_spec()
    assert dataclasses.replace(with_task, task=None) == default


def test_explicit_options_that_contradict_a_task_are_refused() -> None:
    robust = load_task("robust")
    assert apply_task(robust, {"trajectory": "forward", "trials": robust.trials})["trials_perturb"] == robust.perturb
    for explicit in ({"trajectory": "curved"}, {"trials": 3}, {"duration_s": 4.0}, {"trials_perturb": "push=10"}):
        with pytest.raises(ConfigurationError, match="conflicts with task 'robust'"):
            apply_task(robust, explicit)
    assert apply_task(robust, {"objective": "g2"})["objective"] == "g2"  # the objective may be chosen


def test_a_tune_on_a_task_file_scores_as_the_same_options_and_stores_its_task(tmp_path: Path) -> None:
    """A 3 s nominal task is ``--duration 3``: the same points, the same scores; the study keeps the task,
    and resuming it with another task is refused in one line."""
    task = tmp_path / "short.yaml"
    task.write_text("name: short\ntrajectories: [forward]\nduration_s: 3.0\nobjective: g2\n")
    common = ["--algo", "random", "--budget", "2", "--popsize", "2", "--executor", "serial", "--nominal"]
    a, b = tmp_path / "a.sqlite", tmp_path / "b.sqlite"
    assert cli("tune", *common, "--task", str(task), "--study", str(a)).exit_code == 0
    assert cli("tune", *common, "--duration", "3", "--study", str(b)).exit_code == 0
    with StudyStore.open(a, readonly=True) as sa, StudyStore.open(b, readonly=True) as sb:
        assert [r.score for r in sa.records()] == [r.score for r in sb.records()]
        assert sa.settings()["task"]["name"] == "short" and sb.settings()["task"] is None
        assert [len(t) for t in sa.trials().values()] == [1, 1]
    result = cli("tune", "--resume", str(a), "--task", "paper", "--executor", "serial")
    assert result.exit_code == 2 and "task 'paper' (the study has 'short')" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


def test_every_gain_vector_of_a_study_meets_the_same_perturbation_draws(monkeypatch: pytest.MonkeyPatch) -> None:
    """Common random numbers: trial j's drawn perturbation is the same whatever the gains, differs between
    trials, and is none that validate draws (its own stream)."""
    import walktune.tasks.trials as trials_module
    from walktune.simulation.perturbations import Perturbation, trial_seed

    task = load_task("robust")
    spec = StudySettings(**apply_task(task, {})).evaluation_spec()
    context = EvaluationContext(dataclasses.replace(spec, duration_s=2.5))
    seen: list[tuple[int, dict]] = []

    def recording(trial, *args, **kwargs):  # noqa: ANN001, ANN202
        perturbation = original(trial, *args, **kwargs)
        seen.append((trial.index, perturbation.describe()))
        return perturbation

    original = trials_module.draw_perturbation
    monkeypatch.setattr(trials_module, "draw_perturbation", recording)
    context.walk_trials(Gains.default(), 0, 3)
    by_default, seen[:] = list(seen), []
    context.walk_trials(Gains.random(3), 0, 3)
    assert seen == by_default and [i for i, _ in seen] == [0, 1, 2]
    described = [d for _, d in by_default]
    assert len({d["seed"] for d in described}) == 3 and len({str(d["push_force_n"]) for d in described}) == 3
    held_out = Perturbation.draw(task.perturb, context.robot, "forward", 2.5, trial_seed(task.seed, 0)).describe()
    assert held_out["seed"] != described[0]["seed"]


def test_a_robust_evaluation_keeps_each_trial_and_its_mean_is_robust_episode() -> None:
    """The per-trial walks reach the objective; G1/G2 see the mean walk exactly as ``--trials K`` did."""
    from walktune.objectives import g2, success
    from walktune.simulation.perturbations import robust_episode

    spec = EvaluationSpec(duration_s=2.5, trials=2, trials_perturb="push=300")
    context = EvaluationContext(spec)
    episode = context.episode(Gains.default())
    assert len(episode.trials) == 2
    reference = robust_episode(context.robot, Gains.default(), "forward", 2.5, "push=300", 2, seed=0)
    assert g2(episode) == g2(reference) and episode.walked_time_s == reference.walked_time_s
    complete = sum(t.success for t in episode.trials)
    assert complete <= success(episode) < complete + 1


def test_evaluate_trials_walks_a_range_of_the_task_and_numbers_its_trials() -> None:
    """Multi-fidelity's entry point: trials [1, 3) of a 3-trial task are trials 1 and 2 of the full one."""
    from walktune.execution.evaluation import evaluate_trials
    from walktune.tuning.study import trial_records

    spec = EvaluationSpec(duration_s=2.5, trials=3, trials_perturb="push=300", trials_seed=4)
    full = EvaluationContext(spec).episode(Gains.default())
    part = evaluate_trials(spec, 7, Gains.default().to_vector(), 1, 3)
    assert part.first_trial == 1 and len(part.walk.trials) == 2
    assert [t.walked_time_s for t in part.walk.trials] == [t.walked_time_s for t in full.trials[1:]]
    assert [(r.eval_id, r.trial) for r in trial_records(7, part)] == [(7, 1), (7, 2)]


def test_the_com_tracking_error_is_small_on_a_good_walk_and_grows_under_a_push() -> None:
    """The cheap per-episode tracking RMS the success objective reads (CoM relative to the feet)."""
    import walktune as wt
    from walktune.simulation.perturbations import Perturbation

    robot = wt.load_robot("icub")
    calm = wt.simulate(robot, Gains.default(), "forward", 3.0)
    push = Perturbation.draw("push=150", robot, "forward", 3.0, seed=1)
    pushed = wt.simulate(robot, Gains.default(), "forward", 3.0, perturbation=push)
    assert 0 < calm.com_tracking_rms_m < 0.01
    assert pushed.com_tracking_rms_m > 1.5 * calm.com_tracking_rms_m
