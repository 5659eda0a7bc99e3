"""Simulation layer: runs the controller on the MuJoCo robot and reports an EpisodeResult."""

from walktune.simulation.episode import FallCriteria, simulate
from walktune.simulation.result import EpisodeResult, Failure

__all__ = ["simulate", "EpisodeResult", "Failure", "FallCriteria"]
