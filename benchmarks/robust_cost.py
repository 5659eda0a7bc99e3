"""What a robust tune costs against a nominal one, timed alone: the CPU-seconds of ``robust_tuning.py``'s two tunes
of each gait rerun one after the other on an otherwise idle host, with the simulated seconds each walked.

    python benchmarks/robust_cost.py --gaits benchmarks/walks/edge-0.4-0.6-0.48.yaml \\
        --against docs/results/robust-by-default-swing --out docs/results/robust-cost-alone/cost.json

The tunes are deterministic, so each rerun must end on the best vector the study in ``--against`` holds (checked,
and written down); only the timing changes. CPU-seconds move with the host's load (the first table shared the host
with a census), and the nominal tune's CPU per simulated second is what the ratio divides by, so both are given.
The study files go to a scratch folder; the load average is written before and after each gait.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import tempfile
from pathlib import Path

from walktune.storage import StudyStore

_spec = importlib.util.spec_from_file_location("robust_tuning", Path(__file__).with_name("robust_tuning.py"))
robust_tuning = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(robust_tuning)


def simulated_s(study: str) -> float:
    """Seconds walked by every episode of a study (every trial of a multi-fidelity one)."""
    with StudyStore.open(study, readonly=True) as store:
        trials = store.trials()
        if trials:
            return sum(t.walked_time_s for ts in trials.values() for t in ts)
        return sum(r.walked_time_s for r in store.records())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--gaits", required=True)
    parser.add_argument("--against", type=Path, required=True, help="robust_tuning.py's folder with the same tunes")
    parser.add_argument("--budget", type=int, default=150)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    stored = json.loads((args.against / "results.json").read_text())
    results = json.loads(args.out.read_text()) if args.out.is_file() else {}
    scratch = Path(tempfile.mkdtemp(prefix="robust-cost-"))
    for gait in args.gaits.split(","):
        name = Path(gait).stem if gait.endswith((".yaml", ".yml")) else gait
        if name in results:
            continue
        row: dict = {"gait": gait, "budget": args.budget, "workers": args.workers, "load_before": os.getloadavg()[0]}
        for mode in ("robust", "nominal"):
            tune = robust_tuning._tune(gait, args.budget, scratch / f"{name}-{mode}.sqlite", mode == "nominal",
                                       args.workers, args.seed)
            sim = simulated_s(tune["study"])
            before = stored.get(name, {}).get(mode, {})
            row[mode] = {"cpu_s": tune["cpu_s"], "wall_s": tune["wall_s"], "simulated_s": round(sim, 1),
                         "cpu_per_simulated_s": round(tune["cpu_s"] / sim, 4),
                         "same_best_as_stored": before.get("best_gains") == tune["best_gains"],
                         "stored_cpu_s": before.get("cpu_s")}
            print(f"{name} {mode}: {row[mode]}", flush=True)
        row["ratio"] = round(row["robust"]["cpu_s"] / row["nominal"]["cpu_s"], 2)
        row["load_after"] = os.getloadavg()[0]
        results[name] = row
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(results, indent=1))
    for name, row in results.items():
        print(f"{name}: robust {row['robust']['cpu_s']} / nominal {row['nominal']['cpu_s']} CPU-s = {row['ratio']}x "
              f"(stored {row['robust']['stored_cpu_s']} / {row['nominal']['stored_cpu_s']})")


if __name__ == "__main__":
    main()
