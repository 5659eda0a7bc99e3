"""Held-out proof: the best tuned gains of each task against the default gains, on walks and draws no
task scored.

    python benchmarks/held_out.py --gains fast=FILE --gains fast-robust=FILE [--gains robust=FILE]
        [--trials 20] [--workers 2] [--out-dir docs/results/held-out]

A task tunes on its own trials: the trajectories it names and K perturbations drawn from the
``ROBUST_STREAM`` of its seed. Here every case walks something none of the tasks walked: other
gaits (a long-stride 0.33 m/s walk, the curved path), the validation stream's draws
(``trial_seed(seed, j)``, which no task draws from), and larger perturbation sizes. For each case
and gain set: successes of ``--trials`` walks with the 95 % Wilson interval, mean walked time, and
the one-sided Fisher exact p-value of "the tuned gains walk more often than the defaults".

Writes ``<out>/<tasks>.md`` (the table) and ``<out>/<tasks>.json`` (every walk's result), named by the
tasks given (``fast.md``, ``fast-robust-robust.md``...).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from scipy import stats

from walktune.errors import ConfigurationError, WalktuneError
from walktune.gains import resolve_gains
from walktune.simulation.perturbations import PerturbationSpec
from walktune.validation import run_walks, validation_plan, wilson_interval
from walktune.validation.run import walk_spec_and_context

HERE = Path(__file__).resolve().parent
LONG_STRIDE_WALK = HERE / "walks" / "walk-0.33-long.yaml"


@dataclass(frozen=True)
class Case:
    """One held-out check of a task's tuned gains: a walk, a perturbation spec, a validation seed."""

    task: str
    label: str
    trajectory: str
    perturb: str  # "none": nominal (one walk says everything: the simulator is deterministic)
    seed: int = 0


CASES: tuple[Case, ...] = (
    Case("fast", "walk-0.4, 20 N pushes (validation draws)", "walk-0.4", "push=20"),
    Case("fast", "long strides 0.33 m/s (0.4 s swing, 0.32 m), nominal", str(LONG_STRIDE_WALK), "none"),
    Case("fast", "walk-0.35, 5 mm noise (validation draws)", "walk-0.35", "noise=0.005"),
    Case("fast-robust", "walk-0.3, 1 cm noise (validation draws)", "walk-0.3", "noise=0.01"),
    Case("fast-robust", "walk-0.3, 1.5 cm noise (larger)", "walk-0.3", "noise=0.015"),
    Case("fast-robust", "walk-0.25, 1 cm noise (another rung)", "walk-0.25", "noise=0.01"),
    Case("robust", "curved path, the robust task's spec (validation draws)", "curved",
         "mass=0.1,friction=0.3,latency=0.02,noise=0.005,push=100"),
    Case("robust", "forward, 2.5 cm noise (validation draws)", "forward", "noise=0.025"),
)


def run_case(case: Case, gain_sets: list[tuple[str, object]], trials: int, workers: int) -> list[dict]:
    spec = PerturbationSpec.parse(None if case.perturb == "none" else case.perturb)
    walk_spec, context = walk_spec_and_context("icub", None, case.trajectory, None, False)
    # validate's own draws (trial j from trial_seed(seed, j)), every kind at once; a nominal case is one walk
    plan = validation_plan(spec, context.robot, context.trajectory, None, trials, case.seed, per_kind=False,
                           nominal=False)
    draws = [perturbation for _, _, perturbation in plan]
    walks = [(tuple(map(float, gains.to_vector())), p) for _, gains in gain_sets for p in draws]
    results = run_walks(walk_spec, walks, "process", workers, label=f"held-out {case.label}")
    rows = []
    for i, (name, _) in enumerate(gain_sets):
        mine = results[i * len(draws):(i + 1) * len(draws)]
        successes = sum(r.success for r in mine)
        rows.append({"task": case.task, "case": case.label, "gains": name, "trials": len(mine),
                     "successes": successes, "ci95": wilson_interval(successes, len(mine)),
                     "walked_mean_s": sum(r.walked_time_s for r in mine) / len(mine),
                     "walks": [r.to_dict() for r in mine]})
    default = rows[0]
    for row in rows[1:]:
        table = [[row["successes"], row["trials"] - row["successes"]],
                 [default["successes"], default["trials"] - default["successes"]]]
        row["p_vs_default"] = float(stats.fisher_exact(table, alternative="greater").pvalue)
    return rows


def markdown(rows: list[dict], header: str) -> str:
    lines = [header, "", "| task | held-out case | gains | walked 20 s | 95 % Wilson | mean walked [s] | p (tuned > default) |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        low, high = r["ci95"]
        p = f"{r['p_vs_default']:.3g}" if "p_vs_default" in r else ""
        lines.append(f"| {r['task']} | {r['case']} | {r['gains']} | {r['successes']}/{r['trials']} | "
                     f"{100 * low:.0f}-{100 * high:.0f} % | {r['walked_mean_s']:.1f} | {p} |")
    return "\n".join(lines) + "\n"


def _tuned_gains(items: list[str]) -> dict[str, tuple[str, object]]:
    """TASK=GAINS items, checked before any walk (a task without held-out cases, unreadable gains)."""
    tasks = sorted({case.task for case in CASES})
    tuned: dict[str, tuple[str, object]] = {}
    for item in items:
        task, _, text = item.partition("=")
        if task not in tasks or not text:
            raise ConfigurationError(f"--gains wants TASK=GAINS with TASK one of {', '.join(tasks)}, got {item!r}")
        tuned[task] = (Path(text).stem if Path(text).suffix else text, resolve_gains(text)[1])
    if not tuned:
        raise ConfigurationError("give the tuned gains of at least one task: --gains TASK=GAINS")
    return tuned


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--gains", action="append", default=[], metavar="TASK=GAINS",
                        help="the tuned gains of a task (a gains file or shipped name); repeatable")
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out-dir", dest="out", type=Path, default=Path("docs/results/held-out"))
    args = parser.parse_args(argv)
    try:
        tuned = _tuned_gains(args.gains)
    except WalktuneError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    rows: list[dict] = []
    started = time.time()
    for case in CASES:
        if case.task not in tuned:
            continue
        gain_sets = [("default", resolve_gains("default")[1]), tuned[case.task]]
        rows += run_case(case, gain_sets, args.trials, args.workers)
        print(markdown(rows[-2:], ""), flush=True)
    args.out.mkdir(parents=True, exist_ok=True)
    header = (f"Held-out walks, {args.trials} validation draws per perturbed case "
              f"({time.time() - started:.0f} s wall, {args.workers} workers)")
    stem = "-".join(sorted(tuned))
    (args.out / f"{stem}.md").write_text(markdown(rows, header))
    (args.out / f"{stem}.json").write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
