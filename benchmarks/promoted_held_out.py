"""Could a better pick have saved a robust tune? Every promoted gain vector of a robust study walks the held-out
verdict's draws.

A robust tune reports the best of its top rung (8 study draws). Where that best walks few held-out draws, either the
pick was unlucky (a vector the search met walks more of them) or the search met nothing robust. This walks the
study's vectors that reached the second rung (4 draws or more; at most ``--cap`` of them, the most trials and the
best scores first) on the same ``--trials`` held-out draws as ``validation.verdict`` and writes, per vector, its
study draws and its held-out ones.

    python benchmarks/promoted_held_out.py docs/results/robust-by-default-swing/edge-0.3-0.2-0.44-robust.sqlite \\
        --out docs/results/robust-by-default-swing/edge-0.3-0.2-0.44-promoted.json
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

from walktune.execution.evaluation import worker_context
from walktune.simulation.perturbations import Perturbation
from walktune.storage import StudyStore
from walktune.tuning.study import stored_settings
from walktune.validation.run import run_walks
from walktune.validation.verdict import verdict_perturbation, verdict_seeds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("study", type=Path)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--cap", type=int, default=16)
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    with StudyStore.open(args.study, readonly=True) as store:
        settings = stored_settings(store)
        records = {r.eval_id: r for r in store.records()}
        trials = store.trials()
    promoted = sorted(((len(ts), sum(t.success for t in ts), records[e].score, e) for e, ts in trials.items()
                       if len(ts) >= 4), reverse=True)[: args.cap]
    spec = settings.evaluation_spec()
    perturb = verdict_perturbation(spec.trials, spec.trials_perturb)
    walk_spec = dataclasses.replace(spec, trials=0, extra_trajectories=(), log_signals=False)
    context = worker_context(walk_spec)
    draws = [Perturbation.draw(perturb, context.robot, context.trajectory, spec.duration_s, seed)
             for seed in verdict_seeds(args.trials, settings.trials_seed)]
    walks = [(tuple(map(float, records[e].gains)), draw) for (*_, e) in promoted for draw in draws]
    results = run_walks(walk_spec, walks, "process", args.workers, None, label="promoted vectors")
    rows = []
    for i, (n, walked, _, e) in enumerate(promoted):
        held_out = [bool(r.success) for r in results[i * args.trials:(i + 1) * args.trials]]
        rows.append({"eval_id": e, "study_trials": n, "study_walked": walked,
                     "study": [bool(t.success) for t in sorted(trials[e], key=lambda t: t.trial)],
                     "held_out_walked": sum(held_out), "held_out": held_out})
        print(f"evaluation {e}: study {walked}/{n}, held out {sum(held_out)}/{args.trials}", flush=True)
    args.out.write_text(json.dumps({"study": str(args.study), "trials": args.trials, "vectors": rows}, indent=1))


if __name__ == "__main__":
    main()
