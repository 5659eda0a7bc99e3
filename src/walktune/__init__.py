"""walktune: automatic tuning of all the gains of a humanoid walking controller.

The public API: ``load_robot``, ``Gains``, ``simulate``, ``objectives.g1/g2``, ``load_trajectory``.
Data flows one way: trajectory -> controller -> simulator -> episode result -> objective -> optimiser.
"""

from __future__ import annotations

from walktune import objectives
from walktune.errors import WalktuneError
from walktune.gains import GAIN_NAMES, GAIN_SPECS, Gains
from walktune.planning import load_trajectory
from walktune.robot import Robot, load_robot
from walktune.simulation import EpisodeResult, Failure, simulate

__version__ = "0.1.0"

__all__ = [
    "EpisodeResult", "Failure", "GAIN_NAMES", "GAIN_SPECS", "Gains", "Robot", "WalktuneError",
    "load_robot", "load_trajectory", "objectives", "simulate", "__version__",
]
