"""The gains the real robots run today, imported and walked in simulation, with Fig.-5 tracking figures.

    python benchmarks/deployed_walks.py --ergocub-model PATH [--out-dir docs/deploy]

Imports ergoCubSN001's dnn-mpc-walking gains and iCubGenova09's centroidal-mpc-walking gains from the fixture
config files (tests/fixtures/stacks: the deployed values as facts) with ``walktune.deploy.import_gains`` (the
wide box), walks each on its robot on ``forward`` and ``walk-0.2`` at walktune's default rates and at the robot's
(``rates="robot"``), and draws the default-rate walks' tracking (CoM, ZMP, angular momentum, foot forces).
Prints one JSON line per walk and a markdown table.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import walktune as wt
from walktune.deploy import import_gains
from walktune.reports.tracking import compute_tracking, plot_tracking

FIXTURES = Path(__file__).resolve().parents[1] / "tests" / "fixtures" / "stacks"
CASES = (("ergocub", "blf-dnn-mpc", "ergoCubSN001"), ("icub", "blf-centroidal-mpc", "iCubGenova09"))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ergocub-model", default=None)
    parser.add_argument("--out-dir", dest="out", type=Path, default=Path("docs/deploy"))
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    rows = []
    for robot_name, fmt, serial in CASES:
        robot = wt.load_robot(robot_name, robot_model=args.ergocub_model if robot_name == "ergocub" else None)
        report = import_gains([FIXTURES / fmt / serial], fmt)
        for trajectory in ("forward", "walk-0.2"):
            for rates in ("default", "robot"):
                start = time.process_time()
                result = wt.simulate(robot, report.gains, trajectory, rates=rates, log_signals=rates == "default")
                row = {"robot": robot_name, "gains": f"{serial} ({fmt})", "trajectory": trajectory, "rates": rates,
                       "success": result.success, "walked_s": result.walked_time_s,
                       "torque_nm": round(result.mean_torque_norm_nm, 2),
                       "tracking_mm": round(1000 * result.com_tracking_rms_m, 2), "failure": result.failure_detail,
                       "cpu_s": round(time.process_time() - start, 2),
                       "from_defaults": sorted(report.from_base), "outside_table_i": list(report.outside_table_i)}
                rows.append(row)
                print(json.dumps(row), flush=True)
                if rates == "default":
                    title = f"{serial}'s deployed gains ({fmt}), {robot_name}, {trajectory}, 100/10 Hz"
                    data = compute_tracking([result.signals], [serial], (6.0, 11.0), title)
                    plot_tracking(data, args.out / f"deployed-{serial}-{trajectory}.png", formats=("png",), dpi=80)
    print("\n| robot | deployed gains | walk | 100/10 Hz: walked s, torque N m, tracking mm | robot rates: the same |")
    print("|---|---|---|---|---|")
    for a, b in zip(rows[::2], rows[1::2]):
        print(f"| {a['robot']} | {a['gains']} | {a['trajectory']} | {a['walked_s']:.2f}, {a['torque_nm']:.1f}, "
              f"{a['tracking_mm']:.1f} {a['failure']} | {b['walked_s']:.2f}, {b['torque_nm']:.1f}, {b['tracking_mm']:.1f} "
              f"{b['failure']} |")
    (args.out / "deployed.json").write_text(json.dumps(rows, indent=1) + "\n")


if __name__ == "__main__":
    main()
