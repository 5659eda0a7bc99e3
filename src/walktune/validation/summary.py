"""What a validation found: its trials, and per group the success rate with its 95 % interval,
walked time, torque and failures (``ValidationReport``)."""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from walktune.simulation.perturbations import Perturbation, PerturbationSpec
from walktune.simulation.result import EpisodeResult


@dataclass(frozen=True)
class Trial:
    """One validation episode."""

    group: str  # a kind, "combined", or "nominal"
    index: int
    perturbation: Perturbation | None
    result: EpisodeResult

    def to_dict(self) -> dict[str, Any]:
        return {
            "group": self.group,
            "trial": self.index,
            "perturbation": self.perturbation.describe() if self.perturbation is not None else None,
            "result": self.result.to_dict(),
        }


def wilson_interval(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95 % Wilson score interval of a success rate."""
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    denominator = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denominator
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denominator
    return (max(0.0, centre - half), min(1.0, centre + half))


@dataclass(frozen=True)
class GroupSummary:
    group: str
    trials: int
    successes: int
    walked_time_mean_s: float
    walked_time_min_s: float
    torque_mean_nm: float
    torque_std_nm: float
    failures: dict[str, int]

    @property
    def success_rate(self) -> float:
        return self.successes / self.trials if self.trials else float("nan")

    @classmethod
    def of(cls, group: str, trials: Sequence[Trial]) -> GroupSummary:
        results = [t.result for t in trials]
        torques = np.array([r.mean_torque_norm_nm for r in results])
        walked = np.array([r.walked_time_s for r in results])
        return cls(
            group=group,
            trials=len(results),
            successes=sum(r.success for r in results),
            walked_time_mean_s=float(walked.mean()),
            walked_time_min_s=float(walked.min()),
            torque_mean_nm=float(torques.mean()),
            torque_std_nm=float(torques.std()),
            failures=dict(Counter(r.failure.value for r in results if not r.success)),
        )

    def to_dict(self) -> dict[str, Any]:
        low, high = wilson_interval(self.successes, self.trials)
        return {
            "trials": self.trials,
            "successes": self.successes,
            "success_rate": self.success_rate,
            "success_rate_ci95": [low, high],
            "walked_time_mean_s": self.walked_time_mean_s,
            "walked_time_min_s": self.walked_time_min_s,
            "mean_torque_norm_Nm": self.torque_mean_nm,
            "mean_torque_norm_std_Nm": self.torque_std_nm,
            "failures": self.failures,
        }


@dataclass(frozen=True)
class ValidationReport:
    """``validate``'s outcome. ``groups``: the nominal run, one group per kind (N trials with that
    kind alone), and ``combined`` (N trials with every kind at once, the headline rate)."""

    spec: PerturbationSpec
    trials_per_group: int
    seed: int
    trajectory: str
    duration_s: float
    trials: tuple[Trial, ...]

    def group(self, name: str) -> list[Trial]:
        return [t for t in self.trials if t.group == name]

    @property
    def group_names(self) -> list[str]:
        seen: list[str] = []
        for t in self.trials:
            if t.group not in seen:
                seen.append(t.group)
        return seen

    def summaries(self) -> dict[str, GroupSummary]:
        return {name: GroupSummary.of(name, self.group(name)) for name in self.group_names}

    @property
    def success_rate(self) -> float:
        """Headline: the combined group's rate (the single kind's when only one kind is on)."""
        for name in ("combined", *self.spec.kinds, "nominal"):
            group = self.group(name)
            if group:
                return GroupSummary.of(name, group).success_rate
        return float("nan")

    def overall(self) -> GroupSummary:
        """Every perturbed trial pooled (per-kind and combined)."""
        perturbed = [t for t in self.trials if t.group != "nominal"]
        return GroupSummary.of("overall", perturbed or list(self.trials))

    def to_dict(self, episodes: bool = True) -> dict[str, Any]:
        out: dict[str, Any] = {
            "trajectory": self.trajectory,
            "duration_s": self.duration_s,
            "perturbation": str(self.spec),
            "perturbation_sizes": self.spec.to_dict(),
            "trials_per_group": self.trials_per_group,
            "seed": self.seed,
            "success_rate": self.success_rate,
            "overall": self.overall().to_dict(),
            "groups": {name: s.to_dict() for name, s in self.summaries().items()},
        }
        if episodes:
            out["episodes"] = [t.to_dict() for t in self.trials]
        return out


__all__ = ["GroupSummary", "Trial", "ValidationReport", "wilson_interval"]
