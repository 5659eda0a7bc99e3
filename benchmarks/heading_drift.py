"""How far the feet turn and the walk strays on a straight gait: the default gains (or ``--gains``) on the nominal
model and on the verdict's held-out draws of the error model; per walk its largest foot heading, the heading a
second before its end and how far the left foot ends from its plan.

Without the heading loop (``--heading-loop``, ``control.heading_loop``) the whole-body QP's model keeps its feet on
the plan, and a foot that turns on the floor turns every later step with it (the QP's torso and pelvis tasks read
the IMU, the feet do not). This measures how much that is on a gait, and whether the falls go with it.

    python benchmarks/heading_drift.py --trajectory benchmarks/walks/edge-0.3-0.1-0.44.yaml \\
        --out docs/results/heading-drift/edge-0.3-0.1-0.44.json
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from multiprocessing import Pool
from pathlib import Path

import mujoco
import numpy as np

from walktune.control.measurement import sole_yaw_rad
from walktune.control.walking_controller import ControllerSettings
from walktune.gains import Gains
from walktune.planning.trajectory import load_trajectory
from walktune.robot import load_robot
from walktune.simulation.episode import simulate
from walktune.simulation.error_model import REAL_ROBOT
from walktune.simulation.perturbations import Perturbation, PerturbationSpec
from walktune.validation.verdict import verdict_seeds

_ARGS: dict = {}


def _walk(draw: int) -> dict:
    robot = load_robot(_ARGS["robot"])
    trajectory = load_trajectory(_ARGS["trajectory"])
    perturbation = None
    if draw >= 0:
        seed = verdict_seeds(_ARGS["trials"], 0)[draw]
        perturbation = Perturbation.draw(str(PerturbationSpec.parse(REAL_ROBOT)), robot, trajectory,
                                         trajectory.duration_s, seed)
    gains = Gains.default() if _ARGS["gains"] is None else Gains.load(_ARGS["gains"], box="wide")
    settings = ControllerSettings.for_robot(robot)
    if _ARGS["heading_loop"] is not None:
        settings = dataclasses.replace(settings, heading_loop=_ARGS["heading_loop"] == "on")
    result = simulate(robot, gains, trajectory, log_signals=True, perturbation=perturbation, settings=settings)
    log = result.signals
    model, data = robot.model, mujoco.MjData(robot.model)
    headings = []
    for qpos in log["qpos"][::10]:  # every 0.1 s
        data.qpos[:] = qpos
        mujoco.mj_kinematics(model, data)
        headings.append(np.degrees(sole_yaw_rad(data.site_xmat[robot.foot_site_ids])))
    headings = np.array(headings)
    before = max(0, len(headings) - 11)  # a second before the end (the fall itself turns the robot)
    off = np.linalg.norm(log["left_foot_m"][-1, :2] - log["left_foot_ref_m"][-1, :2])
    return {"draw": draw, "walked": bool(result.success), "walked_time_s": round(result.walked_time_s, 2),
            "failure": result.failure.value, "max_foot_heading_deg": round(float(np.abs(headings).max()), 1),
            "foot_heading_1s_before_end_deg": round(float(headings[before].mean()), 1),
            "left_foot_off_plan_m": round(float(off), 2)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--trajectory", required=True)
    parser.add_argument("--robot", default="icub")
    parser.add_argument("--gains", type=Path, default=None, help="a gains file (default: the default gains)")
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("--heading-loop", choices=("on", "off"),
                        help="the heading loop (control.heading_loop) on or off; default: as the robot's profile says")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    _ARGS.update(vars(args))
    with Pool(args.workers, initializer=_ARGS.update, initargs=(vars(args),)) as pool:
        rows = pool.map(_walk, range(-1, args.trials))
    for row in rows:
        print(row, flush=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"trajectory": args.trajectory, "robot": args.robot,
                                    "gains": None if args.gains is None else str(args.gains),
                                    "heading_loop": args.heading_loop or "as the profile", "walks": rows}, indent=1))


if __name__ == "__main__":
    main()
