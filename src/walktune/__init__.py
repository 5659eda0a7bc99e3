"""walktune: automatic tuning of all the gains of a humanoid walking controller.

The public API: ``load_robot``, ``Gains``, ``simulate``, ``objectives.g1/g2``, ``load_trajectory``
for one walk; ``tune`` (a study), ``campaign`` (the comparison) and ``validate`` (a gain set under
perturbations) for the product, imported on first use (they bring the executors and storage).
Data flows one way: trajectory -> controller -> simulator -> episode result -> objective -> optimiser.
"""

from walktune.errors import WalktuneError

# not `from typing import TYPE_CHECKING`: typing (with re) is 6 ms of the command's start-up that a
# Ctrl-C would turn into a traceback, before the entry point installs its handlers; type checkers
# read a local TYPE_CHECKING constant the same way
TYPE_CHECKING = False

if TYPE_CHECKING:
    from walktune import objectives
    from walktune.gains import GAIN_NAMES, GAIN_SPECS, Gains
    from walktune.planning import load_trajectory
    from walktune.robot import Robot, load_robot
    from walktune.simulation import EpisodeResult, Failure, simulate

__version__ = "0.1.0"

# Everything is imported on first use: `import walktune` stays instant, so the command's own
# signal handling starts before MuJoCo and numpy load (a Ctrl-C then is one line, not a traceback).
_LAZY = {
    "objectives": ("walktune.objectives", None),
    "GAIN_NAMES": ("walktune.gains", "GAIN_NAMES"), "GAIN_SPECS": ("walktune.gains", "GAIN_SPECS"),
    "Gains": ("walktune.gains", "Gains"), "load_trajectory": ("walktune.planning", "load_trajectory"),
    "Robot": ("walktune.robot", "Robot"), "load_robot": ("walktune.robot", "load_robot"),
    "EpisodeResult": ("walktune.simulation", "EpisodeResult"), "Failure": ("walktune.simulation", "Failure"),
    "simulate": ("walktune.simulation", "simulate"),
    "tune": ("walktune.tuning.api", "tune"),
    "campaign": ("walktune.tuning.api", "campaign"),
    "validate": ("walktune.validation", "validate"),
    "StudySettings": ("walktune.tuning.settings", "StudySettings"),
    "CampaignSettings": ("walktune.tuning.campaign_settings", "CampaignSettings"),
}


def __getattr__(name: str):  # PEP 562: the engine is imported only when used
    if name not in _LAZY:
        raise AttributeError(f"module 'walktune' has no attribute {name!r}")
    import importlib

    module, attribute = _LAZY[name]
    loaded = importlib.import_module(module)
    return loaded if attribute is None else getattr(loaded, attribute)


__all__ = [
    "EpisodeResult", "Failure", "GAIN_NAMES", "GAIN_SPECS", "Gains", "Robot", "WalktuneError",
    "load_robot", "load_trajectory", "objectives", "simulate", "__version__",
    "tune", "campaign", "validate", "StudySettings", "CampaignSettings",
]
