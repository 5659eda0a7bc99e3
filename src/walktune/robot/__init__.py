"""Robot layer: profiles (data) and the MuJoCo model built from them."""

from __future__ import annotations

import os
from functools import lru_cache
from pathlib import Path

from walktune.errors import RobotModelError
from walktune.robot.builder import GRAVITY_MPS2, build_robot
from walktune.robot.model import Robot
from walktune.robot.profile import RobotProfile, builtin_profile_names, load_builtin_profile
from walktune.robot.urdf_source import resolve_urdf_path

DEFAULT_ROBOT = "icub"


def _profile(name: str) -> RobotProfile:
    if name.endswith((".yaml", ".yml")):
        return RobotProfile.load(name)
    return load_builtin_profile(name.lower())


def load_robot(name: str = DEFAULT_ROBOT, robot_model: str | Path | None = None, visual: bool = False) -> Robot:
    """Build a robot by built-in profile name (``icub``, ``ergocub``) or profile YAML path.

    ``robot_model`` is the model of a robot walktune does not ship (ergoCub); without it, the
    profile's environment variable (``WALKTUNE_ERGOCUB_MODEL``) is read. Robots shipped on PyPI
    (iCub) refuse one (silently ignoring it would build another robot than the one asked for). Built robots are cached per process by profile, absolute path and visuals.
    """
    name = str(name)
    profile, robot_model = _source(name, robot_model)
    if robot_model is not None and str(robot_model).strip():
        robot_model = str(Path(robot_model).expanduser().resolve())
    return _load_robot_cached(name, robot_model, bool(visual))


def _source(name: str, robot_model: str | Path | None) -> tuple[RobotProfile, str | Path | None]:
    """The profile and the model path it will be built from (given, or the profile's variable)."""
    profile = _profile(name)
    if profile.source.get("kind") == "icub-models":
        if robot_model is not None:
            raise RobotModelError(
                f"robot {profile.name!r} is built from the PyPI package icub-models: --robot-model is for a "
                "robot walktune does not ship (ergocub)")
        return profile, None
    if robot_model is None and profile.source.get("env_var"):
        robot_model = os.environ.get(profile.source["env_var"]) or None
    return profile, robot_model


def check_robot_source(name: str = DEFAULT_ROBOT, robot_model: str | Path | None = None) -> None:
    """Raise RobotModelError if ``load_robot(name, robot_model)`` cannot find its profile or
    model file (checked in milliseconds, before a command starts any work)."""
    profile, robot_model = _source(str(name), robot_model)
    resolve_urdf_path(profile, robot_model)


@lru_cache(maxsize=8)
def _load_robot_cached(name: str, model_path: str | None, visual: bool) -> Robot:
    return build_robot(_profile(name), model_path, visual)


__all__ = ["Robot", "RobotProfile", "check_robot_source", "load_robot", "builtin_profile_names", "GRAVITY_MPS2", "DEFAULT_ROBOT"]
