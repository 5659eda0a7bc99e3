"""Planning layer: trajectory specs -> footsteps, ZMP/CoM references and swing-foot motion."""

from walktune.planning.footsteps import LEFT, RIGHT, Footstep
from walktune.planning.plan import FootReference, WalkingPlan
from walktune.planning.trajectory import TrajectorySpec, builtin_trajectory_names, load_trajectory

__all__ = ["LEFT", "RIGHT", "Footstep", "FootReference", "WalkingPlan", "TrajectorySpec",
           "builtin_trajectory_names", "load_trajectory"]
