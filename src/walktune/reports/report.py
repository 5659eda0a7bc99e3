"""`walktune report DIR`: the comparison report of a campaign folder (or any folder of studies).

``compute_report(DIR)`` computes every number (tested against the SQLite files);
``build_report(DIR, OUT)`` renders them: the paper's Fig. 4 for G1 and G2 (PNG and SVG), the mean
and std tables (Markdown and CSV), evaluations to the first full walk, the spread of the tuned
gains, and ``report.md`` showing them all with relative links.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from walktune.errors import StudyError
from walktune.files import check_writable_target, write_file
from walktune.reports.convergence import (
    algorithm_label,
    objective_label,
    plot_fig4,
    plot_first_walk_ecdf,
    plot_median_convergence,
)
from walktune.reports.data import CampaignData, load_campaign, manifest_summary
from walktune.reports.effort import TARGET_FRACTION, effort_markdown, effort_table, plot_success_curves
from walktune.reports.gain_spread import HIGHLIGHT, plot_gain_spread
from walktune.reports.tables import (
    BEST_DIGITS,
    GAIN_LABELS,
    best_objective_markdown,
    best_objective_table,
    first_walk_markdown,
    first_walk_table,
    fmt,
    gain_focus_markdown,
    gain_focus_table,
    gain_spread_table,
    gain_torque_markdown,
    gain_torque_table,
    runs_table,
    write_csv,
)

REPORT_FILE = "report.md"


@dataclass
class ReportData:
    data: CampaignData
    runs: pd.DataFrame
    best: pd.DataFrame
    first_walk: pd.DataFrame
    spread: pd.DataFrame
    focus: pd.DataFrame
    torque: pd.DataFrame
    summary: dict[str, Any]
    effort: pd.DataFrame = field(default_factory=pd.DataFrame)


@dataclass
class ReportResult:
    directory: Path
    report: Path
    files: list[Path] = field(default_factory=list)
    data: ReportData | None = None


def compute_report(directory: str | Path, task: str | None = None) -> ReportData:
    data = load_campaign(directory, task)
    spread = gain_spread_table(data)
    return ReportData(
        data=data, runs=runs_table(data), best=best_objective_table(data), first_walk=first_walk_table(data),
        spread=spread, focus=gain_focus_table(spread), torque=gain_torque_table(data),
        summary=manifest_summary(data.manifest), effort=effort_table(data),
    )


def build_report(directory: str | Path, out: str | Path | None = None, task: str | None = None) -> ReportResult:
    """The report of a folder's studies (``task``: only that task's, by name)."""
    directory = Path(directory)
    out = Path(out) if out is not None else directory / "report"
    rd = compute_report(directory, task)  # before anything is written: a bad DIR leaves no trace
    _check_report_folder(directory, out)
    out.mkdir(parents=True, exist_ok=True)
    data = rd.data
    files: list[Path] = []
    figures: dict[str, list[Path]] = {}
    for objective in data.objectives:
        figures[f"fig4_{objective}"] = plot_fig4(data, objective, out / f"fig4_{objective}")
    figures["convergence_median"] = plot_median_convergence(data, out / "convergence_median")
    figures["first_walk"] = plot_first_walk_ecdf(data, out / "first_walk")
    figures["success_rate"] = plot_success_curves(data, out / "success_rate")
    figures["gains_spread"] = plot_gain_spread(rd.spread, data.algorithms, data.objectives, out / "gains_spread")
    for paths in figures.values():
        files.extend(paths)
    files += [
        write_csv(rd.best, out / "best_objective.csv"),
        write_csv(rd.first_walk, out / "first_walk.csv"),
        write_csv(rd.runs, out / "runs.csv"),
        write_csv(rd.spread, out / "gains_best.csv"),
        write_csv(rd.focus, out / "gains_focus.csv"),
        write_csv(rd.torque, out / "gains_torque.csv"),
        write_csv(rd.effort, out / "effort.csv"),
    ]
    best_md = "\n\n".join(
        f"**{objective_label(o).strip('$').replace('_', '')}**\n\n{best_objective_markdown(rd.best, o)}"
        for o in data.objectives
    )
    write_file(out / "best_objective.md", best_md + "\n")
    write_file(out / "first_walk.md", first_walk_markdown(rd.first_walk) + "\n")
    files += [out / "best_objective.md", out / "first_walk.md"]
    report = out / REPORT_FILE
    write_file(report, _report_markdown(rd, out, figures))
    files.append(report)
    return ReportResult(directory, report, files, rd)


def _check_report_folder(directory: Path, out: Path) -> None:
    """Before anything is written: the report folder is no link out of DIR, and holds no link or
    special file where a report file would go (a received folder may have planted one)."""
    if out.is_symlink() and not out.resolve().is_relative_to(directory.resolve()):
        raise StudyError(f"report folder {str(out)!r} is a link leading out of {str(directory)!r}; refused "
                         "(walktune writes no file through a link): remove it or give --out-dir")
    if out.is_dir():
        for entry in sorted(out.iterdir()):
            if entry.is_symlink() or not entry.is_dir():
                check_writable_target(entry, StudyError)


# --- report.md ---------------------------------------------------------------------------------
def _hms(seconds: float) -> str:
    seconds = int(round(seconds))
    return f"{seconds // 3600}:{seconds % 3600 // 60:02d}:{seconds % 60:02d}"


def _settings_lines(rd: ReportData) -> list[str]:
    data, s = rd.data, rd.summary
    studies = data.studies
    budgets = sorted({st.budget for st in studies})
    popsizes = sorted({st.popsize for st in studies})
    durations = sorted({st.duration_s for st in studies})
    done = sum(st.n_done for st in studies)
    total = sum(st.budget for st in studies)
    runs = sorted({len(data.group(a, o)) for a in data.algorithms for o in data.objectives if data.group(a, o)})
    settings = s.get("settings", {})
    lines = [
        f"- algorithms: {', '.join(algorithm_label(a) for a in data.algorithms)}; objectives: "
        f"{', '.join(o.upper() for o in data.objectives)}; runs per algorithm and objective: {', '.join(map(str, runs))}",
        f"- budget: {', '.join(map(str, budgets))} evaluations per run; population: {', '.join(map(str, popsizes))}; "
        f"walk: {', '.join(f'{d:g}' for d in durations)} s"
        + (f" ({settings.get('robot')}, trajectory {settings.get('trajectory')})" if settings else ""),
        f"- evaluations: {done} of {total} ({len(studies)} studies, {sum(st.complete for st in studies)} complete)",
    ]
    tasks = sorted({st.task or "none (made before tasks)" for st in studies})
    lines.append(f"- task: {', '.join(tasks)}")
    if settings:
        lines.append(f"- preset: {settings.get('preset') or 'none'}; campaign seed: {settings.get('seed')}"
                     + (f"; options: {settings.get('options')}" if settings.get("options") else ""))
    if s:
        wall = s["wall_s"]
        rate = done / wall if wall > 0 else float("nan")
        lines.append(
            f"- wall time: {_hms(wall)} ({wall:.0f} s) in {s['sessions']} session(s), executor "
            f"{'/'.join(s['executor'])} with {'/'.join(map(str, s['workers']))} worker(s) on "
            f"{'/'.join(map(str, s['cpu_count']))} CPU(s): {fmt(rate)} evaluations/s"
        )
        if s.get("load_average_mean") is not None:
            lines.append(f"- 1-min load average during the campaign: mean {s['load_average_mean']:.2f}, "
                         f"max {s['load_average_max']:.2f} (sampled every 30 s)")
    walks = sum(st.full_walks for st in studies)
    if done:
        lines.append(f"- wall time per evaluation: mean {sum(st.wall_time_sum_s for st in studies) / done:.2f} s"
                     + (f", full walks {sum(st.full_walk_wall_time_sum_s for st in studies) / walks:.2f} s"
                        if walks else ""))
    return lines


# The paper's ranking (Sec. V, Tables II-III, 10 runs of 30 000 evaluations): GA first (G2 mean of the
# runs' best 2.386e3, sigma 4.04; converged within 10k evaluations), CMA-ES and DE next (up to 20k, one run
# in ten failed each, sigma about 700), ES last (never converged).
PAPER_RANKING = ("ga", "cmaes", "de", "es")


def _paper_ranking(name: str, sub: Any) -> list[str]:
    """Whether this folder's order of mean best values keeps the paper's (GA first, ES last)."""
    present = sub[sub["algorithm"].isin(PAPER_RANKING)].sort_values("mean", ascending=False)
    if not {"ga", "es"} <= set(present["algorithm"]):
        return []
    order = list(present["algorithm"])
    if np.allclose(present["mean"], present["mean"].iloc[0], rtol=1e-12, atol=0):
        tied = ", ".join(algorithm_label(a) for a in order)
        return [f"{name}, the paper's ranking (GA first, ES last): cannot show here, {tied} tie "
                f"({fmt(present['mean'].iloc[0], BEST_DIGITS)})."]
    rank = {a: order.index(a) + 1 for a in order}
    n = len(order)
    ga = "first (holds)" if rank["ga"] == 1 else f"{rank['ga']} of {n} (does not hold)"
    es = "last (holds)" if rank["es"] == n else f"{rank['es']} of {n} (does not hold)"
    listing = ", ".join(f"{algorithm_label(r.algorithm)} {fmt(r.mean, BEST_DIGITS)}" for r in present.itertuples())
    return [f"{name}, the paper's ranking (GA first, ES last; its G2 means GA 2.386e3 ± 4.04, CMA-ES and DE "
            f"σ ≈ 700 from one failed run in ten, ES never converged): here, by mean best, {listing}: "
            f"GA {ga}, ES {es}."]


def _findings(rd: ReportData) -> list[str]:
    """Plain statements read off the tables (no judgement beyond the numbers)."""
    lines = []
    best, fw = rd.best, rd.first_walk
    studies = rd.data.studies
    incomplete = [s for s in studies if not s.complete]
    if incomplete:
        lines.append(f"**Incomplete:** {len(incomplete)} of {len(studies)} runs have not spent their budget "
                     f"({sum(s.n_done for s in studies)} of {sum(s.budget for s in studies)} evaluations); "
                     "the numbers below are of the evaluations that finished.")
    for objective in rd.data.objectives:
        sub = best[best["objective"] == objective]
        if not len(sub):
            continue
        name = objective.upper()
        top = sub.loc[sub["mean"].idxmax()]
        ties = sub[np.isclose(sub["mean"], top["mean"], rtol=1e-12, atol=0)]
        if len(ties) > 1:
            lines.append(f"{name}: {', '.join(map(algorithm_label, ties['algorithm']))} tie on the highest mean "
                         f"best value ({fmt(top['mean'])}).")
        else:
            low = sub.loc[sub["mean"].idxmin()]
            lines.append(f"{name}: highest mean best value {algorithm_label(top['algorithm'])} "
                         f"({fmt(top['mean'], BEST_DIGITS)} ± {fmt(top['std'], 2)}); lowest "
                         f"{algorithm_label(low['algorithm'])} ({fmt(low['mean'], BEST_DIGITS)} ± {fmt(low['std'], 2)}).")
        if "p_vs_random" in sub and sub["p_vs_random"].notna().any():
            others = sub[sub["algorithm"] != "random"].dropna(subset=["p_vs_random"])
            base = sub[sub["algorithm"] == "random"]
            if len(others) and len(base):
                b0 = float(base["mean"].iloc[0])
                better = [algorithm_label(r.algorithm) for r in others.itertuples() if r.p_vs_random < 0.05 and r.mean > b0]
                worse = [algorithm_label(r.algorithm) for r in others.itertuples() if r.p_vs_random < 0.05 and r.mean < b0]
                same = [algorithm_label(r.algorithm) for r in others.itertuples() if r.p_vs_random >= 0.05]
                lines.append(
                    f"{name} against random search (Mann–Whitney U on the runs' best, p < 0.05): "
                    f"better {', '.join(better) or 'none'}; worse {', '.join(worse) or 'none'}; "
                    f"not distinguishable {', '.join(same) or 'none'}."
                )
        lines += _paper_ranking(name, sub)
        f = fw[fw["objective"] == objective]
        if len(f):
            all_walk = [algorithm_label(a) for a, w, r in zip(f["algorithm"], f["walked_runs"], f["runs"]) if w == r]
            some_not = [f"{algorithm_label(a)} ({n} of {r})" for a, n, r in zip(f["algorithm"], f["never_walked_runs"], f["runs"]) if n]
            if all_walk:
                lines.append(f"{name}: every run walked the full duration within the budget with {', '.join(all_walk)}.")
            if some_not:
                lines.append(f"{name}: runs that never walked the full duration: {', '.join(some_not)}.")
            low = f["median"].min()
            if np.isfinite(low):
                fastest = [algorithm_label(a) for a, m in zip(f["algorithm"], f["median"]) if m == low]
                worst = f.loc[f["worst"].idxmax()]
                lines.append(f"{name}: fewest evaluations to the first full walk (median): {', '.join(fastest)} "
                             f"({fmt(low)}); the slowest run needed {fmt(worst['worst'])} "
                             f"({algorithm_label(worst['algorithm'])}).")
    focus = rd.focus
    if len(focus) and {"g1", "g2"} <= set(rd.data.objectives):
        for gain in HIGHLIGHT:
            parts = []
            for algorithm in rd.data.algorithms:
                g1 = focus[(focus["gain"] == gain) & (focus["algorithm"] == algorithm) & (focus["objective"] == "g1")]
                g2 = focus[(focus["gain"] == gain) & (focus["algorithm"] == algorithm) & (focus["objective"] == "g2")]
                if len(g1) and len(g2):
                    parts.append(f"{algorithm_label(algorithm)} {fmt(g1.iloc[0]['median'])} → {fmt(g2.iloc[0]['median'])}")
            if parts:
                lines.append(f"{GAIN_LABELS[gain]} (normalised, median G1 → G2): {'; '.join(parts)}.")
    torque = rd.torque.dropna(subset=["spearman_rho"])
    if len(torque):
        top = torque.reindex(torque["spearman_rho"].abs().sort_values(ascending=False).index).head(3)
        lines.append(f"Torque of the {int(top['full_walks'].iloc[0])} full walks, strongest rank correlations: "
                     + "; ".join(f"{GAIN_LABELS.get(r.gain, r.gain)} ρ = {fmt(r.spearman_rho, 2)}" for r in top.itertuples())
                     + ".")
    return lines


def _img(path: Path, out: Path, alt: str) -> str:
    return f"![{alt}]({os.path.relpath(path, out).replace(os.sep, '/')})"


def _verdict_lines(rd: ReportData) -> list[str]:
    """The held-out verdict of each run that has one: its best gains and the defaults on the same fresh draws."""
    from walktune.validation.verdict import verdict_table

    judged = [(f"{s.algorithm} {s.objective} run {s.run}", s.verdict) for s in rd.data.studies if s.verdict is not None]
    if not judged:
        return []
    fragile = sum(not v.robust for _, v in judged)
    return ["## Held-out verdict", "",
            f"Each run's best gains and the default gains on the same {judged[0][1].trials} fresh draws of the error "
            "model (draws no tune used); robust: at least 80 % walked. "
            + (f"**{fragile} of {len(judged)} runs are not robust.**" if fragile else "Every run is robust."),
            "", *verdict_table(judged), ""]


def _report_markdown(rd: ReportData, out: Path, figures: dict[str, list[Path]]) -> str:
    data = rd.data
    name = data.directory.resolve().name
    where = os.path.relpath(data.directory, out).replace(os.sep, "/")
    if data.manifest is not None:
        source = (f"the campaign [`{where}/campaign.json`]({where}/campaign.json) and its study files in "
                  f"[`{where}/studies`]({where}/studies)")
    else:
        source = f"the study files in [`{where}`]({where})"
    parts = [
        f"# Gain-tuning comparison: `{name}`",
        "",
        f"Generated by `walktune report` on {time.strftime('%Y-%m-%d')} from {source} "
        "(one SQLite file per algorithm, objective and run).",
        "",
        "## Setup",
        "",
        *_settings_lines(rd),
        "",
        "## What it says",
        "",
        *[f"- {line}" for line in _findings(rd)],
        "",
        *_verdict_lines(rd),
        "## Convergence (the paper's Fig. 4)",
        "",
        "Best objective so far against function evaluations (completion order), log scale, one line per run, "
        "one panel per algorithm; a dot marks each run's first full walk. A complete walk scores "
        "G1 = 1/0.002 s = 500 (the paper's 4.85e15 was a floating-point artefact of t* − t = 0).",
        "",
    ]
    for objective in data.objectives:
        png, svg = figures[f"fig4_{objective}"]
        parts += [f"### {objective.upper()}", "", _img(png, out, f"best {objective.upper()} so far"), "",
                  f"[SVG]({os.path.relpath(svg, out)})", ""]
    png, _ = figures["convergence_median"]
    parts += ["All algorithms together: the median run and the interquartile band.", "",
              _img(png, out, "median convergence"), ""]
    parts += [
        "## Best objective per algorithm (the paper's tables)",
        "",
        "Mean μ and standard deviation σ (n − 1) over the runs of each run's best objective value; the last "
        "rows give the mean joint-torque norm of those best walks, which G2 trades against the walked time "
        "([`best_objective.csv`](best_objective.csv); per run: [`runs.csv`](runs.csv)).",
        "",
    ]
    for objective in data.objectives:
        parts += [f"**{objective.upper()}**", "", best_objective_markdown(rd.best, objective), ""]
    parts += [
        "## Evaluations to the first full walk",
        "",
        "How many evaluations had finished when a run's first full walk (the whole trajectory, no fall) "
        "finished. Median and quartiles count a run that never walked as ∞ (so they read 'never' once "
        "that many runs failed); the success rate is the share of runs with a full walk within the budget "
        "([`first_walk.csv`](first_walk.csv)).",
        "",
        first_walk_markdown(rd.first_walk),
        "",
        _img(figures["first_walk"][0], out, "share of runs with a full walk"),
        "",
        "## Success rate and CPU-seconds",
        "",
        "The best share of a task's trials walked to the end so far (a nominal walk: 0 or 1), median run "
        "and interquartile band, against evaluations and against CPU-seconds (the sum of the evaluations' "
        "wall times, each on one core). The table gives the CPU-seconds to the first full walk and to "
        f"{TARGET_FRACTION:.0%} of the best score any run of this folder reached under that objective "
        "(medians over runs; 'never' once half the runs never got there; [`effort.csv`](effort.csv)). "
        "Significance against random search is the Mann–Whitney U row of the best-objective tables above.",
        "",
        effort_markdown(rd.effort),
        "",
        _img(figures["success_rate"][0], out, "share of trials walked"),
        "",
        "## Spread of the tuned gains",
        "",
        "Each run's best gain set (the first evaluation reaching its best score: under G1 every full walk "
        "ties at 500, so that is its first full walk), normalised to the bounds of Table I: 0 = lower, "
        "1 = upper bound. Shaded: W_f and K_zmp, which the paper finds higher under G2 than under G1 "
        "([`gains_best.csv`](gains_best.csv)).",
        "",
        _img(figures["gains_spread"][0], out, "tuned gains, normalised"),
        "",
        "Median (Q1–Q3) of the normalised W_f and K_zmp ([`gains_focus.csv`](gains_focus.csv)):",
        "",
        gain_focus_markdown(rd.focus, data.algorithms, data.objectives),
        "",
        "Which gains a low-torque walk needs: the rank correlation of each gain with the mean joint-torque "
        "norm over every full walk in this folder, all algorithms and objectives together "
        "([`gains_torque.csv`](gains_torque.csv)); ρ > 0: a higher gain costs more torque.",
        "",
        gain_torque_markdown(rd.torque),
        "",
        "## Files",
        "",
        "Every figure is also in SVG next to its PNG; CSV files hold full-precision numbers; "
        "`walktune report DIR` regenerates this folder from the study files.",
        "",
    ]
    return "\n".join(parts)


__all__ = ["REPORT_FILE", "ReportData", "ReportResult", "build_report", "compute_report"]
