"""`walktune tune` end to end in subprocesses: interrupts, kills, resumes and bad input."""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from walktune.gains import Gains
from walktune.storage import load_evaluations
from walktune.storage.study_store import UNIT_COLUMNS
from walktune.tuning.run import run_study
from walktune.tuning.settings import StudySettings

SRC = str(Path(__file__).resolve().parents[1] / "src")
LAUNCH = [sys.executable, "-c", "from walktune.cli.main import app; app()", "tune"]
SYNTHETIC = ["--problem", "synthetic"]


def env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in (SRC, os.environ.get("PYTHONPATH")) if p)}


def tune(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([*LAUNCH, *args], env=env(), capture_output=True, text=True, timeout=timeout)


def start(*args: str) -> subprocess.Popen:
    # Own session: a signal to its process group reaches the workers too, as Ctrl-C in a terminal does.
    return subprocess.Popen([*LAUNCH, *args], env=env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)


def count(study: Path) -> int:
    try:
        db = sqlite3.connect(f"{study.as_uri()}?mode=ro", uri=True, timeout=5)
        try:
            return db.execute("SELECT COUNT(*) FROM evaluations").fetchone()[0]
        finally:
            db.close()
    except sqlite3.Error:
        return 0


def wait_for(study: Path, n: int, process: subprocess.Popen, timeout: float = 60) -> None:
    deadline = time.monotonic() + timeout
    while count(study) < n:
        assert process.poll() is None, process.communicate()
        assert time.monotonic() < deadline, f"study stuck at {count(study)} evaluations"
        time.sleep(0.05)


def assert_complete(study: Path, budget: int) -> None:
    frame = load_evaluations(study)
    assert len(frame) == budget
    assert sorted(frame.eval_id) == list(range(budget))  # none repeated, none dropped
    assert sorted(frame.tell_index) == list(range(budget))


# GA with 2 workers: generational, so the points are those of an uninterrupted run.
GA = ["--algo", "ga", "--budget", "60", "--popsize", "10", "--seed", "11", "--workers", "2", *SYNTHETIC,
      "--synthetic-cost", "1.0"]
GA_SETTINGS = StudySettings(algorithm="ga", budget=60, popsize=10, seed=11, problem="synthetic", synthetic_cost_s=1.0)


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory: pytest.TempPathFactory):
    path = tmp_path_factory.mktemp("reference") / "ga.sqlite"
    run_study(path, GA_SETTINGS.__class__(**{**GA_SETTINGS.__dict__, "synthetic_cost_s": 0.0}), executor="serial")
    return load_evaluations(path).set_index("eval_id")


def assert_same_points(study: Path, reference) -> None:
    frame = load_evaluations(study).set_index("eval_id")
    np.testing.assert_array_equal(frame[list(UNIT_COLUMNS)].to_numpy(), reference[list(UNIT_COLUMNS)].to_numpy())
    np.testing.assert_array_equal(frame.score.to_numpy(), reference.score.to_numpy())


def test_sigint_then_resume_ends_with_the_budget_and_the_uninterrupted_points(tmp_path: Path, uninterrupted) -> None:
    study = tmp_path / "ga.sqlite"
    process = start(*GA, "--study", str(study))
    wait_for(study, 15, process)
    os.killpg(process.pid, signal.SIGINT)
    out, err = process.communicate(timeout=60)
    assert process.returncode == 130, err
    assert f"continue with: walktune tune --resume {study}" in err
    assert "Traceback" not in err
    interrupted_at = count(study)
    assert 15 <= interrupted_at < 60

    resumed = tune("--resume", str(study), "--workers", "2")
    assert resumed.returncode == 0, resumed.stderr
    assert f"resuming at {interrupted_at}" in resumed.stderr
    assert "(60/60 evaluations, finished)" in resumed.stdout
    assert_complete(study, 60)
    assert_same_points(study, uninterrupted)
    assert Gains.load(Path(str(study) + ".best.yaml")) == Gains.from_normalised(
        uninterrupted.loc[uninterrupted.score.idxmax(), list(UNIT_COLUMNS)].to_numpy(dtype=float)
    )


def test_sigkill_then_resume_ends_with_the_budget_and_the_uninterrupted_points(tmp_path: Path, uninterrupted) -> None:
    study = tmp_path / "ga.sqlite"
    process = start(*GA, "--study", str(study))
    wait_for(study, 25, process)
    process.kill()  # SIGKILL to the driver only, as `kill -9 PID`; its workers exit on their own
    process.communicate(timeout=30)
    killed_at = count(study)
    assert 25 <= killed_at < 60

    resumed = tune("--resume", str(study), "--workers", "2", "--export")
    assert resumed.returncode == 0, resumed.stderr
    assert_complete(study, 60)
    assert_same_points(study, uninterrupted)
    assert study.with_suffix(".csv").exists() and study.with_suffix(".parquet").exists()


def test_steady_state_study_killed_and_resumed_keeps_exactly_the_budget(tmp_path: Path) -> None:
    study = tmp_path / "de.sqlite"
    args = ["--algo", "de", "--budget", "40", "--popsize", "8", "--workers", "2", *SYNTHETIC, "--synthetic-cost", "1.0"]
    process = start(*args, "--study", str(study))
    wait_for(study, 12, process)
    os.killpg(process.pid, signal.SIGKILL)
    process.communicate(timeout=30)
    assert 12 <= count(study) < 40
    resumed = tune("--resume", str(study), "--workers", "2")
    assert resumed.returncode == 0, resumed.stderr
    assert_complete(study, 40)


# --- bad input: exit 2, one line, no traceback --------------------------------------------------
@pytest.fixture(scope="module")
def finished_study(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("finished") / "done.sqlite"
    run_study(path, StudySettings(algorithm="random", budget=5, seed=1, problem="synthetic"), executor="serial")
    return path


def assert_usage_error(result: subprocess.CompletedProcess, message: str) -> None:
    assert result.returncode == 2, (result.stdout, result.stderr)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("walktune: error: "), result.stderr
    assert message in lines[0]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--algo", "nope"], "unknown algorithm 'nope'; choose one of ga, cmaes, de, es, random, cma-ipop, tpe, zo"),
        (["--budget", "0"], "budget must be a positive number of evaluations, got 0"),
        (["--budget", "-3"], "budget must be a positive number of evaluations, got -3"),
        (["--objective", "g3"], "unknown objective 'g3'; choose one of g1, g2"),
        (["--bound", "k_zmp=0.9:0.6"], "bounds of 'k_zmp' are inverted or empty: lower must be < upper, got [0.9, 0.6]"),
        (["--bound", "k_zmpp=0.6:0.9"], "--bound: unknown gain 'k_zmpp'"),
        (["--executor", "dask"], "unknown executor 'dask'; choose one of process, serial, ray"),
        (["--option", "sigma0=0.2"], "unknown option(s) ['sigma0'] for 'ga'"),
        (["--preset", "fast"], "unknown preset 'fast'; choose one of default, paper"),
    ],
)
def test_bad_settings_exit_2_with_one_line(tmp_path: Path, args: list[str], message: str) -> None:
    study = tmp_path / "s.sqlite"
    assert_usage_error(tune(*SYNTHETIC, "--algo", "ga", *args, "--study", str(study)), message)
    assert not study.exists()  # nothing created for a refused study


def test_unreadable_and_missing_studies_exit_2(tmp_path: Path) -> None:
    junk = tmp_path / "junk.sqlite"
    junk.write_text("this is not a study " * 50)
    assert_usage_error(tune("--resume", str(junk)), "not a walktune study file")
    assert_usage_error(tune("--resume", str(tmp_path / "missing.sqlite")), "does not exist")
    assert_usage_error(tune("--resume"), "--resume needs the study file")


def test_resume_with_other_settings_exits_2(finished_study: Path) -> None:
    assert_usage_error(
        tune("--resume", str(finished_study), "--budget", "99", "--algo", "ga"),
        "with different settings: algorithm 'ga' (the study has 'random'); budget 99 (the study has 5)",
    )


def test_existing_study_without_resume_exits_2(finished_study: Path) -> None:
    assert_usage_error(tune(*SYNTHETIC, "--study", str(finished_study)), "already exists; resume it with --resume")


def test_resuming_a_finished_study_only_writes_its_outputs(finished_study: Path, tmp_path: Path) -> None:
    out = tmp_path / "best.yaml"
    result = tune("--resume", str(finished_study), "--out", str(out))
    assert result.returncode == 0, result.stderr
    assert "(5/5 evaluations, finished)" in result.stdout
    assert Gains.load(out)


def test_paper_preset_sets_the_paper_settings_and_explicit_options_win(tmp_path: Path) -> None:
    study = tmp_path / "paper.sqlite"
    result = tune("--preset", "paper", "--algo", "cmaes", "--budget", "4", "--popsize", "4", "--executor", "serial",
                  *SYNTHETIC, "--study", str(study))
    assert result.returncode == 0, result.stderr
    from walktune.storage import StudyStore

    with StudyStore.open(study, readonly=True) as store:
        row = store.study_row()
    assert (row.algorithm, row.budget, row.popsize, row.duration_s) == ("cmaes", 4, 4, 20.0)
    assert row.options == {"sigma0": 0.5}  # the paper's scale=10, in box widths
