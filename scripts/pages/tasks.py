"""docs/results/tasks.md: where tuning pays, from the built-in tasks (src/walktune/tasks/builtin/) and
the held-out checks of their tuned gains (docs/results/held-out/*.json, benchmarks/held_out.py)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _page import DOCS, ROOT, main, table  # noqa: E402

TASKS = ROOT / "src" / "walktune" / "tasks" / "builtin"
HELD_OUT = DOCS / "results" / "held-out"


def _wilson(successes: int, n: int) -> str:
    low, high = (f"{100 * v:.0f}" for v in _wilson_bounds(successes, n))
    return f"{low}–{high} %"


def _wilson_bounds(k: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * ((p * (1 - p) / n + z * z / (4 * n * n)) ** 0.5) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def _fisher_greater(a: int, n_a: int, b: int, n_b: int) -> float:
    """One-sided Fisher exact p that the first walks more often than the second."""
    from scipy.stats import fisher_exact

    return float(fisher_exact([[a, n_a - a], [b, n_b - b]], alternative="greater")[1])


def _tasks_table() -> str:
    rows = []
    for path in sorted(TASKS.glob("*.yaml")):
        task = yaml.safe_load(path.read_text(encoding="utf-8"))
        trials = "nominal" if not task.get("trials") else f"K = {task['trials']} of `{task['perturb']}`"
        rows.append([f"`{task['name']}`", ", ".join(f"`{t}`" for t in task["trajectories"]),
                     f"{task['duration_s']:g} s", trials, f"`{task['objective']}`", task.get("description", "")])
    return table(["task", "walks", "duration", "trials", "objective", "what it is"], rows)


def _held_out_table() -> str:
    rows = []
    for path in sorted(HELD_OUT.glob("*.json")):
        results = json.loads(path.read_text(encoding="utf-8"))
        default = {r["case"]: r for r in results if r["gains"] == "default"}
        for r in results:
            if r["gains"] == "default":
                continue
            d = default[r["case"]]
            p = _fisher_greater(r["successes"], r["trials"], d["successes"], d["trials"])
            rows.append([f"`{r['task']}`", r["case"],
                         f"**{r['successes']}/{r['trials']}** ({_wilson(r['successes'], r['trials'])})",
                         f"{d['successes']}/{d['trials']} ({_wilson(d['successes'], d['trials'])})",
                         f"{r['walked_mean_s']:.1f} s / {d['walked_mean_s']:.1f} s", f"{p:.2g}"])
    return table(["task", "held-out case", "tuned: walked 20 s (95 % Wilson)", "default gains",
                  "mean walked, tuned / default", "one-sided Fisher p"], rows)


def build() -> str:
    return "\n".join([
        "# Where tuning pays",
        "",
        "A task names what a gain vector is scored on ([Tasks and objectives](../tasks.md)). The built-in",
        "tasks:",
        "",
        _tasks_table(),
        "",
        "Each task's best tuned gains (the campaigns in [Comparing the optimisers](campaigns.md)) walk",
        "cases that no evaluation of the campaign used: validation draws of the perturbations, a larger",
        "error, another gait. `benchmarks/held_out.py` walks them beside the default gains on the same draws:",
        "",
        _held_out_table(),
        "",
        "Speed is where the gains decide: on `walk-0.4` the tuned set walks what the defaults cannot. Under",
        "1 cm of CoM noise on `walk-0.3` the tuned set walks more held-out draws than the defaults, short of",
        "significance at 20 draws. On the paper's slow walk under pushes (`robust`), what falls is set by",
        "where and when the push lands, not by the 14 gains: the tuned set gains nothing held out.",
        "",
        "```bash",
        "python benchmarks/held_out.py --gains fast=docs/results/held-out/fast-best.yaml \\",
        "    --gains fast-robust=docs/results/held-out/fast-robust-best.yaml --out-dir docs/results/held-out",
        "python scripts/pages/tasks.py      # this page",
        "```",
    ])


if __name__ == "__main__":
    sys.exit(main("tasks.py", DOCS / "results" / "tasks.md", build))
