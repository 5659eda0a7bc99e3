"""Multi-fidelity search settings: which rungs of the K robust trials a gain vector may climb.

The fidelity of a robust score is the number of its K perturbed trials that were walked, always
the *first* k (trial j is the same common-random-number draw for every gain vector, so rung scores
compare across vectors, and a promotion only walks the trials the lower rung did not). ``asha``
(asynchronous successive halving, Li et al., "A System for Massively Parallel Hyperparameter
Tuning", MLSys 2020) scores every vector on ``min`` trials, then promotes the best ``1/eta`` of each
rung to ``eta`` times as many trials, up to all K: rungs ``min, min*eta, min*eta^2, ..., K``, a
geometric rung dropped where K is less than twice it (K = 10, eta = 3: 1, 3, 10 trials).

``FidelitySpec.parse("asha:eta=3,min=2")``; ``full`` (the default) walks all K at once.

``rotate=1`` (``asha:eta=4,min=1,rotate=1,end=1``, the robust default) turns the trial order of a vector of generation
g by g: it walks trials g, g+1, ... (mod K). Without it every vector's first rung is trial 0, and the optimiser,
told first-rung scores only, tunes for that one draw. With it the vectors of one generation still share their
draws (an optimiser ranks within a generation, so common random numbers hold where they matter) while the
generations cycle through all K, so the search is pushed towards gains that walk every draw. The top rung is all
K trials for every vector; lower rungs then compare vectors on different draws (noisier promotion, the price).

``end=1`` holds every promotion until the optimiser has asked its last vector, then halves synchronously (the best
1/eta of each rung, from the lowest up). The optimiser is told first-rung scores only, so promotions never guide the
search; asynchronous promotion behind an improving optimiser promotes most new vectors (each beats the earlier
ones), 3.3-3.9 walks per vector at K = 8, eta = 3, where synchronous halving costs about 2.
"""

from __future__ import annotations

from dataclasses import dataclass

from walktune.errors import ConfigurationError

METHODS = ("full", "asha")
DEFAULT_ETA = 3  # Hyperband's
DEFAULT_MIN_TRIALS = 1
MAX_ETA = 100
_HELP = ("--fidelity is full or asha[:eta=E,min=M,rotate=R,end=N] (eta >= 2: promote the best 1/eta; min >= 1: trials "
         "of the first rung; rotate 0 or 1: the trial order turns with the generation; end 0 or 1: promote only after "
         "the last ask)")


@dataclass(frozen=True)
class FidelitySpec:
    """How a study spends its trials: ``full`` (all K per vector) or ``asha`` (rungs, see the module)."""

    method: str = "full"
    eta: int = DEFAULT_ETA
    min_trials: int = DEFAULT_MIN_TRIALS
    rotate: int = 0
    end: int = 0

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ConfigurationError(f"unknown fidelity {self.method!r}; {_HELP}")
        for name, value, low, high in (("eta", self.eta, 2, MAX_ETA), ("min", self.min_trials, 1, None),
                                       ("rotate", self.rotate, 0, 1), ("end", self.end, 0, 1)):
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
            if not sep or key not in ("eta", "min", "rotate", "end") or key in values or method == "full":
                raise ConfigurationError(f"{_HELP}; got {text!r}")
            try:
                values[key] = int(value)
            except ValueError:
                raise ConfigurationError(f"--fidelity {key} must be an integer, got {value!r}") from None
        return cls(method, values.get("eta", DEFAULT_ETA), values.get("min", DEFAULT_MIN_TRIALS), values.get("rotate", 0),
                   values.get("end", 0))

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

    def order(self, k: int, generation: int) -> tuple[int, ...]:
        """The order in which a vector of ``generation`` walks the ``k`` trials (rung r: the first ``rungs[r]``)."""
        start = generation % k if self.rotate else 0
        return tuple((start + m) % k for m in range(k))

    def check(self, k: int) -> None:
        """Multi-fidelity needs a task of more trials (K draws x trajectories) than its first rung."""
        if not self.is_full and (k < 2 or self.min_trials >= k):
            raise ConfigurationError(f"--fidelity {self} needs a task (or --trials K) of more trials than its "
                                     f"first rung's {self.min_trials}, got {k}")

    def __str__(self) -> str:
        if self.is_full:
            return "full"
        return (f"asha:eta={self.eta},min={self.min_trials}" + (",rotate=1" if self.rotate else "")
                + (",end=1" if self.end else ""))


__all__ = ["METHODS", "FidelitySpec"]
