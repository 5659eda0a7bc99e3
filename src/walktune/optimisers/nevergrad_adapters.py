"""The paper's nevergrad optimisers (CMA-ES, DE, ES), over [0, 1]^14.

Every adapter searches ``ng.p.Array(init=0.5, lower=0, upper=1)`` (bound method "bouncing", the
nevergrad default and the paper's), seeded from the study's seed, minimising ``-score``. All are
steady-state: nevergrad can ask while earlier candidates are still being evaluated, and
``num_workers`` is the population size (the paper ran 100 workers for populations of 100) so that
the algorithm does not depend on how many cores a study happens to run on.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np

from walktune.errors import ConfigurationError
from walktune.gains import N_GAINS
from walktune.optimisers.base import Candidate, Optimiser, OptimiserSettings

# nevergrad 1.0.12, ``_CMA.es``: CMA's sigma0 is ``scale * m`` in nevergrad's standardised space,
# with m = 0.3 for a fully bounded space of dimension < 18; one standardised unit is the Array's
# sigma, which is range / 6 for an Array built with lower and upper bounds.
_NG_CMA_BOUNDED_MULTIPLIER = 0.3
_NG_ARRAY_SIGMA = 1.0 / 6.0


def cma_scale_for_sigma(sigma0: float) -> float:
    """nevergrad ``ParametrizedCMA(scale=...)`` giving an initial sigma of ``sigma0`` box widths."""
    return sigma0 / (_NG_CMA_BOUNDED_MULTIPLIER * _NG_ARRAY_SIGMA)


class _NevergradOptimiser(Optimiser):
    def __init__(self, settings: OptimiserSettings) -> None:
        super().__init__(settings)
        import nevergrad as ng


        parametrization = ng.p.Array(init=np.full(N_GAINS, 0.5), lower=0.0, upper=1.0)
        parametrization.random_state = np.random.RandomState(settings.seed)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            self._ng = self._configured(ng)(parametrization, budget=settings.budget, num_workers=self.popsize)

    def _configured(self, ng: Any) -> Any:
        raise NotImplementedError

    def _ask_one(self) -> tuple[np.ndarray, int, Any]:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            parameter = self._ng.ask()
        return np.asarray(parameter.value, dtype=float), int(getattr(parameter, "generation", 0) or 0), parameter

    def _tell(self, candidate: Candidate, score: float) -> None:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            self._ng.tell(candidate.handle, -score)


class NevergradCMA(_NevergradOptimiser):
    """``ParametrizedCMA`` (pycma inside), mean at the box centre, not elitist.

    The paper's sigma^2 = 10 (code: ``scale=10``) has no single meaning across gains whose ranges
    span 0.5 to 140 units, and nevergrad turns ``scale=10`` into sigma0 = 10 x 0.3 x range/6 = 0.5 x
    range of every gain (nevergrad 1.0.12), so many samples bounce off the bounds. walktune
    states sigma0 in box widths (option ``sigma0``): 0.3 by default, the usual CMA-ES rule
    (sigma0 ~ 0.3 x (upper - lower) when the optimum lies in the box); ``--preset paper`` sets 0.5,
    what the paper's code runs with this nevergrad.
    """

    name = "cmaes"
    default_popsize = 100
    default_options = {"sigma0": 0.3, "elitist": False}

    def _configured(self, ng: Any) -> Any:
        sigma0 = float(self.options["sigma0"])
        if not sigma0 > 0:
            raise ConfigurationError(f"cmaes: sigma0 must be > 0 box widths, got {sigma0}")
        return ng.optimizers.ParametrizedCMA(
            popsize=self.popsize,
            scale=cma_scale_for_sigma(sigma0),
            random_init=False,
            elitist=bool(self.options["elitist"]),
        )


class NevergradDE(_NevergradOptimiser):
    """``DifferentialEvolution`` with the paper's crossover rate 0.5 and differential weights 0.8."""

    name = "de"
    default_popsize = 100
    default_options = {"crossover": 0.5, "F1": 0.8, "F2": 0.8}

    def _configured(self, ng: Any) -> Any:
        return ng.optimizers.DifferentialEvolution(
            popsize=self.popsize,
            crossover=float(self.options["crossover"]),
            F1=float(self.options["F1"]),
            F2=float(self.options["F2"]),
        )


class NevergradES(_NevergradOptimiser):
    """``EvolutionStrategy`` with recombination ratio 1.0 and popsize - 1 (99) offspring."""

    name = "es"
    default_popsize = 100
    default_options = {"recombination_ratio": 1.0, "offsprings": None}

    def _configured(self, ng: Any) -> Any:
        offsprings = self.options["offsprings"]
        return ng.families.EvolutionStrategy(
            recombination_ratio=float(self.options["recombination_ratio"]),
            popsize=self.popsize,
            offsprings=int(offsprings) if offsprings is not None else self.popsize - 1,
        )
