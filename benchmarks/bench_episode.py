"""Time one 20 s episode with the default gains against the physics alone, on one core.

    python benchmarks/bench_episode.py [--robot icub] [--robot-model PATH] [--repeats 3]

The physics-alone run uses the same model, timestep, duration and 10 ms control loop, with the
robot held in its stance by its servos. Figures are medians over the repeats; the ratio is the
median over back-to-back (physics, episode) pairs, with its range, because the speed of a shared
machine drifts by tens of percent between runs. The machine is printed with them. Peak memory is the resident set of a fresh process that builds the robot and
runs one evaluation.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import subprocess
import sys
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


def physics_alone(robot, duration_s: float) -> float:  # noqa: ANN001
    import mujoco

    data = robot.new_data()
    n_sub = int(round(0.01 / robot.model.opt.timestep))
    hold = robot.stance_qpos[robot.qpos_indices].copy()
    start = time.perf_counter()
    for _ in range(int(round(duration_s / 0.01))):
        data.ctrl[robot.actuator_indices] = hold
        mujoco.mj_step(robot.model, data, nstep=n_sub)
    return time.perf_counter() - start


def peak_memory_mb(robot: str, robot_model: str | None, duration: float) -> float:
    code = (
        "import resource, walktune as w;"
        f"r = w.load_robot({robot!r}, {robot_model!r});"
        f"w.simulate(r, w.Gains.default(), 'forward', {duration});"
        "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="icub")
    parser.add_argument("--robot-model", default=None)
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})  # one core

    import walktune as w

    robot = w.load_robot(args.robot, args.robot_model)
    gains = w.Gains.default()
    w.simulate(robot, gains, "forward", 2.0)  # warm caches and imports
    episodes, physics = [], []
    for _ in range(args.repeats):
        physics.append(physics_alone(robot, args.duration))
        episodes.append(w.simulate(robot, gains, "forward", args.duration))
    result = min(episodes, key=lambda r: abs(r.wall_time_s - statistics.median(e.wall_time_s for e in episodes)))
    episode_s = statistics.median(e.wall_time_s for e in episodes)
    physics_s = statistics.median(physics)
    # each episode against the physics run just before it: the machine's speed drifts between runs
    pair_ratios = sorted(e.wall_time_s / p for e, p in zip(episodes, physics))
    parts = result.timings_s
    cpu = next((line.split(":", 1)[1].strip() for line in open("/proc/cpuinfo") if line.startswith("model name")),
               platform.processor()) if os.path.exists("/proc/cpuinfo") else platform.processor()
    print(f"machine: {cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, run on 1 core")
    print(f"robot {robot.name}, timestep {robot.timestep_s * 1e3:g} ms, {args.duration:g} s episode, "
          f"success={result.success}, walked {result.walked_time_s:g} s")
    print(f"episode (default gains)   : {episode_s:.3f} s wall  ({args.duration / episode_s:.1f}x real time)")
    print(f"physics alone (held pose) : {physics_s:.3f} s wall")
    print(f"ratio episode / physics   : {statistics.median(pair_ratios):.2f}  (median of {len(pair_ratios)} "
          f"back-to-back pairs; range {pair_ratios[0]:.2f}-{pair_ratios[-1]:.2f})")
    for name in ("physics", "mpc", "qp"):
        print(f"  share {name:<8}: {parts.get(name, 0.0):.3f} s  ({100 * parts.get(name, 0.0) / result.wall_time_s:.0f} %)")
    rest = result.wall_time_s - sum(parts.values())
    print(f"  share other   : {rest:.3f} s  ({100 * rest / result.wall_time_s:.0f} %)  (planner, sensing, ZMP-CoM, checks)")
    print(f"peak memory of an evaluation process: {peak_memory_mb(args.robot, args.robot_model, args.duration):.0f} MB")


if __name__ == "__main__":
    main()
