"""What the runs spent to get somewhere: success-rate curves, CPU-seconds to the first full walk and
to 95 % of the best score.

* **Share of trials walked**: for each evaluation, the share of its task's trials walked to the end
  (a nominal walk: 0 or 1; from the study's ``trials`` rows, or its ``success`` in files older than
  them); a run's curve is the best share so far.
* **CPU-seconds**: every evaluation runs on one core (one worker process or Ray actor), so the sum of
  the evaluations' wall times (``wall_time_s``, measured in the worker) in completion order is the CPU
  time the run had spent when each finished. On a loaded host this overstates the work (time slices
  lost to other jobs count); compare runs of one campaign, which shared the host alike.
* **95 % of the best**: the target is 95 % of the best score any run of the folder reached under that
  objective (one target for every algorithm, so that "reached it" means the same for all of them).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from walktune.reports.convergence import (
    _pyplot,
    algorithm_label,
    convergence_curves,
    kept_index,
    objective_label,
    quantile_with_inf,
    save_figure,
)
from walktune.reports.data import CampaignData, StudyData
from walktune.reports.tables import fmt, markdown_table

TARGET_FRACTION = 0.95
GRID_POINTS = 200


def cpu_seconds(study: StudyData) -> np.ndarray:
    """CPU-seconds the run had spent when each kept evaluation finished (``study.curve.index``:
    every evaluation of a study of up to ``study_summary.CURVE_POINTS``)."""
    return study.curve.cpu_s


def best_share_so_far(study: StudyData) -> np.ndarray:
    """Best share of trials walked after each kept evaluation (``study.curve.index``)."""
    return study.curve.best_share


def _first(mask: np.ndarray) -> int | None:
    hits = np.flatnonzero(mask)
    return int(hits[0]) if hits.size else None


def effort_table(data: CampaignData) -> pd.DataFrame:
    """One row per (objective, algorithm): CPU-seconds (median over runs, a run that never got there
    counting as infinite) to the first full walk and to ``TARGET_FRACTION`` of the folder's best score."""
    rows = []
    for objective in data.objectives:
        best = max(s.best_score for s in data.studies if s.objective == objective)
        target = TARGET_FRACTION * best if best > 0 else float("nan")
        for algorithm, runs in convergence_curves(data, objective).items():
            to_walk, to_target, evals_to_target = [], [], []
            for study, curve in runs:  # the first evaluation reaching the target changes the curve: it is kept
                hit = _first(curve.best_score >= target) if np.isfinite(target) else None
                to_walk.append(np.inf if study.cpu_s_first_walk is None else study.cpu_s_first_walk)
                to_target.append(np.inf if hit is None else float(curve.cpu_s[hit]))
                evals_to_target.append(np.inf if hit is None else float(curve.index[hit] + 1))
            rows.append({
                "objective": objective, "algorithm": algorithm, "runs": len(runs), "target_score": target,
                "cpu_s_first_walk_median": quantile_with_inf(to_walk, 0.5),
                "walked_runs": int(np.isfinite(to_walk).sum()),
                "cpu_s_to_target_median": quantile_with_inf(to_target, 0.5),
                "evaluations_to_target_median": quantile_with_inf(evals_to_target, 0.5),
                "target_runs": int(np.isfinite(to_target).sum()),
                "cpu_s_total_median": float(np.median([cpu_seconds(s)[-1] for s, _ in runs])),
                "best_share_median": float(np.median([best_share_so_far(s)[-1] for s, _ in runs])),
            })
    return pd.DataFrame(rows)


def effort_markdown(table: pd.DataFrame) -> str:
    header = ["objective", "algorithm", "best share of trials walked (median)", "CPU-s to a full walk (median)",
              "runs that walked", f"CPU-s to {TARGET_FRACTION:.0%} of the best (median)",
              "evaluations to it (median)", "runs that got there", "CPU-s per run (median)"]
    rows = [[objective_label(r.objective).strip("$").replace("_", ""), algorithm_label(r.algorithm),
             fmt(r.best_share_median, 3), fmt(r.cpu_s_first_walk_median), f"{r.walked_runs}/{r.runs}",
             fmt(r.cpu_s_to_target_median), fmt(r.evaluations_to_target_median), f"{r.target_runs}/{r.runs}",
             fmt(r.cpu_s_total_median)] for r in table.itertuples()]
    return markdown_table(header, rows, ["l", "l", *["r"] * 7])


def _on_grid(x: np.ndarray, y: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """A step curve (value y[i] from x[i] on, 0 before the first) sampled at ``grid``."""
    index = np.searchsorted(x, grid, side="right") - 1
    return np.where(index >= 0, y[np.clip(index, 0, None)], 0.0)


def plot_success_curves(data: CampaignData, stem: Path) -> list[Path]:
    """Per objective: the median run's best share of trials walked against evaluations and against
    CPU-seconds, one line per algorithm, the interquartile band shaded."""
    plt = _pyplot()
    objectives = data.objectives
    fig, axes = plt.subplots(len(objectives), 2, figsize=(10.4, 3.3 * len(objectives)), squeeze=False)
    cmap = plt.get_cmap("tab10")
    for row, objective in zip(axes, objectives):
        curves = convergence_curves(data, objective)
        horizon = max(cpu_seconds(s)[-1] for runs in curves.values() for s, _ in runs)
        grid = np.linspace(0.0, horizon, GRID_POINTS)
        for algorithm, runs in curves.items():
            colour = cmap(data.algorithms.index(algorithm) % 10)
            label = f"{algorithm_label(algorithm)} ({len(runs)} runs)"
            index = kept_index([c for _, c in runs])  # a run past its end keeps its last value
            by_eval = np.array([c.sample(c.best_share, index) for _, c in runs])
            by_cpu = np.array([_on_grid(c.cpu_s, c.best_share, grid) for _, c in runs])
            for ax, x, stack in ((row[0], index + 1, by_eval), (row[1], grid, by_cpu)):
                q1, med, q3 = np.percentile(stack, [25, 50, 75], axis=0)
                ax.step(x, med, where="post", color=colour, lw=1.6, label=label)
                ax.fill_between(x, q1, q3, step="post", color=colour, alpha=0.15, lw=0)
        for ax, xlabel in zip(row, ("function evaluations", "CPU-seconds")):
            ax.set_ylim(-0.03, 1.03)
            ax.set_xlabel(xlabel)
            ax.set_ylabel("best share of trials walked")
            ax.grid(True, alpha=0.3)
            ax.set_title(f"runs scored by {objective_label(objective)}: median, band = IQR", fontsize=10)
        row[1].legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    return save_figure(fig, stem)


__all__ = ["TARGET_FRACTION", "best_share_so_far", "cpu_seconds", "effort_markdown", "effort_table",
           "plot_success_curves"]
