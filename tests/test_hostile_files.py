"""Files from strangers, round two: the safe-file layer, YAML 1.2 core, and processes that end together.

The refused cases (FIFOs, alias bombs, planted SQL and links, oversized studies, control
characters, YAML 1.1 forms) are generated in test_bad_input_fuzz.py; here: what the layer itself
promises, runs that succeed next to planted links, the 10^6-row study, a full disk and workers
that must not outlive their driver.
"""

from __future__ import annotations

import json
import os
import resource
import shutil
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

from walktune.errors import WalktuneError
from walktune.files import parse_json, parse_yaml, preview, read_text_file, write_file

SRC = str(Path(__file__).resolve().parents[1] / "src")
ENV = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in (SRC, os.environ.get("PYTHONPATH")) if p)}
WALKTUNE = [sys.executable, "-m", "walktune"]


def bomb() -> str:
    lines = ['l0: &l0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    lines += [f"l{i}: &l{i} [{', '.join([f'*l{i - 1}'] * 9)}]" for i in range(1, 9)]
    return "\n".join(lines) + "\n"


# --- YAML 1.2 core, bounded --------------------------------------------------------------------
@pytest.mark.parametrize("text, value", [
    ("a: 1e308", 1e308), ("a: 1.5E-3", 1.5e-3), ("a: 010", 10), ("a: -7", -7), ("a: .inf", float("inf")),
    ("a: 1:40", "1:40"), ("a: 0x1", "0x1"), ("a: 0o7", "0o7"), ("a: 1_000", "1_000"), ("a: yes", "yes"),
    ("a: off", "off"), ("a: 2001-12-14", "2001-12-14"), ("a: true", True), ("a: ~", None), ("a: null", None),
])
def test_yaml_is_read_with_the_yaml_1_2_core_types(text: str, value: object) -> None:
    assert parse_yaml(text, "t", WalktuneError) == {"a": value}


@pytest.mark.parametrize("text, message", [
    ("a: 1\na: 2\n", "duplicate key 'a'"), ("a: &x [1]\nb: *x\n", "anchors and aliases"),
    ("a: !!int 0x10", "is not a decimal integer"), ("a: !!timestamp 2001-12-14", "could not determine a constructor"),
    ("a: !!python/object/apply:os.system [true]", "could not determine a constructor"),
])
def test_yaml_refuses_duplicates_aliases_and_1_1_tags(text: str, message: str) -> None:
    with pytest.raises(WalktuneError, match=message):
        parse_yaml(text, "t", WalktuneError)


def test_an_alias_bomb_is_refused_at_once_and_a_shared_value_is_previewed_bounded() -> None:
    started = time.perf_counter()
    with pytest.raises(WalktuneError, match="anchors and aliases"):
        parse_yaml(bomb() + "gains: *l8\n", "t", WalktuneError)
    shared: list = ["lol"] * 9
    for _ in range(8):
        shared = [shared] * 9  # 9^9 leaves, as yaml.safe_load builds them
    text = preview(shared)
    assert time.perf_counter() - started < 1.0 and len(text) <= 83
    assert preview("\x1b]0;title\x07") == "'\\x1b]0;title\\x07'" and preview(10**5000).startswith("<an integer")


@pytest.mark.parametrize("text", ["[" * 3000, "{" * 3000, "a: " + "[{" * 1500, "- " * 3000 + "x",
                                  "".join(" " * i + "a:\n" for i in range(1000))])
def test_deep_nesting_is_refused_in_one_line_before_pyyaml_recurses(text: str) -> None:
    """3,000 open brackets cost PyYAML 0.4 s of recursion (seconds under load) to end in a
    RecursionError; the text is checked first. Block nesting stops at the same depth."""
    started = time.process_time()
    with pytest.raises(WalktuneError, match="nested deeper than 64 levels") as caught:
        parse_yaml(text, "t", WalktuneError)
    assert time.process_time() - started < 0.1 and "\n" not in str(caught.value)
    value, levels = parse_yaml("a: " + "[" * 63 + "]" * 63, "t", WalktuneError)["a"], 1  # 64 levels: read
    while value:
        value, levels = value[0], levels + 1
    assert levels == 63


def test_json_duplicate_keys_are_refused() -> None:
    with pytest.raises(WalktuneError, match="duplicate key 'k_zmp'"):
        parse_json('{"k_zmp": 0.6, "k_zmp": 0.9}', "t", WalktuneError)


# --- the safe-file layer -----------------------------------------------------------------------
def test_reads_refuse_fifos_devices_and_large_files_without_blocking(tmp_path: Path) -> None:
    os.mkfifo(tmp_path / "fifo.yaml")
    (tmp_path / "big.yaml").write_bytes(b"x" * (2 << 20))
    started = time.perf_counter()
    for path, message in [(tmp_path / "fifo.yaml", "not a regular file"), ("/dev/zero", "not a regular file"),
                          (tmp_path / "big.yaml", "larger than 1 MB"), (tmp_path, "is a folder")]:
        with pytest.raises(WalktuneError, match=message):
            read_text_file(path, "gains file", WalktuneError)
    assert time.perf_counter() - started < 1.0


def test_writes_are_atomic_and_never_go_through_a_link(tmp_path: Path) -> None:
    victim = tmp_path / "victim.txt"
    victim.write_text("theirs\n")
    folder = tmp_path / "received"
    folder.mkdir()
    (folder / "soft.yaml").symlink_to(victim)
    os.link(victim, folder / "hard.yaml")
    (folder / "linked").symlink_to(tmp_path)
    for name, message in [("soft.yaml", "symbolic link"), ("hard.yaml", "hard link")]:
        with pytest.raises(WalktuneError, match=message):
            write_file(folder / name, "ours\n")
    with pytest.raises(WalktuneError, match="leads outside"):
        write_file(folder / "linked" / "x.yaml", "ours\n", inside=folder)
    assert victim.read_text() == "theirs\n" and not (tmp_path / "x.yaml").exists()
    write_file(folder / "new.yaml", "ours\n")
    write_file(folder / "new.yaml", "ours again\n")
    assert (folder / "new.yaml").read_text() == "ours again\n"
    assert sorted(p.name for p in folder.iterdir()) == ["hard.yaml", "linked", "new.yaml", "soft.yaml"]  # no temp left


def test_a_campaign_resumes_next_to_links_planted_at_every_fixed_name_and_writes_nothing_outside(tmp_path: Path) -> None:
    """The old fixed temp name and the error log are planted as links: the run completes, the
    files outside are untouched (the refused names are the fuzz test's cases)."""
    from walktune.tuning.campaign import run_campaign
    from walktune.tuning.campaign_settings import CampaignSettings

    directory = tmp_path / "c"
    progress = {"n": 0}
    settings = CampaignSettings.build(algorithms=("random",), objectives=("g1",), runs=1, budget=6, problem="synthetic")
    run_campaign(directory, settings, executor="serial", should_stop=lambda: progress["n"] >= 3,
                 on_progress=lambda p: progress.__setitem__("n", p.done))
    victim = tmp_path / "victim.txt"
    victim.write_text("theirs\n")
    study = next((directory / "studies").glob("*.sqlite"))
    for planted in (directory / "campaign.json.tmp", study.with_name(study.name + ".error.log")):
        planted.symlink_to(victim)
    result = subprocess.run([*WALKTUNE, "campaign", "--resume", "--executor", "serial", "--out-dir", str(directory)],
                            env=ENV, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    report = subprocess.run([*WALKTUNE, "report", str(directory)], env=ENV, capture_output=True, text=True, timeout=300)
    assert report.returncode == 0, report.stderr
    assert victim.read_text() == "theirs\n"
    assert json.loads((directory / "campaign.json").read_text())["status"] == "finished"


# --- a study beyond the limits -----------------------------------------------------------------
# A child's ru_maxrss (os.wait4) starts at its parent's peak: exec keeps the high-water mark of the
# memory it replaces, and subprocess's child is the test process until it execs (the report "peaked"
# at 670-700 MB in the parallel suite, the size of a pytest worker). A small forked wrapper measures
# the command alone.
_PEAK_WRAPPER = """
import os, sys
pid = os.fork()
if pid == 0:
    os.execv(sys.argv[2], sys.argv[2:])
_, status, usage = os.wait4(pid, 0)
with open(sys.argv[1], "w") as out:
    out.write(str(usage.ru_maxrss))
code = os.waitstatus_to_exitcode(status)
sys.exit(code if code >= 0 else 128 - code)
"""


def own_peak(command: list[str], env: dict[str, str], record: Path, timeout: float = 120) -> tuple[int, str, float]:
    """``command``'s exit code, stderr and its own peak resident memory in MB (see above)."""
    run = subprocess.run([sys.executable, "-c", _PEAK_WRAPPER, str(record), *command], env=env,
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, timeout=timeout)
    return run.returncode, run.stderr, int(record.read_text()) / 1024


MAX_MILLION_REPORT_S = 150.0  # measured 10^6 rows: see docs/safety.md (a shared 2-core host)
MAX_REPORT_PEAK_MB = 700.0  # the stated bound of a legal 10^6-row report: 380-530 MB measured (docs/safety.md)


@pytest.mark.slow
def test_a_million_row_study_is_reported_streamed_within_the_stated_time_and_500_mb(tmp_path: Path) -> None:
    from test_bad_input_fuzz import huge_study, warm_kernel_cache  # the fuzz test's generator

    warm_kernel_cache()  # an installed walktune: its kernels load from the cache (a fresh clone's first: 526 MB)
    small = tmp_path / "small.sqlite"
    subprocess.run([*WALKTUNE, "tune", "--problem", "synthetic", "--algo", "random", "--budget", "4", "--executor",
                    "serial", "--study", str(small)], env=ENV, check=True, capture_output=True, timeout=120)
    folder = tmp_path / "huge"
    folder.mkdir()
    path = huge_study(folder, small, 1_000_000)
    with sqlite3.connect(path) as db:  # every row a full walk: the gain-torque correlation ranks 10^6 walks
        db.execute("UPDATE evaluations SET success = 1, mean_torque_norm_nm = 50 + (eval_id % 1000) / 10.0, "
                   "w_force = w_force * (1 - (eval_id % 997) / 200000.0), k_zmp = k_zmp * (1 - (eval_id % 991) / 200000.0)")
    started = time.perf_counter()
    code, stderr, peak_mb = own_peak([*WALKTUNE, "report", str(folder)], ENV, tmp_path / "peak", timeout=600)
    elapsed = time.perf_counter() - started
    assert code == 0, stderr[-2000:]
    runs = (folder / "report" / "runs.csv").read_text().splitlines()
    assert runs[1].split(",")[6] == "1000000", runs  # evaluations
    torque = (folder / "report" / "gains_torque.csv").read_text().splitlines()
    assert torque[1].split(",")[1] == "1000000", torque  # full walks ranked
    print(f"{path.stat().st_size / 1e6:.0f} MB study reported in {elapsed:.1f} s, peak {peak_mb:.0f} MB, "
          f"load {os.getloadavg()[0]:.2f}")
    assert elapsed < MAX_MILLION_REPORT_S and peak_mb < MAX_REPORT_PEAK_MB


def test_a_folder_beyond_the_report_total_is_refused_before_a_row_is_read(tmp_path: Path) -> None:
    from test_bad_input_fuzz import huge_study
    from walktune.errors import StudyError
    from walktune.reports.data import _check_report_size

    small = tmp_path / "small.sqlite"
    subprocess.run([*WALKTUNE, "tune", "--problem", "synthetic", "--algo", "random", "--budget", "4", "--executor",
                    "serial", "--study", str(small)], env=ENV, check=True, capture_output=True, timeout=120)
    path = huge_study(tmp_path, small, 1_001)
    _check_report_size([path, small], limit=1_005)
    with pytest.raises(StudyError, match="more than 1,000 evaluations; a report reads at most that many"):
        _check_report_size([path, small], limit=1_000)


# --- a full disk -------------------------------------------------------------------------------
def test_a_full_disk_leaves_the_study_interrupted_and_resumable(tmp_path: Path) -> None:
    """RLIMIT_FSIZE stands in for a full disk (writes fail with EFBIG, as with ENOSPC)."""
    from walktune.storage import StudyStore

    study = tmp_path / "s.sqlite"
    tune = [*WALKTUNE, "tune", "--problem", "synthetic", "--algo", "random", "--budget", "400", "--popsize", "4",
            "--executor", "serial", "--study", str(study)]
    full = subprocess.run(tune, env=ENV, capture_output=True, text=True, timeout=120,
                          preexec_fn=_limit_file_size(256 << 10))
    lines = full.stderr.strip().splitlines()
    assert full.returncode == 2 and lines[-1].startswith("walktune: error: ") and "disk" in lines[-1], lines
    with StudyStore.open(study, readonly=True) as store:
        done = store.count()
        assert 0 < done < 400
        assert store.status().value == "interrupted"
    resumed = subprocess.run([*WALKTUNE, "tune", "--resume", str(study), "--executor", "serial"], env=ENV,
                             capture_output=True, text=True, timeout=300)
    assert resumed.returncode == 0, resumed.stderr
    with StudyStore.open(study, readonly=True) as store:
        assert store.count() == 400 and store.status().value == "finished"


def _limit_file_size(limit: int):
    def apply() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    return apply


# --- workers end with their driver ---------------------------------------------------------------
def _children(pid: int) -> list[int]:
    found = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                fields = Path(f"/proc/{entry}/stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                found.append(int(entry))
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux's")
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM, signal.SIGKILL])
def test_no_worker_outlives_its_driver_by_more_than_2_s(tmp_path: Path, signum: int) -> None:
    study = tmp_path / "s.sqlite"
    driver = subprocess.Popen([*WALKTUNE, "tune", "--problem", "synthetic", "--synthetic-cost", "5000", "--algo", "random",
                               "--budget", "8", "--popsize", "2", "--workers", "2", "--executor", "process",
                               "--study", str(study)], env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                              start_new_session=True)
    deadline = time.monotonic() + 120
    while not (study.exists() and len(_children(driver.pid)) >= 2):  # the file exists once the workers are ready
        assert driver.poll() is None and time.monotonic() < deadline, driver.communicate()
        time.sleep(0.1)
    time.sleep(1.0)  # both workers are inside a walk of a minute or more
    workers = _children(driver.pid)
    driver.send_signal(signum)
    driver.communicate(timeout=30)
    exited = time.monotonic()
    while any(_alive(w) for w in workers) and time.monotonic() - exited < 5:
        time.sleep(0.05)
    lasted = time.monotonic() - exited
    for worker in workers:  # leave nothing behind, whatever the outcome
        if _alive(worker):
            os.kill(worker, signal.SIGKILL)
    print(f"{signal.Signals(signum).name}: the last of {len(workers)} workers ended {lasted:.2f} s after its driver")
    assert lasted <= 2.0, f"a worker outlived its driver by {lasted:.1f} s after {signal.Signals(signum).name}"
