"""Robust by default, measured: on gaits beyond the default gains' envelope, a robust `walktune tune` (its
defaults) against a `--nominal` one of the same budget, both judged on the same held-out draws.

For each gait: `walktune tune --trajectory GAIT --budget B` and the same with `--nominal`, each in its own
process (CPU-seconds: the tune process and its workers, from the kernel's rusage), then both best gain sets
and the defaults on the same N held-out draws of the real robot's error model (``validation.verdict``).

    python benchmarks/robust_tuning.py --gaits walk-0.4,benchmarks/walks/walk-0.33-long.yaml --budget 150 \\
        --out-dir docs/results/robust-by-default

Writes ``results.json`` and ``README.md`` (a table) into ``--out-dir``; state the host's load with the figures.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

from walktune.gains import Gains
from walktune.storage import StudyStore
from walktune.validation.summary import wilson_interval


def _tune(gait: str, budget: int, study: Path, nominal: bool, workers: int, seed: int, robot: str = "icub") -> dict:
    for suffix in ("", ".best.yaml", ".lock", "-wal", "-shm"):
        Path(str(study) + suffix).unlink(missing_ok=True)
    command = [sys.executable, "-c", "from walktune.cli.main import app; app()", "tune", "--trajectory", gait,
               "--budget", str(budget), "--study", str(study), "--workers", str(workers), "--seed", str(seed),
               "--verdict-trials", "0", "--robot", robot]
    if nominal:
        command.append("--nominal")
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        raise SystemExit(f"tune failed ({done.returncode}): {done.stderr.strip()[-500:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    with StudyStore.open(study, readonly=True) as store:
        best = store.best()
        frame = store.evaluations()
    first = frame[frame["success"]]
    # the gains the tune reports (its best file): with multi-fidelity the best over all K draws, not store.best()
    best_gains = Gains.load(Path(str(study) + ".best.yaml"), box="wide").to_vector()
    return {"study": str(study), "cpu_s": round(cpu, 1), "wall_s": round(wall, 1), "best_score": best.score,
            "best_gains": [float(v) for v in best_gains], "first_complete_eval": int(first["eval_id"].min()) if len(first) else None,
            "stdout": done.stdout.strip().splitlines()[-4:]}


def _verdict(gait: str, gains: dict[str, list[float]], trials: int, workers: int,
             robot: str = "icub") -> dict[str, dict]:
    """Every gain set and the defaults on the same held-out draws."""
    from walktune.execution.evaluation import EvaluationSpec
    from walktune.tasks.robust_default import error_model_text
    from walktune.validation.verdict import held_out_verdict

    spec = EvaluationSpec(robot=robot, trajectory=gait, duration_s=20.0, trials=8, trials_perturb=error_model_text())
    out = {}
    cache: dict = {}
    for name, vector in gains.items():
        v = held_out_verdict(spec, Gains.from_vector(vector), trials=trials, workers=workers, defaults_cache=cache)
        out[name] = {"walked": v.best_walked, "trials": v.trials, "walked_time_mean_s": v.best_walked_time_mean_s}
        out["default"] = {"walked": v.default_walked, "trials": v.trials,
                          "walked_time_mean_s": v.default_walked_time_mean_s}
    return out


def _heading_loop_profile(folder: Path, on: bool) -> Path:
    """iCub's built-in profile with ``controller.heading_loop`` set to ``on`` (the one line changed), as a file."""
    from importlib import resources

    text = (resources.files("walktune.robot") / "profiles" / "icub.yaml").read_text()
    lines = {flag: f"  heading_loop: {'true' if flag else 'false'}\n" for flag in (True, False)}
    if lines[True] not in text and lines[False] not in text:
        raise SystemExit("iCub's profile has no 'heading_loop: true/false' line to switch")
    path = folder / f"icub-heading-loop-{'on' if on else 'off'}.yaml"
    path.write_text(text.replace(lines[not on], lines[on]))
    return path.resolve()


def _ci(walked: int, n: int) -> str:
    lo, hi = wilson_interval(walked, n)
    return f"{lo:.0%}-{hi:.0%}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--gaits", default="walk-0.4")
    parser.add_argument("--budget", type=int, default=150)
    parser.add_argument("--trials", type=int, default=20, help="held-out draws")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out-dir", dest="out", type=Path, default=Path("docs/results/robust-by-default"))
    parser.add_argument("--modes", default="robust,nominal", help="which tunes: robust, nominal or both (another "
                        "seed of the robust tune alone, say)")
    parser.add_argument("--robot", default="icub", help="the robot (a built-in name or a profile file), as for "
                        "`walktune tune --robot`; ergoCub needs WALKTUNE_ERGOCUB_MODEL")
    parser.add_argument("--heading-loop", choices=("on", "off"), help="iCub with the heading loop on or off "
                        "(control.heading_loop; default: as its profile says): a copy of its profile in --out-dir")
    args = parser.parse_args()
    modes = tuple(m for m in ("robust", "nominal") if m in args.modes.split(","))
    if not modes or set(args.modes.split(",")) - set(modes):
        raise SystemExit(f"--modes takes robust, nominal or both, got {args.modes!r}")
    args.out.mkdir(parents=True, exist_ok=True)
    robot = args.robot
    if args.heading_loop:
        if robot != "icub":
            raise SystemExit("--heading-loop switches iCub's profile; give it without --robot")
        robot = str(_heading_loop_profile(args.out, args.heading_loop == "on"))
    results_file = args.out / "results.json"
    results = json.loads(results_file.read_text()) if results_file.is_file() else {}
    for gait in args.gaits.split(","):
        name = Path(gait).stem if gait.endswith((".yaml", ".yml")) else gait
        if name in results:
            continue
        row: dict = {"gait": gait, "budget": args.budget, "load_before": os.getloadavg()[0]}
        for mode in modes:
            row[mode] = _tune(gait, args.budget, args.out / f"{name}-{mode}.sqlite", mode == "nominal",
                              args.workers, args.seed, robot)
            print(f"{name} {mode}: {row[mode]['cpu_s']} CPU-s, best {row[mode]['best_score']:.4g}", flush=True)
        row["verdict"] = _verdict(gait, {m: row[m]["best_gains"] for m in modes}, args.trials,
                                  args.workers, robot)
        row["load_after"] = os.getloadavg()[0]
        print(f"{name} verdict: {row['verdict']}", flush=True)
        results[name] = row
        results_file.write_text(json.dumps(results, indent=1))
    lines = ["| gait | robust tune: held-out walked (95 % CI) | nominal tune | defaults | CPU-s robust / nominal | ratio |",
             "|---|---|---|---|---|---|"]
    for name, row in results.items():
        v = row["verdict"]
        cells = [f"{v[m]['walked']}/{v[m]['trials']} ({_ci(v[m]['walked'], v[m]['trials'])})" if m in v else "-"
                 for m in ("robust", "nominal", "default")]
        cpu = [f"{row[m]['cpu_s']:.0f}" if m in row else "-" for m in ("robust", "nominal")]
        ratio = f"{row['robust']['cpu_s'] / row['nominal']['cpu_s']:.2f}" if "robust" in row and "nominal" in row else "-"
        lines.append(f"| {name} | {' | '.join(cells)} | {' / '.join(cpu)} | {ratio} |")
    (args.out / "README.md").write_text("# Robust by default, measured\n\n"
                                        f"{Path(robot).stem}, budget {args.budget} gain vectors per tune, {args.trials} "
                                        "held-out draws of the real robot's error model (`benchmarks/robust_tuning.py`)."
                                        "\n\n"
                                        + "\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
