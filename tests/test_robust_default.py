"""`walktune tune` is robust by default: the error model's draws, multi-fidelity, the held-out verdict stored in
the study and shown by `report` (real walks, short ones)."""

from __future__ import annotations

import json
import sqlite3

import numpy as np
import pytest
from typer.testing import CliRunner

from walktune.cli.main import app
from walktune.simulation.perturbations import PerturbationSpec
from walktune.storage import StudyStore
from walktune.tasks.robust_default import DEFAULT_FIDELITY, DEFAULT_TRIALS, error_model_text
from walktune.validation.verdict import stored_verdict

COMMON = ["--trajectory", "walk-0.4", "--duration", "2.5", "--budget", "2", "--popsize", "2", "--executor", "serial",
          "--verdict-trials", "2"]


def _cli(*args: str):
    return CliRunner().invoke(app, list(args))


def _settings(path) -> dict:
    with StudyStore.open(path, readonly=True) as store:
        return store.settings()


def test_a_named_model_takes_changed_sizes():
    spec = PerturbationSpec.parse("real,stiffness=0.2,push=0")
    real = PerturbationSpec.parse("real")
    assert spec.stiffness == 0.2 and spec.push == 0 and spec.mass == real.mass and spec.tilt == real.tilt
    with pytest.raises(Exception, match="twice"):
        PerturbationSpec.parse("real,mass=0.1,mass=0.2")


def test_tune_scores_the_error_model_and_ends_with_a_stored_verdict(tmp_path):
    study = tmp_path / "robust.sqlite"
    result = _cli("tune", *COMMON, "--study", str(study))
    assert result.exit_code == 0, result.output
    settings = _settings(study)
    assert settings["trials"] == DEFAULT_TRIALS and settings["trials_perturb"] == error_model_text()
    assert settings["fidelity"] == DEFAULT_FIDELITY and settings["objective"] == "success"
    assert "held-out verdict: best gains walk" in result.output
    with StudyStore.open(study, readonly=True) as store:
        verdict = stored_verdict(store)
    assert verdict is not None and verdict.trials == 2 and verdict.perturb == error_model_text()
    assert 0 <= verdict.best_walked <= 2 and verdict.trajectories == ("walk-0.4",)
    from walktune.gains import Gains
    from walktune.tuning.study import stored_settings
    from walktune.validation.verdict import _study_best

    with StudyStore.open(study, readonly=True) as store:  # the verdict judges the gains the tune wrote
        judged = _study_best(store, stored_settings(store))
    assert judged == tuple(Gains.load(str(study) + ".best.yaml").to_vector())
    assert verdict.best_gains == judged  # what it judged is stored with it
    # a finished study resumed: the same gains on the same draws reuse the stored verdict, walking nothing again
    again = _cli("tune", "--resume", str(study), "--executor", "serial", "--verdict-trials", "2")
    assert again.exit_code == 0, again.output
    assert f"{verdict.line()} (stored" in again.output and "fresh draws each ..." not in again.stderr
    more = _cli("tune", "--resume", str(study), "--executor", "serial", "--verdict-trials", "3")  # other draws: walked
    assert more.exit_code == 0 and "fresh draws each ..." in more.stderr and "(stored" not in more.output
    with StudyStore.open(study, readonly=True) as store:
        assert stored_verdict(store).trials == 3
    report = _cli("report", str(tmp_path), "--out-dir", str(tmp_path / "report"))
    assert report.exit_code == 0, report.output
    text = (tmp_path / "report" / "report.md").read_text()
    assert "## Held-out verdict" in text and "/3" in text


def test_nominal_is_asked_for_and_judged_on_the_error_model(tmp_path):
    study = tmp_path / "nominal.sqlite"
    result = _cli("tune", *COMMON, "--nominal", "--study", str(study))
    assert result.exit_code == 0, result.output
    settings = _settings(study)
    assert settings["trials"] == 0 and settings["fidelity"] == "full"
    with StudyStore.open(study, readonly=True) as store:
        verdict = stored_verdict(store)
    assert verdict.perturb == error_model_text()  # judged on what a robot brings, not on its one nominal walk


def test_nominal_conflicts_with_robust_trials(tmp_path):
    result = _cli("tune", *COMMON, "--nominal", "--trials", "4", "--study", str(tmp_path / "x.sqlite"))
    assert result.exit_code == 2 and "--nominal conflicts" in result.output
    assert not (tmp_path / "x.sqlite").exists()


def test_a_nominal_task_becomes_robust_and_a_robust_task_keeps_its_draws(tmp_path):
    a, b = tmp_path / "a.sqlite", tmp_path / "b.sqlite"
    args = ["--duration", "2.5", "--budget", "2", "--popsize", "2", "--executor", "serial", "--verdict-trials", "0"]
    task = tmp_path / "short.yaml"
    task.write_text("name: short\ntrajectories: [walk-0.4]\nduration_s: 2.5\nobjective: g2\n")
    assert _cli("tune", "--task", str(task), *args[2:], "--study", str(a)).exit_code == 0
    stored = _settings(a)
    assert stored["task"]["name"] == "short+real" and stored["task"]["trials"] == DEFAULT_TRIALS
    assert stored["trials"] == DEFAULT_TRIALS and stored["fidelity"] == DEFAULT_FIDELITY
    robust = tmp_path / "robust.yaml"
    robust.write_text("name: pushes\ntrajectories: [walk-0.4]\nduration_s: 2.5\nperturb: push=30\ntrials: 3\n")
    assert _cli("tune", "--task", str(robust), *args[2:], "--study", str(b)).exit_code == 0
    assert _settings(b)["trials"] == 3 and _settings(b)["task"]["name"] == "pushes"


def test_a_tampered_verdict_is_refused_in_one_line(tmp_path):
    study = tmp_path / "robust.sqlite"
    assert _cli("tune", *COMMON, "--study", str(study)).exit_code == 0
    db = sqlite3.connect(study)
    with db:
        db.execute("UPDATE meta SET value = ? WHERE key = 'verdict'", (json.dumps({"trials": "many"}),))
    db.close()
    result = _cli("report", str(tmp_path), "--out-dir", str(tmp_path / "report"))
    assert result.exit_code == 2 and "verdict" in result.output and "Traceback" not in result.output


@pytest.mark.parametrize("command", ["tune", "campaign"])
def test_bad_verdict_trials_are_one_line_before_any_walk(tmp_path, command):
    target = ["--study", str(tmp_path / "s.sqlite")] if command == "tune" else ["--out-dir", str(tmp_path / "c")]
    result = _cli(command, "--verdict-trials", "-1", *target)
    assert result.exit_code == 2 and "--verdict-trials must be in [0, 1000]" in result.output
    assert not any(tmp_path.iterdir())


def test_a_robots_imported_gains_start_a_tune_in_the_wide_box(tmp_path):
    """`import` -> `tune --bounds wide --start FILE`: the start is walked first, outside Table I, and the study
    resumes."""
    from pathlib import Path

    from walktune.gains import LOWER_BOUNDS, UPPER_BOUNDS, Gains

    stacks = Path(__file__).parent / "fixtures" / "stacks" / "blf-centroidal-mpc" / "iCubGenova09"
    imported = tmp_path / "icub.yaml"
    assert _cli("import", str(stacks), "--format", "blf-centroidal-mpc", "--out", str(imported)).exit_code == 0
    start = Gains.load(imported, box="wide")
    vector = start.to_vector()
    assert ((vector < LOWER_BOUNDS) | (vector > UPPER_BOUNDS)).any()  # what the robot runs lies outside Table I
    study = tmp_path / "wide.sqlite"
    args = ["--bounds", "wide", "--start", str(imported), "--trajectory", "walk-0.2", "--duration", "2.5",
            "--popsize", "2", "--executor", "serial", "--verdict-trials", "0", "--study", str(study)]
    assert _cli("tune", *args, "--budget", "2").exit_code == 0
    with StudyStore.open(study, readonly=True) as store:
        first = store.records()[0]
        np.testing.assert_allclose(first.gains, start.to_vector(), rtol=1e-12)  # through the unit cube and back
        assert store.settings()["gains_box"] == "wide"
    assert _cli("tune", "--resume", str(study), "--budget", "2", "--executor", "serial").exit_code == 0
    assert _cli("tune", *args[2:], "--budget", "2", "--study", str(tmp_path / "paper.sqlite")).exit_code == 2


EDGE_GAIT = "benchmarks/walks/edge-0.5-0.4-0.50.yaml"  # 0.50 m strides: the defaults walk 7 of these 10 draws


def test_a_small_robust_tune_beats_a_nominal_one_on_held_out_draws(tmp_path):
    """At the envelope's edge a nominal tune's best can be a knife's edge: 40 gain vectors each, the same start (the
    default gains) and the same 10 held-out draws of the error model; the robust tune's best walks more of them.
    Measured with the two-stance heading loop (iCub's profile): robust 8/10, nominal 4/10, defaults 7/10, on the
    serial executor and on two worker processes alike (cma-ipop is generational and the promotions come after the
    last ask, so the study does not depend on which worker finishes first; two workers halve the test's 420 s);
    at budget 150 on 20 draws, 17, 11 and 14 (docs/robust.md, "Measured"). With the one-stance loop this test
    walked edge-0.3-0.1-0.44 (9, 3 and 6 of 10; now 8, 7 and 6, too close), and before the loop edge-0.5-0.2-0.40."""
    from pathlib import Path

    gait = str(Path(__file__).resolve().parents[1] / EDGE_GAIT)
    verdicts = {}
    for mode in ("robust", "nominal"):
        study = tmp_path / f"{mode}.sqlite"
        args = ["tune", "--trajectory", gait, "--budget", "40", "--workers", "2", "--verdict-trials", "10",
                "--study", str(study), *(["--nominal"] if mode == "nominal" else [])]
        result = _cli(*args)
        assert result.exit_code == 0, result.output
        with StudyStore.open(study, readonly=True) as store:
            verdicts[mode] = stored_verdict(store)
    robust, nominal = verdicts["robust"], verdicts["nominal"]
    assert robust.perturb == nominal.perturb == error_model_text() and robust.seed == nominal.seed  # the same draws
    assert robust.default_walked == nominal.default_walked  # the defaults on those draws, twice
    assert robust.best_walked > nominal.best_walked, (robust, nominal)


def test_plain_progress_goes_on_through_the_promotions_without_repeating_itself(capsys):
    """Without a terminal: a line every 5 % of the budget, then one every 5 % of the walks while the best
    vectors are promoted to more draws (the evaluation count no longer moves there)."""
    from walktune.cli.tune import _ProgressDisplay
    from walktune.tuning.run import Progress

    display = _ProgressDisplay()
    display._plain_every = 5  # a started display on a pipe, budget 100 (its rich bar: disabled, a no-op)
    display._progress = type("DisabledBar", (), {"update": lambda *a, **k: None})()
    for done in range(1, 101):
        display.update(Progress(done, 100, None, 1.0, 1.0, work_done=done / 200))
    for walk in range(1, 101):  # 100 promoted walks after the last evaluation
        display.update(Progress(100, 100, None, 1.0, 1.0, work_done=0.5 + walk / 200))
    lines = capsys.readouterr().err.splitlines()
    asking = [line for line in lines if "promoting" not in line]
    promoting = [line for line in lines if "promoting" in line]
    assert len(asking) == 20 and asking[-1].startswith("100/100 evaluations, best -")  # 19 asking, 1 at the end
    assert len(promoting) == 10 and "(50% of the walks)" in promoting[0] and "(95% of the walks)" in promoting[-1]


def test_the_best_line_says_how_many_of_a_robust_scores_draws_walked():
    """A robust score's best is K draws, not one walk: `tune` says how many walked to the end, not one mean time."""
    from walktune.cli.tune import _best_walks
    from walktune.gains import Gains
    from walktune.objectives import success
    from walktune.simulation.result import EpisodeResult, Failure, combine_results, fell_of_trials
    from walktune.storage.records import EvaluationRecord

    def walk(walked_s: float, failure: Failure = Failure.NONE, detail: str = "") -> EpisodeResult:
        return EpisodeResult(success=failure is Failure.NONE, walked_time_s=walked_s, duration_s=20.0, failure=failure,
                             distance_m=1.0, mean_torque_norm_nm=40.0, wall_time_s=1.0, failure_detail=detail)

    combined = combine_results([walk(20.0), walk(8.0, Failure.TORSO_TILTED, "pelvis tilted 35 deg"), walk(20.0),
                                walk(12.0, Failure.TORSO_TILTED, "pelvis tilted 40 deg")])
    assert fell_of_trials(combined.failure_detail) == (2, 4)
    assert fell_of_trials("pelvis tilted 35 deg") is None and fell_of_trials("") is None
    gains = Gains.default()
    stored = {"generation": 0, "worker": "local:1", "wall_time_s": 1.0, "started_at": 1.7e9, "finished_at": 1.7e9 + 1,
              "unit_vector": tuple(gains.to_normalised()), "gains": tuple(gains.to_vector())}
    record = EvaluationRecord.of_walk(combined, eval_id=3, tell_index=3, score=success(combined), **stored)
    assert _best_walks(record) == "2/4 draws walked 20 s (2 fell, mostly torso_tilted; mean 15.00 s)"
    one = combine_results([walk(20.0), walk(10.0, Failure.MPC_FAILED, "centroidal MPC QP not solved")])
    record = EvaluationRecord.of_walk(one, eval_id=5, tell_index=5, score=success(one), **stored)
    assert _best_walks(record) == "1/2 draws walked 20 s (1 fell: mpc_failed; mean 15.00 s)"
    single = EvaluationRecord.of_walk(walk(8.0, Failure.TORSO_TILTED, "pelvis tilted 35 deg"), eval_id=4, tell_index=4,
                                      score=0.2, **stored)
    assert _best_walks(single) == "walked 8.00/20 s (torso_tilted)"
    every = combine_results([walk(20.0)] * 4)  # the mean walk of K complete draws: the count comes from the study
    record = EvaluationRecord.of_walk(every, eval_id=6, tell_index=6, score=success(every), **stored)
    assert _best_walks(record, 4) == "4/4 draws walked 20 s (every one)"
    assert _best_walks(record) == "walked 20.00/20 s (complete walk)"  # a nominal study's one walk
