"""How the OSQP back-end of the centroidal MPC is set up, measured on the QPs of a real walk.

    python benchmarks/bench_mpc_osqp.py [--robot icub] [--repeats 3]

Records the 200 QPs that the MPC solves during a 20 s forward walk with the default gains, then
replays them, in order, through variants of ``OsqpBackend``: with or without the twin equality rows
that keep OSQP's constraint types fixed (one KKT factorisation per solve instead of two when a foot
lifts or lands), with OSQP's own warm start or the previous solution shifted one knot, and with
OSQP's default 10 passes of Ruiz equilibration (redone at every matrix update) or 2. Each
variant reports ms per solve (median over the repeats, update + solve), OSQP iterations, and how far
its knot-0 foot forces are from a tight solve (eps 1e-7) of the same QP. Run on one core.
"""

from __future__ import annotations

import argparse
import copy
import os
import platform
import statistics
import time

import numpy as np

os.environ.setdefault("OMP_NUM_THREADS", "1")


def record(robot_name: str) -> list:
    import walktune as w
    from walktune.control import mpc_qp_backends

    recorded = []
    original = mpc_qp_backends.OsqpBackend.solve

    def recording(self, data):  # noqa: ANN001
        recorded.append(copy.deepcopy(data))
        return original(self, data)

    mpc_qp_backends.OsqpBackend.solve = recording
    try:
        w.simulate(w.load_robot(robot_name), w.Gains.default(), "forward", 20.0)
    finally:
        mpc_qp_backends.OsqpBackend.solve = original
    return recorded


def replay(problems: list, settings, **flags) -> tuple[float, float, np.ndarray]:  # noqa: ANN001
    from walktune.control.mpc_qp_backends import OsqpBackend

    backend = OsqpBackend(settings, **flags)
    times, iterations, forces = [], [], []
    for problem in problems:
        # a fresh copy: OSQP's wrapper re-points the .data of the matrices it was set up with at every update
        data = copy.deepcopy(problem)
        start = time.perf_counter()
        result = backend.solve(data)
        times.append(time.perf_counter() - start)
        iterations.append(result.iterations)
        forces.append(result.x[:24].reshape(2, 4, 3).sum(axis=1))
    return float(np.mean(times[1:])), float(np.median(iterations)), np.array(forces)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="icub")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    from dataclasses import replace

    from walktune.control.centroidal_mpc import MpcSettings

    import walktune as w

    problems = record(args.robot)
    settings = MpcSettings()
    f_nom = w.load_robot(args.robot).mass_kg * 9.81 / 8.0  # the QP's force unit
    _, _, tight = replay(problems, replace(settings, eps_abs=1e-7, max_iterations=100000), shifted_warm_start=False)
    default_scaling = replace(settings, osqp_scaling_iterations=10)  # OSQP's own default
    variants = [
        ("plain (OSQP warm start, types switch)", default_scaling, dict(fixed_types=False, shifted_warm_start=False)),
        ("fixed constraint types", default_scaling, dict(fixed_types=True, shifted_warm_start=False)),
        ("shifted warm start", default_scaling, dict(fixed_types=False, shifted_warm_start=True)),
        ("both", default_scaling, {}),
        ("both + 2 Ruiz passes (the product)", settings, {}),
    ]
    print(f"machine: {platform.processor() or platform.machine()}, Python {platform.python_version()}, 1 core; "
          f"{len(problems)} QPs of a 20 s walk on {args.robot}")
    print(f"{'variant':40s} {'ms/solve':>9s} {'iter':>5s}  knot-0 foot force vs tight solve: median / 99th pct / max N")
    for name, variant_settings, flags in variants:
        runs = [replay(problems, variant_settings, **flags) for _ in range(args.repeats)]
        ms = statistics.median(r[0] for r in runs) * 1e3
        error = np.abs(runs[0][2] - tight).max(axis=(1, 2)) * f_nom
        print(f"{name:40s} {ms:9.2f} {runs[0][1]:5.0f}  {np.median(error):.3f} / {np.percentile(error, 99):.2f} / "
              f"{error.max():.2f} (solve {int(error.argmax())})")

if __name__ == "__main__":
    main()
