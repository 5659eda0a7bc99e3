"""Every shipped tuned gain set through the held-out verdict: on its own rung, N fresh draws of the real robot's
error model, beside the default gains on the same draws (``validation.verdict``).

    python benchmarks/verdict_shipped.py --trials 20 --out-dir docs/results/verdict-shipped

The rung is the trajectory named in the set's name (``icub-walk-0.3`` walks ``walk-0.3``); ergoCub sets need
``--ergocub-model`` (skipped without it). Writes ``results.json`` and ``README.md``.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

from walktune.execution.evaluation import EvaluationSpec
from walktune.gains import Gains, tuned_gains_names
from walktune.tasks.robust_default import error_model_text
from walktune.validation.summary import wilson_interval
from walktune.validation.verdict import ROBUST_SHARE, held_out_verdict


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--ergocub-model", default=None)
    parser.add_argument("--names", default=None, help="comma-separated subset of the shipped sets")
    parser.add_argument("--out-dir", dest="out", type=Path, default=Path("docs/results/verdict-shipped"))
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    results_file = args.out / "results.json"
    results = json.loads(results_file.read_text()) if results_file.is_file() else {}
    names = args.names.split(",") if args.names else tuned_gains_names()
    for name in names:
        robot, _, trajectory = name.partition("-")
        if name in results or (robot == "ergocub" and not args.ergocub_model):
            continue
        spec = EvaluationSpec(robot=robot, robot_model=args.ergocub_model if robot == "ergocub" else None,
                              trajectory=trajectory, duration_s=20.0)
        v = held_out_verdict(spec, Gains.named(name), trials=args.trials, perturb=error_model_text(),
                             workers=args.workers)
        results[name] = {"trajectory": trajectory, **v.to_dict(), "load": os.getloadavg()[0]}
        results_file.write_text(json.dumps(results, indent=1))
        print(f"{name} on {trajectory}: {v.line()}", flush=True)
    lines = ["| set | rung | set walks (95 % CI) | defaults walk | robust (>= 80 %) |", "|---|---|---|---|---|"]
    for name, r in results.items():
        lo, hi = wilson_interval(r["best_walked"], r["trials"])
        robust = r["best_walked"] >= ROBUST_SHARE * r["trials"]
        lines.append(f"| `{name}` | {r['trajectory']} | {r['best_walked']}/{r['trials']} ({lo:.0%}-{hi:.0%}) | "
                     f"{r['default_walked']}/{r['trials']} | {'yes' if robust else '**no**'} |")
    (args.out / "README.md").write_text("# The shipped gain sets through the held-out verdict\n\n"
                                        f"{args.trials} fresh draws of the real robot's error model on each set's "
                                        "rung (`benchmarks/verdict_shipped.py`).\n\n" + "\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
