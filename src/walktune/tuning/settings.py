"""``StudySettings``: everything that defines one study, each field declared once.

A campaign is a grid of these (``tuning.campaign``), ``tune`` runs one, and the study file
stores one (its JSON, checked field by field on read: a study file from someone else is data).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from walktune.errors import ConfigurationError
from walktune.execution.evaluation import EvaluationSpec
from walktune.gains import LOWER_BOUNDS, N_GAINS, UPPER_BOUNDS
from walktune.objectives import get_objective
from walktune.optimisers import OptimiserSettings, SearchSpace, make_optimiser, optimiser_class
from walktune.tasks import Task
from walktune.tuning.fidelity import FidelitySpec

DEFAULT_ALGORITHM = "cma-ipop"
DEFAULT_BUDGET = 300  # ~10 min of 20 s walks on 2 cores; the first full walk comes within the first minute
DEFAULT_OBJECTIVE = "g2"
# Settings renamed since study files and campaign manifests were first written (one name per concept: K is
# ``trials`` everywhere). A stored file may hold an old key: it is read under the new name (``from_dict``),
# the file itself is left as it is. What a user passes (the API's keywords) takes the new names only.
RENAMED_SETTINGS = {"robust_k": "trials", "robust_perturb": "trials_perturb", "robust_seed": "trials_seed"}


def walktune_version() -> str:
    try:
        from importlib.metadata import version

        return version("walktune")
    except Exception:  # noqa: BLE001 - not installed (running from a checkout)
        import walktune

        return str(getattr(walktune, "__version__", "0+unknown"))


@dataclass(frozen=True)
class StudySettings(EvaluationSpec):
    """Everything that defines a study: the walk (``EvaluationSpec``'s fields: robot, model,
    trajectory, duration, problem, robust walks), how it is scored (``objective``) and how it
    searches (popsize ``None`` = the algorithm's default). ``task``: the task it was made from
    (``Task.to_dict``; its walk fields are then the task's, checked), or None."""

    algorithm: str = DEFAULT_ALGORITHM
    objective: str = DEFAULT_OBJECTIVE
    budget: int = DEFAULT_BUDGET
    popsize: int | None = None
    seed: int = 0
    lower: tuple[float, ...] = tuple(LOWER_BOUNDS)
    upper: tuple[float, ...] = tuple(UPPER_BOUNDS)
    options: dict[str, Any] = field(default_factory=dict)
    task: dict[str, Any] | None = None
    fidelity: str = "full"  # full, or asha[:eta=E,min=M,rotate=R] over the K trials (tuning.fidelity)

    def resolved(self) -> StudySettings:
        """Validate every setting and fill in the algorithm's default popsize.

        Done once, where settings enter (the CLI, ``walktune.tune``, a stored file): a resolved record
        returns itself, so ``run_study`` and ``create_study`` check nothing again (``dataclasses.replace``
        gives a record to resolve anew)."""
        if self.__dict__.get("_resolved", False):
            return self
        cls = optimiser_class(self.algorithm)  # unknown algorithm -> ConfigurationError
        get_objective(self.objective)  # unknown objective -> ConfigurationError
        space = SearchSpace(self.lower, self.upper, self.gains_box)
        self.evaluation_spec()
        if self.task is not None:
            task = Task.from_dict(self.task, origin="the study's task")
            differing = [name for name, value in task_settings(task).items() if getattr(self, name) != value]
            if differing:
                raise ConfigurationError(f"settings {', '.join(differing)} differ from those of task {task.name!r}")
        fidelity = FidelitySpec.parse(self.fidelity)
        fidelity.check(self.walks_per_vector)
        resolved = dataclasses.replace(
            self,
            algorithm=cls.name,
            objective=self.objective.lower(),
            popsize=int(self.popsize if self.popsize is not None else cls.default_popsize),
            lower=tuple(map(float, space.lower)),
            upper=tuple(map(float, space.upper)),
            options=dict(self.options),
            fidelity=str(fidelity),
        )
        make_optimiser(resolved.optimiser_settings())  # checks budget, popsize, seed and options
        object.__setattr__(resolved, "_resolved", True)  # not a field: not stored, not compared
        return resolved

    def optimiser_settings(self) -> OptimiserSettings:
        return OptimiserSettings(self.algorithm, self.budget, self.popsize, self.seed, dict(self.options))

    def evaluation_spec(self) -> EvaluationSpec:
        """What every worker receives (the walk, without the search)."""
        return EvaluationSpec(**{f.name: getattr(self, f.name) for f in dataclasses.fields(EvaluationSpec)})

    def search_space(self) -> SearchSpace:
        return SearchSpace(self.lower, self.upper, self.gains_box)

    def to_dict(self) -> dict[str, Any]:
        data = dataclasses.asdict(self)
        data["lower"], data["upper"] = list(self.lower), list(self.upper)
        return data

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> StudySettings:
        """Settings from stored JSON: every known field must have its type (ConfigurationError); a key of
        ``RENAMED_SETTINGS`` (a file written before the rename) is read under its new name."""
        known = {f.name: f for f in dataclasses.fields(cls)}
        values = {k: _checked(k, v) for k, v in renamed_on_read(data).items() if k in known}
        if values.get("trials") and "trials_perturb" not in values:  # never guess what a stored study walked
            raise ConfigurationError("the settings store trials (K) but not the perturbation they draw from")
        for name in ("lower", "upper", "extra_trajectories"):
            if name in values:
                values[name] = tuple(values[name])
        return cls(**values)

    def mismatches(self, requested: dict[str, Any]) -> list[str]:
        """The requested settings that differ from this (stored) study's, as readable phrases (another
        task: that alone, not the walk settings it implies)."""
        if "task" in requested and requested["task"] != self.task:
            return [task_mismatch(requested["task"], self.task, "study")]
        out = []
        for name, value in requested.items():
            stored = getattr(self, name)
            if name in ("lower", "upper"):
                same = np.allclose(np.asarray(value, dtype=float), np.asarray(stored, dtype=float), rtol=0, atol=1e-12)
            elif name == "algorithm":
                same = optimiser_class(value).name == stored
            elif name == "objective":
                same = str(value).lower() == stored
            elif name == "fidelity":
                same = FidelitySpec.parse(value) == FidelitySpec.parse(stored)
            else:
                same = value == stored
            if not same:
                out.append(f"{name} {value!r} (the study has {stored!r})")
        return out


def task_settings(task: Task) -> dict[str, Any]:
    """The settings a task fixes (what is walked, and the task itself); the objective is its default. A nominal
    task (K = 0) fixes no perturbation: none is walked, and a study keeps the one it stored."""
    fixed = {"task": task.to_dict(), "trajectory": task.trajectories[0], "extra_trajectories": task.trajectories[1:],
             "duration_s": task.duration_s, "trials": task.trials, "trials_seed": task.seed}
    if task.trials:
        fixed["trials_perturb"] = task.perturb
    return fixed


# how the command line spells the settings a task fixes
TASK_OPTIONS = {"trajectory": "--trajectory", "duration_s": "--duration", "trials": "--trials",
                "trials_perturb": "--trials-perturb"}


def apply_task(task: Task | None, explicit: dict[str, Any], objective_key: str | None = "objective") -> dict[str, Any]:
    """``explicit`` settings with ``task``'s: an explicit walk option that differs from the task's is a
    ConfigurationError (one that agrees is fine); the task's objective fills a missing
    ``objective_key`` (``objectives`` for a campaign; None on resume, where the stored one stands)."""
    if task is None:
        return explicit
    from walktune.simulation.perturbations import PerturbationSpec

    fixed = task_settings(task)
    for name, option in TASK_OPTIONS.items():
        given = explicit.get(name)
        if name == "trials_perturb" and given is not None:
            given = str(PerturbationSpec.parse(given))
        if name in explicit and given != fixed.get(name):
            has = fixed[name] if name in fixed else "no trials"
            raise ConfigurationError(f"{option} {explicit[name]} conflicts with task {task.name!r} "
                                     f"(it has {has}): drop {option} or write a task file")
    merged = {**explicit, **fixed}
    if objective_key is not None and objective_key not in merged:
        merged[objective_key] = task.objective if objective_key == "objective" else (task.objective,)
    return merged


def task_mismatch(requested: Any, stored: Any, what: str) -> str:
    """'task 'fast' (the study has 'robust')': a resume with another task, in one phrase."""
    def name(task: Any) -> str:
        return "none" if task is None else repr(task.get("name")) if isinstance(task, dict) else repr(task)

    if name(requested) == name(stored):  # same name, other content: an edited task file
        return f"task {name(requested)} with other contents ({requested} against the {what}'s {stored})"
    return f"task {name(requested)} (the {what} has {name(stored)})"


_TEXT_FIELDS = ("algorithm", "objective", "robot", "trajectory", "problem", "synthetic_cost", "trials_perturb",
                "fidelity", "rates", "gains_box")
_INT_FIELDS = ("budget", "seed", "trials", "trials_seed")
_FLOAT_FIELDS = ("duration_s", "synthetic_cost_s")


def check_setting_names(names: Any) -> None:
    """Settings given by name (the API's keywords): an old name is a one-line error that says the new one."""
    old = [name for name in names if name in RENAMED_SETTINGS]
    if old:
        raise ConfigurationError("renamed setting(s): " + ", ".join(f"{name} is now {RENAMED_SETTINGS[name]}"
                                                                     for name in old))


def renamed_on_read(data: dict[str, Any]) -> dict[str, Any]:
    """Stored settings under today's names (a file written before ``RENAMED_SETTINGS``' renames)."""
    out = dict(data)
    for old, new in RENAMED_SETTINGS.items():
        if old in out:
            if new in out:
                raise ConfigurationError(f"setting {new!r} is stored twice, also under its old name {old!r}")
            out[new] = out.pop(old)
    return out


def _checked(name: str, value: Any) -> Any:
    """A stored setting if it has its field's type (JSON scalars, lists, objects only)."""
    def wrong(kind: str) -> ConfigurationError:
        return ConfigurationError(f"setting {name!r} must be {kind}, got {value!r}"[:300])

    if name in _TEXT_FIELDS or (name == "robot_model" and value is not None):
        if not isinstance(value, str):
            raise wrong("a text")
    elif name in _INT_FIELDS or (name == "popsize" and value is not None):
        if isinstance(value, bool) or not isinstance(value, int):
            raise wrong("an integer")
    elif name in _FLOAT_FIELDS:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise wrong("a finite number")
    elif name in ("lower", "upper"):
        if not isinstance(value, (list, tuple)) or len(value) != N_GAINS or any(
                isinstance(v, bool) or not isinstance(v, (int, float)) for v in value):
            raise wrong(f"a list of {N_GAINS} numbers")
    elif name == "log_signals":
        if not isinstance(value, bool):
            raise wrong("true or false")
    elif name == "extra_trajectories":
        if not isinstance(value, (list, tuple)) or not all(isinstance(v, str) for v in value):
            raise wrong("a list of trajectory names")
    elif name == "task":
        if value is not None:
            Task.from_dict(value, origin="the study's task")
    elif name == "options":
        if not isinstance(value, dict) or not all(_is_plain(v) for v in value.values()):
            raise wrong("an object of numbers, texts and lists")
    return value


def _is_plain(value: Any) -> bool:
    if isinstance(value, (list, tuple)):
        return all(_is_plain(v) for v in value)
    return value is None or isinstance(value, (bool, int, float, str))


__all__ = ["DEFAULT_ALGORITHM", "DEFAULT_BUDGET", "DEFAULT_OBJECTIVE", "RENAMED_SETTINGS", "TASK_OPTIONS",
           "StudySettings", "apply_task", "check_setting_names", "renamed_on_read", "task_mismatch", "task_settings",
           "walktune_version"]
