"""Uniform random search over the box: the baseline every comparison needs."""

from __future__ import annotations

from typing import Any

import numpy as np

from walktune.gains import N_GAINS
from walktune.optimisers.base import Candidate, Optimiser, OptimiserSettings


class RandomSearch(Optimiser):
    """Independent uniform samples of [0, 1]^14; steady-state (ask any time)."""

    name = "random"
    default_popsize = 100  # only labels generations in the store: generation = id // popsize

    def __init__(self, settings: OptimiserSettings) -> None:
        super().__init__(settings)
        self._rng = np.random.default_rng(settings.seed)

    def _ask_one(self) -> tuple[np.ndarray, int, Any]:
        return self._rng.random(N_GAINS), self.n_asked // self.popsize, None

    def _tell(self, candidate: Candidate, score: float) -> None:
        pass
