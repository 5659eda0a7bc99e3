"""The comparison's numbers as tables: data (pandas) first, then Markdown and CSV.

* ``best_objective_table``: per objective and algorithm, the best objective of each run, its mean
  and standard deviation (the paper's tables under Fig. 4), plus min, median and max.
* ``first_walk_table``: evaluations to the first full walk (median, quartiles, worst run, runs
  that never walked) and the success rate within the budget.
* ``runs_table``: one row per run (study), everything the other tables are made of.
* ``gain_spread_table``: the best gain set of each run, raw and normalised to its bounds.

CSV files keep full precision (``%.17g``); Markdown shows 4 significant digits.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from walktune.gains import GAIN_NAMES
from walktune.reports.convergence import algorithm_label, first_walk_stats, objective_label, quantile_with_inf
from walktune.reports.data import CampaignData
from walktune.reports.walks import TORQUE

# std over runs uses ddof = 1 (the sample standard deviation); with one run it is undefined (nan).
STD_DDOF = 1

GAIN_LABELS = {
    "w_force": "W_f", "w_force_rate_xy": "W_ḟ,xy", "w_force_rate_z": "W_ḟ,z",
    "w_linear_momentum_xy": "W_hp,xy", "w_linear_momentum_z": "W_hp,z", "w_angular_momentum": "W_hω",
    "w_contact_position": "W_p", "k_zmp": "K_zmp", "k_com": "K_com", "k_foot_linear": "k_F",
    "k_foot_angular": "k_ωF", "k_com_qp": "K^p_CoM", "k_torso_height": "k_zT", "k_torso_angular": "k_ωT",
}


# Significant digits of the best-objective tables: G2 values of full walks differ in the 3rd decimal.
BEST_DIGITS = 5


def fmt(value: Any, digits: int = 4) -> str:
    """A number for Markdown: ``digits`` significant digits, 'n/a' for nan, 'never' for inf."""
    if value is None:
        return "n/a"
    if isinstance(value, (bool, np.bool_)):
        return "yes" if value else "no"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    value = float(value)
    if math.isnan(value):
        return "n/a"
    if math.isinf(value):
        return "never"
    if value == 0:
        return "0"
    if value == int(value) and abs(value) < 1e6:
        return str(int(value))
    return f"{value:.{digits}g}"


def runs_table(data: CampaignData) -> pd.DataFrame:
    rows = []
    for study in sorted(data.studies, key=lambda s: (data.objectives.index(s.objective),
                                                      data.algorithms.index(s.algorithm), s.run)):
        best = study.best_row
        rows.append({
            "objective": study.objective, "algorithm": study.algorithm, "run": study.run, "seed": study.seed,
            "study": str(study.path.relative_to(data.directory)), "budget": study.budget,
            "evaluations": study.n_done, "complete": study.complete,
            "best_score": study.best_score,
            "best_eval_id": None if best is None else int(best["eval_id"]),
            "best_walked_time_s": None if best is None else float(best["walked_time_s"]),
            "best_success": None if best is None else bool(best["success"]),
            "best_mean_torque_norm_nm": None if best is None else float(best["mean_torque_norm_nm"]),
            "first_walk": study.first_walk,
            "full_walks": study.full_walks,
            "mean_eval_wall_time_s": study.mean_eval_wall_time_s,
            "verdict_trials": None if study.verdict is None else study.verdict.trials,
            "verdict_best_walked": None if study.verdict is None else study.verdict.best_walked,
            "verdict_default_walked": None if study.verdict is None else study.verdict.default_walked,
        })
    return pd.DataFrame(rows)


def best_objective_table(data: CampaignData, baseline: str = "random") -> pd.DataFrame:
    """One row per (objective, algorithm): statistics of the runs' best objective values.

    ``p_vs_<baseline>``: two-sided Mann-Whitney U test of the runs' best values against those of
    the baseline (random search) on the same objective; nan without a baseline or with ties only.
    """
    from scipy import stats

    rows = []
    for objective in data.objectives:
        base = np.array([s.best_score for s in data.group(baseline, objective) if s.n_done])
        for algorithm in data.algorithms:
            group = [s for s in data.group(algorithm, objective) if s.n_done]
            if not group:
                continue
            best = np.array([s.best_score for s in group])
            torque = np.array([float(s.best_row["mean_torque_norm_nm"]) for s in group])
            rows.append({
                "objective": objective, "algorithm": algorithm, "runs": len(group),
                "complete_runs": sum(s.complete for s in group),
                "mean": float(best.mean()),
                "std": float(best.std(ddof=STD_DDOF)) if len(best) > STD_DDOF else float("nan"),
                "min": float(best.min()), "median": float(np.median(best)), "max": float(best.max()),
                "best_torque_mean_nm": float(torque.mean()),
                f"p_vs_{baseline}": _mann_whitney(stats, best, base) if algorithm != baseline else float("nan"),
            })
    return pd.DataFrame(rows)


def _mann_whitney(stats: Any, a: np.ndarray, b: np.ndarray) -> float:
    if a.size < 2 or b.size < 2 or np.unique(np.concatenate([a, b])).size < 2:
        return float("nan")
    return float(stats.mannwhitneyu(a, b, alternative="two-sided").pvalue)


def first_walk_table(data: CampaignData) -> pd.DataFrame:
    rows = []
    for st in first_walk_stats(data):
        rows.append({
            "objective": st.objective, "algorithm": st.algorithm, "runs": st.runs, "walked_runs": st.walked,
            "never_walked_runs": st.never, "incomplete_runs": st.incomplete, "budget": st.budget,
            "success_rate": st.success_rate, "median": st.median, "q1": st.q1, "q3": st.q3,
            "worst": st.worst, "best": st.best,
            "per_run": ";".join("never" if v is None else str(v) for v in st.per_run),
        })
    return pd.DataFrame(rows)


def gain_spread_table(data: CampaignData) -> pd.DataFrame:
    """Long format: one row per (run, gain) with the best gain set's value and its normalised value."""
    rows = []
    for study in data.studies:
        best = study.best_row
        if best is None:
            continue
        normalised = study.best_gains_normalised()
        for i, name in enumerate(GAIN_NAMES):
            rows.append({
                "objective": study.objective, "algorithm": study.algorithm, "run": study.run,
                "study": str(study.path.relative_to(data.directory)), "gain": name,
                "value": float(best[name]), "lower": float(study.lower[i]), "upper": float(study.upper[i]),
                "normalised": float(normalised[i]), "best_score": study.best_score,
                "best_success": bool(best["success"]),
            })
    frame = pd.DataFrame(rows)
    if len(frame):
        order = {(o, a): k for k, (o, a) in enumerate(
            (o, a) for o in data.objectives for a in data.algorithms)}
        frame["_k"] = [order[(o, a)] for o, a in zip(frame["objective"], frame["algorithm"])]
        frame["_g"] = [GAIN_NAMES.index(g) for g in frame["gain"]]
        frame = frame.sort_values(["_k", "run", "_g"], kind="stable").drop(columns=["_k", "_g"]).reset_index(drop=True)
    return frame


def gain_focus_table(spread: pd.DataFrame, gains: tuple[str, ...] = ("w_force", "k_zmp")) -> pd.DataFrame:
    """Median and quartiles of the normalised best value of ``gains`` per (gain, algorithm, objective)."""
    rows = []
    if not len(spread):
        return pd.DataFrame(rows)
    for gain in gains:
        sub = spread[spread["gain"] == gain]
        for (algorithm, objective), group in sub.groupby(["algorithm", "objective"], sort=False):
            values = group["normalised"].to_numpy(dtype=float)
            rows.append({
                "gain": gain, "algorithm": algorithm, "objective": objective, "runs": len(values),
                "median": float(np.median(values)), "q1": quantile_with_inf(values, 0.25),
                "q3": quantile_with_inf(values, 0.75), "min": float(values.min()), "max": float(values.max()),
            })
    return pd.DataFrame(rows)


def gain_torque_table(data: CampaignData) -> pd.DataFrame:
    """Spearman rank correlation of each gain (normalised) with the mean joint-torque norm, over every
    full walk of the folder (all algorithms and objectives): which gains a low-torque walk needs.
    The walks are read from ``data.walks`` two columns at a time (millions in a paper-scale folder)."""
    from scipy import stats

    n = int(data.walks.count)
    torque = data.walks.column(TORQUE) if n >= 3 else np.empty(0)
    varies = n >= 3 and _distinct(torque) > 1
    rows = []
    for gain in GAIN_NAMES:
        values = data.walks.column(f"_n_{gain}") if varies else np.empty(0)
        if varies and _distinct(values) > 1:
            result = stats.spearmanr(values, torque)
            rho, pvalue = float(result[0]), float(result[1])
        else:
            rho, pvalue = float("nan"), float("nan")
        rows.append({"gain": gain, "full_walks": n, "spearman_rho": rho, "p_value": pvalue})
    return pd.DataFrame(rows)


def _distinct(values: np.ndarray) -> int:
    """Distinct values, NaN not counted (``pandas.Series.nunique``)."""
    return int(np.unique(values[~np.isnan(values)]).size)


def gain_torque_markdown(table: pd.DataFrame) -> str:
    rows = [[GAIN_LABELS.get(r.gain, r.gain), fmt(r.spearman_rho, 2),
             "< 1e-300" if r.p_value == 0 else fmt(r.p_value, 2)] for r in table.itertuples()]
    return markdown_table(["gain", "Spearman ρ with ‖τ‖", "p"], rows)


# --- Markdown ----------------------------------------------------------------------------------
def markdown_table(header: list[str], rows: list[list[str]], align: list[str] | None = None) -> str:
    align = align or ["l"] + ["r"] * (len(header) - 1)
    sep = {"l": ":--", "r": "--:", "c": ":-:"}
    lines = ["| " + " | ".join(header) + " |", "| " + " | ".join(sep[a] for a in align) + " |"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def best_objective_markdown(table: pd.DataFrame, objective: str) -> str:
    """The paper's layout: algorithms as columns, mean and std as rows, then min / median / max."""
    sub = table[table["objective"] == objective]
    header = [objective_label(objective).strip("$").replace("_", ""), *map(algorithm_label, sub["algorithm"])]
    d = BEST_DIGITS
    rows = [
        ["μ (mean of the runs' best)", *(fmt(v, d) for v in sub["mean"])],
        ["σ (std, n − 1)", *(fmt(v, d) for v in sub["std"])],
        ["min", *(fmt(v, d) for v in sub["min"])],
        ["median", *(fmt(v, d) for v in sub["median"])],
        ["max", *(fmt(v, d) for v in sub["max"])],
        ["torque ‖τ‖ of the best, N·m (mean)", *(fmt(v) for v in sub["best_torque_mean_nm"])],
        *([["p vs Random (Mann–Whitney U)", *(fmt(v, 2) for v in sub["p_vs_random"])]]
          if "p_vs_random" in sub and sub["p_vs_random"].notna().any() else []),
        ["runs (complete)", *(f"{r} ({c})" for r, c in zip(sub["runs"], sub["complete_runs"]))],
    ]
    return markdown_table(header, rows)


def first_walk_markdown(table: pd.DataFrame) -> str:
    header = ["objective", "algorithm", "success rate", "median", "IQR (Q1–Q3)", "worst run", "never walked",
              "per run"]
    rows = []
    for r in table.itertuples():
        rows.append([
            objective_label(r.objective).strip("$").replace("_", ""), algorithm_label(r.algorithm),
            f"{r.walked_runs}/{r.runs} ({fmt(100 * r.success_rate)} %)", fmt(r.median),
            f"{fmt(r.q1)}–{fmt(r.q3)}", fmt(r.worst), str(r.never_walked_runs),
            r.per_run.replace(";", ", "),
        ])
    return markdown_table(header, rows, ["l", "l", "r", "r", "r", "r", "r", "l"])


def gain_focus_markdown(focus: pd.DataFrame, algorithms: list[str], objectives: list[str]) -> str:
    if not len(focus):
        return "_no evaluations_"
    gains = list(dict.fromkeys(focus["gain"]))
    header = ["algorithm"] + [f"{GAIN_LABELS.get(g, g)} {objective_label(o).strip('$').replace('_', '')}"
                              for g in gains for o in objectives]
    rows = []
    for algorithm in algorithms:
        row = [algorithm_label(algorithm)]
        for gain in gains:
            for objective in objectives:
                hit = focus[(focus["gain"] == gain) & (focus["algorithm"] == algorithm) & (focus["objective"] == objective)]
                if len(hit):
                    h = hit.iloc[0]
                    row.append(f"{fmt(h['median'])} ({fmt(h['q1'])}–{fmt(h['q3'])})")
                else:
                    row.append("n/a")
        rows.append(row)
    return markdown_table(header, rows)


def write_csv(frame: pd.DataFrame, path: Path) -> Path:
    from walktune.files import write_file

    path.parent.mkdir(parents=True, exist_ok=True)
    return write_file(path, frame.to_csv(index=False, float_format="%.17g"))  # atomic, through no link


__all__ = [
    "BEST_DIGITS",
    "GAIN_LABELS",
    "STD_DDOF",
    "best_objective_markdown",
    "best_objective_table",
    "first_walk_markdown",
    "first_walk_table",
    "fmt",
    "gain_focus_markdown",
    "gain_focus_table",
    "gain_spread_table",
    "gain_torque_markdown",
    "gain_torque_table",
    "markdown_table",
    "runs_table",
    "write_csv",
]
