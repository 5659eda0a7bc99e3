"""Robot layer: profiles (data) and the MuJoCo model built from them."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from walktune.robot.builder import GRAVITY_MPS2, build_robot
from walktune.robot.model import Robot
from walktune.robot.profile import RobotProfile, builtin_profile_names, load_builtin_profile

DEFAULT_ROBOT = "icub"


def load_robot(name: str = DEFAULT_ROBOT, model_path: str | Path | None = None, visual: bool = False) -> Robot:
    """Build a robot by built-in profile name (``icub``, ``ergocub``) or profile YAML path."""
    return _load_robot_cached(str(name), None if model_path is None else str(model_path), bool(visual))


@lru_cache(maxsize=8)
def _load_robot_cached(name: str, model_path: str | None, visual: bool) -> Robot:
    if name.endswith((".yaml", ".yml")):
        profile = RobotProfile.load(name)
    else:
        profile = load_builtin_profile(name.lower())
    return build_robot(profile, model_path, visual)


__all__ = ["Robot", "RobotProfile", "load_robot", "builtin_profile_names", "GRAVITY_MPS2", "DEFAULT_ROBOT"]
