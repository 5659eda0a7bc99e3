"""Multi-fidelity search settings: which rungs of the K robust trials a gain vector may climb.

The fidelity of a robust score is the number of its K perturbed trials that were walked, always
the *first* k (trial j is the same common-random-number draw for every gain vector, so rung scores
compare across vectors, and a promotion only walks the trials the lower rung did not). ``asha``
(asynchronous successive halving, Li et al., "A System for Massively Parallel Hyperparameter
Tuning", MLSys 2020) scores every vector on ``min`` trials, then promotes the best ``1/eta`` of each
rung to ``eta`` times as many trials, up to all K: rungs ``min, min*eta, min*eta^2, ..., K``, a
geometric rung dropped where K is less than twice it (K = 10, eta = 3: 1, 3, 10 trials).

``FidelitySpec.parse("asha:eta=3,min=2")``; ``full`` (the default) walks all K at once.
"""

from __future__ import annotations

from dataclasses import dataclass

from walktune.errors import ConfigurationError

METHODS = ("full", "asha")
DEFAULT_ETA = 3  # Hyperband's
DEFAULT_MIN_TRIALS = 1
MAX_ETA = 100
_HELP = "--fidelity is full or asha[:eta=E,min=M] (eta >= 2: promote the best 1/eta; min >= 1: trials of the first rung)"


@dataclass(frozen=True)
class FidelitySpec:
    """How a study spends its trials: ``full`` (all K per vector) or ``asha`` (rungs, see the module)."""

    method: str = "full"
    eta: int = DEFAULT_ETA
    min_trials: int = DEFAULT_MIN_TRIALS

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ConfigurationError(f"unknown fidelity {self.method!r}; {_HELP}")
        for name, value, low, high in (("eta", self.eta, 2, MAX_ETA), ("min", self.min_trials, 1, None)):
            if isinstance(value, bool) or not isinstance(value, int) or value < low or (high and value > high):
                bounds = f">= {low}" if high is None else f"in [{low}, {high}]"
                raise ConfigurationError(f"--fidelity {name} must be an integer {bounds}, got {value!r}")

    @classmethod
    def parse(cls, text: str | FidelitySpec) -> FidelitySpec:
        """``full``, ``asha`` or ``asha:eta=E,min=M`` (ConfigurationError, one line, otherwise)."""
        if isinstance(text, FidelitySpec):
            return text
        if not isinstance(text, str):
            raise ConfigurationError(f"{_HELP}; got {text!r}")
        method, colon, rest = text.strip().partition(":")
        method = method.strip()
        values: dict[str, int] = {}
        for item in rest.split(",") if colon else ():
            key, sep, value = (part.strip() for part in item.partition("="))
            if not sep or key not in ("eta", "min") or key in values or method == "full":
                raise ConfigurationError(f"{_HELP}; got {text!r}")
            try:
                values[key] = int(value)
            except ValueError:
                raise ConfigurationError(f"--fidelity {key} must be an integer, got {value!r}") from None
        return cls(method, values.get("eta", DEFAULT_ETA), values.get("min", DEFAULT_MIN_TRIALS))

    @property
    def is_full(self) -> bool:
        return self.method == "full"

    def rungs(self, k: int) -> tuple[int, ...]:
        """Trials per rung for a task of ``k`` trials, lowest first, ending at k (``(k,)`` at full fidelity)."""
        self.check(k)
        if self.is_full:
            return (k,)
        out = [self.min_trials]
        while out[-1] * self.eta < k:
            out.append(out[-1] * self.eta)
        if len(out) > 1 and k < 2 * out[-1]:  # each rung at least doubles the trials of the one below
            out.pop()
        return (*out, k)

    def check(self, k: int) -> None:
        """Multi-fidelity needs a task of more trials (K draws x trajectories) than its first rung."""
        if not self.is_full and (k < 2 or self.min_trials >= k):
            raise ConfigurationError(f"--fidelity {self} needs a task (or --robust K) of more trials than its "
                                     f"first rung's {self.min_trials}, got {k}")

    def __str__(self) -> str:
        if self.is_full:
            return "full"
        return f"asha:eta={self.eta},min={self.min_trials}"


__all__ = ["METHODS", "FidelitySpec"]
