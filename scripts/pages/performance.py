"""docs/performance.md: what a walk costs, from docs/performance/*.csv (benchmarks/bench_episode.py,
benchmarks/bench_mpc.py)."""

from __future__ import annotations

import csv
import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _page import DOCS, main, table  # noqa: E402

DATA = DOCS / "performance"


def _rows(name: str) -> list[dict[str, str]]:
    with (DATA / name).open(encoding="utf-8", newline="") as stream:
        return list(csv.DictReader(stream))


def build() -> str:
    rounds = _rows("episode.csv")
    ratio = statistics.median(float(r["ratio"]) for r in rounds)
    episode = statistics.median(float(r["episode_cpu_s"]) for r in rounds)
    physics = statistics.median(float(r["physics_cpu_s"]) for r in rounds)
    ticks = _rows("ticks.csv")
    total_us = sum(int(r["us_per_tick"]) for r in ticks)
    total_x = sum(float(r["x_physics"]) for r in ticks)
    solvers = _rows("solvers.csv")
    return "\n".join([
        "# Performance",
        "",
        f"One 20 s walk (forward, default gains) costs **{episode:.2f} CPU-seconds**, {20 / episode:.0f}× real",
        f"time, and **{ratio:.2f}×** the physics alone ({physics:.3f} s: the same model, 2 ms timestep, 20 s, the",
        "robot held in its stance). `python benchmarks/bench_episode.py --repeats 7` measures both in one",
        "process, pinned to one core, as back-to-back pairs (the host's speed drifts, so each episode is",
        "compared with the physics run just before it), in CPU time, and prints the host's load with them:",
        "on a busy host the ratio rises, because Python slows more than the C code.",
        "",
        table(["round", "episode, CPU s", "physics alone, CPU s", "ratio"],
              [[r["round"], r["episode_cpu_s"], r["physics_cpu_s"], r["ratio"]] for r in rounds]),
        "",
        "## Where a tick goes",
        "",
        "`bench_episode.py --layers` times each layer inside instrumented episodes (one 10 ms tick; the",
        "MPC's 10 Hz solves spread over the ticks):",
        "",
        table(["layer", "µs a tick", "× physics alone"],
              [[r["layer"], r["us_per_tick"], r["x_physics"]] for r in ticks]
              + [["**total**", f"**{total_us}**", f"**{total_x:.2f}** (instrumented)"]]),
        "",
        "The C code (MuJoCo inside the episode, OSQP's 200 solves a walk with a KKT refactorisation each,",
        "daqp and the QP's Jacobians) is about 2.8× the physics alone. The per-tick and per-solve arithmetic",
        "that would be some 150 numpy calls on 2- to 400-element arrays is one compiled",
        "[numba](https://numba.pydata.org) call per layer, in a kernel module beside the layer it serves",
        "(`control/*_kernels.py`, `simulation/*_kernels.py`, `planning/plan_kernels.py`). The kernels are",
        "compiled once per machine (about 9 s, cached beside the sources or in the user's cache); a fresh",
        "process then pays about 0.1 s more to import and 0.2-0.4 s more on its first walk. An evaluation",
        "process peaks at about 470 MB.",
        "",
        "**Numerics.** Most kernels do numpy's arithmetic in the same order and are bit-identical. Three",
        "change the last bits, because their loops replace BLAS products or numpy's pairwise sums (the",
        "whole-body QP's assembly, the foot wrenches' rotation, the MPC's QP values): a walk's results move",
        "in the 11th-12th digit. On the fast rungs a change in the last digits can decide a walk",
        "([Known limitations](limitations.md)), which is why the installs are pinned",
        "([Development](development.md)).",
        "",
        "## The MPC's solver",
        "",
        "`python benchmarks/bench_mpc.py` compares the MPC solvers on the same 201 problems of a synthetic",
        "walk and checks the convex QP against the exact nonlinear MPC (casadi + IPOPT): knot-0 forces within",
        "1.7 N per foot, CoM predictions within 0.4 mm.",
        "",
        table(["solver", "ms a solve"], [[r["solver"], r["ms_per_solve"]] for r in solvers]),
        "",
        "`python benchmarks/bench_executors.py` measures throughput with 1 and 2 local workers and with Ray:",
        "on 24 real 4 s walks, 2 worker processes give 1.64× one (two cores share caches and memory",
        "bandwidth), Ray actors 0.92× the local processes (11 ms of overhead an evaluation against 6.5 ms).",
        "",
        "```bash",
        "python scripts/pages/performance.py      # this page, from docs/performance/",
        "```",
    ])


if __name__ == "__main__":
    sys.exit(main("performance.py", DOCS / "performance.md", build))
