"""Gradient-free optimisers behind one ask/tell interface over the normalised box [0, 1]^14.

``make_optimiser(OptimiserSettings(algorithm="ga", budget=30000, seed=0))`` builds one by name;
``ALGORITHMS`` lists the names. Libraries are imported only when their optimiser is built.
"""

from __future__ import annotations

import importlib

from walktune.errors import ConfigurationError
from walktune.optimisers.base import Candidate, Optimiser, OptimiserSettings, SearchSpace

# name -> (module, class, one-line description)
_REGISTRY: dict[str, tuple[str, str, str]] = {
    "ga": ("walktune.optimisers.ga", "GeneticAlgorithm", "pygad GA, paper settings (generational)"),
    "cmaes": ("walktune.optimisers.nevergrad_adapters", "NevergradCMA", "nevergrad CMA-ES, paper settings"),
    "de": ("walktune.optimisers.nevergrad_adapters", "NevergradDE", "nevergrad differential evolution, paper settings"),
    "es": ("walktune.optimisers.nevergrad_adapters", "NevergradES", "nevergrad evolution strategy, paper settings"),
    "random": ("walktune.optimisers.random_search", "RandomSearch", "uniform random search (baseline)"),
    "cma-ipop": ("walktune.optimisers.cma_ipop", "IpopCMA", "CMA-ES with IPOP restarts and box bounds (cmaes)"),
    "tpe": ("walktune.optimisers.tpe", "OptunaTPE", "optuna TPE (small budgets: slows past ~1k trials)"),
    "zo": ("walktune.optimisers.zo", "StructuredZerothOrder", "structured zeroth-order ascent (orthonormal directions)"),
}

ALGORITHMS: tuple[str, ...] = tuple(_REGISTRY)
PAPER_ALGORITHMS: tuple[str, ...] = ("ga", "cmaes", "de", "es")


def optimiser_class(algorithm: str) -> type[Optimiser]:
    """The optimiser class registered under ``algorithm`` (ConfigurationError listing the names)."""
    try:
        module, cls, _ = _REGISTRY[algorithm.lower()]
    except (KeyError, AttributeError):
        raise ConfigurationError(f"unknown algorithm {algorithm!r}; choose one of {', '.join(ALGORITHMS)}") from None
    return getattr(importlib.import_module(module), cls)


def describe_algorithms() -> dict[str, str]:
    return {name: entry[2] for name, entry in _REGISTRY.items()}


def make_optimiser(settings: OptimiserSettings) -> Optimiser:
    return optimiser_class(settings.algorithm)(settings)


__all__ = [
    "ALGORITHMS",
    "PAPER_ALGORITHMS",
    "Candidate",
    "Optimiser",
    "OptimiserSettings",
    "SearchSpace",
    "describe_algorithms",
    "make_optimiser",
    "optimiser_class",
]
