"""`walktune campaign`: several studies over one executor, seeds, re-scoring, resume, bad input.

Bookkeeping tests use the engine's synthetic problem (same 14 bounds, a walk "lasts" a fraction of
the duration); the report tests (test_report.py) use the real simulator.
"""

from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from walktune.cli.main import app
from walktune.storage.manifest import read_manifest
from walktune.tuning.campaign import run_campaign
from walktune.tuning.campaign_settings import CampaignSettings, run_seed
from walktune.tuning.presets import PAPER_ALGORITHM_OPTIONS, PRESETS
from walktune.execution.evaluation import EvaluationOutcome, EvaluationSpec, evaluate
from walktune.gains import Gains
from walktune.objectives import get_objective
from walktune.simulation.result import EpisodeResult, Failure
from walktune.storage import load_evaluations
from walktune.storage.study_store import GAIN_COLUMNS, UNIT_COLUMNS

SRC = str(Path(__file__).resolve().parents[1] / "src")
LAUNCH = [sys.executable, "-c", "from walktune.cli.main import app; app()", "campaign"]
SYNTHETIC = ["--problem", "synthetic"]


def env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in (SRC, os.environ.get("PYTHONPATH")) if p)}


def small(**changes) -> CampaignSettings:
    values = dict(algorithms=("ga", "cmaes", "random"), objectives=("g1", "g2"), runs=2, budget=12, popsize=4,
                  seed=5, problem="synthetic")
    values.update(changes)
    return CampaignSettings.build(**values)


def study_counts(directory: Path) -> dict[str, int]:
    out = {}
    for path in sorted((directory / "studies").glob("*.sqlite")):
        try:
            db = sqlite3.connect(f"{path.as_uri()}?mode=ro", uri=True, timeout=5)
            try:
                out[path.name] = db.execute("SELECT COUNT(*) FROM evaluations").fetchone()[0]
            finally:
                db.close()
        except sqlite3.Error:
            out[path.name] = 0
    return out


# --- settings ----------------------------------------------------------------------------------
def test_run_seeds_are_deterministic_distinct_and_32_bit() -> None:
    settings = CampaignSettings(runs=10).resolved()
    seeds = [e.seed for e in settings.studies()]
    assert len(seeds) == 5 * 2 * 10 == len(set(seeds))
    assert all(0 <= s < 2**32 for s in seeds)
    assert seeds == [e.seed for e in CampaignSettings(runs=10).resolved().studies()]
    assert run_seed(0, "ga", "g1", 0) != run_seed(1, "ga", "g1", 0)
    assert run_seed(7, "de", "g2", 3) == run_seed(7, "de", "g2", 3)


def test_presets() -> None:
    from walktune.tuning.presets import study_preset

    # the same paper settings as `walktune tune --preset paper`
    assert study_preset("paper", {"algorithm": "cmaes"})["options"] == PAPER_ALGORITHM_OPTIONS["cmaes"]
    paper = CampaignSettings.from_preset("paper").resolved()
    assert (paper.budget, paper.popsize, paper.runs, paper.duration_s) == (30000, 100, 10, 20.0)
    assert paper.options == {"cmaes": {"sigma0": 0.5}}
    assert paper.total_budget == 5 * 2 * 10 * 30000
    laptop = CampaignSettings.from_preset(None, algorithms=("ga", "random"), budget=30).resolved()
    assert laptop.preset == "laptop" and laptop.budget == 30 and laptop.runs == PRESETS["laptop"]["runs"]
    assert laptop.options == {}  # the preset's CMA-ES option is dropped when CMA-ES is not in the campaign


# --- one executor for every study --------------------------------------------------------------
def test_a_study_scores_a_walk_as_a_worker_of_that_objective_would() -> None:
    gains = np.linspace(0.1, 0.9, 14)
    vector = Gains.from_normalised(gains).to_vector()
    spec = EvaluationSpec(problem="synthetic")
    outcome = evaluate(spec, 0, vector)  # a worker returns the walk; each study scores it
    walk = outcome.walk
    episode = EpisodeResult(walk.success, walk.walked_time_s, walk.duration_s, walk.failure, walk.distance_m,
                            walk.mean_torque_norm_nm, 0.0)
    for objective in ("g1", "g2"):
        assert get_objective(objective)(walk) == get_objective(objective)(episode)
    lost = EvaluationOutcome.lost(3, "w", "worker_lost", "died")  # a worker died: no walk to score
    assert lost.is_lost and not outcome.is_lost
    with pytest.raises(ValueError, match="evaluation 3 has no walk"):
        lost.walk  # noqa: B018 - the property raises


@pytest.fixture(scope="module")
def serial_campaign(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, CampaignSettings, object]:
    directory = tmp_path_factory.mktemp("campaign") / "c"
    settings = small()
    result = run_campaign(directory, settings, executor="serial")
    return directory, settings.resolved(), result


def test_every_study_reaches_its_budget_with_its_own_seed_and_objective(serial_campaign) -> None:
    directory, settings, result = serial_campaign
    assert result.status == "finished" and result.done == result.total == 3 * 2 * 2 * 12
    manifest = read_manifest(directory)
    assert manifest["status"] == "finished" and len(manifest["studies"]) == 12
    for entry in manifest["studies"]:
        frame = load_evaluations(directory / entry["path"])
        assert sorted(frame.eval_id) == list(range(12)) and sorted(frame.tell_index) == list(range(12))
        db = sqlite3.connect(directory / entry["path"])
        algorithm, objective, seed, budget, popsize, status = db.execute(
            "SELECT algorithm, objective, seed, budget, popsize, status FROM studies").fetchone()
        db.close()
        assert (algorithm, objective, seed, budget, popsize, status) == (
            entry["algorithm"], entry["objective"], entry["seed"], 12, 4, "finished")
        assert entry["seed"] == run_seed(5, entry["algorithm"], entry["objective"], entry["run"])
        # each study is scored with its own objective (the executor's spec says g1)
        objective_fn = get_objective(objective)
        for row in frame.itertuples():
            episode = EpisodeResult(bool(row.success), row.walked_time_s, row.duration_s,
                                    Failure(row.failure), row.distance_m, row.mean_torque_norm_nm, 0.0)
            assert row.score == objective_fn(episode)
        # and a fresh walk of the stored gains scores the same with that objective
        row = frame.iloc[0]
        walk = evaluate(EvaluationSpec(problem="synthetic"), 0, row[list(GAIN_COLUMNS)].to_numpy(float))
        assert get_objective(objective)(walk.walk) == row.score


def test_studies_are_interleaved_over_the_executor(serial_campaign) -> None:
    directory, _, _ = serial_campaign
    spans = []
    for path in sorted((directory / "studies").glob("*.sqlite")):
        frame = load_evaluations(path)
        spans.append((frame.finished_at.min(), frame.finished_at.max()))
    # every study had started before any study finished: they ran together, not one after another
    assert max(start for start, _ in spans) < min(end for _, end in spans)


def test_random_search_points_are_those_of_its_own_study(serial_campaign, tmp_path: Path) -> None:
    """A study run inside a campaign asks what the same study run alone asks (deterministic optimisers)."""
    from walktune.tuning.run import run_study

    directory, settings, _ = serial_campaign
    for entry in [e for e in settings.studies() if e.algorithm in ("random", "ga")][:3]:
        alone = tmp_path / f"{entry.algorithm}-{entry.objective}-{entry.run}.sqlite"
        run_study(alone, settings.study_settings(entry), executor="serial")
        a = load_evaluations(alone).set_index("eval_id")
        b = load_evaluations(directory / entry.path).set_index("eval_id")
        np.testing.assert_array_equal(a[list(UNIT_COLUMNS)].to_numpy(), b[list(UNIT_COLUMNS)].to_numpy())
        np.testing.assert_array_equal(a.score.to_numpy(), b.score.to_numpy())


def test_resuming_a_finished_campaign_does_nothing(serial_campaign) -> None:
    directory, _, _ = serial_campaign
    result = run_campaign(directory, resume=True, executor="serial")
    assert result.status == "finished" and result.new_evaluations == 0 and result.done == result.total


# --- interrupted and killed campaigns resume to exactly the budgets ----------------------------
def test_sigint_then_sigkill_then_resume_gives_exact_budgets_and_no_repeats(tmp_path: Path) -> None:
    directory = tmp_path / "c"
    args = ["--algos", "ga,de,random", "--objectives", "g1,g2", "--runs", "2", "--budget", "20", "--popsize", "5",
            "--seed", "3", "--workers", "2", *SYNTHETIC, "--synthetic-cost", "0.1"]
    total = 3 * 2 * 2 * 20

    def start(*extra: str) -> subprocess.Popen:
        return subprocess.Popen([*LAUNCH, "--out-dir", str(directory), *extra], env=env(), stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True, start_new_session=True)

    def wait_until(n: int, process: subprocess.Popen) -> None:
        deadline = time.monotonic() + 60
        while sum(study_counts(directory).values()) < n:
            assert process.poll() is None, process.communicate()
            assert time.monotonic() < deadline
            time.sleep(0.05)

    process = start(*args)
    wait_until(40, process)
    os.killpg(process.pid, signal.SIGINT)  # Ctrl-C: stops after the current write
    out, err = process.communicate(timeout=60)
    assert process.returncode == 130, err
    assert "continue with: walktune campaign --resume" in err and "Traceback" not in err
    assert read_manifest(directory)["status"] == "interrupted"
    after_sigint = sum(study_counts(directory).values())
    assert 40 <= after_sigint < total

    process = start("--resume", "--workers", "2")
    wait_until(after_sigint + 40, process)
    process.kill()  # SIGKILL the driver; its workers exit on their own
    process.communicate(timeout=30)
    after_kill = sum(study_counts(directory).values())
    assert after_kill < total

    resumed = subprocess.run([*LAUNCH, "--out-dir", str(directory), "--resume", "--workers", "2"], env=env(),
                             capture_output=True, text=True, timeout=120)
    assert resumed.returncode == 0, resumed.stderr
    assert f"resuming at {after_kill}" in resumed.stderr
    assert f"({total}/{total} evaluations, finished" in resumed.stdout

    manifest = read_manifest(directory)
    assert [s["status"] for s in manifest["sessions"]] == ["interrupted", "killed", "finished"]
    assert manifest["sessions"][-1]["evaluations"] == total
    reference = tmp_path / "reference"
    run_campaign(reference, CampaignSettings.build(algorithms=("ga", "de", "random"), runs=2, budget=20, popsize=5, seed=3,
                                             problem="synthetic"), executor="serial")
    for entry in manifest["studies"]:
        frame = load_evaluations(directory / entry["path"])
        assert len(frame) == 20
        assert sorted(frame.eval_id) == list(range(20))  # none repeated, none dropped
        assert sorted(frame.tell_index) == list(range(20))
        if entry["algorithm"] in ("ga", "random"):  # their points do not depend on the interleaving
            ref = load_evaluations(reference / entry["path"]).set_index("eval_id")
            np.testing.assert_array_equal(frame.set_index("eval_id")[list(UNIT_COLUMNS)].to_numpy(),
                                          ref[list(UNIT_COLUMNS)].to_numpy())
        if entry["algorithm"] == "random":
            assert len(np.unique(frame[list(UNIT_COLUMNS)].to_numpy(), axis=0)) == 20


# --- bad input: exit 2, one line ----------------------------------------------------------------
runner = CliRunner()


def campaign_cli(*args: str):
    return runner.invoke(app, ["campaign", *args])


def assert_usage_error(result, message: str) -> None:
    assert result.exit_code == 2, (result.stdout, result.stderr)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("walktune: error: "), result.stderr
    assert message in lines[0]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--algos", "ga,nope"], "unknown algorithm 'nope'"),
        (["--algos", "ga,,de"], "--algos expects a comma-separated list"),
        (["--objectives", "g1,g3"], "unknown objective 'g3'"),
        (["--objectives", "g1,G1"], "objective listed twice: g1"),
        (["--runs", "0"], "runs must be an integer >= 1, got 0"),
        (["--budget", "0"], "budget must be a positive number of evaluations, got 0"),
        (["--popsize", "1"], "popsize must be an integer in [2, 10,000]"),
        (["--seed", "-1"], "seed must be an integer in [0, 2**32)"),
        (["--duration", "-2"], "duration must be a positive number of seconds"),
        (["--preset", "huge"], "unknown preset 'huge'; choose one of paper, laptop"),
        (["--executor", "dask"], "unknown executor 'dask'; choose one of process, serial, ray"),
        (["--workers", "0"], "--workers must be in [1, 256], got 0"),
        (["--robot", "asimo", "--executor", "serial"], "unknown robot 'asimo'"),
    ],
)
def test_bad_input_exits_2_with_one_line_and_writes_nothing(tmp_path: Path, args: list[str], message: str) -> None:
    directory = tmp_path / "c"
    assert_usage_error(campaign_cli("--out-dir", str(directory), *args), message)
    assert not directory.exists()


def test_resume_errors_exit_2(serial_campaign, tmp_path: Path) -> None:
    directory, _, _ = serial_campaign
    assert_usage_error(campaign_cli("--out-dir", str(tmp_path / "none"), "--resume"), "is not a campaign folder")
    assert_usage_error(campaign_cli("--out-dir", str(directory), "--resume", "--budget", "99", "--algos", "ga"),
                       "with different settings: algorithms ga (the campaign has ga,cmaes,random); budget 99 (the campaign has 12)")
    assert_usage_error(campaign_cli("--out-dir", str(directory), *SYNTHETIC), "already holds a campaign; continue it with --resume")
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "campaign.json").write_text("{not json")
    assert_usage_error(campaign_cli("--out-dir", str(broken), "--resume"), "is not valid JSON")
    other = tmp_path / "other"
    other.mkdir()
    (other / "campaign.json").write_text(json.dumps({"kind": "something else"}))
    assert_usage_error(campaign_cli("--out-dir", str(other), "--resume"), "is not a walktune campaign manifest")


def test_every_study_setting_reaches_a_campaign(tmp_path: Path) -> None:
    """One settings record: bounds, robust scoring and the robot model are a campaign's too."""
    directory = tmp_path / "c"
    args = ["--out-dir", str(directory), "--algos", "random", "--objectives", "g1", "--runs", "1", "--budget", "3",
            "--executor", "serial", "--bound", "k_zmp=0.6:0.9", "--trials", "2", *SYNTHETIC]
    result = campaign_cli(*args)
    assert result.exit_code == 0, result.stderr
    frame = load_evaluations(directory / "studies" / "random-g1-run00.sqlite")
    assert frame.k_zmp.between(0.6, 0.9).all() and len(frame) == 3
    settings = read_manifest(directory)["settings"]
    assert settings["trials"] == 2 and settings["lower"][list(GAIN_COLUMNS).index("k_zmp")] == 0.6
    assert_usage_error(campaign_cli("--out-dir", str(directory), "--resume", "--bound", "k_zmp=0.5:0.9"),
                       "with different settings: lower")
