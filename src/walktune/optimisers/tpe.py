"""Optuna's TPE sampler through its ask/tell API, on an in-memory study."""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np

from walktune.gains import N_GAINS
from walktune.optimisers.base import Candidate, Optimiser, OptimiserSettings

_PARAM_NAMES = tuple(f"u{i:02d}" for i in range(N_GAINS))


class OptunaTPE(Optimiser):
    """Multivariate TPE with the constant-liar strategy for pending trials; steady-state.

    Sample-efficient for a few hundred to ~1000 evaluations. Its cost per ask grows with the
    number of finished trials (optuna #2172): past ~1k trials each ask takes tens of milliseconds
    and keeps growing, so it is the wrong choice for a 30k-evaluation study (and replaying a long
    TPE study on resume is slow for the same reason). The walktune store, not optuna's, is the
    record of the study; optuna's study lives in memory and is rebuilt by replay.
    """

    name = "tpe"
    default_popsize = 10  # pending trials at once (only labels generations in the store)
    default_options = {"n_startup_trials": 20, "multivariate": True, "constant_liar": True}

    def __init__(self, settings: OptimiserSettings) -> None:
        super().__init__(settings)
        import optuna

        optuna.logging.set_verbosity(optuna.logging.WARNING)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # ExperimentalWarning for multivariate / constant_liar
            sampler = optuna.samplers.TPESampler(
                seed=settings.seed,
                n_startup_trials=int(self.options["n_startup_trials"]),
                multivariate=bool(self.options["multivariate"]),
                constant_liar=bool(self.options["constant_liar"]),
            )
        self._study = optuna.create_study(direction="maximize", sampler=sampler)
        distribution = optuna.distributions.FloatDistribution(0.0, 1.0)
        self._distributions = {name: distribution for name in _PARAM_NAMES}

    def _ask_one(self) -> tuple[np.ndarray, int, Any]:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            trial = self._study.ask(self._distributions)
        u = np.array([trial.params[name] for name in _PARAM_NAMES])
        return u, self.n_asked // self.popsize, trial.number

    def _tell(self, candidate: Candidate, score: float) -> None:
        self._study.tell(candidate.handle, score)
