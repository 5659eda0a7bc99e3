"""`walktune dashboard`: a study or campaign mirrored into optuna, served on 127.0.0.1, live in a browser.

The browser test drives the system's headless Chromium through playwright (nothing is downloaded);
it is skipped where Chromium is missing on a developer's machine, never in CI.
"""

from __future__ import annotations

import os
import queue
import re
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from test_ray_safety import LOOPBACK, env, listening_of_tree
from walktune.gains import GAIN_NAMES
from walktune.reports.dashboard import Mirror, speed_m_s
from walktune.storage import StudyStore
from walktune.validation.verdict import Verdict

ROOT = Path(__file__).resolve().parents[1]
CAMPAIGN = ROOT / "docs" / "results" / "fast"
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "walktune", *args], cwd=cwd, env=env(), capture_output=True,
                          text=True, timeout=120)


def test_a_campaign_is_mirrored_grouped_by_algorithm_with_the_walk_as_attributes():
    mirror = Mirror(CAMPAIGN)
    try:
        assert mirror.step() > 0 and mirror.step() == 0  # a second step finds nothing new
        names = [s.study_name for s in mirror.storage.get_all_studies()]
        assert names == sorted(names) and len(names) == len(mirror.sources)
        assert names[0].startswith("cma-ipop/success/run-")
        source = mirror.sources[0]
        with StudyStore.open(source.path, readonly=True) as store:
            records = store.records()
        trials = mirror.storage.get_all_trials(mirror.storage.get_study_id_from_name(source.name))
        assert len(trials) == len(records)
        for trial, record in zip(trials, records):
            assert trial.value == record.score
            assert [trial.params[name] for name in GAIN_NAMES] == list(record.gains)
            assert trial.user_attrs["walked_time_s"] == round(record.walked_time_s, 4)
            assert trial.user_attrs["failure"] == record.failure
            assert trial.user_attrs["speed_m_s"] == round(speed_m_s(record), 4)
            assert trial.user_attrs["mean_torque_norm_nm"] == round(record.mean_torque_norm_nm, 4)
        assert {t.user_attrs["failure"] for t in trials} >= {"none"}
        study = next(s for s in mirror.storage.get_all_studies() if s.study_name == source.name)
        assert study.user_attrs["algorithm"] == "cma-ipop"
    finally:
        mirror.close()
    assert not any(p.name.endswith((".optuna", ".journal")) for p in CAMPAIGN.rglob("*"))  # nothing written there


def test_a_study_s_held_out_verdict_becomes_its_attributes(tmp_path):
    study = tmp_path / "s.sqlite"
    shutil.copy(CAMPAIGN / "studies" / "cmaes-success-run00.sqlite", study)
    verdict = Verdict(trials=20, perturb="noise=0.01", seed=0, trajectories=("walk-0.4",), best_walked=17,
                      default_walked=2, best_walked_time_mean_s=19.1, default_walked_time_mean_s=4.2)
    with StudyStore.open(study) as store:  # as a tune stores it at its end
        store.record_verdict(verdict.to_dict())
    mirror = Mirror(study)
    try:
        mirror.step()
        (summary,) = mirror.storage.get_all_studies()
    finally:
        mirror.close()
    assert summary.user_attrs["held_out_best_walked"] == "17/20"
    assert summary.user_attrs["held_out_default_walked"] == "2/20"
    assert summary.user_attrs["held_out_robust"] is True
    assert summary.user_attrs["held_out_verdict"] == verdict.line()


def test_bad_paths_and_a_port_in_use_are_one_line_and_exit_2(tmp_path):
    not_a_study = tmp_path / "notes.sqlite"
    not_a_study.write_text("hello")
    for args in (["dashboard", str(tmp_path / "missing.sqlite")], ["dashboard", str(not_a_study)],
                 ["dashboard", str(tmp_path)], ["dashboard", str(CAMPAIGN), "--port", "70000"]):
        done = _cli(*args, cwd=tmp_path)
        assert done.returncode == 2, (args, done.stderr)
        assert len(done.stderr.strip().splitlines()) == 1 and "Traceback" not in done.stderr, done.stderr
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        done = _cli("dashboard", str(CAMPAIGN), "--port", str(port), cwd=tmp_path)
    assert done.returncode == 2 and "in use" in done.stderr and len(done.stderr.strip().splitlines()) == 1


def _lines(process: subprocess.Popen) -> queue.Queue:
    lines: queue.Queue = queue.Queue()
    threading.Thread(target=lambda: [lines.put(line) for line in process.stdout], daemon=True).start()
    return lines


def _count(study: Path) -> int:
    if not study.is_file():
        return 0
    try:
        with StudyStore.open(study, readonly=True) as store:
            return store.count()
    except Exception:  # noqa: BLE001 - the file is being created
        return 0


def _wait(condition, timeout_s: float, what: str, sleep=time.sleep) -> None:
    end = time.monotonic() + timeout_s
    while not condition():
        assert time.monotonic() < end, f"timed out waiting for {what}"
        sleep(0.2)


def _browser():
    if CHROMIUM is None:
        if os.environ.get("CI") == "true":
            pytest.fail("chromium is missing in CI: .ci/run installs it (apt-get install chromium)")
        pytest.skip("no chromium on this machine (apt-get install chromium)")
    from playwright.sync_api import sync_playwright

    return sync_playwright, CHROMIUM


def _trial_numbers(response) -> list[int]:
    """The trial numbers in one of the page's study fetches (``/api/studies/ID?after=N``)."""
    if "/api/studies/" not in response.url or response.status != 200:
        return []
    try:
        return [t["number"] for t in response.json().get("trials", [])]
    except Exception:  # noqa: BLE001 - a response that is not a study's JSON
        return []


def test_a_running_tune_is_seen_live_in_the_browser_on_loopback_only(tmp_path):
    sync_playwright, chromium = _browser()
    study = tmp_path / "live.sqlite"
    tune = subprocess.Popen(
        [sys.executable, "-m", "walktune", "tune", "--algo", "random", "--trajectory", "walk-0.4", "--duration", "2",
         "--budget", "2000", "--popsize", "2", "--workers", "1", "--executor", "process", "--study", str(study)],
        cwd=tmp_path, env=env(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    dashboard = None
    try:
        _wait(lambda: _count(study) >= 1 or tune.poll() is not None, 180, "the tune's first evaluation")
        assert tune.poll() is None, tune.stderr.read()
        dashboard = subprocess.Popen(
            [sys.executable, "-m", "walktune", "dashboard", str(study), "--port", "0", "--interval", "0.2"],
            cwd=tmp_path, env=env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        first = _lines(dashboard).get(timeout=120)
        url = re.search(r"http://127\.0\.0\.1:(\d+)/dashboard", first)
        assert url, first
        port = int(url.group(1))
        listening = {address for address, p in listening_of_tree(dashboard.pid) if p == port}
        assert listening and listening <= LOOPBACK, listening
        with sync_playwright() as playwright:
            browser = playwright.chromium.launch(executable_path=chromium, headless=True,
                                                 args=["--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage"])
            try:
                page = browser.new_page(viewport={"width": 1400, "height": 1000})
                page.set_default_timeout(180_000)
                received: list[int] = []  # trial numbers the page fetched, as it fetched them
                page.on("response", lambda r: received.extend(_trial_numbers(r)))
                page.goto(f"{url.group(0)}/studies/0/trials", wait_until="commit")
                page.get_by_text(re.compile(r"^Trial 0$")).first.wait_for()
                page.get_by_text("walked_time_s").first.wait_for()  # the walk, as the trial's user attributes
                body = page.inner_text("body")
                for name in ("walked_time_s", "failure", "speed_m_s", "mean_torque_norm_nm"):
                    assert re.search(rf"^{name}\b", body, flags=re.M), name
                at_load = max(received)
                _wait(lambda: _count(study) > at_load + 3, 180, "more evaluations")
                assert tune.poll() is None  # still running: what follows is live
                # the page polls the server by itself (its Live Update); playwright hands over its
                # events while the test waits inside playwright
                _wait(lambda: max(received) > at_load + 3, 180, "the page to fetch the new trials by itself",
                      sleep=lambda s: page.wait_for_timeout(1000 * s))
            finally:
                browser.close()
    finally:
        for process in (dashboard, tune):
            if process is not None and process.poll() is None:
                process.send_signal(signal.SIGINT)
        for process in (dashboard, tune):
            if process is not None:
                try:
                    process.wait(timeout=60)
                except subprocess.TimeoutExpired:
                    process.kill()
    assert dashboard.returncode in (0, 130), dashboard.stderr.read()
