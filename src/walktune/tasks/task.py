"""``Task``: what a gain vector is scored on, as data (a YAML file; built-in ones ship as package data).

A task names the walk (one or more trajectories, the duration), the trials (a perturbation spec, the
number of trials K and the seed they are drawn from) and the default objective. K = 0 is the nominal
walk (the simulator is deterministic: one trial per trajectory says everything); K >= 1 draws trial j
of every trajectory from ``trial_seed(seed, j, ROBUST_STREAM)``, so every gain vector of a study meets
the very same K perturbations (common random numbers), and none of them is one that ``validate``
draws (its own stream stays held out).

A task file, every key but ``name`` optional::

    name: robust
    description: the paper's walk under chest pushes
    trajectories: [forward]        # built-in names or YAML paths
    duration_s: 20.0               # default: the first trajectory's
    perturb: push=120              # PerturbationSpec text; 'none' (default) for the nominal walk
    trials: 8                      # K, in [1, MAX_TRIALS] with a perturbation, 0 without
    seed: 0                        # the perturbations' seed
    objective: success             # the default objective (g1, g2, success)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from walktune.errors import ConfigurationError, TrajectoryError
from walktune.files import parse_yaml, preview, read_text_file, write_file
from walktune.gains import MAX_SEED
from walktune.objectives import get_objective

MAX_TRIALS = 100  # K per trajectory: 100 walks per gain vector is already a cluster's job
MAX_TRAJECTORIES = 10
_KEYS = ("name", "description", "trajectories", "duration_s", "perturb", "trials", "seed", "objective")


class TaskError(ConfigurationError):
    """A task file or task setting breaks a rule (one line, exit 2 on the command line)."""


@dataclass(frozen=True)
class Task:
    """A checked task; see the module docstring for what each field means."""

    name: str
    description: str = ""
    trajectories: tuple[str, ...] = ("forward",)
    duration_s: float = 20.0
    perturb: str = "none"
    trials: int = 0
    seed: int = 0
    objective: str = "g2"

    def __post_init__(self) -> None:
        from walktune.planning.trajectory import load_trajectory, walk_duration_s
        from walktune.simulation.perturbations import PerturbationSpec

        for key in ("name", "description", "perturb", "objective"):
            if not isinstance(getattr(self, key), str):
                raise TaskError(f"task {key!r} must be a text, got {preview(getattr(self, key))}")
        if not self.name.strip() or len(self.name) > 100 or not self.name.isprintable():
            raise TaskError(f"task name must be a non-empty printable text of at most 100 characters, got {preview(self.name)}")
        trajectories = self.trajectories
        if isinstance(trajectories, str):
            trajectories = (trajectories,)
        if (not isinstance(trajectories, (list, tuple)) or not trajectories or len(trajectories) > MAX_TRAJECTORIES
                or not all(isinstance(t, str) and t for t in trajectories)):
            raise TaskError(f"task {self.name!r}: trajectories must be a list of 1 to {MAX_TRAJECTORIES} "
                            f"trajectory names or files, got {preview(self.trajectories)}")
        object.__setattr__(self, "trajectories", tuple(trajectories))
        for key, high in (("trials", MAX_TRIALS), ("seed", MAX_SEED)):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= high:
                raise TaskError(f"task {self.name!r}: {key} must be an integer in [0, {high}], got {preview(value)}")
        duration = self.duration_s
        if isinstance(duration, bool) or not isinstance(duration, (int, float)) or not math.isfinite(duration):
            raise TaskError(f"task {self.name!r}: duration_s must be a number of seconds, got {preview(duration)}")
        object.__setattr__(self, "duration_s", float(duration))
        try:
            spec = PerturbationSpec.parse(self.perturb)
            for trajectory in self.trajectories:
                walk_duration_s(load_trajectory(trajectory), self.duration_s)
            get_objective(self.objective)
        except (ConfigurationError, TrajectoryError) as exc:
            raise TaskError(f"task {self.name!r}: {exc}") from None
        object.__setattr__(self, "perturb", str(spec))
        object.__setattr__(self, "objective", self.objective.lower())
        if spec.is_nominal and self.trials:
            raise TaskError(f"task {self.name!r}: trials must be 0 without a perturbation (the simulator is "
                            f"deterministic: repeating a nominal walk repeats it exactly), got {self.trials}")
        if not spec.is_nominal and not self.trials:
            raise TaskError(f"task {self.name!r}: perturbation {spec} needs trials (K) in [1, {MAX_TRIALS}]")

    @property
    def n_trials(self) -> int:
        """Walks per gain vector: K (or 1 nominal walk) per trajectory."""
        return max(self.trials, 1) * len(self.trajectories)

    # --- files -------------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "description": self.description, "trajectories": list(self.trajectories),
                "duration_s": self.duration_s, "perturb": self.perturb, "trials": self.trials, "seed": self.seed,
                "objective": self.objective}

    @classmethod
    def from_dict(cls, data: Any, origin: str = "task") -> Task:
        """A task from plain data (a parsed file or a study's stored task): keys and types checked."""
        if not isinstance(data, dict):
            raise TaskError(f"{origin} must be a mapping of {', '.join(_KEYS)}, got {type(data).__name__}")
        unknown = sorted(str(k) for k in data if k not in _KEYS)
        if unknown:
            raise TaskError(f"{origin}: unknown key(s) {', '.join(unknown)}; valid: {', '.join(_KEYS)}")
        if "name" not in data:
            raise TaskError(f"{origin} has no 'name'")
        values = dict(data)
        if "duration_s" not in values and isinstance(values.get("trajectories"), (list, tuple, str)):
            from walktune.planning.trajectory import load_trajectory

            first = values["trajectories"] if isinstance(values["trajectories"], str) else (values["trajectories"] or [None])[0]
            if isinstance(first, str):
                try:
                    values["duration_s"] = load_trajectory(first).duration_s
                except TrajectoryError as exc:
                    raise TaskError(f"{origin}: {exc}") from None
        return cls(**values)

    def dump(self, path: str | Path) -> None:
        import yaml

        write_file(Path(path), yaml.safe_dump(self.to_dict(), sort_keys=False), TaskError)


def builtin_task_names() -> list[str]:
    folder = resources.files("walktune.tasks") / "builtin"
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".yaml"))


def load_task(name: str | Path) -> Task:
    """A built-in task by name (``paper``, ``fast``, ``robust``, ``fast-robust``) or a YAML file by path."""
    text_name = str(name)
    if text_name in builtin_task_names():
        text = (resources.files("walktune.tasks") / "builtin" / f"{text_name}.yaml").read_text()
    elif text_name.endswith((".yaml", ".yml")) or Path(text_name).exists():
        text = read_text_file(text_name, "task file", TaskError)
    else:
        raise TaskError(f"unknown task {text_name!r}; available: {', '.join(builtin_task_names())} (or a YAML path)")
    return Task.from_dict(parse_yaml(text, f"task {text_name!r}", TaskError), origin=f"task {text_name!r}")


__all__ = ["MAX_TRIALS", "Task", "TaskError", "builtin_task_names", "load_task"]
