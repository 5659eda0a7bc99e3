"""The objectives, to be maximised: the paper's G1 and G2, and ``success`` for tasks of several trials.

G1 = 1 / (t* - t) and G2 = 1 / (W1 (t* - t) + W2 ||tau_mean||), with t the walked time and t* the
trajectory duration. A complete walk makes t* - t zero; the paper's code used t* = T + dt_sim
(dt_sim = 2 ms) and accumulated time in floating point, which turned a complete walk into
1 / 2e-13 = 4.85e15. Here the remaining time is floored at ``MIN_REMAINING_TIME_S`` = 2 ms (the
paper's dt_sim, without the artefact), so a complete walk has the finite, documented
G1 = 1 / 0.002 = 500 and G2 = 1 / (W1 * 0.002 + W2 ||tau||) (about 4.5 for iCub): every complete
walk ties under G1 and is ranked by its torque under G2. On a task of several trials (K perturbed
walks, or several trajectories) G1 and G2 score the mean walk (``simulation.result.combine_results``:
mean walked time, mean torque; complete only when every trial is), exactly as ``--trials K`` did.

``success`` ranks by what users tune for, lexicographically: the number of trials walked to the end
first, then how far the others got, then torque and CoM tracking on the trials that walked::

    success = S + 0.5 f + 0.3 c_tau + 0.19 c_com

with S the trials walked to the end (0..n), f the mean walked fraction over all n trials (walked
time / duration, in [0, 1]), c_tau = mean over the S complete trials of max(0, 1 - tau / 100 N m)
(tau: the trial's mean joint-torque norm; iCub walks at 23-45 N m) and c_com = the same mean of
max(0, 1 - e / 5 cm) (e: the trial's RMS horizontal CoM tracking error relative to the feet,
``EpisodeResult.com_tracking_rms_m``: 3 mm on the paper's walk, 23 mm at 0.3-0.4 m/s); both are 0
when no trial completes. The fractional part is below 0.99, so one more
complete trial always beats any gain in walked time, torque or tracking; on a nominal task (one
trial) a complete walk scores 1.5 + 0.3 c_tau + 0.19 c_com and a fall 0.5 t / t*.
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


SUCCESS_WALKED_WEIGHT = 0.5
SUCCESS_TORQUE_WEIGHT = 0.3
SUCCESS_TRACKING_WEIGHT = 0.19
TORQUE_REFERENCE_NM = 100.0
TRACKING_REFERENCE_M = 0.05


def success(result: EpisodeResult) -> float:
    """Trials walked to the end, then walked fraction, torque and CoM tracking (module docstring)."""
    trials = result.trial_results
    complete = [t for t in trials if t.success]
    walked = sum(min(t.walked_time_s / t.duration_s, 1.0) if t.duration_s > 0 else 0.0 for t in trials) / len(trials)
    score = len(complete) + SUCCESS_WALKED_WEIGHT * walked
    if complete:
        torque = sum(max(0.0, 1.0 - t.mean_torque_norm_nm / TORQUE_REFERENCE_NM) for t in complete) / len(complete)
        tracking = sum(max(0.0, 1.0 - t.com_tracking_rms_m / TRACKING_REFERENCE_M) for t in complete) / len(complete)
        score += SUCCESS_TORQUE_WEIGHT * torque + SUCCESS_TRACKING_WEIGHT * tracking
    return float(score)


OBJECTIVES: dict[str, Callable[[EpisodeResult], float]] = {"g1": g1, "g2": g2, "success": success}


def get_objective(name: str) -> Callable[[EpisodeResult], float]:
    try:
        return OBJECTIVES[name.lower()]
    except KeyError:
        raise ConfigurationError(f"unknown objective {name!r}; choose one of {', '.join(OBJECTIVES)}") from None


__all__ = ["g1", "g2", "get_objective", "success", "OBJECTIVES", "W1", "W2", "MIN_REMAINING_TIME_S"]
