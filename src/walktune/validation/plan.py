"""What a validation runs: the nominal walk, N trials per kind of perturbation (that kind alone) and
N trials with every kind at once; trial j of every group is seeded ``trial_seed(seed, j)``, so the
per-kind trials share their random numbers with the combined ones (see ``simulation.perturbations``)."""

from __future__ import annotations

from typing import Any

import numpy as np

from walktune.errors import ConfigurationError
from walktune.robot.model import Robot
from walktune.simulation.perturbations import Perturbation, PerturbationSpec, trial_seed

MAX_VALIDATION_TRIALS = 10_000  # N per group of a validation (a task's K per trajectory is tasks.MAX_TRIALS)


def validation_plan(spec: PerturbationSpec, robot: Robot, trajectory: Any, duration_s: float | None,
                    trials: int, seed: int, *, per_kind: bool = True,
                    nominal: bool = True) -> list[tuple[str, int, Perturbation | None]]:
    """(group, trial index, perturbation) of every episode ``validate`` runs, in order."""
    if isinstance(trials, bool) or not isinstance(trials, (int, np.integer)) or not 1 <= trials <= MAX_VALIDATION_TRIALS:
        raise ConfigurationError(f"trials must be an integer in [1, {MAX_VALIDATION_TRIALS:,}], got {trials!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ConfigurationError(f"seed must be an integer >= 0, got {seed!r}")
    jobs: list[tuple[str, int, Perturbation | None]] = []
    if nominal or spec.is_nominal:
        jobs.append(("nominal", 0, None))
    kinds = spec.kinds
    groups: list[tuple[str, PerturbationSpec]] = []
    if per_kind or len(kinds) == 1:
        groups += [(kind, spec.only(kind)) for kind in kinds]
    if len(kinds) > 1:
        groups.append(("combined", spec))
    for name, group_spec in groups:
        for j in range(int(trials)):
            jobs.append((name, j, Perturbation.draw(group_spec, robot, trajectory, duration_s, trial_seed(seed, j))))
    return jobs


__all__ = ["validation_plan"]
