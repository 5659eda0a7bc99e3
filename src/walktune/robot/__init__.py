"""Robot layer: profiles (data) and the MuJoCo model built from them."""

from __future__ import annotations

import os
from functools import lru_cache
from pathlib import Path

from walktune.robot.builder import GRAVITY_MPS2, build_robot
from walktune.robot.model import Robot
from walktune.robot.profile import RobotProfile, builtin_profile_names, load_builtin_profile

DEFAULT_ROBOT = "icub"


def _profile(name: str) -> RobotProfile:
    if name.endswith((".yaml", ".yml")):
        return RobotProfile.load(name)
    return load_builtin_profile(name.lower())


def load_robot(name: str = DEFAULT_ROBOT, model_path: str | Path | None = None, visual: bool = False) -> Robot:
    """Build a robot by built-in profile name (``icub``, ``ergocub``) or profile YAML path.

    ``model_path`` is the model of a robot walktune does not ship (ergoCub); without it, the
    profile's environment variable (``WALKTUNE_ERGOCUB_MODEL``) is read. Robots shipped on PyPI
    (iCub) ignore it. Built robots are cached per process by profile, absolute path and visuals.
    """
    name = str(name)
    profile = _profile(name)
    if profile.source.get("kind") == "icub-models":
        model_path = None
    elif model_path is None and profile.source.get("env_var"):
        model_path = os.environ.get(profile.source["env_var"]) or None
    if model_path is not None and str(model_path).strip():
        model_path = str(Path(model_path).expanduser().resolve())
    return _load_robot_cached(name, model_path, bool(visual))


@lru_cache(maxsize=8)
def _load_robot_cached(name: str, model_path: str | None, visual: bool) -> Robot:
    return build_robot(_profile(name), model_path, visual)


__all__ = ["Robot", "RobotProfile", "load_robot", "builtin_profile_names", "GRAVITY_MPS2", "DEFAULT_ROBOT"]
