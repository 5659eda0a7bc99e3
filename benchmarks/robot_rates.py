"""Do gains tuned at walktune's 100 Hz control / 10 Hz MPC still walk at the real robot's rates?

    python benchmarks/robot_rates.py [--ergocub-model PATH] [--census N] [--out docs/deploy/rates.json]

Walks every shipped gain set on its rung twice, at ``rates="default"`` and ``rates="robot"`` (the profile's
``controller.robot_rates``: iCub 500 Hz / 10 Hz, ergoCub 500 Hz / 20 Hz), serially in this process, and prints a
markdown table: walked time, mean torque norm, CoM tracking, and the CPU-time ratio of the walk (robot / default;
CPU time rather than wall time, which a loaded host inflates). A short
warm-up walk first loads the compiled kernels, so no row pays for them. ``--census N`` adds N random Table I
vectors (seeds 0..N-1) on forward and walk-0.25 at both rates. Not a timing benchmark of the machine: the ratio
is what matters, both walks of a row run back to back on the same load.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import walktune as wt

SHIPPED = (  # (robot, gains, rung): each set on the rung it was tuned for, and the defaults on the paper's walk
    ("icub", "default", "forward"),
    ("icub", "icub-walk-0.1", "walk-0.1"),
    ("icub", "icub-walk-0.2", "walk-0.2"),
    ("icub", "icub-walk-0.25", "walk-0.25"),
    ("icub", "icub-walk-0.3", "walk-0.3"),
    ("icub", "icub-walk-0.35", "walk-0.35"),
    ("icub", "icub-turn-0.1", "turn-0.1"),
    ("icub", "icub-walk-0.4", "walk-0.4"),
    ("ergocub", "ergocub-walk-0.2", "walk-0.2"),
)


def walk(robot: wt.Robot, gains: wt.Gains, rung: str, rates: str) -> dict:
    start, cpu = time.perf_counter(), time.process_time()
    result = wt.simulate(robot, gains, trajectory=rung, rates=rates)
    return {"cpu_s": time.process_time() - cpu, "success": result.success, "walked_s": result.walked_time_s, "torque_nm": result.mean_torque_norm_nm,
            "tracking_m": result.com_tracking_rms_m, "distance_m": result.distance_m,
            "wall_s": time.perf_counter() - start, "failure": result.failure_detail}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ergocub-model", default=None)
    parser.add_argument("--census", type=int, default=0)
    parser.add_argument("--only", default=None, help="comma-separated robots to run (icub, ergocub)")
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    robots: dict[str, wt.Robot] = {}
    rows = []
    cases = [c for c in SHIPPED if args.only is None or c[0] in args.only.split(",")]
    if args.census:
        cases += [("icub", f"random:{seed}", rung) for rung in ("forward", "walk-0.25") for seed in range(args.census)]
    for robot_name, gains_name, rung in cases:
        if robot_name not in robots:
            robots[robot_name] = wt.load_robot(robot_name, robot_model=args.ergocub_model if robot_name == "ergocub" else None)
            wt.simulate(robots[robot_name], wt.Gains.default(), "forward", duration_s=2.5)  # load the kernels
            wt.simulate(robots[robot_name], wt.Gains.default(), "forward", duration_s=2.5, rates="robot")
        _, gains = wt.gains.resolve_gains(gains_name)
        row = {"robot": robot_name, "gains": gains_name, "rung": rung,
               "default": walk(robots[robot_name], gains, rung, "default"),
               "robot_rates": walk(robots[robot_name], gains, rung, "robot")}
        rows.append(row)
        print(json.dumps(row), flush=True)
    print("\n| robot | gains | rung | walked s (100/10 Hz -> robot) | torque N m | CoM tracking mm | CPU-time ratio |")
    print("|---|---|---|---|---|---|---|")
    for row in rows:
        a, b = row["default"], row["robot_rates"]
        print(f"| {row['robot']} | `{row['gains']}` | {row['rung']} | {a['walked_s']:.2f} -> {b['walked_s']:.2f} | "
              f"{a['torque_nm']:.1f} -> {b['torque_nm']:.1f} | {1000 * a['tracking_m']:.1f} -> {1000 * b['tracking_m']:.1f} | "
              f"{b['cpu_s'] / a['cpu_s']:.1f}x |")
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(rows, indent=1) + "\n")


if __name__ == "__main__":
    main()
