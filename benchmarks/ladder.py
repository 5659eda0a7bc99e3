"""The speed ladder: the default gains on every built-in walk and the two fastest benchmark gaits, per robot.

    python benchmarks/ladder.py [--robots icub,ergocub] [--out docs/envelope/ladder.csv]

One 20 s walk per trajectory and robot, nominal model. Speed: the CoM's distance over the walking phase (first
lift-off to last touch-down), for complete walks; a fall is given with its time. Both end with how far the CoM
is from the plan's at the last tick. ergoCub's model comes from
``WALKTUNE_ERGOCUB_MODEL`` (its column is left empty without it). Feeds ``scripts/pages/envelope.py``.
"""

from __future__ import annotations

import argparse
import csv
import os
import sys
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from envelope import walking_time_s  # noqa: E402 - beside this script: the grid's definition of the walking phase
from walktune import Gains, WalktuneError, load_robot, load_trajectory, simulate  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
LADDER = ("forward", "walk-0.1", "walk-0.2", "walk-0.25", "walk-0.3", "walk-0.35", "walk-0.4", "walk-0.45",
          "turn-0.1", "stride-0.40", "stride-0.44", "benchmarks/walks/walk-0.5-long.yaml",
          "benchmarks/walks/walk-0.55-long.yaml", "benchmarks/walks/walk-0.6-long.yaml")


def _off_plan_m(result) -> float:
    """The CoM's horizontal distance from the plan's CoM at the walk's last tick [m]: a walk can last 20 s and
    still end beside its path (a foot that slips moves the rest of the walk, which the controller cannot see: it
    measures from its feet)."""
    signals = result.signals
    return float(np.linalg.norm(signals["com_m"][-1, :2] - signals["com_ref_m"][-1, :2]))


def _cell(robot, spec) -> str:
    result = simulate(robot, Gains.default(), spec, log_signals=True)
    off = f"{_off_plan_m(result):.2f} m off its plan"
    if not result.success:
        return f"falls at {result.walked_time_s:.1f} s, {off}"
    return f"20 s, {result.distance_m / walking_time_s(spec):.3f} m/s, {off}"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--robots", default="icub,ergocub")
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "envelope" / "ladder.csv")
    args = parser.parse_args()
    robots = {}
    for name in args.robots.split(","):
        try:
            robots[name] = load_robot(name)
        except WalktuneError as exc:
            print(f"{name}: skipped ({exc})", file=sys.stderr)
    rows = []
    for trajectory in LADDER:
        spec = load_trajectory(str(ROOT / trajectory) if trajectory.endswith(".yaml") else trajectory)
        row = {"trajectory": Path(trajectory).stem if trajectory.endswith(".yaml") else trajectory,
               "swing_s": spec.swing_s, "double_support_s": spec.double_support_s, "stride_m": spec.stride_m}
        for name in args.robots.split(","):
            row[name] = _cell(robots[name], spec) if name in robots else ""
        print(row, flush=True)
        rows.append(row)
    with args.out.open("w", newline="", encoding="utf-8") as stream:
        writer = csv.DictWriter(stream, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
