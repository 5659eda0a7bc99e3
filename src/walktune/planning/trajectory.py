"""A walking trajectory as data: gait timing, strides, path shape. A new walk is a new YAML file."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any

from walktune.errors import TrajectoryError
from walktune.files import parse_yaml, preview, read_text_file

_PATH_KINDS = ("straight", "parabola")
_PATH_KEYS = {"kind", "lateral_m"}
_NUMBER_FIELDS = ("duration_s", "stride_m", "initial_double_support_s", "double_support_s", "swing_s",
                  "swing_height_m", "arm_swing_rad")
_TEXT_FIELDS = ("name", "first_swing_foot", "description")
MAX_STEPS = 200  # a 200-step plan is 400 s of walking; more would only build huge plans
MAX_DURATION_S = 600.0  # 30 times the paper's 20 s walk; one takes about 45 s of wall time


def walk_duration_s(spec: TrajectorySpec, duration_s: float | None, scored: bool = True) -> float:
    """The duration of a walk on ``spec`` (``None``: the trajectory's own), checked.

    At most MAX_DURATION_S. A scored walk (evaluate, tune, validate) must also last until the
    end of the first step (initial double support plus one swing; the initial double support
    for a trajectory without steps): a shorter walk never lifts a foot, so it "completes"
    trivially and G1/G2 would rank it above any real walk.
    """
    value = spec.duration_s if duration_s is None else duration_s
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
        raise TrajectoryError(f"duration must be a positive number of seconds, got {preview(value)}")
    if value > MAX_DURATION_S:
        raise TrajectoryError(f"duration must be at most {MAX_DURATION_S:g} s, got {value:g}")
    first_step_end_s = spec.initial_double_support_s + (spec.swing_s if spec.steps else 0.0)
    if scored and value < first_step_end_s:
        raise TrajectoryError(
            f"duration {value:g} s ends before the first step of {spec.name!r} ({first_step_end_s:g} s): "
            "such a walk completes without walking, and G1/G2 would rank it above any real walk")
    return float(value)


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
            (0 < self.duration_s <= MAX_DURATION_S, f"duration_s must be in (0, {MAX_DURATION_S:g}] s, got {self.duration_s}"),
            (self.steps >= 0, f"steps must be >= 0, got {self.steps}"),
            (0 <= self.stride_m <= 0.5, f"stride_m must be in [0, 0.5] m, got {self.stride_m}"),
            (0 < self.initial_double_support_s <= 60, "initial_double_support_s must be in (0, 60] s"),
            (0 < self.double_support_s <= 10, f"double_support_s must be in (0, 10] s, got {self.double_support_s}"),
            (0.2 <= self.swing_s <= 10, f"swing_s must be in [0.2, 10] s, got {self.swing_s}"),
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
        unknown = sorted(set(map(str, data)) - known)
        if unknown:
            raise TrajectoryError(f"trajectory {origin}: unknown field(s) {unknown}")
        _check_types(data, origin)
        try:
            return cls(**data)
        except TypeError as exc:
            raise TrajectoryError(f"trajectory {origin}: {exc}") from None


def _check_types(data: dict[str, Any], origin: str) -> None:
    """Each field of the YAML has its type (a bool or a quoted number is not a number)."""
    def bad(name: str, wanted: str) -> TrajectoryError:
        return TrajectoryError(f"trajectory {origin}: {name} must be {wanted}, got {preview(data[name])}")

    for name in _NUMBER_FIELDS:
        if name in data and (isinstance(data[name], bool) or not isinstance(data[name], (int, float))):
            raise bad(name, "a number")
    for name in _TEXT_FIELDS:
        if name in data and not isinstance(data[name], str):
            raise bad(name, "text")
    if "steps" in data and (isinstance(data["steps"], bool) or not isinstance(data["steps"], int)
                            or not 0 <= data["steps"] <= MAX_STEPS):
        raise bad("steps", f"a whole number in [0, {MAX_STEPS}]")
    path = data.get("path", {"kind": "straight"})
    if not isinstance(path, dict) or set(map(str, path)) - _PATH_KEYS:
        raise bad("path", f"a mapping of {sorted(_PATH_KEYS)}")
    lateral = path.get("lateral_m", 0.0)
    if isinstance(lateral, bool) or not isinstance(lateral, (int, float)) or not abs(lateral) <= 0.5:
        raise TrajectoryError(f"trajectory {origin}: path.lateral_m must be a number within +-0.5 m, got {preview(lateral)}")


def builtin_trajectory_names() -> list[str]:
    folder = resources.files("walktune.planning") / "trajectories"
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".yaml"))


def load_trajectory(name: str | Path = "forward") -> TrajectorySpec:
    """A built-in trajectory by name, or a YAML file by path."""
    text: str
    if str(name).endswith((".yaml", ".yml")):
        text = read_text_file(name, "trajectory file", TrajectoryError)
    else:
        names = builtin_trajectory_names()
        if str(name) not in names:
            raise TrajectoryError(f"unknown trajectory {name!r}; available: {', '.join(names)} (or a YAML path)")
        text = (resources.files("walktune.planning") / "trajectories" / f"{name}.yaml").read_text()
    data = parse_yaml(text, f"trajectory {str(name)!r}", TrajectoryError)
    return TrajectorySpec.from_dict(data, origin=str(name))
