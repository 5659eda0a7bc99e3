"""Time one 20 s episode with the default gains against the physics alone, on one core.

    python benchmarks/bench_episode.py [--robot icub] [--robot-model PATH] [--repeats 3] [--trajectory forward]
                                       [--layers]

The physics-alone run uses the same model, timestep, duration and 10 ms control loop, with the
robot held in its stance by its servos. Figures are medians over the repeats; the ratio is the
median over back-to-back (physics, episode) pairs, with its range, because the speed of a shared
machine drifts by tens of percent between runs. The machine and its load average (other processes
competing for the cores) are printed with them, and the same ratio in CPU time (``process_time``:
what the process itself spent, less sensitive to the processes beside it than the wall clock). Peak memory is the resident set of a fresh process
that builds the robot and runs one evaluation.

``--layers`` then runs three more episodes with a timer around each layer's functions and prints
where a control tick's time goes (microseconds per 10 ms tick, the MPC's 10 Hz solves spread over
the ticks), splitting the MPC and the whole-body QP into their solvers' C code and the Python
around them. The timers add about 0.3 us per call; their total is printed too.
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


def physics_alone(robot, duration_s: float) -> tuple[float, float]:  # noqa: ANN001
    """Wall and CPU seconds of the physics alone: the held pose, same model, timestep and control loop."""
    import mujoco

    data = robot.new_data()
    n_sub = int(round(0.01 / robot.model.opt.timestep))
    hold = robot.stance_qpos[robot.qpos_indices].copy()
    start, cpu_start = time.perf_counter(), time.process_time()
    for _ in range(int(round(duration_s / 0.01))):
        data.ctrl[robot.actuator_indices] = hold
        mujoco.mj_step(robot.model, data, nstep=n_sub)
    return time.perf_counter() - start, time.process_time() - cpu_start


def timed_episode(robot, gains, trajectory: str, duration_s: float):  # noqa: ANN001, ANN201
    """The episode and the CPU time it took (what a study pays on a machine other processes share)."""
    import walktune as w

    cpu_start = time.process_time()
    result = w.simulate(robot, gains, trajectory, duration_s)
    return result, time.process_time() - cpu_start


def layer_costs(robot, gains, trajectory: str, duration_s: float, repeats: int = 3) -> None:  # noqa: ANN001
    """Print the per-tick cost of each layer: timers wrapped around the functions that make it up; beside each,
    its multiple of the physics alone (timed before each episode), so that runs on a host whose speed drifts
    can be compared."""
    import collections
    import functools

    import daqp
    import mujoco
    import osqp

    import walktune as w
    from walktune.control import mpc_adapter, state_estimator, walking_controller, whole_body_qp
    from walktune.planning import plan
    from walktune.simulation import episode

    spent: dict[str, float] = collections.defaultdict(float)
    restore = []

    def timed(owner, name: str, label: str) -> None:  # noqa: ANN001
        original = getattr(owner, name)

        @functools.wraps(original)
        def wrapper(*args, **kwargs):  # noqa: ANN002, ANN003, ANN202
            start = time.perf_counter()
            try:
                return original(*args, **kwargs)
            finally:
                spent[label] += time.perf_counter() - start

        restore.append((owner, name, original))
        setattr(owner, name, wrapper)

    # (owner, function, label); labels that nest are subtracted from their parents below
    for owner, name, label in [
        (episode, "WalkingPlan", "setup"), (episode, "WalkingController", "setup"),
        (episode, "measure", "sensing"), (episode, "_check_fall", "fall check"),
        (walking_controller.WalkingController, "update", "controller"),
        (state_estimator.LipmEstimator, "update", "estimator"), (walking_controller, "anchor_shift", "estimator"),
        (mpc_adapter.MpcLayer, "solve", "mpc"),
        # the compiled solver's own calls (the back-end calls them directly, the osqp.OSQP wrapper calls them too)
        *((osqp.ext_builtin.OSQPSolver, f, "mpc: OSQP") for f in ("update_data_vec", "update_data_mat", "solve",
                                                                 "warm_start")),
        (mpc_adapter.MpcLayer, "reference", "planner lookups"), (plan.WalkingPlan, "feet", "planner lookups"),
        (plan.WalkingPlan, "zmp", "planner lookups"), (plan.WalkingPlan, "arm_swing", "planner lookups"),
        (walking_controller, "zmp_com_velocity", "ZMP-CoM"),
        (whole_body_qp.WholeBodyQP, "step", "qp"), (daqp, "solve", "qp: daqp"),
        *((mujoco, f, "qp: MuJoCo kinematics") for f in ("mj_jacSubtreeCom", "mj_jacSite", "mj_jacBody",
                                                          "mj_integratePos", "mj_kinematics", "mj_comPos")),
    ]:
        timed(owner, name, label)
    walls, physics, alone = [], [], []
    try:
        for _ in range(repeats):
            alone.append(physics_alone(robot, duration_s)[0])
            result = w.simulate(robot, gains, trajectory, duration_s)
            walls.append(result.wall_time_s)
            physics.append(result.timings_s["physics"])
    finally:
        for owner, name, original in reversed(restore):
            setattr(owner, name, original)
    ticks = repeats * int(round(duration_s / 0.01))
    per_tick = {label: 1e6 * value / ticks for label, value in spent.items()}
    per_tick["physics"] = 1e6 * sum(physics) / ticks
    wall = 1e6 * sum(walls) / ticks
    mpc_python = per_tick["mpc"] - per_tick["mpc: OSQP"]
    qp_python = per_tick["qp"] - per_tick["qp: daqp"] - per_tick["qp: MuJoCo kinematics"]
    controller_rest = per_tick["controller"] - sum(per_tick[k] for k in (
        "mpc", "qp", "estimator", "planner lookups", "ZMP-CoM"))
    loop_rest = wall - sum(per_tick[k] for k in ("physics", "controller", "sensing", "fall check", "setup"))
    rows = [("physics (mj_step)", per_tick["physics"]),
            ("MPC: OSQP (C)", per_tick["mpc: OSQP"]), ("MPC: Python (schedule, QP assembly, unpack)", mpc_python),
            ("whole-body QP: daqp (C)", per_tick["qp: daqp"]),
            ("whole-body QP: MuJoCo Jacobians, kinematics (C)", per_tick["qp: MuJoCo kinematics"]),
            ("whole-body QP: Python/numpy", qp_python),
            ("sensing (FT wrenches, ZMP, leg odometry)", per_tick["sensing"]),
            ("estimator (anchor, fusion, Kalman)", per_tick["estimator"]),
            ("planner lookups (feet, ZMP, MPC reference)", per_tick["planner lookups"]),
            ("ZMP-CoM law", per_tick["ZMP-CoM"]), ("fall check", per_tick["fall check"]),
            ("controller glue", controller_rest), ("episode setup (plan, controller), spread", per_tick["setup"]),
            ("episode loop rest", loop_rest)]
    unit = 1e6 * statistics.median(alone) / (ticks / repeats)  # the physics alone, per tick
    print(f"per-layer cost, {trajectory}, {repeats} instrumented episodes ({wall * ticks / repeats / 1e6:.3f} s "
          f"each): us per 10 ms tick, share, and x the physics alone ({unit:.1f} us per tick)")
    for label, value in rows:
        print(f"  {label:<50s} {value:7.1f} us  ({100 * value / wall:4.1f} %)  {value / unit:5.2f}x")
    print(f"  {'total':<50s} {wall:7.1f} us            {wall / unit:5.2f}x")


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
    parser.add_argument("--trajectory", default="forward")
    parser.add_argument("--layers", action="store_true", help="then time each layer (instrumented episodes)")
    args = parser.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})  # one core

    import walktune as w

    robot = w.load_robot(args.robot, args.robot_model)
    gains = w.Gains.default()
    w.simulate(robot, gains, args.trajectory, 2.0)  # warm caches and imports
    load_before = os.getloadavg()[0]
    episodes, physics, cpu_pairs = [], [], []
    for _ in range(args.repeats):
        physics_wall, physics_cpu = physics_alone(robot, args.duration)
        episode, episode_cpu = timed_episode(robot, gains, args.trajectory, args.duration)
        physics.append(physics_wall)
        episodes.append(episode)
        cpu_pairs.append((episode_cpu, physics_cpu))
    load_after = os.getloadavg()[0]
    result = min(episodes, key=lambda r: abs(r.wall_time_s - statistics.median(e.wall_time_s for e in episodes)))
    episode_s = statistics.median(e.wall_time_s for e in episodes)
    physics_s = statistics.median(physics)
    # each episode against the physics run just before it: the machine's speed drifts between runs
    pair_ratios = sorted(e.wall_time_s / p for e, p in zip(episodes, physics))
    parts = result.timings_s
    cpu = next((line.split(":", 1)[1].strip() for line in open("/proc/cpuinfo") if line.startswith("model name")),
               platform.processor()) if os.path.exists("/proc/cpuinfo") else platform.processor()
    print(f"machine: {cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, run on 1 core")
    print(f"load average (1 min): {load_before:.1f} before, {load_after:.1f} after, on {os.cpu_count()} cores")
    print(f"robot {robot.name}, trajectory {args.trajectory}, timestep {robot.timestep_s * 1e3:g} ms, {args.duration:g} s episode, "
          f"success={result.success}, walked {result.walked_time_s:g} s")
    print(f"episode (default gains)   : {episode_s:.3f} s wall  ({args.duration / episode_s:.1f}x real time)")
    print(f"physics alone (held pose) : {physics_s:.3f} s wall")
    print(f"ratio episode / physics   : {statistics.median(pair_ratios):.2f}  (median of {len(pair_ratios)} "
          f"back-to-back pairs; range {pair_ratios[0]:.2f}-{pair_ratios[-1]:.2f})")
    cpu_ratios = sorted(e / p for e, p in cpu_pairs)
    print(f"same in CPU time          : {statistics.median(cpu_ratios):.2f}  (episode "
          f"{statistics.median(e for e, _ in cpu_pairs):.3f} s, physics {statistics.median(p for _, p in cpu_pairs):.3f} s; "
          f"range {cpu_ratios[0]:.2f}-{cpu_ratios[-1]:.2f})")
    for name in ("physics", "mpc", "qp"):
        print(f"  share {name:<8}: {parts.get(name, 0.0):.3f} s  ({100 * parts.get(name, 0.0) / result.wall_time_s:.0f} %)")
    rest = result.wall_time_s - sum(parts.values())
    print(f"  share other   : {rest:.3f} s  ({100 * rest / result.wall_time_s:.0f} %)  (planner, sensing, ZMP-CoM, checks)")
    print(f"peak memory of an evaluation process: {peak_memory_mb(args.robot, args.robot_model, args.duration):.0f} MB")
    if args.layers:
        layer_costs(robot, gains, args.trajectory, args.duration)


if __name__ == "__main__":
    main()
