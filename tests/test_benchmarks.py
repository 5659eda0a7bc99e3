"""The envelope and census benchmarks: bad input refused in one line before any walk; one real cell.

The scripts' figures live in docs/envelope/; here only their mechanics, with walks that fall in
about 2 s of simulated time.
"""

from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path

import pytest

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


def run_script(name: str, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, str(BENCHMARKS / name), *args], capture_output=True, text=True,
                          timeout=300)


@pytest.mark.parametrize("script, args, message", [
    ("envelope.py", ["--gains", "no-such-gains.yaml"], "no-such-gains.yaml"),
    ("envelope.py", ["--swing", "0.1"], "swing_s must be in"),
    ("envelope.py", ["--swing", "4", "--walk-end", "6"], "fewer than 2 steps"),
    ("envelope.py", ["--robot", "no-such-robot"], "no-such-robot"),
    ("random_gains.py", ["--trajectory", "forward,no-such-walk"], "unknown trajectory 'no-such-walk'"),
    ("held_out.py", ["--gains", "no-such-task=default"], "TASK one of fast, fast-robust, robust"),
    ("held_out.py", ["--gains", "fast=no-such-gains.yaml"], "no-such-gains.yaml"),
    ("held_out.py", [], "at least one task"),
])
def test_bad_input_is_one_line_and_exit_2(script: str, args: list[str], message: str, tmp_path: Path) -> None:
    result = run_script(script, *args, *(["--out-dir", str(tmp_path)] if script in ("envelope.py", "held_out.py") else []))
    assert result.returncode == 2, result.stderr
    assert message in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1, result.stderr
    assert not list(tmp_path.iterdir())  # nothing written


def test_envelope_cell_that_falls(tmp_path: Path) -> None:
    """iCub with 0.48 m strides at 0.3 s swing falls before the walk ends: recorded, drawn, tabled."""
    result = run_script("envelope.py", "--swing", "0.3", "--double-support", "0.1", "--stride", "0.48",
                        "--workers", "1", "--out-dir", str(tmp_path))
    assert result.returncode == 0, result.stderr
    with open(tmp_path / "envelope-icub.csv") as stream:
        (row,) = list(csv.DictReader(stream))
    assert row["success"] == "False" and 0 < float(row["walked_s"]) < 16.9
    assert row["speed_mps"] == ""  # measured only for a complete walk
    # 40 steps of 0.4 s (the last lands at 1 + 40 * 0.3 + 39 * 0.1 = 16.9 s, by --walk-end 17 s)
    assert row["steps"] == "40" and float(row["walking_end_s"]) == pytest.approx(16.9)
    assert float(row["planned_speed_mps"]) == pytest.approx(39 * 0.24 / 15.9, abs=1e-3)
    assert "0 of 1 gaits walk 20 s" in result.stdout
    assert (tmp_path / "envelope-icub-default.png").stat().st_size > 1000


def test_census_table_has_a_row_per_rung(tmp_path: Path) -> None:
    """Two seeds on walk-0.3 (most random gains fall there within seconds): one row, its counts."""
    table = tmp_path / "census.md"
    result = run_script("random_gains.py", "-n", "2", "--workers", "1", "--trajectory", "walk-0.3",
                        "--markdown", str(table))
    assert result.returncode == 0, result.stderr
    rows = [line for line in table.read_text().splitlines() if line.startswith("| walk-0.3 |")]
    assert len(rows) == 1
    walks = int(rows[0].split("|")[2].split("/")[0])
    assert rows[0].split("|")[2].strip().startswith(f"{walks}/2 ({walks / 2:.0%})")
    assert "seeds 0..1" in table.read_text()


def test_episode_benchmark_prints_the_ratio_and_a_per_layer_table_that_adds_up() -> None:
    """bench_episode's mechanics on a 2 s walk (its figures are for the README, not asserted here): the
    timers it wraps around each layer's functions still find them, and the layers add up to the tick."""
    result = run_script("bench_episode.py", "--duration", "2", "--repeats", "1", "--layers")
    assert result.returncode == 0, result.stderr
    assert "ratio episode / physics" in result.stdout and "load average" in result.stdout
    rows = [line for line in result.stdout.splitlines() if line.rstrip().endswith("x") and " us " in line]
    values = {line[:52].strip(): float(line[52:].split("us")[0]) for line in rows}
    total = values.pop("total")
    assert len(values) == 14 and all(value >= 0 for value in values.values()), values
    assert sum(values.values()) == pytest.approx(total, abs=1.0)  # rows printed to 0.1 us
    assert values["MPC: OSQP (C)"] > 0 and values["whole-body QP: daqp (C)"] > 0
