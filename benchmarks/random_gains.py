"""How hard is the tuning problem on each rung? Walk N seeded random gain vectors from the Table I box.

    python benchmarks/random_gains.py [-n 100] [--workers N] [--robot icub] [--robot-model PATH]
        [--trajectory forward,walk-0.1 --trajectory walk-0.2 ...] [--markdown docs/envelope/census.md]

``Gains.random(seed)`` for seeds 0..N-1 (uniform in the box), each walked for the trajectory's
20 s on the process executor, the same seeds on every trajectory (rung). Per rung it prints the
fraction that completes, the distribution of walked time, the failure kinds, and the correlation
of each normalised gain with walked time (which gains decide whether the robot walks); the
markdown table puts the rungs side by side. A rung where most random vectors walk leaves tuning
little to win; one where none does is where tuning matters. Not a timing benchmark.
"""

from __future__ import annotations

import argparse
import collections
import os
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from walktune import Gains, WalktuneError, load_trajectory
from walktune.execution import EvaluationOutcome, EvaluationSpec, Job, make_executor
from walktune.gains import GAIN_NAMES
from walktune.robot import check_robot_source


@dataclass(frozen=True)
class RungCensus:
    """The walks of the N random gain vectors on one trajectory."""

    trajectory: str
    walked_s: np.ndarray  # per seed
    complete: np.ndarray  # per seed, bool
    failures: collections.Counter[str]
    correlation: dict[str, float]  # of each normalised gain with walked time (empty if all walked alike)

    @property
    def percentiles(self) -> tuple[float, float, float, float]:
        """10th percentile and quartiles of walked time, in s."""
        q10, q25, q50, q75 = np.percentile(self.walked_s, [10, 25, 50, 75])
        return float(q10), float(q25), float(q50), float(q75)


def walk_rung(spec: EvaluationSpec, gains: list[Gains], workers: int) -> RungCensus:
    """Walk every gain vector on ``spec``'s trajectory, in parallel."""
    outcomes: dict[int, EvaluationOutcome] = {}
    with make_executor("process", spec, n_workers=workers) as executor:
        executor.submit(Job(seed, tuple(g.to_vector())) for seed, g in enumerate(gains))
        while executor.n_pending:
            for outcome in executor.wait(timeout=30.0):
                if outcome.error:
                    raise SystemExit(f"evaluation {outcome.eval_id} raised:\n{outcome.error}")
                outcomes[outcome.eval_id] = outcome
    ordered = [outcomes[i].walk for i in range(len(gains))]
    walked = np.array([o.walked_time_s for o in ordered])
    units = np.array([g.to_normalised() for g in gains])
    correlation = ({name: float(np.corrcoef(units[:, j], walked)[0, 1]) for j, name in enumerate(GAIN_NAMES)}
                   if np.ptp(walked) else {})  # every vector walked alike: no gain decides anything
    return RungCensus(
        trajectory=load_trajectory(spec.trajectory).name,
        walked_s=walked,
        complete=np.array([o.success for o in ordered]),
        failures=collections.Counter(o.failure.value for o in ordered if not o.success),
        correlation=correlation,
    )


def describe(census: RungCensus) -> str:
    """The rung's figures as a few printed lines."""
    q10, q25, q50, q75 = census.percentiles
    ranked = sorted(census.correlation.items(), key=lambda item: -abs(item[1]))
    return "\n".join([
        f"{census.trajectory}: complete {census.complete.mean():.0%} of {census.complete.size}",
        f"  walked time: 10th pct {q10:.1f} s, quartiles {q25:.1f} / {q50:.1f} / {q75:.1f} s",
        "  failures: " + (", ".join(f"{name} {count}" for name, count in census.failures.most_common()) or "none"),
        "  correlation with walked time: "
        + (", ".join(f"{name} {value:+.2f}" for name, value in ranked[:5]) or "none (all walked alike)"),
    ])


def markdown_table(censuses: list[RungCensus], robot: str) -> str:
    """One row per rung: fraction complete, walked-time percentiles, failure kinds."""
    n = censuses[0].complete.size
    lines = [
        f"Random gains census, {robot}: `Gains.random(seed)`, seeds 0..{n - 1}, 20 s walks.",
        "",
        "| trajectory | walks 20 s | walked time p10 | p25 | median | p75 | failures |",
        "|---|---|---|---|---|---|---|",
    ]
    for census in censuses:
        q10, q25, q50, q75 = census.percentiles
        failures = ", ".join(f"{name} {count}" for name, count in census.failures.most_common()) or "none"
        lines.append(f"| {census.trajectory} | {int(census.complete.sum())}/{n} ({census.complete.mean():.0%}) "
                     f"| {q10:.1f} s | {q25:.1f} s | {q50:.1f} s | {q75:.1f} s | {failures} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-n", type=int, default=100, help="random gain vectors (seeds 0..N-1)")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--robot", default="icub")
    parser.add_argument("--robot-model", default=None)
    parser.add_argument("--trajectory", action="append", default=None,
                        help="trajectory name or YAML file; repeat it or give a comma list (default: forward)")
    parser.add_argument("--markdown", type=Path, default=None, help="write the table to this file")
    args = parser.parse_args()
    if args.n < 1 or args.workers < 1:
        parser.error("-n and --workers must be >= 1")
    names = [name.strip() for item in args.trajectory or ["forward"] for name in item.split(",") if name.strip()]
    try:
        check_robot_source(args.robot, args.robot_model)
        specs = [EvaluationSpec(robot=args.robot, robot_model=args.robot_model, trajectory=name)
                 for name in names]
        for spec in specs:
            load_trajectory(spec.trajectory)  # an unknown rung is refused before any walk
        gains = [Gains.random(seed) for seed in range(args.n)]
        censuses = []
        for spec in specs:
            censuses.append(walk_rung(spec, gains, args.workers))
            print(describe(censuses[-1]), flush=True)
    except WalktuneError as exc:
        print(f"error: {exc}", file=sys.stderr)
        raise SystemExit(2) from None
    table = markdown_table(censuses, args.robot)
    print(table)
    if args.markdown is not None:
        args.markdown.parent.mkdir(parents=True, exist_ok=True)
        args.markdown.write_text(table)


if __name__ == "__main__":
    main()
