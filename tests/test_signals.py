"""SIGINT/SIGTERM stop a tune promptly whatever it computes; limits refuse memory-eating settings at once."""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

SRC = str(Path(__file__).resolve().parents[1] / "src")
TUNE = [sys.executable, "-c", "from walktune.cli.main import app; app()", "tune"]


def env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in (SRC, os.environ.get("PYTHONPATH")) if p)}


def start(*args: str) -> subprocess.Popen:
    return subprocess.Popen([*TUNE, *args], env=env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)


def rows(study: Path, table: str) -> int:
    try:
        db = sqlite3.connect(f"{study.as_uri()}?mode=ro", uri=True, timeout=5)
        try:
            return db.execute(f"SELECT COUNT(*) FROM {table}").fetchone()[0]
        finally:
            db.close()
    except sqlite3.Error:
        return 0


def wait_until(condition, process: subprocess.Popen, timeout: float = 60) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        assert process.poll() is None, process.communicate()
        assert time.monotonic() < deadline, "timed out waiting for the tune"
        time.sleep(0.05)


def test_sigterm_stops_a_tune_stuck_inside_one_evaluation(tmp_path: Path) -> None:
    """The serial executor runs a minute-long evaluation in the main thread (a synthetic fall costs
    its share of 3000 s), where the stop flag is not
    polled: the watchdog ends the process 10 s after SIGTERM, with 128 + 15."""
    study = tmp_path / "stuck.sqlite"
    process = start("--problem", "synthetic", "--synthetic-cost", "3000", "--executor", "serial", "--algo", "random",
                    "--budget", "4", "--popsize", "2", "--study", str(study))
    wait_until(lambda: rows(study, "asks") > 0, process)
    time.sleep(0.5)  # inside the first evaluation
    sent = time.monotonic()
    process.send_signal(signal.SIGTERM)
    _, err = process.communicate(timeout=30)
    elapsed = time.monotonic() - sent
    assert process.returncode == 128 + signal.SIGTERM, err
    assert elapsed < 15, f"SIGTERM took {elapsed:.1f} s to stop the tune"
    assert "exiting now (every finished evaluation is saved)" in err
    again = subprocess.run([*TUNE, "--resume", str(study), "--budget", "5"], env=env(), capture_output=True,
                           text=True, timeout=60)  # the study opens again: its writer is gone
    assert again.returncode == 2 and "budget 5 (the study has 4)" in again.stderr, again.stderr


def test_sigterm_stops_a_parallel_tune_at_once_and_it_resumes_to_its_budget(tmp_path: Path) -> None:
    study = tmp_path / "parallel.sqlite"
    args = ["--problem", "synthetic", "--synthetic-cost", "0.3", "--workers", "2", "--algo", "random",
            "--budget", "40", "--popsize", "2", "--seed", "3", "--study", str(study)]
    process = start(*args)
    wait_until(lambda: rows(study, "evaluations") >= 3, process)
    sent = time.monotonic()
    process.send_signal(signal.SIGTERM)
    _, err = process.communicate(timeout=30)
    assert process.returncode == 128 + signal.SIGTERM, err
    assert time.monotonic() - sent < 5, "SIGTERM did not stop the tune within 5 s"
    done = rows(study, "evaluations")
    assert 3 <= done < 40
    resumed = subprocess.run([*TUNE, "--resume", str(study)], env=env(), capture_output=True, text=True, timeout=120)
    assert resumed.returncode == 0, resumed.stderr
    assert rows(study, "evaluations") == 40


def test_a_population_or_budget_that_would_exhaust_memory_is_refused_at_once(tmp_path: Path) -> None:
    for args in (["--algo", "cma-ipop", "--popsize", "100000000"], ["--algo", "ga", "--popsize", "100000000"],
                 ["--budget", "1000000000000"]):
        study = tmp_path / "huge.sqlite"
        started = time.monotonic()
        run = subprocess.run([*TUNE, *args, "--executor", "serial", "--study", str(study)], env=env(),
                             capture_output=True, text=True, timeout=60)
        assert run.returncode == 2, run.stderr
        assert len(run.stderr.strip().splitlines()) == 1 and ("at most" in run.stderr or "[2, 10,000]" in run.stderr)
        assert time.monotonic() - started < 20 and not study.exists()


def _python_start_up_s() -> float:
    """The slowest of three bare interpreter start-ups now (``python -c pass``, site included): a
    signal within it lands before any walktune code runs (Python's own behaviour, out of reach)."""
    slowest = 0.0
    for _ in range(3):
        started = time.monotonic()
        subprocess.run([sys.executable, "-c", "pass"], check=True)
        slowest = max(slowest, time.monotonic() - started)
    return slowest


def _default_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


PYTHON_FINDING_THE_SCRIPT = "Failed checking if argv[0] is an import path entry"  # CPython's Modules/main.c


def test_sigint_in_the_first_instants_is_one_line_and_exit_130() -> None:
    """The command's imports take a second or more; a Ctrl-C at any point of them is
    ``walktune: interrupted`` and exit 130, never a traceback (issue 21: a 27-35-line one). Before
    Python has started (delay 0) the default action ends it (killed by SIGINT, which a shell also
    reports as 130, and nothing printed); within Python's own start-up, Python's handling is
    accepted (see docs/safety.md), but never a traceback from walktune's own start-up; later than
    twice a bare interpreter's start-up, only walktune's one line is."""
    script = Path(sys.executable).with_name("walktune")
    command = [str(script)] if script.exists() else [sys.executable, "-m", "walktune"]
    window_s = 2 * _python_start_up_s()
    for delay_s in (0.0, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5):
        # started as a terminal starts it, with SIGINT at its default: a child inherits an ignored SIGINT, and a
        # library in this test process may ignore it below Python's view (twice in a fresh clone's CI the command
        # then ran to its end, exit 0, nothing printed: walktune keeps an ignored SIGINT, as nohup asks)
        process = subprocess.Popen([*command, "evaluate", "default", "--duration", "2"], env=env(),
                                   stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                                   preexec_fn=_default_sigint)
        time.sleep(delay_s)
        process.send_signal(signal.SIGINT)
        _, err = process.communicate(timeout=60)
        ours = process.returncode == 130 and err == "walktune: interrupted\n"
        if delay_s > window_s:
            assert ours, (f"SIGINT after {delay_s * 1000:.0f} ms (Python starts in {window_s * 500:.0f} ms)",
                          process.returncode, err)
        else:  # ours, or killed before Python has a handler (nothing printed), or Python's own start-up; finding
            # the script, CPython prints its own message and may even exit 0 (seen once in a fast suite, under load)
            python_own = process.returncode in (-signal.SIGINT, 1) or err.startswith(PYTHON_FINDING_THE_SCRIPT)
            assert ours or python_own and "cli/main.py" not in err, (process.returncode, err)
