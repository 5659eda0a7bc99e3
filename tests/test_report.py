"""`walktune report`: made from small real studies (the real simulator, short walks); every plot a
non-empty image, every table number equal to what the SQLite files hold (recomputed here with
plain sqlite3, not through walktune's readers)."""

from __future__ import annotations

import csv
import json
import math
import re
import sqlite3
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from walktune.cli.main import app
from walktune.gains import GAIN_NAMES
from walktune.reports.convergence import quantile_with_inf
from walktune.reports.report import build_report
from walktune.reports.tables import BEST_DIGITS, fmt
from walktune.tuning.campaign import run_campaign
from walktune.tuning.campaign_settings import CampaignSettings
from walktune.tuning.run import run_study
from walktune.tuning.settings import StudySettings

runner = CliRunner()


# --- fixtures: real studies --------------------------------------------------------------------
@pytest.fixture(scope="module")
def real_campaign(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """GA and random search on G1 and G2, 2 runs of 4 real 2 s walks each, over 2 worker processes."""
    directory = tmp_path_factory.mktemp("real") / "campaign"
    settings = CampaignSettings.build(algorithms=("ga", "random"), objectives=("g1", "g2"), runs=2, budget=4, popsize=3,
                                seed=1, duration_s=2.0)
    result = run_campaign(directory, settings, executor="process", workers=2)
    assert result.status == "finished"
    return directory


@pytest.fixture(scope="module")
def real_report(real_campaign: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("report")
    result = runner.invoke(app, ["report", str(real_campaign), "--out-dir", str(out)])
    assert result.exit_code == 0, result.stderr
    return out


@pytest.fixture(scope="module")
def synthetic_report(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """A campaign in which no run ever walks (the synthetic problem's walk region is small)."""
    directory = tmp_path_factory.mktemp("synthetic") / "campaign"
    run_campaign(directory, CampaignSettings.build(algorithms=("cmaes", "de"), runs=3, budget=6, popsize=3,
                                             problem="synthetic"), executor="serial")
    out = directory / "report"
    build_report(directory)
    return directory, out


# --- independent recomputation from the SQLite files --------------------------------------------
def study_rows(directory: Path) -> list[dict]:
    rows = []
    for path in sorted(directory.rglob("*.sqlite")):
        db = sqlite3.connect(f"{path.resolve().as_uri()}?mode=ro", uri=True)
        try:
            algorithm, objective, budget, lower, upper = db.execute(
                "SELECT algorithm, objective, budget, lower, upper FROM studies").fetchone()
            (n,) = db.execute("SELECT COUNT(*) FROM evaluations").fetchone()
            best = db.execute(f"SELECT score, eval_id, mean_torque_norm_nm, {', '.join(GAIN_NAMES)} FROM evaluations "
                              "ORDER BY score DESC, tell_index ASC LIMIT 1").fetchone()
            (first,) = db.execute("SELECT MIN(tell_index) FROM evaluations WHERE success = 1").fetchone()
            (walks,) = db.execute("SELECT COUNT(*) FROM evaluations WHERE success = 1").fetchone()
        finally:
            db.close()
        rows.append({
            "study": path.relative_to(directory).as_posix(), "algorithm": algorithm, "objective": objective,
            "budget": budget, "n": n, "best": best[0], "best_eval_id": best[1], "best_torque": best[2],
            "gains": np.array(best[3:]),
            "lower": np.array(json.loads(lower)), "upper": np.array(json.loads(upper)),
            "first_walk": None if first is None else first + 1, "walks": walks,
        })
    return rows


def read_csv(path: Path) -> list[dict]:
    with path.open() as f:
        return list(csv.DictReader(f))


def groups(rows: list[dict]) -> dict[tuple[str, str], list[dict]]:
    out: dict[tuple[str, str], list[dict]] = {}
    for row in rows:
        out.setdefault((row["objective"], row["algorithm"]), []).append(row)
    return out


def as_float(text: str) -> float:
    return float(text) if text not in ("", "nan") else math.nan


def same(a: float, b: float) -> bool:
    return (math.isnan(a) and math.isnan(b)) or a == b or math.isclose(a, b, rel_tol=1e-12, abs_tol=0)


def check_tables(directory: Path, out: Path) -> None:
    rows = study_rows(directory)
    by_group = groups(rows)

    # best objective: mean / std (n - 1) / min / median / max of each run's best score
    table = read_csv(out / "best_objective.csv")
    assert {(r["objective"], r["algorithm"]) for r in table} == set(by_group)
    for r in table:
        best = np.array([s["best"] for s in by_group[(r["objective"], r["algorithm"])]])
        assert int(r["runs"]) == best.size
        assert int(r["complete_runs"]) == sum(s["n"] >= s["budget"] for s in by_group[(r["objective"], r["algorithm"])])
        expected = {"mean": best.mean(), "std": best.std(ddof=1) if best.size > 1 else math.nan,
                    "min": best.min(), "median": np.median(best), "max": best.max(),
                    "best_torque_mean_nm": np.mean([s["best_torque"] for s in by_group[(r["objective"], r["algorithm"])]])}
        base = np.array([s["best"] for s in by_group.get((r["objective"], "random"), [])])
        if r["algorithm"] != "random" and base.size >= 2 and best.size >= 2 and np.unique(np.r_[best, base]).size > 1:
            from scipy import stats

            expected["p_vs_random"] = stats.mannwhitneyu(best, base, alternative="two-sided").pvalue
        else:
            expected["p_vs_random"] = math.nan
        for key, value in expected.items():
            assert same(as_float(r[key]), float(value)), (r, key, value)

    # the Markdown tables show the same numbers
    markdown = (out / "best_objective.md").read_text()
    for (objective, algorithm), group in by_group.items():
        best = np.array([s["best"] for s in group])
        mu_row = next(line for line in section(markdown, objective.upper()) if line.startswith("| μ"))
        sigma_row = next(line for line in section(markdown, objective.upper()) if line.startswith("| σ"))
        assert fmt(best.mean(), BEST_DIGITS) in cells(mu_row)
        assert fmt(best.std(ddof=1) if best.size > 1 else math.nan, BEST_DIGITS) in cells(sigma_row)

    # evaluations to the first full walk
    first = read_csv(out / "first_walk.csv")
    assert {(r["objective"], r["algorithm"]) for r in first} == set(by_group)
    for r in first:
        group = by_group[(r["objective"], r["algorithm"])]
        per_run = [s["first_walk"] for s in group]
        values = np.array([math.inf if v is None else v for v in per_run], dtype=float)
        assert r["per_run"] == ";".join("never" if v is None else str(v) for v in per_run)
        assert int(r["walked_runs"]) == sum(v is not None for v in per_run)
        assert int(r["never_walked_runs"]) == sum(v is None for v in per_run)
        assert same(as_float(r["success_rate"]), sum(v is not None for v in per_run) / len(per_run))
        if np.isfinite(values).all():  # then the quartiles are numpy's own
            for key, q in (("q1", 25), ("median", 50), ("q3", 75)):
                assert same(as_float(r[key]), float(np.percentile(values, q))), (r, key)
        else:
            for key, q in (("q1", 0.25), ("median", 0.5), ("q3", 0.75)):
                assert same(as_float(r[key]), quantile_with_inf(values, q))
        assert same(as_float(r["worst"]), float(values.max()))

    # per run
    runs = {r["study"]: r for r in read_csv(out / "runs.csv")}
    assert set(runs) == {s["study"] for s in rows}
    for s in rows:
        r = runs[s["study"]]
        assert int(r["evaluations"]) == s["n"] and same(as_float(r["best_score"]), s["best"])
        assert int(r["best_eval_id"]) == s["best_eval_id"] and int(r["full_walks"]) == s["walks"]
        assert r["first_walk"] == ("" if s["first_walk"] is None else str(s["first_walk"]))

    # tuned gains, normalised to the bounds
    spread = read_csv(out / "gains_best.csv")
    assert len(spread) == 14 * len(rows)
    for r in spread:
        s = next(x for x in rows if x["study"] == r["study"])
        i = GAIN_NAMES.index(r["gain"])
        assert same(as_float(r["value"]), s["gains"][i])
        assert same(as_float(r["normalised"]), (s["gains"][i] - s["lower"][i]) / (s["upper"][i] - s["lower"][i]))
        assert 0.0 <= as_float(r["normalised"]) <= 1.0


    # gain-torque rank correlation over every full walk
    from scipy import stats

    gains, torque = [], []
    for path in sorted(directory.rglob("*.sqlite")):
        db = sqlite3.connect(f"{path.resolve().as_uri()}?mode=ro", uri=True)
        lower, upper = (np.array(json.loads(x)) for x in db.execute("SELECT lower, upper FROM studies").fetchone())
        for row in db.execute(f"SELECT mean_torque_norm_nm, {', '.join(GAIN_NAMES)} FROM evaluations WHERE success = 1"):
            torque.append(row[0])
            gains.append((np.array(row[1:]) - lower) / (upper - lower))
        db.close()
    correlation = {r["gain"]: r for r in read_csv(out / "gains_torque.csv")}
    for i, name in enumerate(GAIN_NAMES):
        assert int(correlation[name]["full_walks"]) == len(torque)
        if len(torque) >= 3 and len(set(torque)) > 1:
            rho = stats.spearmanr(np.array(gains)[:, i], torque)[0]
            assert same(as_float(correlation[name]["spearman_rho"]), float(rho))


def section(markdown: str, title: str) -> list[str]:
    lines = markdown.splitlines()
    start = lines.index(f"**{title}**")
    end = next((i for i in range(start + 1, len(lines)) if lines[i].startswith("**")), len(lines))
    return lines[start:end]


def cells(row: str) -> list[str]:
    return [c.strip() for c in row.strip("|").split("|")]


def check_images(out: Path, objectives: list[str]) -> None:
    import matplotlib.image as mpimg

    stems = [*(f"fig4_{o}" for o in objectives), "convergence_median", "first_walk", "gains_spread"]
    for stem in stems:
        png = mpimg.imread(out / f"{stem}.png")
        assert png.ndim == 3 and png.shape[0] > 200 and png.shape[1] > 300, stem
        pixels = png[::3, ::3, :3].reshape(-1, 3)
        assert pixels.std(axis=0).max() > 0.05, f"{stem}.png is uniform"
        assert len(np.unique(pixels.round(2), axis=0)) > 20, f"{stem}.png has hardly any colours"
        svg = ET.parse(out / f"{stem}.svg").getroot()
        assert svg.tag.endswith("svg")
        assert sum(1 for e in svg.iter() if e.tag.endswith("path")) > 20, f"{stem}.svg is empty"


def check_report_md(out: Path, objectives: tuple[str, ...] = ("g1", "g2")) -> None:
    text = (out / "report.md").read_text()
    links = re.findall(r"\]\(([^)]+)\)", text)
    assert links
    for link in links:
        assert not Path(link).is_absolute()
        assert (out / link).exists(), link
    for stem in (*(f"fig4_{o}.png" for o in objectives), "gains_spread.png", "first_walk.png"):
        assert f"({stem})" in text
    assert "| μ (mean of the runs' best)" in text and "| σ (std, n − 1)" in text
    assert "evaluations to the first full walk" in text.lower()


# --- tests -------------------------------------------------------------------------------------
def test_report_of_a_real_campaign_has_every_table_number_from_the_store(real_campaign: Path, real_report: Path) -> None:
    check_tables(real_campaign, real_report)


def test_report_of_a_real_campaign_has_non_empty_images_and_a_linked_report(real_report: Path) -> None:
    check_images(real_report, ["g1", "g2"])
    check_report_md(real_report)
    text = (real_report / "report.md").read_text()
    assert "GA" in text and "Random" in text and "- wall time:" in text


def test_real_campaign_stores_the_real_walks(real_campaign: Path) -> None:
    rows = study_rows(real_campaign)
    assert len(rows) == 8 and all(r["n"] == 4 for r in rows)
    db = sqlite3.connect(real_campaign / rows[0]["study"])
    (max_walked,) = db.execute("SELECT MAX(walked_time_s) FROM evaluations").fetchone()
    (sim,) = db.execute("SELECT MIN(sim_wall_time_s) FROM evaluations").fetchone()
    db.close()
    assert 0 < max_walked <= 2.0 and sim > 0  # real 2 s episodes, simulated


def test_report_counts_runs_that_never_walked(synthetic_report: tuple[Path, Path]) -> None:
    directory, out = synthetic_report
    check_tables(directory, out)
    check_images(out, ["g1", "g2"])
    check_report_md(out)
    first = read_csv(out / "first_walk.csv")
    assert all(r["never_walked_runs"] == "3" and r["worst"] == "inf" and r["success_rate"] == "0" for r in first)
    assert "| G1 | CMA-ES | 0/3 (0 %) | never | never–never | never | 3 | never, never, never |" in (out / "first_walk.md").read_text()


def test_report_of_a_single_real_study(tmp_path: Path) -> None:
    """Any folder of study files works: here one study made by `walktune tune`'s engine."""
    folder = tmp_path / "studies"
    run_study(folder / "one.sqlite", StudySettings(algorithm="random", objective="g2", budget=3, seed=2, duration_s=2.5),
              executor="serial")
    out = tmp_path / "report"
    result = runner.invoke(app, ["report", str(folder), "--out-dir", str(out)])
    assert result.exit_code == 0, result.stderr
    check_tables(folder, out)
    check_images(out, ["g2"])
    check_report_md(out, ("g2",))


def test_report_bad_input_exits_2(tmp_path: Path) -> None:
    for args, message in (
        ([str(tmp_path / "missing")], "is not a folder"),
        ([str(tmp_path)], "no study files"),
    ):
        result = runner.invoke(app, ["report", *args])
        assert result.exit_code == 2
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1 and message in lines[0]
    junk = tmp_path / "junk"
    junk.mkdir()
    (junk / "x.sqlite").write_text("not a study " * 20)
    result = runner.invoke(app, ["report", str(junk)])
    assert result.exit_code == 2 and "not a walktune study file" in result.stderr


def test_report_of_a_task_study_counts_the_share_of_trials_walked_and_cpu_seconds(tmp_path: Path) -> None:
    """A task of 2 perturbed trials: each evaluation's share of trials walked is that of its stored
    trials, the CPU-seconds are the summed evaluation wall times, and --task selects its studies."""
    from walktune.tuning.settings import apply_task
    from walktune.reports.effort import cpu_seconds, effort_table
    from walktune.reports.report import compute_report
    from walktune.storage import StudyStore
    from walktune.tasks import load_task

    task_file = tmp_path / "pushed.yaml"
    task_file.write_text("name: pushed\ntrajectories: [forward]\nduration_s: 2.5\nperturb: push=400\ntrials: 2\n"
                         "objective: success\n")
    folder = tmp_path / "studies"
    settings = StudySettings(**apply_task(load_task(task_file), {"algorithm": "random", "budget": 3, "seed": 1}))
    run_study(folder / "task.sqlite", settings, executor="serial")
    run_study(folder / "plain.sqlite", StudySettings(algorithm="random", budget=2, duration_s=2.5,
                                                     problem="synthetic"), executor="serial")
    with pytest.raises(Exception, match="no study of task 'other'"):
        compute_report(folder, "other")
    rd = compute_report(folder, "pushed")
    (study,) = rd.data.studies
    with StudyStore.open(folder / "task.sqlite", readonly=True) as store:
        trials = store.trials()
    assert [len(trials[e]) for e in study.evaluations["eval_id"]] == [2, 2, 2]
    expected = [np.mean([t.success for t in trials[e]]) for e in study.evaluations["eval_id"]]
    assert study.evaluations["trial_share"].tolist() == expected
    row = effort_table(rd.data).iloc[0]
    assert row["cpu_s_total_median"] == pytest.approx(study.evaluations["wall_time_s"].sum())
    assert row["best_share_median"] == max(expected)
    assert np.all(np.diff(cpu_seconds(study)) > 0)
    out = tmp_path / "report"
    result = runner.invoke(app, ["report", str(folder), "--out-dir", str(out), "--task", str(task_file)])
    assert result.exit_code == 0, result.stderr
    text = (out / "report.md").read_text()
    assert "## Success rate and CPU-seconds" in text and "- task: pushed" in text
    assert (out / "success_rate.png").stat().st_size > 0 and (out / "effort.csv").is_file()


def test_the_report_says_whether_the_papers_ranking_holds() -> None:
    import pandas as pd

    from walktune.reports.report import _paper_ranking

    table = pd.DataFrame({"algorithm": ["ga", "cmaes", "de", "es", "random"], "mean": [1.6, 1.7, 1.3, 1.1, 1.65]})
    (line,) = _paper_ranking("SUCCESS", table)
    assert "GA 2 of 4 (does not hold)" in line and "ES last (holds)" in line
    table["mean"] = [2.0, 1.7, 1.3, 1.4, 1.65]
    (line,) = _paper_ranking("G2", table)
    assert "GA first (holds)" in line and "ES 3 of 4 (does not hold)" in line
    table["mean"] = [500.0] * 5
    (line,) = _paper_ranking("G1", table)
    assert "tie" in line
    assert _paper_ranking("G1", table[table["algorithm"] != "es"]) == []
