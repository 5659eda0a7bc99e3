"""A task's trials: which walks score a gain vector, in a fixed order, and walking a range of them.

Trial ``i`` of a task is a trajectory and (with K >= 1) one perturbation draw, the same for every gain
vector (common random numbers). The order is draw-major: trials ``[0, n_traj)`` are draw 0 on every
trajectory, then draw 1, ... so that the first ``k`` trials (a multi-fidelity rung) cover every
trajectory evenly. ``walk_trials(..., start, stop)`` walks trials ``[start, stop)`` only.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from walktune.simulation.perturbations import ROBUST_STREAM, Perturbation, PerturbationSpec, trial_seed
from walktune.simulation.result import EpisodeResult


@dataclass(frozen=True)
class Trial:
    """One walk of a task: ``trajectory`` under draw ``draw`` (``seed`` None: the nominal walk)."""

    index: int
    trajectory: str
    draw: int
    seed: int | None


def plan_trials(trajectories: Sequence[str], trials: int, seed: int) -> tuple[Trial, ...]:
    """The task's trials: K = ``trials`` draws of every trajectory (one nominal walk each when K = 0).

    Draw j's seed is ``trial_seed(seed, j, ROBUST_STREAM)``: ``robust_episode``'s, so ``--trials K``
    and a task of the same spec, K and seed meet the very same perturbations; ``validate`` draws from
    another stream and stays held out.
    """
    draws = range(max(int(trials), 1))
    out = []
    for j in draws:
        for trajectory in trajectories:
            out.append(Trial(len(out), str(trajectory), j, trial_seed(seed, j, ROBUST_STREAM) if trials else None))
    return tuple(out)


def draw_perturbation(trial: Trial, spec: PerturbationSpec | str, robot: Any, trajectory: Any,
                      duration_s: float | None) -> Perturbation | None:
    """The perturbation trial ``trial`` walks under (None for a nominal trial)."""
    if trial.seed is None:
        return None
    return Perturbation.draw(spec, robot, trajectory, duration_s, trial.seed)


def walk_trials(robot: Any, gains: Any, trials: Sequence[Trial], spec: PerturbationSpec | str,
                duration_s: float | None, trajectories: dict[str, Any], start: int = 0, stop: int | None = None,
                *, log_signals: bool = False, rates: str = "default") -> list[EpisodeResult]:
    """Walk trials ``[start, stop)`` of ``trials`` (``trajectories``: name -> loaded TrajectorySpec)."""
    from walktune.simulation.episode import simulate

    results = []
    for trial in trials[start:stop]:
        trajectory = trajectories[trial.trajectory]
        perturbation = draw_perturbation(trial, spec, robot, trajectory, duration_s)
        results.append(simulate(robot, gains, trajectory, duration_s, log_signals=log_signals,
                                perturbation=perturbation, rates=rates))
    return results


__all__ = ["Trial", "draw_perturbation", "plan_trials", "walk_trials"]
