"""A walking trajectory as data: gait timing, strides, path shape. A new walk is a new YAML file."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from walktune.errors import TrajectoryError

_PATH_KINDS = ("straight", "parabola")


@dataclass(frozen=True)
class TrajectorySpec:
    name: str
    duration_s: float
    steps: int
    stride_m: float
    initial_double_support_s: float
    double_support_s: float
    swing_s: float
    swing_height_m: float
    first_swing_foot: str = "left"
    path: dict[str, Any] = field(default_factory=lambda: {"kind": "straight"})
    arm_swing_rad: float = 0.0
    description: str = ""

    def __post_init__(self) -> None:
        checks = [
            (self.duration_s > 0, f"duration_s must be > 0, got {self.duration_s}"),
            (self.steps >= 0, f"steps must be >= 0, got {self.steps}"),
            (0 <= self.stride_m <= 0.5, f"stride_m must be in [0, 0.5] m, got {self.stride_m}"),
            (self.initial_double_support_s > 0, "initial_double_support_s must be > 0"),
            (self.double_support_s > 0, f"double_support_s must be > 0, got {self.double_support_s}"),
            (self.swing_s >= 0.2, f"swing_s must be >= 0.2 s, got {self.swing_s}"),
            (0 <= self.swing_height_m <= 0.2, f"swing_height_m must be in [0, 0.2] m, got {self.swing_height_m}"),
            (self.first_swing_foot in ("left", "right"), "first_swing_foot must be 'left' or 'right'"),
            (self.path.get("kind") in _PATH_KINDS, f"path.kind must be one of {_PATH_KINDS}"),
            (abs(self.arm_swing_rad) <= 0.6, "arm_swing_rad must be within +-0.6 rad"),
            (all(math.isfinite(v) for v in (self.duration_s, self.stride_m, self.swing_height_m)), "values must be finite"),
        ]
        for ok, message in checks:
            if not ok:
                raise TrajectoryError(f"trajectory {self.name!r}: {message}")

    @property
    def walking_end_s(self) -> float:
        """Time the last foot lands."""
        return self.initial_double_support_s + self.steps * self.swing_s + max(self.steps - 1, 0) * self.double_support_s

    def with_duration(self, duration_s: float) -> TrajectorySpec:
        return replace(self, duration_s=duration_s)

    @classmethod
    def from_dict(cls, data: dict[str, Any], origin: str = "<dict>") -> TrajectorySpec:
        if not isinstance(data, dict):
            raise TrajectoryError(f"trajectory {origin}: expected a mapping")
        known = set(cls.__dataclass_fields__)
        unknown = sorted(set(data) - known)
        if unknown:
            raise TrajectoryError(f"trajectory {origin}: unknown field(s) {unknown}")
        try:
            return cls(**data)
        except TypeError as exc:
            raise TrajectoryError(f"trajectory {origin}: {exc}") from None


def builtin_trajectory_names() -> list[str]:
    folder = resources.files("walktune.planning") / "trajectories"
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".yaml"))


def load_trajectory(name: str | Path = "forward") -> TrajectorySpec:
    """A built-in trajectory by name, or a YAML file by path."""
    text: str
    if str(name).endswith((".yaml", ".yml")):
        try:
            text = Path(name).read_text()
        except OSError as exc:
            raise TrajectoryError(f"cannot read trajectory file {str(name)!r}: {exc.strerror}") from None
    else:
        names = builtin_trajectory_names()
        if name not in names:
            raise TrajectoryError(f"unknown trajectory {name!r}; available: {', '.join(names)} (or a YAML path)")
        text = (resources.files("walktune.planning") / "trajectories" / f"{name}.yaml").read_text()
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise TrajectoryError(f"trajectory {name}: invalid YAML: {exc}") from None
    return TrajectorySpec.from_dict(data, origin=str(name))
