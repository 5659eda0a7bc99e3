"""The one preset table, for ``tune`` (one study) and ``campaign`` (a grid of studies).

A preset fills every setting not given explicitly.
  default: nothing: the engine's defaults (``StudySettings``: 300 evaluations, the algorithm's
           population, 20 s walks); a study only.
  paper:   the paper's experiment - GA, 10 runs of 30 000 evaluations, population 100, 20 s walks.
  laptop:  the same experiment scaled to finish on a 2-core laptop within an hour: 5 algorithms x
           2 objectives x 5 runs x 40 evaluations = 2 000 twenty-second walks. On an idle 2-core
           machine a full walk costs ~2.3 s on one core and two workers give ~1.6x, so with ~80 %
           of the evaluations walking the full 20 s (the rest fall early and return early) that is
           ~1.2 s per evaluation, ~40 min in all. The population shrinks with the budget (10: four
           generations) so that the generational methods still make generations; the walk keeps
           its 20 s so that "a full walk" and the objectives mean what they mean in the paper;
           5 runs is the fewest for which median and quartiles are order statistics of real runs.
"""

from __future__ import annotations

from typing import Any

from walktune.errors import ConfigurationError

# The paper's algorithm settings that differ from the engine's defaults: CMA-ES sigma^2 = 10 of the
# paper's code is sigma0 = 0.5 box widths in nevergrad 1.0.12.
PAPER_ALGORITHM_OPTIONS: dict[str, dict[str, Any]] = {"cmaes": {"sigma0": 0.5}}

PRESETS: dict[str, dict[str, Any]] = {
    "default": {},
    "paper": {"algorithm": "ga", "budget": 30000, "popsize": 100, "runs": 10, "duration_s": 20.0,
              "options": PAPER_ALGORITHM_OPTIONS},
    "laptop": {"budget": 40, "popsize": 10, "runs": 5, "duration_s": 20.0, "options": PAPER_ALGORITHM_OPTIONS},
}
CAMPAIGN_PRESETS: tuple[str, ...] = tuple(name for name, values in PRESETS.items() if "runs" in values)
CAMPAIGN_PRESET = "laptop"  # a campaign's when none is given


def preset(name: str, campaign: bool = False) -> dict[str, Any]:
    """A copy of the preset ``name`` (ConfigurationError listing the presets)."""
    names = CAMPAIGN_PRESETS if campaign else tuple(PRESETS)
    if name not in names:
        raise ConfigurationError(f"unknown preset {name!r}; choose one of {', '.join(names)}")
    return {k: (dict(v) if isinstance(v, dict) else v) for k, v in PRESETS[name].items()}


def study_preset(name: str | None, explicit: dict[str, Any]) -> dict[str, Any]:
    """One study's explicit settings: the preset's, overridden by ``explicit``.

    The preset's options are those of the chosen algorithm; explicit options are added to them.
    """
    values = preset("default" if name is None else name)
    values.pop("runs", None)
    per_algorithm = values.pop("options", {})
    values.update({k: v for k, v in explicit.items() if k != "options"})
    options = {**per_algorithm.get(str(values.get("algorithm")), {}), **explicit.get("options", {})}
    if options:
        values["options"] = options
    return values


__all__ = ["CAMPAIGN_PRESET", "CAMPAIGN_PRESETS", "PAPER_ALGORITHM_OPTIONS", "PRESETS", "preset", "study_preset"]
