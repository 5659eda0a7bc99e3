"""Benchmark of the centroidal MPC on a synthetic 20 s walk: solver comparison, weight sensitivity, QP vs NLP.

Run: ``python benchmarks/bench_mpc.py [--quick] [--no-nlp]``. Scenario: iCub-like mass 33 kg, 0.2 x 0.1 m soles at
y = +-0.1 m; 2 s standing, 8 steps of 1 s swing + 1 s double support, 0.1 m forward per step (0.2 m per foot),
then standing. The CoM reference is the bounded LIPM response to a ZMP reference that sits on the stance foot in
single support and moves across in double support (hence the lateral sway). 201 sequential solves at 10 Hz; the
"plant" integrates the applied knot-0 forces with the exact bilinear dynamics (10 sub-steps per 0.1 s) plus small
noise, and the swing foot lands where the MPC retargeted it.
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from dataclasses import dataclass

import numpy as np

from walktune.control.centroidal_mpc import (
    DEFAULT_CORNER_OFFSETS_M,
    GRAVITY_MPS2,
    CentroidalMPC,
    CentroidalState,
    ContactSchedule,
    MpcFailure,
    MpcSettings,
    MpcWeights,
)

MASS_KG = 33.0
COM_HEIGHT_M = 0.53
FOOT_Y_M = 0.1
STEP_M = 0.1
DT_S = 0.1
N_KNOTS = 12
EPISODE_S = 20.0


@dataclass
class Phase:
    foot: int
    start_s: float
    end_s: float
    position_m: np.ndarray  # nominal (3,)
    offset_m: np.ndarray  # retargeting applied at touchdown (2,)


def walk_phases() -> list[Phase]:
    """Contact phases per foot: stance until lift-off, landing 1 s later, and so on."""
    phases = [Phase(0, -10.0, None, np.array([0.0, FOOT_Y_M, 0.0]), np.zeros(2)),
              Phase(1, -10.0, None, np.array([0.0, -FOOT_Y_M, 0.0]), np.zeros(2))]
    last = {0: phases[0], 1: phases[1]}
    t = 2.0
    for j in range(8):
        foot = 1 if j % 2 == 0 else 0
        x = STEP_M * min(j + 1, 7)
        last[foot].end_s = t
        new = Phase(foot, t + 1.0, 100.0, np.array([x, FOOT_Y_M if foot == 0 else -FOOT_Y_M, 0.0]), np.zeros(2))
        phases.append(new)
        last[foot] = new
        t += 2.0
    for p in last.values():
        p.end_s = 100.0
    return phases


def zmp_reference(phases: list[Phase], t: np.ndarray) -> np.ndarray:
    """On the stance foot in single support; in double support it moves (smoothstep) to the next stance foot.
    The first shift (1-2 s) starts from between the feet, the last (18-19 s) ends between them."""
    keys_t, keys_p = [0.0, 1.0], [np.zeros(2), np.zeros(2)]
    for j in range(8):
        t_lift = 2.0 + 2.0 * j
        swing_foot = 1 if j % 2 == 0 else 0
        stance = [p for p in phases if p.foot != swing_foot and p.start_s <= t_lift < p.end_s][0]
        keys_t += [t_lift, t_lift + 1.0]
        keys_p += [stance.position_m[:2], stance.position_m[:2]]
    final = 0.5 * (phases[-1].position_m[:2] + phases[-2].position_m[:2])
    keys_t += [EPISODE_S - 1.0, 100.0]
    keys_p += [final, final]
    keys_t, keys_p = np.array(keys_t), np.array(keys_p)
    i = np.clip(np.searchsorted(keys_t, t, side="right") - 1, 0, keys_t.size - 2)
    s = np.clip((t - keys_t[i]) / (keys_t[i + 1] - keys_t[i]), 0.0, 1.0)
    s = (3 * s * s - 2 * s ** 3)[:, None]
    return (1 - s) * keys_p[i] + s * keys_p[i + 1]


def com_reference(phases: list[Phase]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Bounded LIPM solution x = (w/2) int exp(-w|t-s|) p(s) ds on a 10 ms grid; returns t, c (T,3), cdot (T,3)."""
    h = 0.01
    t = np.arange(-5.0, EPISODE_S + 8.0, h)
    p = zmp_reference(phases, t)
    w = np.sqrt(GRAVITY_MPS2 / COM_HEIGHT_M)
    tau = np.arange(-4.0, 4.0 + h / 2, h)
    kernel = 0.5 * w * np.exp(-w * np.abs(tau)) * h
    kernel /= kernel.sum()
    c = np.stack([np.convolve(p[:, a], kernel, mode="same") for a in range(2)], axis=1)
    c = np.column_stack([c, np.full(t.size, COM_HEIGHT_M)])
    v = np.gradient(c, h, axis=0)
    return t, c, v


class Walk:
    """Reference sampling and schedule building for one episode."""

    def __init__(self) -> None:
        self.phases = walk_phases()
        self.t_grid, self.c_grid, self.v_grid = com_reference(self.phases)

    def reference(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        times = t + DT_S * np.arange(N_KNOTS + 1)
        c = np.stack([np.interp(times, self.t_grid, self.c_grid[:, a]) for a in range(3)], axis=1)
        v = np.stack([np.interp(times, self.t_grid, self.v_grid[:, a]) for a in range(3)], axis=1)
        return c, v

    def schedule(self, t: float) -> tuple[ContactSchedule, list[Phase | None]]:
        active = np.zeros((N_KNOTS, 2), bool)
        position = np.zeros((N_KNOTS, 2, 3))
        adjustable = np.zeros((N_KNOTS, 2), bool)
        landing: list[Phase | None] = [None, None]
        for k in range(N_KNOTS):
            tk = t + k * DT_S + 1e-9
            for p in self.phases:
                if p.start_s <= tk < p.end_s:
                    active[k, p.foot] = True
                    position[k, p.foot] = p.position_m + np.r_[p.offset_m, 0.0]
                    if p.start_s > t + 1e-9 and (landing[p.foot] is None or landing[p.foot] is p):
                        landing[p.foot] = p
                        adjustable[k, p.foot] = True
                        position[k, p.foot] = p.position_m
        return ContactSchedule(active, position, np.zeros((N_KNOTS, 2)), adjustable), landing


def plant_step(state: np.ndarray, forces: np.ndarray, corners: np.ndarray, substeps: int = 10) -> np.ndarray:
    """Exact bilinear centroidal dynamics, forces held for DT_S, integrated with fine steps."""
    c, v, L = state[:3].copy(), state[3:6].copy(), state[6:].copy()
    h = DT_S / substeps
    g = np.array([0.0, 0.0, -GRAVITY_MPS2])
    total = forces.sum(axis=(0, 1))
    for _ in range(substeps):
        r = corners - c
        L += h * np.cross(r.reshape(-1, 3), forces.reshape(-1, 3)).sum(axis=0)
        c += h * v + 0.5 * h * h * (g + total / MASS_KG)
        v += h * (g + total / MASS_KG)
    return np.concatenate([c, v, L])


@dataclass
class EpisodeStats:
    solve_ms: np.ndarray
    iterations: np.ndarray
    knot0_forces: np.ndarray  # (201, 2, 4, 3)
    com_error_m: np.ndarray  # (201, 3) plant minus reference
    angular_momentum: np.ndarray  # (201, 3)
    offsets_m: np.ndarray  # (201, 2, 2)
    problems: list  # (state, c_ref, v_ref, schedule, previous_force) per solve, to replay on other solvers
    failed: str | None = None


def run_episode(settings: MpcSettings, weights: MpcWeights, noise: float = 1.0, seed: int = 0,
                replay: list | None = None, n_solves: int = 201) -> EpisodeStats:
    """Closed-loop episode, or (replay given) the recorded problems solved in order."""
    rng = np.random.default_rng(seed)
    walk = Walk()
    mpc = CentroidalMPC(MASS_KG, DEFAULT_CORNER_OFFSETS_M, settings, weights)
    c_ref, v_ref = walk.reference(0.0)
    x = np.concatenate([c_ref[0], v_ref[0], np.zeros(3)])
    out = dict(solve_ms=[], iterations=[], knot0_forces=[], com_error_m=[], angular_momentum=[], offsets_m=[])
    problems = []
    previous = None
    for i in range(n_solves):
        t = i * DT_S
        if replay is not None:
            state, c_ref, v_ref, schedule, previous = replay[i]
            landing = [None, None]
        else:
            c_ref, v_ref = walk.reference(t)
            schedule, landing = walk.schedule(t)
            state = CentroidalState(x[:3], x[3:6], x[6:])
            problems.append((state, c_ref, v_ref, schedule, previous))
        try:
            t0 = time.perf_counter()
            sol = mpc.solve(state, c_ref, v_ref, schedule, previous)
            out["solve_ms"].append((time.perf_counter() - t0) * 1e3)
        except MpcFailure as exc:
            return EpisodeStats(*(np.array(v) for v in out.values()), problems, failed=f"t={t:.1f}: {exc}")
        out["iterations"].append(sol.iterations)
        out["knot0_forces"].append(sol.forces_n[0])
        out["com_error_m"].append(state.com_m - c_ref[0])
        out["angular_momentum"].append(state.angular_momentum)
        out["offsets_m"].append(sol.foothold_offset_m)
        if replay is None:
            for foot, phase in enumerate(landing):
                if phase is not None:
                    phase.offset_m = sol.foothold_offset_m[foot].copy()
            previous = sol.forces_n[0]
            x = plant_step(x, sol.forces_n[0], sol.corner_positions_m[0])
            x[:3] += rng.normal(0, 1e-3 * noise, 3)
            x[3:6] += rng.normal(0, 5e-3 * noise, 3)
            x[6:] += rng.normal(0, 1e-2 * noise, 3)
    return EpisodeStats(*(np.array(v) for v in out.values()), problems)


def summarise(stats: EpisodeStats) -> str:
    """Tracking, momentum, force smoothness (2nd difference of the foot forces), centre of pressure inside the
    loaded feet (what W_f trades), foothold offsets (W_p)."""
    if stats.failed:
        return f"FAILED {stats.failed}"
    err = stats.com_error_m
    f = stats.knot0_forces.sum(axis=2)  # (T, 2, 3)
    jerk = np.abs(np.diff(f, n=2, axis=0)).max(axis=(1, 2))
    fz = stats.knot0_forces[..., 2]  # (T, 2, 4)
    corners = DEFAULT_CORNER_OFFSETS_M
    loaded = fz.sum(axis=2) > 0.05 * MASS_KG * GRAVITY_MPS2
    cop = np.einsum("tfc,cd->tfd", fz, corners) / np.maximum(fz.sum(axis=2), 1e-9)[..., None]
    cop_norm = np.linalg.norm(cop, axis=2)[loaded]
    return (f"CoM xy err rms {1e3 * np.sqrt((err[:, :2] ** 2).sum(1).mean()):4.1f} max "
            f"{1e3 * np.abs(err[:, :2]).max():4.1f} mm | z max {1e3 * np.abs(err[:, 2]).max():3.1f} mm | "
            f"|L| rms {np.sqrt((stats.angular_momentum ** 2).sum(1).mean()):4.2f} | force 2nd-diff rms "
            f"{np.sqrt((jerk ** 2).mean()):4.1f} N | CoP-in-foot rms {1e3 * np.sqrt((cop_norm ** 2).mean()):4.1f} mm | "
            f"offset max {1e3 * np.abs(stats.offsets_m).max():4.1f} mm")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="fewer solvers and weight sets")
    parser.add_argument("--no-nlp", action="store_true", help="skip the IPOPT comparison")
    args = parser.parse_args()
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"machine: {platform.machine()}, {os.cpu_count()} cpus, load average {load:.2f} at start, "
          f"python {platform.python_version()}; timings are wall clock, single thread")

    base = MpcSettings()
    weights = MpcWeights()
    print("\n== closed-loop walk, OSQP, default weights (Gains.default) ==")
    ref_run = run_episode(base, weights)
    print(summarise(ref_run))

    print("\n== weight sensitivity (closed loop, OSQP): one weight at a Table I edge, others default ==")
    edges = {"w_force": (10, 150), "w_force_rate_xy": (10, 150), "w_force_rate_z": (10, 150),
             "w_linear_momentum_xy": (2, 50), "w_linear_momentum_z": (80, 140), "w_angular_momentum": (10, 150),
             "w_contact_position": (10, 150)}
    if args.quick:
        edges = {k: edges[k] for k in ("w_force", "w_linear_momentum_xy", "w_contact_position")}
    for name, (lo, hi) in edges.items():
        for value in (lo, hi):
            w = MpcWeights(**{**weights.__dict__, name: float(value)})
            print(f"{name:>22} = {value:5.0f}: {summarise(run_episode(base, w))}")

    print("\n== solvers on the recorded 201 problems (same sequence, in order) ==")
    tight = run_episode(MpcSettings(solver="piqp"), weights, replay=ref_run.problems)  # eps_abs 1e-7
    reference = tight.knot0_forces
    solvers = [("osqp eps 1e-3", MpcSettings()), ("osqp eps 1e-4", MpcSettings(eps_abs=1e-4)),
               ("osqp eps 1e-2", MpcSettings(eps_abs=1e-2)), ("piqp", MpcSettings(solver="piqp")),
               ("clarabel", MpcSettings(solver="clarabel")), ("daqp (dense)", MpcSettings(solver="daqp"))]
    if args.quick:
        solvers = solvers[:1] + solvers[3:4]
    print(f"{'solver':>14} | ms/solve median  p95   max | iters med  max | knot-0 foot force err vs PIQP max [N]")
    for label, settings in solvers:
        n = 60 if settings.solver in ("clarabel", "daqp") else 201
        st = run_episode(settings, weights, replay=ref_run.problems, n_solves=n)
        if st.failed:
            print(f"{label:>14} | FAILED {st.failed}")
            continue
        err = np.abs(st.knot0_forces.sum(axis=2) - reference[:n].sum(axis=2)).max()
        ms = st.solve_ms
        print(f"{label:>14} | {np.median(ms):8.2f} {np.percentile(ms, 95):6.2f} {ms.max():6.2f} | "
              f"{np.median(st.iterations):6.0f} {st.iterations.max():5d} | {err:8.3f}"
              + ("" if n == 201 else f"   (first {n} solves)"))

    if not args.no_nlp:
        from walktune.control.centroidal_mpc_nlp import compare_qp_nlp

        print("\n== QP (linearised lever arm) vs NLP (exact bilinear, IPOPT/MUMPS) ==")
        picks = {"standing": 5, "weight shift": 15, "mid single support": 25, "near touchdown": 29,
                 "double support walking": 35, "single support, later step": 65}
        for label, index in picks.items():
            state, c_ref, v_ref, schedule, previous = ref_run.problems[index]
            report = compare_qp_nlp(MASS_KG, DEFAULT_CORNER_OFFSETS_M, base, weights, ref_run.problems[:index + 1])
            print(f"{label:>24} (t={index * DT_S:4.1f} s): {report}")


if __name__ == "__main__":
    main()
