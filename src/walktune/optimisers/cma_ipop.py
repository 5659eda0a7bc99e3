"""CMA-ES with increasing-population restarts (IPOP) and box bounds, on the ``cmaes`` library."""

from __future__ import annotations

from typing import Any

import numpy as np

from walktune.errors import ConfigurationError
from walktune.gains import N_GAINS
from walktune.optimisers.base import Candidate, Optimiser, OptimiserSettings


class IpopCMA(Optimiser):
    """IPOP-CMA-ES (Auger & Hansen 2005) in the unit cube.

    The first run starts at the box centre (or the ``start`` option's point) with sigma0 box widths; when ``cmaes`` reports
    convergence (``should_stop``: flat fitness, tiny steps or ill-conditioning) the search restarts
    from a uniform random mean with the population multiplied by ``popsize_factor``. Bounds are
    handled by ``cmaes`` itself: an out-of-box sample is redrawn (up to 100 times), then repaired
    to the box, so every point is feasible and the distribution is not distorted by clipping.
    Generational: each generation is asked whole and updated once all its scores are told.
    The default popsize is CMA-ES's own, 4 + floor(3 ln 14) = 11.
    """

    name = "cma-ipop"
    default_popsize = 4 + int(3 * np.log(N_GAINS))
    # start: the first run's mean in the unit cube (14 numbers; [] = the box centre), e.g. the default gains
    default_options = {"sigma0": 0.3, "popsize_factor": 2.0, "lr_adapt": False, "start": []}

    def __init__(self, settings: OptimiserSettings) -> None:
        super().__init__(settings)
        if not float(self.options["sigma0"]) > 0:
            raise ConfigurationError(f"cma-ipop: sigma0 must be > 0 box widths, got {self.options['sigma0']}")
        if not float(self.options["popsize_factor"]) >= 1:
            raise ConfigurationError(f"cma-ipop: popsize_factor must be >= 1, got {self.options['popsize_factor']}")
        self._rng = np.random.default_rng(settings.seed)
        self.restarts = 0
        self._generations_started = 0
        self._run_popsize = self.popsize
        self._start(self._first_mean())

    def _first_mean(self) -> np.ndarray:
        start = self.options["start"]
        if not start:
            return np.full(N_GAINS, 0.5)
        mean = np.asarray(start, dtype=float) if all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in start) else np.array([])
        if mean.shape != (N_GAINS,) or not np.all((mean >= 0) & (mean <= 1)):
            raise ConfigurationError(f"cma-ipop: option start must be {N_GAINS} numbers in [0, 1] (the unit cube)")
        return mean

    def _start(self, mean: np.ndarray) -> None:
        from cmaes import CMA

        self._cma = CMA(
            mean=mean,
            sigma=float(self.options["sigma0"]),
            bounds=np.tile([0.0, 1.0], (N_GAINS, 1)),
            seed=int(self._rng.integers(2**31 - 1)),
            population_size=self._run_popsize,
            lr_adapt=bool(self.options["lr_adapt"]),
        )
        self._new_generation()

    def _new_generation(self) -> None:
        self._generation_points = [self._cma.ask() for _ in range(self._cma.population_size)]
        if self._generations_started == 0 and self.options["start"]:
            self._generation_points[0] = self._first_mean()  # the start itself is walked: the best is never worse
        self._scores: list[float | None] = [None] * len(self._generation_points)
        self._next_index = 0
        self._generation = self._generations_started  # counted across restarts
        self._generations_started += 1

    def _ask_limit(self) -> int | None:
        return len(self._generation_points) - self._next_index

    def _ask_one(self) -> tuple[np.ndarray, int, Any]:
        index = self._next_index
        self._next_index += 1
        return self._generation_points[index], self._generation, (self._generation, index)

    def _tell(self, candidate: Candidate, score: float) -> None:
        generation, index = candidate.handle
        if generation != self._generation:
            raise RuntimeError(f"cma-ipop: candidate {candidate.id} belongs to an older generation")
        self._scores[index] = score
        if self._next_index < len(self._scores) or any(s is None for s in self._scores):
            return
        self._cma.tell([(x, -s) for x, s in zip(self._generation_points, self._scores)])  # type: ignore[operator]
        if self._cma.should_stop():
            self.restarts += 1
            self._run_popsize = int(round(self._run_popsize * float(self.options["popsize_factor"])))
            self._start(self._rng.random(N_GAINS))
        else:
            self._new_generation()

    # ``cmaes.CMA`` pickles without its random generator and with only the upper triangle of its
    # (not exactly symmetric) covariance; keep both, so that a restored state asks exactly the
    # points the original would have asked.
    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_cma_exact"] = (self._cma._rng.get_state(), self._cma._C.copy())
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        rng_state, covariance = state.pop("_cma_exact")
        self.__dict__.update(state)
        self._cma._rng.set_state(rng_state)
        self._cma._C = covariance
