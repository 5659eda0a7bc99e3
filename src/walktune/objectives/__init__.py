"""The paper's objectives, to be maximised.

G1 = 1 / (t* - t) and G2 = 1 / (W1 (t* - t) + W2 ||tau_mean||), with t the walked time and t* the
trajectory duration. A complete walk makes t* - t zero; the paper's code used t* = T + dt_sim
(dt_sim = 2 ms) and accumulated time in floating point, which turned a complete walk into
1 / 2e-13 = 4.85e15. Here the remaining time is floored at ``MIN_REMAINING_TIME_S`` = 2 ms (the
paper's dt_sim, without the artefact), so a complete walk has the finite, documented
G1 = 1 / 0.002 = 500 and G2 = 1 / (W1 * 0.002 + W2 ||tau||) (about 4.5 for iCub): every complete
walk ties under G1 and is ranked by its torque under G2.
"""

from __future__ import annotations

from collections.abc import Callable

from walktune.errors import ConfigurationError
from walktune.simulation.result import EpisodeResult

W1 = 100.0
W2 = 0.001
MIN_REMAINING_TIME_S = 0.002


def _remaining_time_s(result: EpisodeResult) -> float:
    if result.success:
        return MIN_REMAINING_TIME_S
    return max(result.duration_s - result.walked_time_s, MIN_REMAINING_TIME_S)


def g1(result: EpisodeResult) -> float:
    """Inverse of the time left to walk."""
    return 1.0 / _remaining_time_s(result)


def g2(result: EpisodeResult, w1: float = W1, w2: float = W2) -> float:
    """Inverse of the weighted time left plus the mean joint-torque norm."""
    return 1.0 / (w1 * _remaining_time_s(result) + w2 * result.mean_torque_norm_nm)


OBJECTIVES: dict[str, Callable[[EpisodeResult], float]] = {"g1": g1, "g2": g2}


def get_objective(name: str) -> Callable[[EpisodeResult], float]:
    try:
        return OBJECTIVES[name.lower()]
    except KeyError:
        raise ConfigurationError(f"unknown objective {name!r}; choose one of {', '.join(OBJECTIVES)}") from None


__all__ = ["g1", "g2", "get_objective", "OBJECTIVES", "W1", "W2", "MIN_REMAINING_TIME_S"]
