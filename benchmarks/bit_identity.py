"""Walks that must stay bit-identical: every shipped gain set on its rung, two pushed walks, and the
stored rows of a small robust study (``walktune.tune``: the route workers -> study -> file).

``python benchmarks/bit_identity.py --write`` records the figures (repr precision) in
``benchmarks/bit_identity.json`` (``--reference PATH``: another file, e.g. one recorded on this host before a
change: the last bits of a walk differ between machines); without ``--write`` it walks again and exits 1 on any
difference.
ergoCub's model is read from ``WALKTUNE_ERGOCUB_MODEL`` (its walk is skipped, and said so, without it).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import sys
import tempfile
from pathlib import Path

import walktune
from walktune.gains import resolve_gains, tuned_gains_names
from walktune.simulation.perturbations import Perturbation
from walktune.storage import StudyStore

REFERENCE = Path(__file__).with_name("bit_identity.json")
FIELDS = ("walked_time_s", "mean_torque_norm_nm", "com_tracking_rms_m", "distance_m", "failure")
PUSHED = (("icub-walk-0.2", "push=150", 3), ("icub-walk-0.3", "push=150,mass=0.1,latency=0.02", 7))
STUDY = {"algorithm": "random", "budget": 3, "seed": 1, "trajectory": "walk-0.2", "duration_s": 2.5,
         "objective": "success", "trials": 2, "trials_perturb": "push=150,mass=0.1"}


def _robot(name: str) -> walktune.Robot:
    return walktune.load_robot(name)


def _rung(label: str) -> tuple[str, str]:
    """(robot, trajectory) named in the shipped file's header."""
    robot, trajectory = re.fullmatch(r"(icub|ergocub)-(.+)", label).groups()
    return robot, trajectory


def _figures(result: walktune.EpisodeResult) -> dict[str, str]:
    return {name: repr(getattr(result, name)) for name in FIELDS}


def walks() -> dict[str, dict[str, str]]:
    out: dict[str, dict[str, str]] = {}
    for label in tuned_gains_names():
        robot_name, trajectory = _rung(label)
        if robot_name == "ergocub" and not os.environ.get("WALKTUNE_ERGOCUB_MODEL"):
            print(f"skipped {label}: WALKTUNE_ERGOCUB_MODEL is not set", file=sys.stderr)
            continue
        _, gains = resolve_gains(label)
        out[label] = _figures(walktune.simulate(_robot(robot_name), gains, trajectory))
    for label, spec, seed in PUSHED:
        robot_name, trajectory = _rung(label)
        robot = _robot(robot_name)
        _, gains = resolve_gains(label)
        perturbation = Perturbation.draw(spec, robot, trajectory, seed=seed)
        out[f"{label} {spec} seed {seed}"] = _figures(
            walktune.simulate(robot, gains, trajectory, perturbation=perturbation))
    out["study"] = _study()
    return out


def _study() -> dict[str, str]:
    """Each stored evaluation's score and figures, and each trial's, of a small robust study."""
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "s.sqlite"
        walktune.tune(path, executor="serial", **STUDY)
        with StudyStore.open(path, readonly=True) as store:
            rows = {f"evaluation {r.eval_id}": repr((r.score, r.walked_time_s, r.mean_torque_norm_nm, r.distance_m))
                    for r in store.records()}
            rows |= {f"trial {t.eval_id}.{t.trial}": repr((t.walked_time_s, t.mean_torque_norm_nm, t.com_tracking_rms_m))
                     for trials in store.trials().values() for t in trials}
    return rows


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--write", action="store_true", help="record the figures instead of comparing them")
    parser.add_argument("--reference", type=Path, default=REFERENCE, help="the reference file (default: %(default)s)")
    args = parser.parse_args()
    figures = walks()
    if args.write:
        args.reference.write_text(json.dumps(figures, indent=1) + "\n")
        print(f"wrote {len(figures)} walks to {args.reference}")
        return 0
    reference = json.loads(args.reference.read_text())
    differ = [name for name in figures if figures[name] != reference.get(name)]
    for name in differ:
        print(f"DIFFERS {name}: {figures[name]} != {reference.get(name)}")
    print(f"{len(figures) - len(differ)}/{len(figures)} walks bit-identical")
    return 1 if differ else 0


if __name__ == "__main__":
    raise SystemExit(main())
