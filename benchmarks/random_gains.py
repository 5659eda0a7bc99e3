"""How hard is the tuning problem? Walk N seeded random gain vectors from the Table I box.

    python benchmarks/random_gains.py [-n 100] [--workers 2] [--robot icub] [--trajectory forward]

``Gains.random(seed)`` for seeds 0..N-1 (uniform in the box), each walked for the trajectory's
20 s on the process executor. Prints the fraction that completes, the distribution of walked time,
the failure reasons, and the correlation of each normalised gain with walked time (which gains
decide whether the robot walks). Not a timing benchmark; the figures go into the README.
"""

from __future__ import annotations

import argparse
import collections

import numpy as np

from walktune.execution.base import Job
from walktune.execution.evaluation import EvaluationSpec
from walktune.execution import make_executor
from walktune.gains import GAIN_NAMES, Gains


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-n", type=int, default=100)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--robot", default="icub")
    parser.add_argument("--robot-model", default=None)
    parser.add_argument("--trajectory", default="forward")
    args = parser.parse_args()

    spec = EvaluationSpec(robot=args.robot, robot_model=args.robot_model, trajectory=args.trajectory)
    gains = [Gains.random(seed) for seed in range(args.n)]
    outcomes = {}
    with make_executor("process", spec, n_workers=args.workers) as executor:
        executor.submit(Job(seed, tuple(g.to_vector())) for seed, g in enumerate(gains))
        while executor.n_pending:
            for outcome in executor.wait(timeout=30.0):
                outcomes[outcome.eval_id] = outcome
    walked = np.array([outcomes[i].walked_time_s for i in range(args.n)])
    complete = np.array([outcomes[i].success for i in range(args.n)])
    print(f"{args.n} random gain vectors, {args.robot}, {args.trajectory}, {spec.duration_s:g} s")
    print(f"complete: {complete.mean():.0%}")
    q10, q25, q50, q75 = np.percentile(walked, [10, 25, 50, 75])
    print(f"walked time: 10th pct {q10:.1f} s, quartiles {q25:.1f} / {q50:.1f} / {q75:.1f} s")
    failures = collections.Counter(outcomes[i].failure for i in range(args.n) if not outcomes[i].success)
    print("failures: " + ", ".join(f"{name} {count}" for name, count in failures.most_common()))
    units = np.array([g.to_normalised() for g in gains])
    correlation = {name: float(np.corrcoef(units[:, j], walked)[0, 1]) for j, name in enumerate(GAIN_NAMES)}
    ranked = sorted(correlation.items(), key=lambda item: -abs(item[1]))
    print("correlation of each normalised gain with walked time: "
          + ", ".join(f"{name} {value:+.2f}" for name, value in ranked))


if __name__ == "__main__":
    main()
