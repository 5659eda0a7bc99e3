"""Throughput of walktune's executors on one fixed batch of gain sets.

Measures evaluations per second with 1 and 2 local worker processes and with Ray on 2 CPUs (plus
the in-process serial executor as the no-overhead reference), each on the same batch, and the
per-evaluation overhead of each executor:

  * overhead per evaluation = (workers x makespan - sum of in-worker evaluation times) / N, i.e.
    core time per evaluation not spent evaluating (dispatch, pickling, result handling, and the
    idle tail of the batch);
  * round trip = the same figure on a batch of zero-cost synthetic evaluations, i.e. the pure
    cost of sending one job and getting its result back.

Worker start-up (building the robot once per worker) is timed separately and not counted. Each
executor runs ``--repeat`` times and the fastest run is reported (the machine may be shared).

    python benchmarks/bench_executors.py                      # real simulate, 4 s walks, 24 gain sets
    python benchmarks/bench_executors.py --problem synthetic  # CPU-burning stand-in, 0.5 s each
"""

from __future__ import annotations

import os

# One BLAS/OpenMP thread here too, as in every worker: the serial reference must not borrow the
# second core through a threaded BLAS. Set before numpy is imported.
for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "VECLIB_MAXIMUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_name] = "1"

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from walktune.execution import EvaluationSpec, Job, make_executor  # noqa: E402
from walktune.gains import Gains  # noqa: E402
from walktune.objectives import g2  # noqa: E402


def real_simulate_available() -> bool:
    try:
        import walktune

        return hasattr(walktune, "simulate") and hasattr(walktune, "load_robot")
    except ImportError:
        return False


def batch(n: int, seed: int, problem: str = "real") -> list[Job]:
    """Half complete walks (the default gains; the synthetic optimum), half random gain sets
    (mostly early falls), interleaved: the mix of long and short evaluations a study sees."""
    from walktune.execution.synthetic import SYNTHETIC_OPTIMUM

    walk = Gains.default() if problem == "real" else Gains.from_normalised(SYNTHETIC_OPTIMUM)
    rng = np.random.default_rng(seed)
    gains = [walk if i % 2 == 0 else Gains.from_normalised(rng.random(14)) for i in range(n)]
    return [Job(i, tuple(map(float, g.to_vector()))) for i, g in enumerate(gains)]


def measure(name: str, spec: EvaluationSpec, jobs: list[Job], workers: int) -> dict:
    executor = make_executor(name, spec, n_workers=workers)
    t0 = time.perf_counter()
    executor.start()
    startup_s = time.perf_counter() - t0
    try:
        t0 = time.perf_counter()
        executor.submit(jobs)
        outcomes = []
        while executor.n_pending:
            outcomes.extend(executor.wait(timeout=10.0))
        makespan_s = time.perf_counter() - t0
    finally:
        executor.close()
    assert sorted(o.eval_id for o in outcomes) == [j.eval_id for j in jobs]
    busy_s = sum(o.wall_time_s for o in outcomes)
    return {
        "executor": name,
        "workers": executor.n_workers,
        "startup_s": startup_s,
        "makespan_s": makespan_s,
        "evals_per_s": len(jobs) / makespan_s,
        "mean_eval_s": busy_s / len(jobs),
        "overhead_per_eval_ms": 1e3 * (executor.n_workers * makespan_s - busy_s) / len(jobs),
        "scores": [g2(o.walk) for o in sorted(outcomes, key=lambda o: o.eval_id)],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--problem", choices=["real", "synthetic"], default="real" if real_simulate_available() else "synthetic")
    parser.add_argument("--duration", type=float, default=4.0, help="simulated seconds per walk (real problem)")
    parser.add_argument("--burn", type=float, default=0.5, help="CPU seconds per complete synthetic walk")
    parser.add_argument("-n", type=int, default=24, help="gain sets in the batch")
    parser.add_argument("--round-trip-n", type=int, default=400)
    parser.add_argument("--repeat", type=int, default=3, help="runs per executor; the fastest is reported")
    parser.add_argument("--no-ray", action="store_true")
    parser.add_argument("--json", help="also write the results to this file")
    args = parser.parse_args()

    if args.problem == "real":
        spec = EvaluationSpec(duration_s=args.duration)
        what = f"real simulate, iCub, {args.duration:g} s walks"
    else:
        spec = EvaluationSpec(problem="synthetic", duration_s=20.0, synthetic_cost_s=args.burn, synthetic_cost="cpu")
        what = f"synthetic problem, {args.burn:g} s CPU burn per complete walk"
    jobs = batch(args.n, seed=0, problem=args.problem)
    runs = [("serial", 1), ("process", 1), ("process", 2)] + ([] if args.no_ray else [("ray", 2)])
    print(f"{platform.node()}: {platform.processor() or platform.machine()}, {what}, batch of {args.n} gain sets")

    results = []
    for name, workers in runs:
        # Best of --repeat: the machine is shared, and the least disturbed run is the executor's own cost.
        result = min((measure(name, spec, jobs, workers) for _ in range(args.repeat)), key=lambda r: r["makespan_s"])
        trip_spec = dataclasses.replace(spec, problem="synthetic", synthetic_cost_s=0.0)
        trip = measure(name, trip_spec, batch(args.round_trip_n, seed=1, problem="synthetic"), workers)
        result["round_trip_ms"] = 1e3 * trip["workers"] * trip["makespan_s"] / args.round_trip_n
        results.append(result)
        print(f"  {name:8s} x{result['workers']}: {result['evals_per_s']:6.3f} eval/s  (makespan {result['makespan_s']:6.2f} s, "
              f"mean evaluation {result['mean_eval_s']:.3f} s, overhead {result['overhead_per_eval_ms']:7.1f} ms/eval, "
              f"round trip {result['round_trip_ms']:.2f} ms, start-up {result['startup_s']:.1f} s)")

    reference = results[0]["scores"]
    assert all(np.allclose(r["scores"], reference, rtol=0, atol=0) for r in results), "executors disagree on the scores"
    by = {(r["executor"], r["workers"]): r for r in results}
    speedup = by[("process", 2)]["evals_per_s"] / by[("process", 1)]["evals_per_s"]
    print(f"2 workers / 1 worker: {speedup:.2f}x (target >= 1.5x)")
    if ("ray", 2) in by:
        ratio = by[("ray", 2)]["evals_per_s"] / by[("process", 2)]["evals_per_s"]
        print(f"ray (2 CPUs) / local processes (2): {ratio:.2f} (target >= 0.90)")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"what": what, "n": args.n, "results": results}, f, indent=2)


if __name__ == "__main__":
    main()
