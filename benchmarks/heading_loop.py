"""The heading loop against the open heading: the default gains on each gait's nominal walk and its 20 held-out
draws, with and without ``ControllerSettings(heading_loop=True)`` (``benchmarks/heading_drift.py`` for each, same
draws), in one table.

    python benchmarks/heading_loop.py --gaits forward,walk-0.45,benchmarks/walks/edge-0.3-0.1-0.44.yaml \\
        --out-dir docs/results/heading-loop

Writes ``<gait>-open.json`` and ``<gait>-loop.json`` (a rerun keeps the ones there) and ``README.md``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent


def _cells(walks: list[dict]) -> list[str]:
    nominal, draws = walks[0], walks[1:]
    done = [w for w in draws if w["walked"]]
    off = statistics.median(w["left_foot_off_plan_m"] for w in done) if done else float("nan")
    heading = max((w["max_foot_heading_deg"] for w in done), default=float("nan"))
    first = "walks" if nominal["walked"] else f"falls at {nominal['walked_time_s']:.1f} s"
    return [f"{first}, {nominal['left_foot_off_plan_m']:.2f} m off, {nominal['max_foot_heading_deg']:.1f} deg",
            f"{len(done)}/{len(draws)}", f"{off:.2f} m", f"{heading:.0f} deg"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--gaits", required=True)
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out-dir", dest="out", type=Path, default=Path("docs/results/heading-loop"))
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    rows = []
    for gait in args.gaits.split(","):
        name = Path(gait).stem if gait.endswith((".yaml", ".yml")) else gait
        cells = [f"`{name}`"]
        for mode in ("open", "loop"):
            path = args.out / f"{name}-{mode}.json"
            if not path.is_file():
                command = [sys.executable, str(HERE / "heading_drift.py"), "--trajectory", gait, "--trials",
                           str(args.trials), "--workers", str(args.workers), "--out", str(path)]
                subprocess.run(command + ["--heading-loop", "on" if mode == "loop" else "off"], check=True,
                               capture_output=True)
            cells += _cells(json.loads(path.read_text())["walks"])
        rows.append(cells)
    head = ["gait", "open: nominal walk", "open: held out", "off its plan (median)", "largest heading",
            "loop: nominal walk", "loop: held out", "off its plan (median)", "largest heading"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)] + ["| " + " | ".join(r) + " |" for r in rows]
    text = ("# The heading loop against the open heading\n\nThe default gains, `benchmarks/heading_loop.py`: each "
            "gait's nominal walk (how far the left foot ends from its plan, the largest heading of a foot) and its "
            f"{args.trials} held-out draws of the error model (walks to the end; of those, the median distance off "
            "the plan and the largest heading).\n\n" + "\n".join(lines) + "\n")
    (args.out / "README.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
