"""Typed record of one simulated walk: what the objectives, storage and reports consume."""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from enum import Enum
from typing import Any

import numpy as np

from walktune.errors import ConfigurationError


class Failure(str, Enum):
    """Why an episode ended before its duration. NONE means it completed."""

    NONE = "none"
    BASE_TOO_LOW = "base_too_low"
    TORSO_TILTED = "torso_tilted"
    SELF_FLOOR_CONTACT = "body_touched_floor"
    MPC_FAILED = "mpc_failed"
    IK_FAILED = "ik_failed"
    NAN = "nan"
    NOT_WALKED = "not_walked"  # a trial a multi-fidelity vector never reached (``k_trial_lower_bound``)


@dataclass(frozen=True)
class EpisodeResult:
    """Outcome of ``simulate``. Times in seconds of simulated time unless named ``wall``."""

    success: bool
    walked_time_s: float
    duration_s: float
    failure: Failure
    distance_m: float
    mean_torque_norm_nm: float
    wall_time_s: float
    failure_detail: str = ""
    # RMS over the walked ticks of the horizontal CoM tracking error relative to the feet, in [m]: (true
    # CoM - mean of the true feet) - (reference CoM - mean of the planned feet), so that a heading drift
    # over a long walk does not count (0 for a state that diverged to NaN: such a walk is a failure)
    com_tracking_rms_m: float = 0.0
    # How far the feet end from where the plan has them, in [m] (the larger of the two, horizontal): a walk counts
    # as complete wherever it ends, this says where (a fast walk strays by up to 1.4 m in 20 s without the heading
    # loop, ``control.heading_loop``). 0 for a state that diverged to NaN. Not stored in studies.
    off_plan_m: float = 0.0
    # the walks this result summarises, one per trial of a task (``combine_results``);
    # empty for a single walk, which is its own only trial
    trials: tuple[EpisodeResult, ...] = field(default=(), repr=False, compare=False)
    signals: dict[str, np.ndarray] | None = field(default=None, repr=False, compare=False)
    # wall seconds spent in each part: "mpc", "qp", "physics" (the rest is glue and sensing)
    timings_s: dict[str, float] = field(default_factory=dict, repr=False, compare=False)

    @property
    def trial_results(self) -> tuple[EpisodeResult, ...]:
        """The per-trial walks (this one alone when it is a single walk)."""
        return self.trials or (self,)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (signals left out)."""
        return {
            "success": self.success,
            "walked_time_s": self.walked_time_s,
            "duration_s": self.duration_s,
            "failure": self.failure.value,
            "failure_detail": self.failure_detail,
            "distance_m": self.distance_m,
            "mean_torque_norm_Nm": self.mean_torque_norm_nm,
            "com_tracking_rms_m": self.com_tracking_rms_m,
            "off_plan_m": self.off_plan_m,
            "wall_time_s": self.wall_time_s,
        }


_FELL_SUFFIX = " perturbed episodes fell; first: "


def fell_of_trials(failure_detail: str) -> tuple[int, int] | None:
    """(fell, trials) of a combined episode's ``failure_detail`` (``combine_results``); None for a single walk's."""
    head, sep, _ = failure_detail.partition(_FELL_SUFFIX)
    fell, slash, trials = head.partition("/")
    if not sep or not slash or not fell.isdigit() or not trials.isdigit():
        return None
    return int(fell), int(trials)


def combine_results(results: Sequence[EpisodeResult]) -> EpisodeResult:
    """The mean episode of several (see ``robust_episode``); ``trials`` keeps each one (no signals)."""
    if not results:
        raise ConfigurationError("no episodes to combine")
    fell = [r for r in results if not r.success]
    failure = Failure.NONE
    detail = ""
    if fell:
        failure = Counter(r.failure for r in fell).most_common(1)[0][0]
        detail = f"{len(fell)}/{len(results)}{_FELL_SUFFIX}{fell[0].failure_detail}"
    timings: dict[str, float] = {}
    for r in results:
        for key, value in r.timings_s.items():
            timings[key] = timings.get(key, 0.0) + value
    mean_walked = float(np.mean([r.walked_time_s for r in results]))
    duration = results[0].duration_s
    return EpisodeResult(
        success=not fell,
        walked_time_s=duration if not fell else min(mean_walked, duration),
        duration_s=duration,
        failure=failure,
        distance_m=float(np.mean([r.distance_m for r in results])),
        mean_torque_norm_nm=float(np.mean([r.mean_torque_norm_nm for r in results])),
        wall_time_s=float(sum(r.wall_time_s for r in results)),
        failure_detail=detail,
        com_tracking_rms_m=float(np.mean([r.com_tracking_rms_m for r in results])),
        off_plan_m=float(np.mean([r.off_plan_m for r in results])),
        trials=tuple(replace(r, signals=None, trials=()) for r in results),
        timings_s=timings,
    )


__all__ = ["EpisodeResult", "Failure", "combine_results", "fell_of_trials"]
