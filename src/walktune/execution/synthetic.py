"""The synthetic test problem: a cheap deterministic stand-in for a walk, with the same 14 bounds,
for optimiser and executor mechanics only (``EvaluationSpec(problem="synthetic")`` builds a
``SyntheticProblem`` from plain values, so this module needs nothing of the worker's)."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from walktune.gains import GAIN_NAMES, Gains
from walktune.simulation.result import EpisodeResult, Failure, combine_results

_SYNTHETIC_RNG = np.random.default_rng(20240918)
SYNTHETIC_OPTIMUM = _SYNTHETIC_RNG.uniform(0.2, 0.8, len(GAIN_NAMES))
SYNTHETIC_SCALES = _SYNTHETIC_RNG.uniform(0.4, 1.6, len(GAIN_NAMES))  # per-gain sensitivity
_SYNTHETIC_TRAPS = _SYNTHETIC_RNG.uniform(0.0, 1.0, (6, len(GAIN_NAMES)))  # local optima


def synthetic_walked_fraction(unit_vector: Any) -> float:
    """Fraction of the episode a synthetic walk lasts, in [0, 1]: smooth and multimodal.

    A broad basin around a fixed optimum (height 1.15, clipped at 1: a small region "walks the
    full duration"), six narrower traps of height 0.45-0.7, and a ripple. Table I normalised
    coordinates, so custom bounds see the same landscape.
    """
    u = np.asarray(unit_vector, dtype=float)
    z = (u - SYNTHETIC_OPTIMUM) * SYNTHETIC_SCALES
    value = 1.15 * math.exp(-float(z @ z) / (2 * 0.3**2))
    for k, trap in enumerate(_SYNTHETIC_TRAPS):
        d = u - trap
        value = max(value, (0.45 + 0.05 * k) * math.exp(-float(d @ d) / (2 * 0.15**2)))
    value += 0.03 * math.cos(12.0 * float(np.sum(u)))
    return float(min(1.0, max(0.02, value)))


def synthetic_trial_fraction(unit_vector: Any, trial: int) -> float:
    """The walked fraction under synthetic perturbation ``trial``: the nominal one scaled by a factor in
    [0.7, 1.1] that varies smoothly with the point and differently per trial, so few trials rank the
    points noisily and the mean of many approaches a fixed landscape (for multi-fidelity mechanics)."""
    u = np.asarray(unit_vector, dtype=float)
    rng = np.random.default_rng([20240918, int(trial)])
    direction, phase = rng.normal(size=len(GAIN_NAMES)), rng.uniform(0.0, 2 * math.pi)
    noise = 0.5 + 0.5 * math.sin(4.0 * float(direction @ u) + phase)
    return float(min(1.0, max(0.01, synthetic_walked_fraction(u) * (1.1 - 0.4 * noise))))


@dataclass(frozen=True)
class SyntheticProblem:
    """The synthetic walk of one study: its duration, its trials K and the wall time a complete walk costs.

    Attributes:
        duration_s: simulated time of one walk, in [s].
        trials: K: 0 scores the nominal walk; K > 0 the mean of K synthetic trials.
        cost_s: wall time one *complete* walk costs, in [s] (a fall costs in proportion).
        cost: ``sleep`` (frees the core) or ``cpu`` (busy loop, occupies the core).
    """

    duration_s: float
    trials: int = 0
    cost_s: float = 0.0
    cost: str = "sleep"

    def episode(self, gains: Gains, trial: int | None = None) -> EpisodeResult:
        """The nominal synthetic walk; trial ``trial`` of the robust one; the mean of the ``trials``
        trials when robust and no trial is named (as ``robust_episode``)."""
        if trial is None and self.trials:
            return combine_results([self.episode(gains, j) for j in range(self.trials)])
        started = time.perf_counter()
        u = gains.to_normalised()
        fraction = synthetic_walked_fraction(u) if trial is None else synthetic_trial_fraction(u, trial)
        success = fraction >= 1.0
        self._spend(self.cost_s * fraction)
        torque = 40.0 + 60.0 * float(np.sum((u - 0.35) ** 2))
        walked = self.duration_s if success else fraction * self.duration_s
        return EpisodeResult(
            success=success,
            walked_time_s=walked,
            duration_s=self.duration_s,
            failure=Failure.NONE if success else Failure.BASE_TOO_LOW,
            distance_m=0.05 * walked,
            mean_torque_norm_nm=torque,
            wall_time_s=time.perf_counter() - started,
            failure_detail="" if success else "synthetic fall",
        )

    def _spend(self, cost_s: float) -> None:
        if cost_s <= 0:
            return
        if self.cost == "sleep":
            time.sleep(cost_s)
            return
        deadline = time.perf_counter() + cost_s
        x = 0.0
        while time.perf_counter() < deadline:
            for _ in range(1000):
                x += 1e-9


__all__ = ["SYNTHETIC_OPTIMUM", "SYNTHETIC_SCALES", "SyntheticProblem", "synthetic_trial_fraction",
           "synthetic_walked_fraction"]
