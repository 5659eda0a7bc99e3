"""Ask/tell contract shared by every optimiser, over the normalised unit cube [0, 1]^14."""

from __future__ import annotations

import abc
import math
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from walktune.errors import ConfigurationError
from walktune.gains import GAIN_NAMES, LOWER_BOUNDS, N_GAINS, UPPER_BOUNDS, Gains


class SearchSpace:
    """The box the optimisers search, as a map from the unit cube [0, 1]^14 to gain values.

    ``gains = lower + u * (upper - lower)``. The default box is Table I; a custom box must lie inside
    it (``Gains`` refuses values outside Table I) and have ``lower < upper`` for every gain.
    """

    def __init__(self, lower: Any = None, upper: Any = None, box: str = "paper") -> None:
        from walktune.gains import box_specs

        specs = box_specs(box)  # Table I, or the wide box of the gains robots run (``walktune import``)
        lower_arr = LOWER_BOUNDS.copy() if lower is None else np.asarray(lower, dtype=float).ravel()
        upper_arr = UPPER_BOUNDS.copy() if upper is None else np.asarray(upper, dtype=float).ravel()
        for name, arr in (("lower", lower_arr), ("upper", upper_arr)):
            if arr.shape != (N_GAINS,):
                raise ConfigurationError(f"{name} bounds must have {N_GAINS} entries, got {arr.size}")
            if not np.all(np.isfinite(arr)):
                raise ConfigurationError(f"{name} bounds must be finite, got {arr.tolist()}")
        for spec, lo, hi in zip(specs, lower_arr, upper_arr):
            if not lo < hi:
                raise ConfigurationError(
                    f"bounds of {spec.name!r} are inverted or empty: lower must be < upper, got [{lo:g}, {hi:g}]"
                )
            if lo < spec.lower or hi > spec.upper:
                raise ConfigurationError(
                    f"bounds of {spec.name!r} [{lo:g}, {hi:g}] leave its {'Table I' if box == 'paper' else box + ' box'} "
                    f"range [{spec.lower:g}, {spec.upper:g}]" + (" (--bounds wide widens it)" if box == "paper" else "")
                )
        self.box = box
        lower_arr.setflags(write=False)
        upper_arr.setflags(write=False)
        self.lower = lower_arr
        self.upper = upper_arr

    @property
    def is_default(self) -> bool:
        return bool(np.array_equal(self.lower, LOWER_BOUNDS) and np.array_equal(self.upper, UPPER_BOUNDS))

    def to_gains(self, unit_vector: Any) -> Gains:
        u = np.clip(np.asarray(unit_vector, dtype=float).ravel(), 0.0, 1.0)
        if self.is_default:
            return Gains.from_normalised(u)
        return Gains.from_vector(np.clip(self.lower + u * (self.upper - self.lower), self.lower, self.upper), self.box)

    def to_unit(self, gains: Gains) -> np.ndarray:
        return (gains.to_vector() - self.lower) / (self.upper - self.lower)

    def to_dict(self) -> dict[str, list[float]]:
        return {"lower": self.lower.tolist(), "upper": self.upper.tolist()}

    def __eq__(self, other: object) -> bool:
        return (
            isinstance(other, SearchSpace)
            and np.array_equal(self.lower, other.lower)
            and np.array_equal(self.upper, other.upper)
        )

    def __repr__(self) -> str:
        if self.is_default:
            return "SearchSpace(Table I)"
        changed = [
            f"{n}=[{lo:g}, {hi:g}]"
            for n, lo, hi, dlo, dhi in zip(GAIN_NAMES, self.lower, self.upper, LOWER_BOUNDS, UPPER_BOUNDS)
            if lo != dlo or hi != dhi
        ]
        return f"SearchSpace({', '.join(changed)})"


# Limits that keep a typo from exhausting memory before the first walk: optimisers hold their
# population (popsize x 14 floats, several copies) and their history (one record per evaluation).
# The paper's experiment is population 100 and 30 000 evaluations.
MAX_POPSIZE = 10_000
MAX_BUDGET = 1_000_000


def check_option_types(name: str, options: dict[str, Any], defaults: dict[str, Any]) -> None:
    """Each option has the type of its default: a number for a number (finite, not a bool), a
    whole number for a whole number, a bool for a bool, text for text; a None default takes a
    whole number. ``sigma0=abc`` is refused here, not deep in the library."""
    for key, value in options.items():
        default = defaults[key]
        if isinstance(default, bool):
            ok, wanted = isinstance(value, bool), "true or false"
        elif isinstance(default, int) or default is None:
            ok = (isinstance(value, int) and not isinstance(value, bool)) or (default is None and value is None)
            wanted = "a whole number"
        elif isinstance(default, float):
            ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
            wanted = "a finite number"
        else:
            ok, wanted = isinstance(value, type(default)), type(default).__name__
        if not ok:
            raise ConfigurationError(f"{name}: option {key} must be {wanted}, got {value!r}")


@dataclass(frozen=True)
class OptimiserSettings:
    """What an optimiser needs to be rebuilt exactly: same settings and seed ask the same points.

    Attributes:
        algorithm: registry name (``ga``, ``cmaes``, ...).
        budget: total number of evaluations the study will make.
        popsize: population / batch size; ``None`` picks the algorithm's default.
        seed: seed of every random draw the optimiser makes.
        options: algorithm-specific settings (closed: an unknown key is an error).
    """

    algorithm: str
    budget: int
    popsize: int | None = None
    seed: int = 0
    options: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if isinstance(self.budget, bool) or not isinstance(self.budget, (int, np.integer)) or self.budget <= 0:
            raise ConfigurationError(f"budget must be a positive number of evaluations, got {self.budget!r}")
        if self.budget > MAX_BUDGET:
            raise ConfigurationError(f"budget must be at most {MAX_BUDGET:,} evaluations, got {self.budget:,}")
        if self.popsize is not None and (isinstance(self.popsize, bool) or not isinstance(self.popsize, (int, np.integer))
                                         or not 2 <= self.popsize <= MAX_POPSIZE):
            raise ConfigurationError(f"popsize must be an integer in [2, {MAX_POPSIZE:,}], got {self.popsize!r}")
        if not isinstance(self.seed, (int, np.integer)) or not 0 <= self.seed < 2**32:
            raise ConfigurationError(f"seed must be an integer in [0, 2**32), got {self.seed!r}")


@dataclass(frozen=True, eq=False)
class Candidate:
    """One asked point. ``id`` is the ask index (0, 1, 2, ...), also the study's evaluation id."""

    id: int
    unit_vector: np.ndarray  # (14,), read-only, in [0, 1]
    generation: int = 0
    handle: Any = field(default=None, repr=False)  # the library's own object (nevergrad Parameter, optuna Trial...)


class Optimiser(abc.ABC):
    """Maximises a score over [0, 1]^14 through ask/tell.

    Contract:
      * ``ask(n)`` returns ``n`` new candidates with consecutive ids; ``ask(n)`` equals ``n`` calls of
        ``ask(1)``, so a run is defined only by the interleaving of asks and tells. Replaying the
        same interleaving with the same settings reproduces the same points (that is how a study
        resumes).
      * ``ask_limit()`` is how many candidates may be asked before more tells are needed: ``None``
        for steady-state optimisers (ask any time), the rest of the generation for generational
        ones (0 while the generation waits for its last scores).
      * ``tell(candidate, score)`` takes a finite score to *maximise*; each candidate is told once,
        in any order.
      * ``best`` is the best told candidate and its score.
    Subclasses implement ``_ask_one`` and ``_tell`` (and ``_ask_limit`` if generational).
    """

    name: ClassVar[str] = ""
    default_popsize: ClassVar[int] = 100
    default_options: ClassVar[dict[str, Any]] = {}

    def __init__(self, settings: OptimiserSettings) -> None:
        unknown = sorted(set(settings.options) - set(self.default_options))
        if unknown:
            valid = ", ".join(sorted(self.default_options)) or "none"
            raise ConfigurationError(f"unknown option(s) {unknown} for {self.name!r}; valid options: {valid}")
        check_option_types(self.name, settings.options, self.default_options)
        self.settings = settings
        self.popsize = int(settings.popsize if settings.popsize is not None else self.default_popsize)
        self.options = {**self.default_options, **settings.options}
        self.n_asked = 0
        self.n_told = 0
        self.pending: dict[int, Candidate] = {}
        self._best: tuple[Candidate, float] | None = None

    # --- public ask/tell ---------------------------------------------------------------------
    def ask(self, n: int = 1) -> list[Candidate]:
        limit = self.ask_limit()
        if limit is not None and n > limit:
            raise RuntimeError(f"{self.name}: asked {n} candidates but only {limit} can be asked before more tells")
        out = []
        for _ in range(n):
            u, generation, handle = self._ask_one()
            u = np.clip(np.asarray(u, dtype=float).ravel(), 0.0, 1.0)
            u.setflags(write=False)
            candidate = Candidate(self.n_asked, u, generation, handle)
            self.n_asked += 1
            self.pending[candidate.id] = candidate
            out.append(candidate)
        return out

    def tell(self, candidate: Candidate, score: float) -> None:
        if self.pending.pop(candidate.id, None) is None:
            raise RuntimeError(f"{self.name}: candidate {candidate.id} was not asked or was already told")
        score = float(score)
        if not math.isfinite(score):
            raise ValueError(f"scores must be finite, got {score} for candidate {candidate.id}")
        self._tell(candidate, score)
        self.n_told += 1
        if self._best is None or score > self._best[1]:
            self._best = (candidate, score)

    def ask_limit(self) -> int | None:
        return self._ask_limit()

    @property
    def best(self) -> tuple[Candidate, float] | None:
        return self._best

    # --- to implement ------------------------------------------------------------------------
    @abc.abstractmethod
    def _ask_one(self) -> tuple[np.ndarray, int, Any]:
        """Return (unit vector, generation, library handle) of one new point."""

    @abc.abstractmethod
    def _tell(self, candidate: Candidate, score: float) -> None:
        """Feed one score (to maximise) back to the library."""

    def _ask_limit(self) -> int | None:
        return None

    def __repr__(self) -> str:
        return f"{type(self).__name__}(popsize={self.popsize}, seed={self.settings.seed}, asked={self.n_asked}, told={self.n_told})"
