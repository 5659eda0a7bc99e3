"""``CampaignSettings``: a campaign as a grid of studies (algorithms x objectives x runs) over one
``StudySettings`` template, with the per-run seeds and study file names it derives."""

from __future__ import annotations

import dataclasses
import zlib
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from walktune.errors import ConfigurationError
from walktune.objectives import get_objective
from walktune.optimisers import optimiser_class
from walktune.tuning.presets import CAMPAIGN_PRESET, PRESETS, preset
from walktune.tuning.settings import StudySettings, check_setting_names, renamed_on_read, task_mismatch

STUDIES_DIR = "studies"
DEFAULT_ALGORITHMS: tuple[str, ...] = ("ga", "cmaes", "de", "es", "random")
DEFAULT_OBJECTIVES: tuple[str, ...] = ("g1", "g2")
DEFAULT_PRESET = CAMPAIGN_PRESET
# Set per study from the grid; every other StudySettings field is shared through the template.
_PER_STUDY = ("algorithm", "objective", "seed", "options")
_SHARED = tuple(f.name for f in dataclasses.fields(StudySettings) if f.name not in _PER_STUDY)
_DEFAULT_TEMPLATE = StudySettings(**{k: v for k, v in PRESETS[CAMPAIGN_PRESET].items() if k in _SHARED})


def run_seed(campaign_seed: int, algorithm: str, objective: str, run: int) -> int:
    """The optimiser seed of run ``run`` (0-based) of ``algorithm`` on ``objective``: a 32-bit integer."""
    key = (int(run), zlib.crc32(algorithm.encode()), zlib.crc32(objective.encode()))
    return int(np.random.SeedSequence(int(campaign_seed), spawn_key=key).generate_state(1, np.uint32)[0])


def study_filename(algorithm: str, objective: str, run: int) -> str:
    return f"{algorithm}-{objective}-run{run:02d}.sqlite"


@dataclass(frozen=True)
class StudyEntry:
    """One study of a campaign; ``path`` is relative to the campaign folder."""

    algorithm: str
    objective: str
    run: int
    seed: int
    path: str

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class CampaignSettings:
    """A grid of studies: algorithms x objectives x runs, each made from the ``study`` template.

    ``study`` holds what the studies share (budget, popsize, the walk, bounds, robust scoring); its
    algorithm, objective, seed and options are set per study: the seed derived from the campaign
    ``seed`` (``run_seed``), the options from ``options`` (algorithm -> optimiser options).
    """

    algorithms: tuple[str, ...] = DEFAULT_ALGORITHMS
    objectives: tuple[str, ...] = DEFAULT_OBJECTIVES
    runs: int = PRESETS[CAMPAIGN_PRESET]["runs"]
    seed: int = 0
    options: dict[str, dict[str, Any]] = field(default_factory=dict)
    preset: str | None = None
    study: StudySettings = _DEFAULT_TEMPLATE

    @classmethod
    def build(cls, **values: Any) -> CampaignSettings:
        """From flat settings: grid fields, and shared study fields (budget, popsize, duration_s...)."""
        check_setting_names(values)
        shared = {k: values.pop(k) for k in list(values) if k in _SHARED}
        unknown = sorted(set(values) - {f.name for f in dataclasses.fields(cls)} - {"study"})
        if unknown:
            raise ConfigurationError(f"unknown campaign setting(s): {', '.join(unknown)}")
        template = dataclasses.replace(values.pop("study", _DEFAULT_TEMPLATE), **shared)
        return cls(**values, study=template)

    @classmethod
    def from_preset(cls, name: str | None, **explicit: Any) -> CampaignSettings:
        """The preset's values (default ``laptop``) overridden by every explicit, non-None value."""
        name = DEFAULT_PRESET if name is None else name
        values = preset(name, campaign=True)
        values.pop("algorithm", None)  # a campaign compares algorithms: its grid names them
        values.update({k: v for k, v in explicit.items() if v is not None})
        if "options" not in explicit:  # the preset's options of the algorithms in the campaign
            chosen = {str(a).strip().lower() for a in _as_tuple(values.get("algorithms", DEFAULT_ALGORITHMS), "algorithms")}
            values["options"] = {a: dict(o) for a, o in values.get("options", {}).items() if a in chosen}
        return cls.build(preset=name, **values)

    @property
    def budget(self) -> int:
        return self.study.budget

    @property
    def popsize(self) -> int | None:
        return self.study.popsize

    @property
    def duration_s(self) -> float:
        return self.study.duration_s

    def resolved(self) -> CampaignSettings:
        """Validate every setting; algorithm names become the registry's canonical ones."""
        algorithms = tuple(optimiser_class(a).name for a in _as_tuple(self.algorithms, "algorithms"))
        objectives = tuple(str(o).lower() for o in _as_tuple(self.objectives, "objectives"))
        for name, values in (("algorithm", algorithms), ("objective", objectives)):
            duplicates = sorted({v for v in values if values.count(v) > 1})
            if duplicates:
                raise ConfigurationError(f"{name} listed twice: {', '.join(duplicates)}")
        for objective in objectives:
            get_objective(objective)
        if isinstance(self.runs, bool) or not isinstance(self.runs, (int, np.integer)) or self.runs < 1:
            raise ConfigurationError(f"runs must be an integer >= 1, got {self.runs!r}")
        if not isinstance(self.seed, (int, np.integer)) or isinstance(self.seed, bool) or not 0 <= self.seed < 2**32:
            raise ConfigurationError(f"seed must be an integer in [0, 2**32), got {self.seed!r}")
        if not isinstance(self.options, dict) or not all(isinstance(o, dict) for o in self.options.values()):
            raise ConfigurationError("options must map an algorithm to its options")
        unknown = sorted(set(self.options) - set(algorithms))
        if unknown:
            raise ConfigurationError(f"options given for algorithms not in the campaign: {', '.join(unknown)}")
        resolved = dataclasses.replace(
            self, algorithms=algorithms, objectives=objectives, runs=int(self.runs), seed=int(self.seed),
            options={a: dict(o) for a, o in self.options.items() if o},
            study=dataclasses.replace(self.study, duration_s=float(self.study.duration_s)),
        )
        for entry in resolved.studies():  # budget, popsize, duration, robot name, options...
            resolved.study_settings(entry).resolved()
        return resolved

    def studies(self) -> list[StudyEntry]:
        """Every study, algorithm-major (algorithm, objective, run)."""
        return [
            StudyEntry(a, o, r, run_seed(self.seed, a, o, r), f"{STUDIES_DIR}/{study_filename(a, o, r)}")
            for a in self.algorithms for o in self.objectives for r in range(self.runs)
        ]

    def study_settings(self, entry: StudyEntry) -> StudySettings:
        return dataclasses.replace(self.study, algorithm=entry.algorithm, objective=entry.objective,
                                   seed=entry.seed, options=dict(self.options.get(entry.algorithm, {})))

    @property
    def total_budget(self) -> int:
        return len(self.algorithms) * len(self.objectives) * self.runs * self.budget

    def to_dict(self) -> dict[str, Any]:
        """Flat, as in the manifest: the grid's fields and the shared study fields."""
        shared = {k: v for k, v in self.study.to_dict().items() if k in _SHARED}
        return {"algorithms": list(self.algorithms), "objectives": list(self.objectives), "runs": self.runs,
                "seed": self.seed, "options": self.options, "preset": self.preset, **shared}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> CampaignSettings:
        """From a manifest's settings; each value is type-checked (ConfigurationError); a manifest written
        before a rename (``RENAMED_SETTINGS``) is read under today's names."""
        data = renamed_on_read(data)
        template = StudySettings.from_dict({k: v for k, v in data.items() if k in _SHARED})
        grid = {k: data[k] for k in ("algorithms", "objectives", "runs", "seed", "options", "preset") if k in data}
        for name in ("algorithms", "objectives"):
            if not isinstance(grid.get(name), list) or not all(isinstance(v, str) for v in grid[name]):
                raise ConfigurationError(f"setting {name!r} must be a list of names")
            grid[name] = tuple(grid[name])
        if grid.get("preset") is not None and not isinstance(grid["preset"], str):
            raise ConfigurationError("setting 'preset' must be a text")
        return cls(**grid, study=template)

    def mismatches(self, requested: dict[str, Any]) -> list[str]:
        """Requested settings that differ from this (stored) campaign's, as readable phrases."""
        if "task" in requested and requested["task"] != self.study.task:
            return [task_mismatch(requested["task"], self.study.task, "campaign")]
        out = []
        for name, value in requested.items():
            stored = getattr(self.study if name in _SHARED else self, name)
            if name == "algorithms":
                value = tuple(optimiser_class(a).name for a in _as_tuple(value, name))
            elif name == "objectives":
                value = tuple(str(o).lower() for o in _as_tuple(value, name))
            elif name == "duration_s":
                value = float(value)
            elif name == "options":
                value = {a: dict(o) for a, o in value.items() if o}
            if value != stored:
                out.append(f"{name} {_show(value)} (the campaign has {_show(stored)})")
        return out


def _as_tuple(values: Any, name: str) -> tuple[str, ...]:
    if isinstance(values, str):
        values = [v for v in values.split(",")]
    values = tuple(str(v).strip() for v in values)
    if not values or any(not v for v in values):
        raise ConfigurationError(f"{name} must be a non-empty comma-separated list, got {','.join(values)!r}")
    return values


def _show(value: Any) -> str:
    if isinstance(value, tuple):
        return ",".join(map(str, value))
    return repr(value)


__all__ = ["DEFAULT_ALGORITHMS", "DEFAULT_OBJECTIVES", "DEFAULT_PRESET", "STUDIES_DIR", "CampaignSettings",
           "StudyEntry", "run_seed", "study_filename"]
