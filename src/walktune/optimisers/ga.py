"""The paper's genetic algorithm: pygad's operators, with walktune driving the generations."""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np

from walktune.errors import ConfigurationError
from walktune.gains import N_GAINS
from walktune.optimisers.base import Candidate, Optimiser, OptimiserSettings


def _fitness_unused(ga_instance: Any, solution: Any, index: Any) -> float:  # pragma: no cover
    raise RuntimeError("walktune evaluates the GA population itself; pygad's fitness step is never run")


class GeneticAlgorithm(Optimiser):
    """pygad GA with the paper's settings, generation by generation.

    Paper (``pygad.GA``): population 100, all 100 members mate, k-tournament with K = 4, two-point
    crossover, random mutation of 10 % of the genes (1 of 14) and elitism 10 (10 % of
    the population for other sizes). Each gene lives in
    [0, 1] (a continuous ``gene_space``; the paper's pygad grid steps are not reproduced) and a
    mutated gene is resampled uniformly in it.

    pygad's ``run()`` and its process pool are not used: each generation's unscored members are
    asked, scored by walktune's executors, and once all are told, pygad's own selection,
    crossover, mutation and population-update steps build the next generation. As in pygad, a
    member identical to one of the previous generation (the elites) keeps its score and is not
    evaluated again, so after the first generation each one costs ``popsize - keep_elitism``
    evaluations.
    """

    name = "ga"
    default_popsize = 100
    default_options = {
        "k_tournament": 4,
        "keep_elitism": None,  # None: 10 % of the population (the paper's 10 of 100)
        "mutation_percent_genes": 10.0,
        "crossover": "two_points",
    }

    def __init__(self, settings: OptimiserSettings) -> None:
        super().__init__(settings)
        import pygad

        elitism = self.options["keep_elitism"]
        keep_elitism = max(1, self.popsize // 10) if elitism is None else int(elitism)
        if not 0 <= keep_elitism < self.popsize:
            raise ConfigurationError(f"ga: keep_elitism must be in [0, popsize), got {keep_elitism}")
        self._ga = pygad.GA(
            num_generations=1,
            num_parents_mating=self.popsize,
            fitness_func=_fitness_unused,
            sol_per_pop=self.popsize,
            num_genes=N_GAINS,
            gene_space={"low": 0.0, "high": 1.0},
            gene_type=float,
            parent_selection_type="tournament",
            K_tournament=int(self.options["k_tournament"]),
            crossover_type=str(self.options["crossover"]),
            mutation_type="random",
            mutation_percent_genes=float(self.options["mutation_percent_genes"]),
            mutation_by_replacement=True,
            keep_elitism=keep_elitism,
            random_seed=int(settings.seed),
            suppress_warnings=True,
        )
        self._generation = 0
        self._fitness = np.full(self.popsize, np.nan)
        self._queue: deque[int] = deque(range(self.popsize))

    def _ask_limit(self) -> int | None:
        return len(self._queue)

    def _ask_one(self) -> tuple[np.ndarray, int, Any]:
        index = self._queue.popleft()
        return self._ga.population[index].copy(), self._generation, (self._generation, index)

    def _tell(self, candidate: Candidate, score: float) -> None:
        generation, index = candidate.handle
        if generation != self._generation:
            raise RuntimeError(f"ga: candidate {candidate.id} belongs to generation {generation}, not {self._generation}")
        self._fitness[index] = score
        while not self._queue and not np.isnan(self._fitness).any():
            self._next_generation()

    def _next_generation(self) -> None:
        ga = self._ga
        previous = {tuple(row): f for row, f in zip(ga.population, self._fitness)}
        ga.last_generation_fitness = self._fitness.copy()
        ga.run_select_parents(call_on_parents=False)
        ga.run_crossover()
        ga.run_mutation()
        ga.run_update_population()
        ga.generations_completed += 1
        ga.previous_generation_fitness = ga.last_generation_fitness.copy()
        self._generation += 1
        self._fitness = np.array([previous.get(tuple(row), np.nan) for row in ga.population])
        self._queue = deque(int(i) for i in np.flatnonzero(np.isnan(self._fitness)))
