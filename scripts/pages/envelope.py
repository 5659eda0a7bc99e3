"""docs/results/envelope.md: the walking envelope, from docs/envelope/ (benchmarks/envelope.py's grids,
benchmarks/random_gains.py's census, the speed ladder and the shipped gain sets)."""

from __future__ import annotations

import csv
import json
import sys
from collections import Counter
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _page import DOCS, main, table  # noqa: E402

DATA = DOCS / "envelope"
ROBOTS = {"icub": "iCub", "ergocub": "ergoCub"}


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open(encoding="utf-8", newline="") as stream:
        return list(csv.DictReader(stream))


def _grid_summary() -> tuple[str, list[str]]:
    rows, figures = [], []
    for robot, label in ROBOTS.items():
        path = DATA / f"envelope-{robot}.csv"
        if not path.is_file():
            continue
        cells = _rows(path)
        for gains in dict.fromkeys(c["gains"] for c in cells):
            mine = [c for c in cells if c["gains"] == gains]
            walks = [c for c in mine if c["success"] == "True"]
            fastest = max(walks, key=lambda c: float(c["speed_mps"]), default=None)
            falls = Counter(c["failure"] for c in mine if c["success"] != "True")
            rows.append([label, f"`{gains}`", f"{len(walks)} of {len(mine)}",
                         "–" if fastest is None else
                         f"{float(fastest['speed_mps']):.2f} m/s ({fastest['swing_s']} s swing, "
                         f"{fastest['double_support_s']} s double support, {fastest['stride_m']} m strides)",
                         ", ".join(f"{k} {v}" for k, v in falls.most_common())])
            image = f"envelope-{robot}-{gains}.png"
            if (DATA / image).is_file():
                figures.append(f"![{label}'s envelope with `{gains}`: walked time per gait](../envelope/{image})")
    header = ["robot", "gains", "gaits walked 20 s", "fastest walk", "falls by kind"]
    return table(header, rows), figures


def _census() -> str:
    lines = [line for line in (DATA / "census.md").read_text(encoding="utf-8").splitlines() if line.startswith("|")]
    return "\n".join(lines)


def _held_out(results: dict, name: str) -> str:
    """The set's held-out verdict and the defaults', walked of 20 (``results``: verdict-shipped's results.json)."""
    r = results.get(name)
    return "–" if r is None else f"{r['best_walked']}/{r['trials']} / {r['default_walked']}/{r['trials']}"


def build() -> str:
    ladder = _rows(DATA / "ladder.csv")
    tuned = _rows(DATA / "tuned.csv")
    held_out = json.loads((DOCS / "results" / "verdict-shipped" / "results.json").read_text())
    grid, figures = _grid_summary()
    return "\n".join([
        "# The walking envelope",
        "",
        "iCub and ergoCub walk the paper's slow gait and a ladder of built-in trajectories, 20 s each (the",
        "walk ends before 17 s, then the robot stands). A trajectory's stride is how far a foot moves per",
        "swing; the CoM advances half a stride per step. Speeds are measured: the CoM's distance over the",
        "walking phase (first lift-off to last touch-down), default gains unless said.",
        "",
        "## The speed ladder",
        "",
        table(["trajectory", "swing / double support / stride", "iCub", "ergoCub"],
              [[f"`{r['trajectory']}`" if " " not in r["trajectory"] else r["trajectory"],
                f"{r['swing_s']} s / {r['double_support_s']} s / {r['stride_m']} m", r["icub"], r["ergocub"] or "–"]
               for r in ladder]),
        "",
        "\"Off its plan\": the CoM's horizontal distance from the plan's CoM, in the world, at the walk's last tick.",
        "The controller follows its plan relative to its own feet (the QP integrates its model open loop, the",
        "measured CoM is anchored to the loaded feet), so a foot that slips a little, or turns a degree in yaw,",
        "moves the rest of the walk with it. Its feet also turn on the floor under load (up to 4.8, 2.4, 7.2 and",
        "9.2 deg on `walk-0.25`, `walk-0.45`, `walk-0.5-long` and `walk-0.55-long` with the open heading,",
        "`benchmarks/heading_drift.py`), and without a heading loop each turn carries into every later step.",
        "iCub's profile switches the heading loop on (each swing takes back half of the walk's heading error, the",
        "mean of the two feet's last stances): the ladder's iCub column is measured with it, and `walk-0.5-long`",
        "and `walk-0.55-long` end 0.20 and 0.26 m off their plan instead of 0.57 and 0.72 m (`walk-0.6-long`,",
        "added with the loop, 0.27 m). ergoCub's profile leaves it off. A planner that follows a path on the",
        "robot would re-plan from odometry; walktune's does not, and a walk counts as complete wherever it ends.",
        "",
        "## The stride ceiling lifted: toe-off, the joints' limits in the QP, a longer swing",
        "",
        "Behind a long stride the whole-body QP, which bounded joint velocities only, sent the ankles past their",
        "-0.61 rad limit: the real joint stopped there and the servo pressed the foot onto its edge at its torque",
        "limit. First the trailing foot: iCub's trailing heel rises 0.2 rad about its toe edge before its lift",
        "(toe-off, profile `controller.toe_off_rad`; ergoCub keeps flat feet; `docs/envelope/stride-ceiling.md`),",
        "which took the grid of strides up to 0.40 m from 42 to 96 of 120 gaits. Then the stance foot at the end",
        "of its single support: the QP now bounds the joints' positions as well, as a velocity damper",
        "(0.5 deg inside each limit, 20/s), and the heel waits 0.1 s after the other foot's touch-down before it",
        "rises: with both, 142 of the 160 gaits walked. Then the swing leg's speed: the foot moved horizontally",
        "over 15-80 % of the swing only, so a 0.44 m stride in 0.3 s peaked at 4.2 m/s and the hips ran at their",
        "5.1 rad/s limit, where the QP found no solution (`walk-0.45` fell at 15.1 s so). It now moves over",
        "5-95 % of the swing:",
        "the default gains walk 157 of 160 gaits (every gait with strides up to 0.48 m but three with 0.3 s",
        "swings and 0.44-0.48 m strides), `icub-walk-0.3` 153; ergoCub's defaults 128 (98 before; three of",
        "its gaits that walked fall now), `ergocub-walk-0.2` 142 (104). With the heading loop on (iCub's",
        "profile now, taking back the two feet's mean turn) the iCub grid is measured again: the defaults walk",
        "158 (they gain 0.3 s / 0.2 s / 0.44 m and lose none), `icub-walk-0.3` 156. The ladder above is measured",
        "with all of it (`benchmarks/ladder.py`); the figures, the choices of the damper's sizes and of the swing's window,",
        "and the held-out draws are in `docs/robust.md` \"Measured\".",
        "",
        "## Shipped tuned gains",
        "",
        "Each set was found by `walktune tune` from the box centre (the command is in each file's header;",
        "`walktune evaluate NAME --trajectory T` walks it). Unless said, the command was",
        "`walktune tune --algo cma-ipop --objective g2 --popsize 11 --seed 0 --budget 44` and:",
        "",
        table(["name", "found by", "walks", "mean torque, tuned / default", "held out: set / defaults"],
              [[f"`{r['name']}`", r["found_by"], r["walks"], r["torque_tuned_default"] or "–", _held_out(held_out, r["name"])]
               for r in tuned]),
        "",
        "Held out: 20 draws of the real robot's error model that no tune used, on the set's rung, with the",
        "default gains on the same draws (`benchmarks/verdict_shipped.py`, `docs/results/verdict-shipped/`). With",
        "toe-off the defaults walk every rung under those draws, and no shipped set walks more.",
        "",
        "## The gait grid",
        "",
        "`benchmarks/envelope.py` walks one gain set over a grid of gaits (5 swing times × 4 double",
        "supports × 8 strides, 160 gaits), each the built-in `forward` walk with the cell's timing and as",
        "many steps as land by 17 s. The full tables, cell by cell, are `docs/envelope/envelope-ROBOT.md`",
        "beside the CSV files they come from.",
        "",
        grid,
        "",
        *[line for figure in figures for line in (figure, "")],
        "```bash",
        "python benchmarks/envelope.py --robot icub --gains default --gains icub-walk-0.3 \\",
        "    --stride 0.16,0.24,0.28,0.32,0.36,0.40,0.44,0.48 --out-dir docs/envelope",
        "python benchmarks/ladder.py           # the speed ladder, docs/envelope/ladder.csv",
        "python scripts/pages/envelope.py      # this page, from docs/envelope/",
        "```",
        "",
        "## How hard is the tuning problem? 100 random gain vectors per rung",
        "",
        "`Gains.random(seed)` for seeds 0–99 (uniform in the Table I box), iCub, 20 s, every rung",
        "(`benchmarks/random_gains.py`). Since the QP bounds the joints' positions, toe-off waits for the landing",
        "foot and the swing foot moves over 90 % of its swing, 98-100 % of the box walks every rung up to `walk-0.4`",
        "(0.39 m/s; before the three, 61 % of `walk-0.25`, 21 % of `walk-0.3` and 9 % of `walk-0.4`; before the",
        "swing's change, 96-100 %): on the ladder G1 cannot rank gain vectors and only G2's torque term separates",
        "them. Tuning has room beyond the ladder, on the long-stride gaits where the defaults fall or walk few draws",
        "of the error model (`short-ds-0.50`, whose 0.05 s double supports are outside the grid, and `stride-0.48`;",
        "`docs/robust.md`).",
        "",
        _census(),
        "",
        "```bash",
        "python benchmarks/random_gains.py -n 100 --robot icub \\",
        "    --trajectory forward,walk-0.1,walk-0.2,walk-0.25,walk-0.3,walk-0.35,walk-0.4,turn-0.1 \\",
        "    --markdown docs/envelope/census.md",
        "```",
    ])


if __name__ == "__main__":
    sys.exit(main("envelope.py", DOCS / "results" / "envelope.md", build))
