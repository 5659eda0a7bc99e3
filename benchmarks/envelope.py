"""Where does the controller walk? 20 s walks over a grid of swing time x double support x stride.

    python benchmarks/envelope.py [--robot icub] [--robot-model PATH] [--gains default --gains FILE ...]
        [--swing 0.3,0.4,0.5,0.6,0.8] [--double-support 0.1,0.2,0.4,0.6] [--stride 0.16,0.24,0.28,0.32,0.40,0.48]
        [--walk-end 17] [--toe-off RAD] [--workers N] [--out-dir docs/envelope]

One trajectory speaks for one gait only; the envelope says which gaits a gain set walks, and so
how far the fastest one is from where it falls. Each cell is the ``forward`` walk with that swing
time, double support and stride, and as many steps as end before ``--walk-end`` s (the robot then
stands until 20 s, so a walk that ends unstable still falls inside the episode). Per cell: walked
time, success, failure kind, and the average forward speed over the walking phase, (CoM distance)
/ (walking end - initial double support), measured for complete walks and planned for all.
``--gains`` takes what ``walktune evaluate`` takes (``default``, ``random:SEED``, a gains file). ``--toe-off``
replaces the robot's default toe-off pitch (``ControllerSettings.toe_off_rad``; 0: flat feet), for A/B runs.
Writes ``envelope-ROBOT.csv`` (every cell), ``envelope-ROBOT.md`` (the tables, also printed) and
one heat map ``envelope-ROBOT-GAINS.png`` per gain set. Not a timing benchmark.
"""

from __future__ import annotations

import argparse
import collections
import csv
import io
import multiprocessing
import os
import sys
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass, replace
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")  # one core per walk: the pool provides the parallelism
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from walktune import Gains, Robot, WalktuneError, load_robot, load_trajectory, simulate  # noqa: E402
from walktune.control.walking_controller import ControllerSettings  # noqa: E402
from walktune.gains import resolve_gains  # noqa: E402 - the GAINS argument of every command
from walktune.errors import TrajectoryError  # noqa: E402
from walktune.planning import TrajectorySpec  # noqa: E402
from walktune.robot import check_robot_source  # noqa: E402


@dataclass(frozen=True)
class Gait:
    """One grid cell: the gait's timing and stride, in s and m."""

    swing_s: float
    double_support_s: float
    stride_m: float

    def trajectory(self, base: TrajectorySpec, walk_end_s: float) -> TrajectorySpec:
        """``base`` walked at this gait, with the most steps that land by ``walk_end_s``."""
        period = self.swing_s + self.double_support_s
        steps = int((walk_end_s - base.initial_double_support_s + self.double_support_s) // period)
        if steps < 2:
            raise TrajectoryError(f"gait {self}: fewer than 2 steps end before {walk_end_s:g} s")
        return replace(base, name=f"swing {self.swing_s:g} s, ds {self.double_support_s:g} s, stride {self.stride_m:g} m",
                       steps=steps, swing_s=self.swing_s, double_support_s=self.double_support_s, stride_m=self.stride_m)


@dataclass(frozen=True)
class CellResult:
    """One gain set's 20 s walk at one gait (a CSV row)."""

    robot: str
    gains: str
    swing_s: float
    double_support_s: float
    stride_m: float
    steps: int
    walking_end_s: float
    planned_speed_mps: float
    walked_s: float
    success: bool
    failure: str
    speed_mps: float | None  # measured; None for a fall


def walking_time_s(spec: TrajectorySpec) -> float:
    return spec.walking_end_s - spec.initial_double_support_s


def planned_speed_mps(spec: TrajectorySpec) -> float:
    """Half strides first and last: the CoM is planned to move (steps - 1) half strides."""
    return (spec.steps - 1) * spec.stride_m / 2 / walking_time_s(spec)


_ROBOT: Robot | None = None  # each worker's robot, built once
_SETTINGS: ControllerSettings | None = None  # None: the robot's defaults


def _init_worker(robot: str, robot_model: str | None, toe_off_rad: float | None = None) -> None:
    global _ROBOT, _SETTINGS
    _ROBOT = load_robot(robot, robot_model=robot_model)
    if toe_off_rad is not None:
        _SETTINGS = replace(ControllerSettings.for_robot(_ROBOT), toe_off_rad=toe_off_rad)


def _walk(robot: str, label: str, gains: Gains, spec: TrajectorySpec) -> CellResult:
    assert _ROBOT is not None, "worker not initialised"
    episode = simulate(_ROBOT, gains, spec, settings=_SETTINGS)
    return CellResult(
        robot=robot, gains=label, swing_s=spec.swing_s, double_support_s=spec.double_support_s,
        stride_m=spec.stride_m, steps=spec.steps, walking_end_s=spec.walking_end_s,
        planned_speed_mps=round(planned_speed_mps(spec), 4), walked_s=round(episode.walked_time_s, 3),
        success=episode.success, failure=episode.failure.value,
        speed_mps=round(episode.distance_m / walking_time_s(spec), 4) if episode.success else None,
    )


def run_grid(robot: str, robot_model: str | None, gain_sets: dict[str, Gains], gaits: list[Gait],
             walk_end_s: float, workers: int, toe_off_rad: float | None = None) -> list[CellResult]:
    """Every gain set at every gait, one walk per core at a time."""
    base = load_trajectory("forward")
    specs = [gait.trajectory(base, walk_end_s) for gait in gaits]  # a bad gait is refused before any walk
    context = multiprocessing.get_context("spawn")  # MuJoCo and the solvers are not fork-safe
    with ProcessPoolExecutor(workers, mp_context=context, initializer=_init_worker,
                             initargs=(robot, robot_model, toe_off_rad)) as pool:
        futures = [pool.submit(_walk, robot, label, gains, spec)
                   for label, gains in gain_sets.items() for spec in specs]
        return [future.result() for future in futures]


def _cell_text(cell: CellResult) -> str:
    if cell.success:
        return f"walks {cell.speed_mps:.2f} m/s"
    return f"falls {cell.walked_s:.1f} s (plan {cell.planned_speed_mps:.2f} m/s)"


def markdown(cells: list[CellResult], robot: str) -> str:
    """Per gain set and stride: a swing x double-support table of what walks, and how fast."""
    lines = [f"## Envelope, {robot}", ""]
    for label in dict.fromkeys(cell.gains for cell in cells):
        mine = [cell for cell in cells if cell.gains == label]
        walking = [cell for cell in mine if cell.success]
        lines.append(f"### {label} gains: {len(walking)} of {len(mine)} gaits walk 20 s")
        if walking:
            best = max(walking, key=lambda cell: cell.speed_mps or 0.0)
            lines.append(f"Fastest: {best.speed_mps:.2f} m/s (swing {best.swing_s:g} s, double support "
                         f"{best.double_support_s:g} s, stride {best.stride_m:g} m).")
        falls = collections.Counter(cell.failure for cell in mine if not cell.success)
        if falls:
            lines.append("Falls: " + ", ".join(f"{kind} {count}" for kind, count in falls.most_common()) + ".")
        ds_values = sorted({cell.double_support_s for cell in mine})
        for stride in sorted({cell.stride_m for cell in mine}):
            lines += ["", f"stride {stride:g} m", "",
                      "| swing \\ double support | " + " | ".join(f"{ds:g} s" for ds in ds_values) + " |",
                      "|---" * (len(ds_values) + 1) + "|"]
            for swing in sorted({cell.swing_s for cell in mine}):
                row = {cell.double_support_s: cell for cell in mine if cell.stride_m == stride and cell.swing_s == swing}
                lines.append(f"| {swing:g} s | " + " | ".join(_cell_text(row[ds]) for ds in ds_values) + " |")
        lines.append("")
    return "\n".join(lines)


def heat_map(cells: list[CellResult], path: Path) -> None:
    """One panel per stride: swing (rows) x double support (columns), colour = walked time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    from PIL import Image

    strides = sorted({cell.stride_m for cell in cells})
    swings = sorted({cell.swing_s for cell in cells})
    ds_values = sorted({cell.double_support_s for cell in cells})
    duration = 20.0
    columns = min(3, len(strides))
    rows = -(-len(strides) // columns)
    figure, axes = plt.subplots(rows, columns, figsize=(3.4 * columns + 1.2, 3.2 * rows), squeeze=False,
                                constrained_layout=True)
    for axis in axes.flat[len(strides):]:
        axis.set_visible(False)
    colours = plt.get_cmap("RdYlGn", 10)  # 2 s bands: few colours, so the PNG packs into a small palette
    image = None
    for axis, stride in zip(axes.flat, strides):
        grid = np.full((len(swings), len(ds_values)), np.nan)
        for cell in cells:
            if cell.stride_m == stride:
                i, j = swings.index(cell.swing_s), ds_values.index(cell.double_support_s)
                grid[i, j] = cell.walked_s
                speed = cell.speed_mps if cell.success else cell.planned_speed_mps
                note = f"{cell.walked_s:.1f} s\n{speed:.2f} m/s" + ("" if cell.success else "\n(plan)")
                axis.text(j, i, note, ha="center", va="center", fontsize=7)
        image = axis.imshow(grid, cmap=colours, vmin=0.0, vmax=duration, origin="lower", aspect="auto")
        axis.set(title=f"stride {stride:g} m", xlabel="double support [s]",
                 xticks=range(len(ds_values)), xticklabels=[f"{v:g}" for v in ds_values],
                 yticks=range(len(swings)), yticklabels=[f"{v:g}" for v in swings], ylabel="swing [s]")
    figure.colorbar(image, ax=axes.ravel().tolist(), label="walked time [s]")
    first = cells[0]
    figure.suptitle(f"{first.robot}, {first.gains} gains: walked time of 20 s, speed", fontsize=9)
    buffer = io.BytesIO()
    figure.savefig(buffer, dpi=72)
    plt.close(figure)
    Image.open(buffer).convert("RGB").quantize(64).save(path, optimize=True)  # committed figures: keep them small


def _floats(text: str) -> list[float]:
    try:
        return [float(item) for item in text.split(",") if item.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a comma list of numbers, got {text!r}") from None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="icub")
    parser.add_argument("--robot-model", default=None)
    parser.add_argument("--gains", action="append", default=None, help="GAINS as for `walktune evaluate`; repeatable")
    parser.add_argument("--swing", type=_floats, default=[0.3, 0.4, 0.5, 0.6, 0.8])
    parser.add_argument("--double-support", type=_floats, default=[0.1, 0.2, 0.4, 0.6])
    parser.add_argument("--stride", type=_floats, default=[0.16, 0.24, 0.28, 0.32, 0.40, 0.48])
    parser.add_argument("--walk-end", type=float, default=17.0, help="the last step lands by this time [s]")
    parser.add_argument("--toe-off", type=float, default=None, help="toe-off pitch [rad] instead of the robot's default")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--out-dir", dest="out", type=Path, default=Path("docs/envelope"))
    args = parser.parse_args()
    if args.workers < 1:
        parser.error("--workers must be >= 1")
    try:
        check_robot_source(args.robot, args.robot_model)
        gain_sets = dict(resolve_gains(text) for text in args.gains or ["default"])
        gaits = [Gait(swing, ds, stride) for stride in args.stride for swing in args.swing for ds in args.double_support]
        cells = run_grid(args.robot, args.robot_model, gain_sets, gaits, args.walk_end, args.workers, args.toe_off)
    except WalktuneError as exc:
        print(f"error: {exc}", file=sys.stderr)
        raise SystemExit(2) from None
    args.out.mkdir(parents=True, exist_ok=True)
    name = Path(args.robot).stem if args.robot.endswith((".yaml", ".yml")) else args.robot  # a profile file's stem
    with open(args.out / f"envelope-{name}.csv", "w", newline="") as stream:
        writer = csv.DictWriter(stream, fieldnames=list(asdict(cells[0])))
        writer.writeheader()
        writer.writerows(asdict(cell) for cell in cells)
    for label in gain_sets:
        heat_map([cell for cell in cells if cell.gains == label], args.out / f"envelope-{name}-{label}.png")
    table = markdown(cells, name)
    (args.out / f"envelope-{name}.md").write_text(table)
    print(table)


if __name__ == "__main__":
    main()
