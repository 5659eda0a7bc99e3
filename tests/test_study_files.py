"""Study files and campaign folders are data: a crafted one runs no code, and is refused in one line.

Also: one writer per study (a lease naming its holder, gone when the holder dies), and old study
files (schema 1, and schema 4 with the old names of K's settings) stay readable and resumable.
"""

from __future__ import annotations

import json
import os
import pickle
import shutil
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from walktune.cli.main import app
from walktune.errors import ConfigurationError, StudyError
from walktune.storage import Lease, StudyStore, load_evaluations
from walktune.storage.study_store import SCHEMA_VERSION
from walktune.tuning.campaign import run_campaign
from walktune.tuning.campaign_settings import CampaignSettings
from walktune.tuning.run import run_study
from walktune.tuning.settings import StudySettings
from walktune.tuning.study import stored_settings

SRC = str(Path(__file__).resolve().parents[1] / "src")
RESULTS = Path(__file__).resolve().parents[1] / "docs" / "results" / "laptop" / "studies"
runner = CliRunner()


def cli(*args: str):
    return runner.invoke(app, list(args))


def assert_one_line_error(result, message: str) -> None:
    assert result.exit_code == 2, (result.stdout, result.stderr)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("walktune: error: "), result.stderr
    assert message in lines[0], lines[0]


class _CreatesAFile:
    """A pickle that creates ``path`` when it is loaded (what a malicious snapshot would do)."""

    def __init__(self, path: Path) -> None:
        self.path = str(path)

    def __reduce__(self):
        return (open, (self.path, "w"))


def _stop_after(n: int):
    done = {"n": 0}

    def on_progress(progress) -> None:
        done["n"] = progress.done

    return on_progress, lambda: done["n"] >= n


def craft(study: Path, marker: Path) -> None:
    """Edit one stored ask (the replay diverges) and plant a live pickle where schema 1 kept its snapshot."""
    payload = pickle.dumps(_CreatesAFile(marker))
    db = sqlite3.connect(study)
    with db:
        db.execute("UPDATE asks SET u_00 = 0.123 WHERE eval_id = 3")
        db.execute("CREATE TABLE IF NOT EXISTS snapshots (tell_count INTEGER PRIMARY KEY, n_asked INTEGER NOT NULL, "
                   "state BLOB NOT NULL, created_at REAL NOT NULL)")
        db.execute("INSERT INTO snapshots VALUES (12, 12, ?, 0)", (payload,))
    db.close()


@pytest.fixture
def marker(tmp_path: Path) -> Path:
    live = tmp_path / "payload-is-live"
    pickle.loads(pickle.dumps(_CreatesAFile(live))).close()  # the payload does create its file when loaded
    assert live.exists()
    return tmp_path / "created-by-the-study-file"


SETTINGS = StudySettings(algorithm="cmaes", budget=30, popsize=4, seed=1, problem="synthetic")


def test_a_crafted_study_runs_no_code_on_tune_resume_and_report(tmp_path: Path, marker: Path) -> None:
    study = tmp_path / "shared" / "s.sqlite"
    on_progress, should_stop = _stop_after(12)
    run_study(study, SETTINGS, executor="serial", on_progress=on_progress, should_stop=should_stop)
    craft(study, marker)

    assert_one_line_error(cli("tune", "--resume", str(study)), "evaluation 3 is not the point asked under its id")
    assert not marker.exists()
    assert_one_line_error(cli("report", str(study.parent), "--out-dir", str(tmp_path / "report")),
                          "is inconsistent: evaluation 3 is not the point asked under its id")
    assert not marker.exists() and not (tmp_path / "report").exists()
    assert len(load_evaluations(study)) == 12  # its rows stay readable


def test_a_crafted_study_in_a_campaign_runs_no_code_on_campaign_resume_and_report(tmp_path: Path, marker: Path) -> None:
    directory = tmp_path / "c"
    settings = CampaignSettings.build(algorithms=("cmaes",), objectives=("g2",), runs=2, budget=24, popsize=4,
                                      seed=2, problem="synthetic")
    progress = {"n": 0}
    run_campaign(directory, settings, executor="serial", should_stop=lambda: progress["n"] >= 20,
                 on_progress=lambda p: progress.__setitem__("n", p.done))
    craft(directory / "studies" / "cmaes-g2-run00.sqlite", marker)

    assert_one_line_error(cli("campaign", "--out-dir", str(directory), "--resume"),
                          "evaluation 3 is not the point asked under its id")
    assert not marker.exists()
    assert_one_line_error(cli("report", str(directory)), "evaluation 3 is not the point asked under its id")
    assert not marker.exists()


def test_a_planted_snapshot_alone_is_never_read_and_is_dropped_on_resume(tmp_path: Path, marker: Path) -> None:
    study = tmp_path / "s.sqlite"
    on_progress, should_stop = _stop_after(12)
    run_study(study, SETTINGS, executor="serial", on_progress=on_progress, should_stop=should_stop)
    craft(study, marker)
    db = sqlite3.connect(study)
    with db:  # undo the edited ask: the history replays, the planted pickle stays
        db.execute("UPDATE asks SET u_00 = (SELECT u_00 FROM evaluations WHERE eval_id = 3) WHERE eval_id = 3")
    db.close()
    result = cli("tune", "--resume", str(study), "--executor", "serial", "--out", str(tmp_path / "best.yaml"))
    assert result.exit_code == 0, result.stderr
    assert not marker.exists() and len(load_evaluations(study)) == SETTINGS.budget
    db = sqlite3.connect(study)
    assert db.execute("SELECT name FROM sqlite_master WHERE name = 'snapshots'").fetchall() == []
    db.close()


def test_stored_values_are_checked_on_read(tmp_path: Path) -> None:
    study = tmp_path / "s.sqlite"
    run_study(study, StudySettings(algorithm="random", budget=6, problem="synthetic"), executor="serial")
    cases = [
        ("UPDATE evaluations SET score = 'nan-ish' WHERE eval_id = 2", "score must be a finite number"),
        ("UPDATE asks SET u_05 = 7.0 WHERE eval_id = 1", "u_05 must be a finite number in [0, 1]"),
        ("UPDATE evaluations SET tell_index = 9 WHERE eval_id = 0", "tell indexes must be 0, 1, 2"),
        ("UPDATE evaluations SET u_02 = 0.5, k_zmp = 0.7 WHERE eval_id = 4", "evaluation 4 is not the point asked"),
        ("UPDATE studies SET settings = '{\"budget\": \"six\"}'", "setting 'budget' must be an integer"),
        ("CREATE TRIGGER t AFTER INSERT ON evaluations BEGIN DELETE FROM asks; END", "holds what no walktune study has (trigger t)"),
    ]
    for sql, message in cases:
        copy = tmp_path / f"case{cases.index((sql, message))}.sqlite"
        shutil.copy(study, copy)
        db = sqlite3.connect(copy)
        with db:
            db.execute(sql)
        db.close()
        assert_one_line_error(cli("tune", "--resume", str(copy), "--executor", "serial"), message)
    # report reads the same checked rows
    bad = tmp_path / "bad"
    bad.mkdir()
    shutil.copy(tmp_path / "case0.sqlite", bad / "s.sqlite")
    assert_one_line_error(cli("report", str(bad)), "score must be a finite number")


def test_campaign_paths_stay_inside_the_folder(tmp_path: Path) -> None:
    directory = tmp_path / "c"
    run_campaign(directory, CampaignSettings.build(algorithms=("random",), objectives=("g1",), runs=1, budget=3,
                                                   problem="synthetic"), executor="serial")
    outside = tmp_path / "elsewhere.sqlite"
    shutil.copy(directory / "studies" / "random-g1-run00.sqlite", outside)
    manifest = json.loads((directory / "campaign.json").read_text())
    for path in ("../elsewhere.sqlite", str(outside)):
        manifest["studies"][0]["path"] = path
        (directory / "campaign.json").write_text(json.dumps(manifest))
        assert_one_line_error(cli("report", str(directory)), "names a study outside its folder")
        assert_one_line_error(cli("campaign", "--out-dir", str(directory), "--resume"), "names a study outside its folder")
    manifest["studies"][0]["path"] = "studies/link.sqlite"
    (directory / "studies" / "link.sqlite").symlink_to(outside)
    (directory / "campaign.json").write_text(json.dumps(manifest))
    assert_one_line_error(cli("report", str(directory)), "names a study outside its folder")


def test_old_schema_1_studies_stay_readable_and_resume_after_migration(tmp_path: Path) -> None:
    original = RESULTS / "random-g2-run00.sqlite"
    with StudyStore.open(original, readonly=True) as store:
        assert store.count() == store.study_row().budget
    copy = tmp_path / "old.sqlite"
    shutil.copy(original, copy)
    # the migration is what is tested; the held-out verdict's 40 walks of 20 s (most of this test's time) are not
    result = cli("tune", "--resume", str(copy), "--out", str(tmp_path / "best.yaml"), "--verdict-trials", "0")
    assert result.exit_code == 0, result.stderr
    db = sqlite3.connect(copy)
    tables = {name for (name,) in db.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
    assert db.execute("SELECT value FROM meta WHERE key = 'schema_version'").fetchone() == (str(SCHEMA_VERSION),)
    db.close()
    assert "snapshots" not in tables and {"lost_attempts", "trials"} <= tables


def test_a_shipped_schema_3_study_opens_with_its_tracking_unknown(tmp_path: Path) -> None:
    shipped = Path(__file__).resolve().parents[1] / "docs" / "results" / "robust" / "studies" / "cmaes-success-run00.sqlite"
    with StudyStore.open(shipped, readonly=True) as store:
        records = store.records()
        assert len(records) == 20 and {r.com_tracking_rms_m for r in records} == {None}  # not stored before schema 4
        assert all(t.com_tracking_rms_m > 0 for trials in store.trials().values() for t in trials)  # per walk it was
    assert (shipped.parent / "cmaes-success-run00.sqlite-wal").exists() is False  # read-only leaves nothing


def test_a_schema_3_study_resumes_into_schema_4_keeping_its_rows(tmp_path: Path) -> None:
    path = tmp_path / "s.sqlite"
    on_progress, stop = _stop_after(4)
    settings = StudySettings(algorithm="random", budget=8, seed=2, problem="synthetic")
    run_study(path, settings, executor="serial", on_progress=on_progress, should_stop=stop)
    with sqlite3.connect(path) as db:  # what a schema-3 file is: no tracking column
        db.execute("ALTER TABLE evaluations DROP COLUMN com_tracking_rms_m")
        db.execute("UPDATE meta SET value = '3' WHERE key = 'schema_version'")
    db.close()
    with StudyStore.open(path, readonly=True) as store:
        old = store.records()
    assert len(old) == 4 and {r.com_tracking_rms_m for r in old} == {None}
    result = run_study(path, resume=True, executor="serial")
    assert result.status == "finished" and result.done == 8
    with StudyStore.open(path, readonly=True) as store:
        records = store.records()
    assert [r.com_tracking_rms_m for r in records] == [None] * 4 + [0.0] * 4  # a synthetic walk tracks exactly
    assert [r.row()[:-1] for r in records[:4]] == [r.row()[:-1] for r in old]
    with sqlite3.connect(path) as db:
        assert db.execute("SELECT value FROM meta WHERE key = 'schema_version'").fetchone() == (str(SCHEMA_VERSION),)
    db.close()


def test_a_study_of_the_current_schema_opens_and_resumes_to_the_points_of_an_uninterrupted_run(tmp_path: Path) -> None:
    """The schema this version writes: an interrupted study opens read-only, then resumes (through the one
    driver) to exactly its budget with the points and scores of a study that never stopped."""
    settings = StudySettings(algorithm="cmaes", budget=10, popsize=4, seed=5, problem="synthetic")
    whole = tmp_path / "whole.sqlite"
    run_study(whole, settings, executor="serial")
    path = tmp_path / "s.sqlite"
    on_progress, stop = _stop_after(5)
    assert run_study(path, settings, executor="serial", on_progress=on_progress, should_stop=stop).status == "interrupted"
    with sqlite3.connect(path) as db:
        assert db.execute("SELECT value FROM meta WHERE key = 'schema_version'").fetchone() == (str(SCHEMA_VERSION),)
    db.close()
    with StudyStore.open(path, readonly=True) as store:
        assert len(store.records()) == 5
    result = run_study(path, resume=True, executor="serial")
    assert (result.status, result.done, result.new_evaluations) == ("finished", 10, 5)
    with StudyStore.open(path, readonly=True) as store, StudyStore.open(whole, readonly=True) as reference:
        resumed, uninterrupted = store.records(), reference.records()
    assert [(r.eval_id, r.gains, r.score) for r in resumed] == [
        (r.eval_id, r.gains, r.score) for r in uninterrupted]


# Before K was named ``trials`` everywhere, schema-4 files stored these keys (``RENAMED_SETTINGS``).
BEFORE_THE_RENAME = {"trials": "robust_k", "trials_perturb": "robust_perturb", "trials_seed": "robust_seed"}


def write_settings_as_before_the_rename(path: Path) -> None:
    """The study's settings JSON with the old key names, as the code before the rename wrote it (same schema 4)."""
    with sqlite3.connect(path) as db:
        (text,) = db.execute("SELECT settings FROM studies WHERE id = 1").fetchone()
        old = {BEFORE_THE_RENAME.get(k, k): v for k, v in json.loads(text).items()}
        db.execute("UPDATE studies SET settings = ? WHERE id = 1", (json.dumps(old, sort_keys=True),))
    db.close()


def computed(path: Path) -> tuple[list, list, list]:
    """What a study computed (asks, told scores, episodes), without where and when."""
    with StudyStore.open(path, readonly=True) as store:
        return ([(a.eval_id, a.tells_before, a.unit_vector) for a in store.asks()],
                [(r.eval_id, r.tell_index, r.gains, r.score) for r in store.records()],
                [(t.eval_id, t.trial, t.walked_time_s) for walked in store.trials().values() for t in walked])


def test_a_study_stored_with_the_old_names_of_k_opens_reports_and_resumes_to_an_uninterrupted_run(tmp_path: Path) -> None:
    """A schema-4 file that stores ``robust_k``/``robust_perturb``/``robust_seed`` (written before the rename):
    read under today's names, left as it is; it reports read-only and resumes to exactly the asks, scores and
    episodes of one uninterrupted run (multi-fidelity: the trials' plan comes from the renamed settings)."""
    settings = StudySettings(algorithm="cmaes", budget=12, popsize=4, seed=5, problem="synthetic", trials=4,
                             trials_seed=3, trials_perturb="mass=0.1,push=25", fidelity="asha:eta=2")
    whole = tmp_path / "whole.sqlite"
    run_study(whole, settings, executor="serial")
    folder = tmp_path / "old"
    folder.mkdir()
    path = folder / "s.sqlite"
    on_progress, stop = _stop_after(5)
    assert run_study(path, settings, executor="serial", on_progress=on_progress, should_stop=stop).status == "interrupted"
    write_settings_as_before_the_rename(path)
    with StudyStore.open(path, readonly=True) as store:
        stored = store.settings()
        assert (stored["robust_k"], stored["robust_seed"], stored["robust_perturb"]) == (4, 3, "mass=0.1,push=25")
        assert "trials" not in stored and stored_settings(store) == settings.resolved()
    report = cli("report", str(folder), "--out-dir", str(tmp_path / "report"))
    assert report.exit_code == 0, report.stderr
    result = run_study(path, resume=True, executor="serial")
    assert (result.status, result.done) == ("finished", 12)
    assert computed(path) == computed(whole)
    with StudyStore.open(path, readonly=True) as store:
        assert "robust_k" in store.settings()  # the file keeps what it was written with
    both = tmp_path / "both.sqlite"
    shutil.copy(whole, both)
    with sqlite3.connect(both) as db:  # the old and the new name of one setting: which one holds is not guessed
        db.execute("UPDATE studies SET settings = json_set(settings, '$.robust_k', 2) WHERE id = 1")
    db.close()
    assert_one_line_error(cli("tune", "--resume", str(both), "--executor", "serial"), "stored twice")


def test_a_shipped_study_of_the_old_names_opens_with_its_trials(tmp_path: Path) -> None:
    shipped = Path(__file__).resolve().parents[1] / "docs" / "results" / "robust" / "studies" / "cmaes-success-run00.sqlite"
    with StudyStore.open(shipped, readonly=True) as store:
        assert store.settings()["robust_k"] == 10
        settings = stored_settings(store)
    assert (settings.trials, settings.trials_seed) == (10, 0)
    assert settings.trials_perturb == "mass=0.1,friction=0.3,latency=0.02,noise=0.005,push=100"


def test_a_campaign_stored_with_the_old_names_of_k_resumes(tmp_path: Path) -> None:
    """A campaign folder of before the rename (its manifest's settings and its studies' with ``robust_k``...)
    resumes to its budgets; an API call with an old name is refused, naming the new one."""
    directory = tmp_path / "c"
    settings = CampaignSettings.build(algorithms=("random",), objectives=("g1",), runs=2, budget=4, popsize=2,
                                      problem="synthetic", trials=3)
    progress = {"n": 0}
    run_campaign(directory, settings, executor="serial", should_stop=lambda: progress["n"] >= 3,
                 on_progress=lambda p: progress.__setitem__("n", p.done))
    manifest = json.loads((directory / "campaign.json").read_text())
    manifest["settings"] = {BEFORE_THE_RENAME.get(k, k): v for k, v in manifest["settings"].items()}
    (directory / "campaign.json").write_text(json.dumps(manifest))
    for study in (directory / "studies").glob("*.sqlite"):
        write_settings_as_before_the_rename(study)
    result = cli("campaign", "--out-dir", str(directory), "--resume", "--executor", "serial", "--trials", "3")
    assert result.exit_code == 0, result.stderr
    assert "(8/8 evaluations, finished" in result.stdout
    from walktune import campaign, tune

    with pytest.raises(ConfigurationError, match="robust_k is now trials"):
        campaign(directory, resume=True, robust_k=3)
    with pytest.raises(ConfigurationError, match="robust_perturb is now trials_perturb"):
        tune(tmp_path / "t.sqlite", problem="synthetic", robust_perturb="push=3")
    with pytest.raises(ConfigurationError, match="robust_seed is now trials_seed"):
        CampaignSettings.build(robust_seed=1)


# --- one writer per study ------------------------------------------------------------------------
def test_a_lease_names_its_holder_and_dies_with_it(tmp_path: Path) -> None:
    study = tmp_path / "s.sqlite"
    holder = subprocess.Popen(
        [sys.executable, "-c", "import sys, time; from pathlib import Path; from walktune.storage import Lease; "
         "Lease.acquire(Path(sys.argv[1])); print('held', flush=True); time.sleep(60)", str(study)],
        env={**os.environ, "PYTHONPATH": SRC}, stdout=subprocess.PIPE, text=True,
    )
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(StudyError, match=rf"is open for writing by pid {holder.pid} on host "):
            Lease.acquire(study)
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait()
    Lease.acquire(study).release()  # the kernel dropped the dead holder's lease: no stale lock
    assert not (tmp_path / "s.sqlite.lock").exists()


def test_two_concurrent_resumes_the_second_is_refused_and_the_first_ends_with_its_budget(tmp_path: Path) -> None:
    study = tmp_path / "s.sqlite"
    on_progress, should_stop = _stop_after(2)
    run_study(study, StudySettings(algorithm="de", budget=30, popsize=4, seed=3, problem="synthetic",
                                   synthetic_cost_s=1.0), executor="serial", on_progress=on_progress,
              should_stop=should_stop)
    launch = [sys.executable, "-c", "from walktune.cli.main import app; app()", "tune", "--resume", str(study)]
    env = {**os.environ, "PYTHONPATH": SRC}
    first = subprocess.Popen([*launch, "--workers", "2"], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True)
    deadline = time.monotonic() + 60
    lock = tmp_path / "s.sqlite.lock"
    while not (lock.exists() and lock.read_text().startswith(f"pid {first.pid} ")):  # the first holds the study
        assert first.poll() is None and time.monotonic() < deadline, first.communicate()
        time.sleep(0.02)
    second = subprocess.run([*launch, "--executor", "serial"], env=env, capture_output=True, text=True, timeout=60)
    assert second.returncode == 2, second.stderr
    lines = second.stderr.strip().splitlines()
    assert len(lines) == 1 and f"is open for writing by pid {first.pid} on host" in lines[0], second.stderr
    out, err = first.communicate(timeout=120)
    assert first.returncode == 0, err
    frame = load_evaluations(study)
    assert len(frame) == 30 and sorted(frame.eval_id) == list(range(30))
    assert "(30/30 evaluations, finished)" in out


def test_a_running_campaign_is_not_opened_twice(tmp_path: Path) -> None:
    directory = tmp_path / "c"
    run_campaign(directory, CampaignSettings.build(algorithms=("random",), objectives=("g1",), runs=1, budget=2,
                                                   problem="synthetic"), executor="serial")
    lease = Lease.acquire(directory / "campaign.json", what="campaign")  # as a running campaign holds it
    try:
        assert_one_line_error(cli("campaign", "--out-dir", str(directory), "--resume", "--executor", "serial"),
                              f"campaign '{directory / 'campaign.json'}' is open for writing by pid {os.getpid()}")
    finally:
        lease.release()
    assert cli("campaign", "--out-dir", str(directory), "--resume", "--executor", "serial").exit_code == 0
