"""Convergence: best objective so far against evaluations (the paper's Fig. 4) and the evaluations
each run needed to its first full walk.

Data first (``convergence_curves``, ``first_walk_stats``), plots second (``plot_fig4``,
``plot_median_convergence``, ``plot_first_walk_ecdf``); every plot is written as PNG and SVG.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from walktune.reports.data import CampaignData, StudyData
from walktune.reports.study_summary import Curve

OBJECTIVE_LABELS = {"g1": "$G_1$", "g2": "$G_2$"}
ALGORITHM_LABELS = {"ga": "GA", "cmaes": "CMA-ES", "de": "DE", "es": "ES", "random": "Random",
                    "cma-ipop": "IPOP-CMA", "tpe": "TPE", "ngopt": "NGOpt", "zo": "ZO"}


def algorithm_label(name: str) -> str:
    return ALGORITHM_LABELS.get(name, name)


def objective_label(name: str) -> str:
    return OBJECTIVE_LABELS.get(name, name.upper())


# --- data --------------------------------------------------------------------------------------
def convergence_curves(data: CampaignData, objective: str) -> dict[str, list[tuple[StudyData, Curve]]]:
    """algorithm -> [(study, its curves after 1..n finished evaluations)] for one objective."""
    return {a: [(s, s.curve) for s in data.group(a, objective)] for a in data.algorithms
            if data.group(a, objective)}


def quantile_with_inf(values: Any, q: float) -> float:
    """numpy's linear quantile, where +inf (a run that never walked) is an allowed value.

    The q-quantile sits at position h = (n - 1) q of the sorted values; it is inf as soon as it
    needs an infinite value (numpy's interpolation would give nan for inf * 0).
    """
    v = np.sort(np.asarray(values, dtype=float))
    if v.size == 0:
        return float("nan")
    h = (v.size - 1) * q
    lo, hi = int(math.floor(h)), int(math.ceil(h))
    if lo == hi or v[lo] == v[hi]:
        return float(v[lo])
    if math.isinf(v[hi]):
        return float("inf")
    return float(v[lo] + (h - lo) * (v[hi] - v[lo]))


@dataclass(frozen=True)
class FirstWalkStats:
    """Evaluations to the first full walk over the runs of one (algorithm, objective).

    ``per_run`` holds each run's count (1-based, completion order) or None if it never walked;
    a run that never walked counts as +inf in the median and quartiles (so the median is inf when
    half the runs or more never walked); ``worst`` is inf if any run never walked.
    """

    algorithm: str
    objective: str
    runs: int
    walked: int
    never: int
    incomplete: int  # runs that have not spent their budget yet (a running or interrupted campaign)
    budget: int
    per_run: tuple[int | None, ...]
    median: float
    q1: float
    q3: float
    worst: float
    best: float

    @property
    def success_rate(self) -> float:
        return self.walked / self.runs if self.runs else float("nan")


def first_walk_stats(data: CampaignData) -> list[FirstWalkStats]:
    out = []
    for objective in data.objectives:
        for algorithm in data.algorithms:
            group = data.group(algorithm, objective)
            if not group:
                continue
            per_run = tuple(s.first_walk for s in group)
            values = np.array([math.inf if v is None else float(v) for v in per_run])
            out.append(FirstWalkStats(
                algorithm=algorithm, objective=objective, runs=len(group),
                walked=sum(v is not None for v in per_run), never=sum(v is None for v in per_run),
                incomplete=sum(not s.complete for s in group), budget=max(s.budget for s in group),
                per_run=per_run, median=quantile_with_inf(values, 0.5), q1=quantile_with_inf(values, 0.25),
                q3=quantile_with_inf(values, 0.75), worst=float(values.max()), best=float(values.min()),
            ))
    return out


def kept_index(curves: list[Curve]) -> np.ndarray:
    """Every evaluation (0-based) any of ``curves`` keeps: where each of their step curves changes."""
    return np.unique(np.concatenate([c.index for c in curves])) if curves else np.empty(0, np.int64)


def median_curve(curves: list[Curve]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Evaluations (1-based) and the median, 25th and 75th percentile of the best-so-far curves there
    (runs that have fewer evaluations drop out of the statistic past their end); exact as a step
    curve, since every run's changes are among the evaluations kept."""
    index = kept_index(curves)
    stack = np.array([c.sample(c.best_score, index, past_end=np.nan) for c in curves]).reshape(len(curves), index.size)
    with np.errstate(all="ignore"):
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            return (index + 1, np.nanmedian(stack, axis=0), np.nanpercentile(stack, 25, axis=0),
                    np.nanpercentile(stack, 75, axis=0))


# --- plotting ----------------------------------------------------------------------------------
def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    plt.rcParams.update({"svg.hashsalt": "walktune", "svg.fonttype": "path", "figure.dpi": 100})
    return plt


def save_figure_file(fig: Any, path: Path, **options: Any) -> Path:
    """``fig.savefig(path)``, atomically and through no link (rendered in memory first)."""
    import io

    from walktune.files import write_file

    buffer = io.BytesIO()
    fig.savefig(buffer, format=path.suffix.lstrip(".").lower(), **options)
    return write_file(path, buffer.getvalue())


def save_figure(fig: Any, stem: Path) -> list[Path]:
    """Write ``stem``.png and ``stem``.svg (no timestamps in the metadata: reruns give the same SVG)."""
    stem.parent.mkdir(parents=True, exist_ok=True)
    png, svg = stem.with_suffix(".png"), stem.with_suffix(".svg")
    save_figure_file(fig, png, dpi=120, metadata={"Software": None})
    save_figure_file(fig, svg, metadata={"Date": None, "Creator": None})
    _pyplot().close(fig)
    return [png, svg]


def log_axis(ax: Any, axis: str = "y", decades: float = 1.0) -> None:
    """Log scale with plain tick labels (0.01, 0.1, 1, 500): cheaper to draw than mathtext powers."""
    from matplotlib import ticker

    getattr(ax, f"set_{axis}scale")("log")
    target = ax.yaxis if axis == "y" else ax.xaxis
    subs = (1.0,) if decades > 2.5 else (1.0, 2.0, 5.0)
    target.set_major_locator(ticker.LogLocator(base=10, subs=subs, numticks=12))
    target.set_major_formatter(ticker.FuncFormatter(lambda v, _: f"{v:g}"))
    target.set_minor_formatter(ticker.NullFormatter())


def _run_colours(n: int) -> list[Any]:
    plt = _pyplot()
    cmap = plt.get_cmap("tab10" if n <= 10 else "tab20")
    return [cmap(i % cmap.N) for i in range(n)]


def walking_range(runs: list[tuple[StudyData, Curve]]) -> tuple[float, float] | None:
    """Lowest and highest best-so-far value after the runs' first full walks (None: no spread)."""
    segments = [c.best_score[c.position(s.first_walk):] for s, c in runs if s.first_walk is not None]
    if not segments:
        return None
    lo, hi = min(float(c.min()) for c in segments), max(float(c.max()) for c in segments)
    return (lo, hi) if hi > lo * (1 + 1e-9) else None


def plot_fig4(data: CampaignData, objective: str, stem: Path) -> list[Path]:
    """The paper's Fig. 4 for one objective: a panel per algorithm, a line per run, log y.

    When the scores of full walks differ (G2 ranks walks by torque), a second row zooms, on a
    linear scale, into the part of each run after its first full walk: on the log scale, the
    fall-to-walk jump (x 10^4) hides the torque improvement (a few per cent).
    """
    plt = _pyplot()
    curves = convergence_curves(data, objective)
    n = len(curves)
    zoom = walking_range([r for runs in curves.values() for r in runs])
    rows = 2 if zoom else 1
    fig, axes = plt.subplots(rows, n, figsize=(3.1 * n + 0.6, 3.0 * rows + 0.7), sharey="row", squeeze=False)
    positive = [c.best_score[c.best_score > 0] for runs in curves.values() for _, c in runs if (c.best_score > 0).any()]
    ymin = min((float(c.min()) for c in positive), default=1e-3)
    ymax = max((float(c.max()) for c in positive), default=1.0)
    for k, (algorithm, runs) in enumerate(curves.items()):
        ax = axes[0][k]
        colours = _run_colours(len(runs))
        budget = max(s.budget for s, _ in runs)
        for (study, kept), colour in zip(runs, colours):
            x, curve = kept.x, kept.best_score
            ax.step(x, curve, where="post", color=colour, lw=1.3, label=f"run {study.run}")
            walk = study.first_walk
            if walk is not None:
                at = kept.position(walk)
                ax.plot([walk], [curve[at]], "o", ms=3.5, color=colour, zorder=3)
                if zoom:
                    axes[1][k].step(x[at:], curve[at:], where="post", color=colour, lw=1.3)
                    axes[1][k].plot([walk], [curve[at]], "o", ms=3.5, color=colour, zorder=3)
        ax.set_xlim(0, budget)
        log_axis(ax, decades=np.log10(ymax / ymin))
        ax.set_ylim(ymin / 1.6, ymax * 1.6)
        ax.set_title(algorithm_label(algorithm))
        ax.grid(True, which="major", alpha=0.3)
        if zoom:
            lo, hi = zoom
            pad = 0.06 * (hi - lo)
            axes[1][k].set_xlim(0, budget)
            axes[1][k].set_ylim(lo - pad, hi + pad)
            axes[1][k].grid(True, alpha=0.3)
        axes[-1][k].set_xlabel("function evaluations")
    axes[0][0].set_ylabel(f"best {objective_label(objective)} so far")
    if zoom:
        axes[1][0].set_ylabel(f"best {objective_label(objective)} so far\nafter the first full walk")
    if n:
        handles, labels = axes[0][0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="lower center", ncol=min(10, len(labels)), fontsize=8, frameon=False)
    fig.suptitle(f"Best {objective_label(objective)} so far against function evaluations (dots: first full walk"
                 + ("; lower row: linear zoom on full walks)" if zoom else ")"), fontsize=11)
    fig.tight_layout(rect=(0, 0.32 / (3.0 * rows + 0.7), 1, 1))
    return save_figure(fig, stem)


def plot_median_convergence(data: CampaignData, stem: Path) -> list[Path]:
    """All algorithms on one axes per objective: median best-so-far with the interquartile band."""
    plt = _pyplot()
    objectives = data.objectives
    fig, axes = plt.subplots(1, len(objectives), figsize=(5.2 * len(objectives), 3.6), squeeze=False)
    cmap = plt.get_cmap("tab10")
    for ax, objective in zip(axes[0], objectives):
        for k, (algorithm, runs) in enumerate(convergence_curves(data, objective).items()):
            x, med, q1, q3 = median_curve([c for _, c in runs])
            colour = cmap(data.algorithms.index(algorithm) % 10)
            ax.step(x, med, where="post", color=colour, lw=1.6, label=f"{algorithm_label(algorithm)} ({len(runs)} runs)")
            ax.fill_between(x, q1, q3, step="post", color=colour, alpha=0.15, lw=0)
        log_axis(ax)
        ax.set_xlabel("function evaluations")
        ax.set_ylabel(f"best {objective_label(objective)} so far")
        ax.set_title(f"{objective_label(objective)}: median over runs, band = interquartile range", fontsize=10)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    return save_figure(fig, stem)


def plot_first_walk_ecdf(data: CampaignData, stem: Path) -> list[Path]:
    """Share of runs that had walked the full duration after n evaluations, per algorithm."""
    plt = _pyplot()
    objectives = data.objectives
    stats = first_walk_stats(data)
    fig, axes = plt.subplots(1, len(objectives), figsize=(5.2 * len(objectives), 3.4), squeeze=False)
    cmap = plt.get_cmap("tab10")
    for ax, objective in zip(axes[0], objectives):
        for st in (s for s in stats if s.objective == objective):
            walked = sorted(v for v in st.per_run if v is not None)
            x = [1, *walked, st.budget]
            y = [0.0, *[(i + 1) / st.runs for i in range(len(walked))], len(walked) / st.runs]
            colour = cmap(data.algorithms.index(st.algorithm) % 10)
            ax.step(x, y, where="post", color=colour, lw=1.6,
                    label=f"{algorithm_label(st.algorithm)} ({st.walked}/{st.runs})")
        ax.set_ylim(-0.03, 1.03)
        if max((s.budget for s in stats), default=1) > 200:
            log_axis(ax, "x")
        ax.set_xlabel("function evaluations")
        ax.set_ylabel("share of runs with a full walk")
        ax.set_title(f"{objective_label(objective)}: evaluations to the first full walk", fontsize=10)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    return save_figure(fig, stem)


__all__ = [
    "FirstWalkStats",
    "algorithm_label",
    "convergence_curves",
    "first_walk_stats",
    "kept_index",
    "median_curve",
    "objective_label",
    "plot_fig4",
    "plot_first_walk_ecdf",
    "plot_median_convergence",
    "quantile_with_inf",
    "save_figure",
]
