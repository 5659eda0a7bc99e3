"""Multi-fidelity (ASHA over a task's trials) against full fidelity, same task, same seeds.

    python benchmarks/fidelity.py [--task robust] [--algo random] [--budget 24] [--eta 3,2]
        [--min-trials 1] [--workers 2] [--seed 0] [--out-dir docs/results/fidelity] [--table-only]

Runs one full-fidelity study (every gain vector walks all the task's trials) and, with the same
optimiser, seed and budget of gain vectors, one ``--fidelity asha:eta=E`` study per ``--eta``, on
the process executor. With ``random`` they ask the very same vectors, so the comparison isolates
what successive halving saves and whether it keeps the best. Reported per study: episodes, worker
CPU-seconds (``getrusage`` of the worker processes, start-up included), and the wall time and
episodes it took until its best score over all trials reached the full-fidelity best, exactly and
within its noise (the one-sigma lower bound of that best's score bootstrapped over its trials,
walked again one by one, which also checks that they reproduce the stored score). Writes
``<out>/fidelity.md`` and ``<out>/costs.json`` (a rerun skips the studies it holds) and keeps the study
files in ``<out>/``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import resource
import sys
import time
from pathlib import Path

import numpy as np

from walktune.execution import make_executor
from walktune.execution.evaluation import EvaluationContext, RobustTrial
from walktune.execution.scheduler import Scheduler
from walktune.gains import Gains
from walktune.objectives import get_objective
from walktune.simulation.result import combine_results
from walktune.storage import StudyStore
from walktune.tasks import Task, load_task
from walktune.tuning.fidelity_study import FidelityStudy
from walktune.tuning.settings import StudySettings, apply_task
from walktune.tuning.studies import create_study
from walktune.tuning.study import Study


def children_cpu_s() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def run(label: str, path: Path, settings: StudySettings, workers: int) -> dict:
    """One study on ``workers`` processes: its CPU-seconds, wall time and progress curve (after each
    recorded job: wall seconds, episodes so far, the best score at all n trials so far, its vector)."""
    for stale in path.parent.glob(path.name + "*"):
        stale.unlink()
    n_trials = len(settings.trial_plan())
    cpu = children_cpu_s()
    executor = make_executor("process", settings.evaluation_spec(), workers)
    executor.start()
    started = time.perf_counter()
    study = create_study(path, settings)
    curve: list[tuple[float, int, float, int]] = []

    def on_record(study: Study, record) -> None:
        full = not isinstance(study, FidelityStudy) or study.best_rung == len(study.rungs) - 1
        episodes = study.episodes if isinstance(study, FidelityStudy) else study.done * n_trials
        best = study.best if full and study.best is not None else None
        curve.append((time.perf_counter() - started, episodes, best.score if best else float("nan"),
                      best.eval_id if best else -1))

    try:
        Scheduler(executor, [study], on_record=on_record).run()
        if not study.finished:
            raise SystemExit(f"{label}: the study did not finish")
    finally:
        study.close()
        executor.close()
    out = {"cpu_s": children_cpu_s() - cpu, "wall_s": time.perf_counter() - started, "curve": curve,
           "best": curve[-1][2], "best_eval": curve[-1][3]}
    print(f"{label}: best {out['best']:.6g} (evaluation {out['best_eval']}), {curve[-1][1]} episodes, "
          f"{out['cpu_s']:.0f} CPU-s, {out['wall_s']:.0f} s", flush=True)
    return out


def run_interleaved(studies: dict[str, tuple[Path, StudySettings]], workers: int) -> dict[str, dict]:
    """Every study at once, over one executor (as a campaign): the scheduler alternates their jobs on
    the same workers, so they meet the same host load. Per study: worker-seconds (the sum of its jobs'
    wall times), episodes and the best score at all trials."""
    for path, _ in studies.values():
        for stale in path.parent.glob(path.name + "*"):
            stale.unlink()
    first = next(iter(studies.values()))[1]
    executor = make_executor("process", first.evaluation_spec(), workers)
    executor.start()
    opened = {label: create_study(path, settings, label=label) for label, (path, settings) in studies.items()}
    spent = dict.fromkeys(opened, 0.0)
    handled: list = []
    wait = executor.wait

    def waited(timeout: float | None = None) -> list:  # the outcomes, in the order the scheduler records them
        outcomes = wait(timeout)
        handled.extend(o for o in outcomes if not o.is_lost and o.error is None)
        return outcomes

    def on_record(study: Study, record) -> None:
        spent[study.label] += handled.pop(0).wall_time_s

    executor.wait = waited
    try:
        Scheduler(executor, list(opened.values()), on_record=on_record).run()
    finally:
        for study in opened.values():
            study.close()
        executor.close()
    out = {}
    for label, study in opened.items():
        n = len(studies[label][1].trial_plan())
        episodes = study.episodes if isinstance(study, FidelityStudy) else study.done * n
        out[label] = {"worker_s": spent[label], "episodes": episodes, "best": study.best.score,
                      "best_eval": study.best.eval_id}
        print(f"{label}: {episodes} episodes, {spent[label]:.0f} worker-s, best {study.best.score:.6g} "
              f"(vector {study.best.eval_id})", flush=True)
    return out


def bootstrap_noise(settings: StudySettings, gains: Gains, stored_score: float, seed: int = 0) -> tuple[float, float]:
    """The K trials of ``gains`` walked one by one: (their score, the one-sigma lower bound of the K-trial
    score: the 15.9th percentile of its bootstrap over the K trials, a sound bound also when the score
    jumps between "every trial walked" and "one fell")."""
    context = EvaluationContext(settings.evaluation_spec())
    episodes = [context.episode(gains, RobustTrial(j)) for j in range(settings.trials)]
    score = get_objective(settings.objective)
    rebuilt = float(score(combine_results(episodes)))
    if not np.isclose(rebuilt, stored_score, rtol=1e-9, atol=0):
        print(f"warning: the best's trials walked one by one score {rebuilt:.9g}, stored {stored_score:.9g}")
    rng = np.random.default_rng(seed)
    draws = [float(score(combine_results([episodes[i] for i in rng.integers(0, len(episodes), len(episodes))])))
             for _ in range(2000)]
    return rebuilt, min(stored_score, float(np.percentile(draws, 15.9)))


def first_reach(curve: list, target: float) -> tuple[float, int, int] | None:
    """(wall seconds, episodes, vector) when the best full-fidelity score first reached ``target``."""
    for wall_s, episodes, score, eval_id in curve:
        if score >= target:
            return wall_s, episodes, eval_id
    return None


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="robust", help="a task name or file (its walks, trials and objective)")
    parser.add_argument("--algo", default="random")
    parser.add_argument("--budget", type=int, default=24, help="gain vectors per study")
    parser.add_argument("--popsize", type=int, default=8)
    parser.add_argument("--eta", default="3,2", help="comma-separated eta values of the multi-fidelity studies")
    parser.add_argument("--min-trials", type=int, default=1)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out-dir", dest="out", type=Path, default=Path("docs/results/fidelity"))
    parser.add_argument("--interleave", action="store_true",
                        help="run the studies at once over one executor (the same host load for all; worker-seconds)")
    parser.add_argument("--table-only", action="store_true",
                        help="only rebuild the table from the studies and <out>/costs.json of an earlier run")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    task = load_task(args.task)
    base = StudySettings(**apply_task(task, {"algorithm": args.algo, "budget": args.budget, "popsize": args.popsize,
                                             "seed": args.seed})).resolved()
    fidelities = {f"asha:eta={int(e)},min={args.min_trials}": args.out / f"asha-eta{int(e)}.sqlite"
                  for e in args.eta.split(",")}
    costs_path = args.out / "costs.json"
    if args.interleave:
        studies = {"full": (args.out / "full.sqlite", base)}
        studies |= {f: (p, dataclasses.replace(base, fidelity=f).resolved()) for f, p in fidelities.items()}
        result = run_interleaved(studies, args.workers)
        lines = ["| fidelity | episodes | simulated s (saving) | worker-s (saving) | best score at all trials |",
                 "|---|---|---|---|---|"]
        for label, (path, _) in studies.items():
            with StudyStore.open(path, readonly=True) as store:
                sim = sum(t.walked_time_s for trials in store.trials().values() for t in trials)
            result[label]["simulated_s"] = sim
            r, f = result[label], result["full"]
            lines.append(f"| {label} | {r['episodes']} | {sim:.0f} ({f['simulated_s'] / sim:.2f}x) | {r['worker_s']:.0f} "
                         f"({f['worker_s'] / r['worker_s']:.2f}x) | {r['best']:.6g} (vector {r['best_eval']}) |")
        (args.out / "interleaved.json").write_text(json.dumps(result, indent=1))
        (args.out / "interleaved.md").write_text("\n".join(lines) + "\n")
        print("\n".join(lines))
        return 0
    # an interrupted benchmark continues: the studies costs.json already has are not run again
    costs = json.loads(costs_path.read_text()) if costs_path.exists() else {}
    costs.setdefault("started", time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()))
    for label, path, settings in [("full", args.out / "full.sqlite", base),
                                  *((f, p, dataclasses.replace(base, fidelity=f).resolved()) for f, p in fidelities.items())]:
        if label not in costs and not args.table_only:
            costs[label] = run(label, path, settings, args.workers)
            costs_path.write_text(json.dumps(costs, indent=1))
    text = table(args, task, base, fidelities, costs)
    (args.out / "fidelity.md").write_text(text)
    print(text)
    return 0


def table(args: argparse.Namespace, task: Task, base: StudySettings, fidelities: dict[str, Path], costs: dict) -> str:
    with StudyStore.open(args.out / "full.sqlite", readonly=True) as store:
        best = store.best()
    n = len(base.trial_plan())
    rebuilt, noisy = bootstrap_noise(base, Gains.from_vector(best.gains), best.score)
    labels = ["full", *fidelities]
    exact = {label: first_reach(costs[label]["curve"], best.score * (1 - 1e-12)) for label in labels}
    within = {label: first_reach(costs[label]["curve"], noisy) for label in labels}

    def reach(label: str, reached: dict) -> str:
        r = reached[label]
        if r is None:
            return "not reached"
        saving = "" if label == "full" or reached["full"] is None else f"; {reached['full'][0] / r[0]:.1f}x less time"
        return f"{r[0]:.0f} s / {r[1]} (vector {r[2]}{saving})"

    lines = [
        "# Multi-fidelity against full fidelity",
        "",
        f"`python benchmarks/fidelity.py --task {args.task} --algo {args.algo} --budget {args.budget} --eta {args.eta} "
        f"--min-trials {args.min_trials} --workers {args.workers} --seed {args.seed}` ({costs['started']}): task "
        f"`{task.name}` ({', '.join(task.trajectories)}, {task.duration_s:g} s walks, `{task.perturb}`, "
        f"{n} trials, the same draws for every vector; objective `{base.objective}`), {args.workers} worker processes "
        "on the shared 2-core host (a Firecracker/KVM guest, Python 3.11, other jobs running beside it).",
        "",
        f"Full-fidelity best: {best.score:.6g} (vector {best.eval_id}; its {n} trials walked again one by one "
        f"score {rebuilt:.6g}). Within its noise: at least {noisy:.6g}, the one-sigma lower bound of its score "
        f"bootstrapped over its {n} trials.",
        "",
        "| fidelity | gain vectors | episodes | simulated s (saving) | worker CPU-s (saving) | best score at all "
        "trials | to the full-fidelity best: wall s / episodes | to within its noise: wall s / episodes |",
        "|---|---|---|---|---|---|---|---|",
    ]
    simulated = {}
    for label in labels:
        result = costs[label]
        path = args.out / "full.sqlite" if label == "full" else fidelities[label]
        with StudyStore.open(path, readonly=True) as store:
            vectors = len(store.asks())
            simulated[label] = sum(t.walked_time_s for trials in store.trials().values() for t in trials)
        lines.append(f"| {label} | {vectors} | {result['curve'][-1][1]} | {simulated[label]:.0f} "
                     f"({simulated['full'] / simulated[label]:.2f}x) | {result['cpu_s']:.0f} "
                     f"({costs['full']['cpu_s'] / result['cpu_s']:.2f}x) | {result['best']:.6g} (vector "
                     f"{result['best_eval']}) | {reach(label, exact)} | {reach(label, within)} |")
    per_s = ", ".join(f"{label} {costs[label]['cpu_s'] / simulated[label]:.3f}" for label in labels)
    lines += ["", "Simulated s: the walked time of every episode (the work, free of the host's load). Worker CPU-s: "
              "`getrusage` of the worker processes, start-up (about 3 CPU-s) included; CPU-s per simulated second: "
              f"{per_s} (the host's load changes it). The 'to reach' columns: wall-clock seconds of the study and "
              "episodes walked when its best score over all trials first reached the target.", ""]
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
