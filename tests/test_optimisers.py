"""Optimiser contract, run over every registered algorithm, on the synthetic test problem."""

from __future__ import annotations

import json
import os
import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from walktune.errors import ConfigurationError
from walktune.execution.synthetic import synthetic_walked_fraction
from walktune.gains import GAIN_NAMES, LOWER_BOUNDS, UPPER_BOUNDS, Gains
from walktune.optimisers import ALGORITHMS, Optimiser, OptimiserSettings, SearchSpace, make_optimiser

SRC = str(Path(__file__).resolve().parents[1] / "src")


def score(u: np.ndarray) -> float:
    """G1-like score of the synthetic walk (positive, maximised)."""
    return 1.0 / max(20.0 * (1.0 - synthetic_walked_fraction(u)), 0.002)


def drive(optimiser: Optimiser, budget: int, batch: int = 4) -> list[np.ndarray]:
    """Ask/tell loop: generational ones get their whole generation, steady-state ones `batch`."""
    points: list[np.ndarray] = []
    while optimiser.n_asked < budget:
        limit = optimiser.ask_limit()
        n = min(budget - optimiser.n_asked, batch if limit is None else limit)
        assert n > 0, "an optimiser with no pending candidates must be able to ask"
        candidates = optimiser.ask(n)
        for c in candidates:
            points.append(c.unit_vector)
        for c in candidates:
            optimiser.tell(c, score(c.unit_vector))
    return points


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_every_algorithm_runs_a_small_budget_inside_the_box(algorithm: str) -> None:
    optimiser = make_optimiser(OptimiserSettings(algorithm, budget=120, popsize=12, seed=1))
    points = drive(optimiser, 120)
    assert len(points) == 120 and optimiser.n_told == 120 and not optimiser.pending
    assert [c for c in range(120)] == list(range(optimiser.n_asked))
    stacked = np.array(points)
    assert stacked.min() >= 0.0 and stacked.max() <= 1.0
    best_candidate, best_score = optimiser.best
    assert best_score == max(score(p) for p in points)
    assert np.array_equal(best_candidate.unit_vector, points[best_candidate.id])


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_same_seed_same_points_different_seed_different_points(algorithm: str) -> None:
    def run(seed: int) -> np.ndarray:
        return np.array(drive(make_optimiser(OptimiserSettings(algorithm, budget=40, popsize=10, seed=seed)), 40))

    first, again, other = run(7), run(7), run(8)
    assert np.array_equal(first, again)
    assert not np.array_equal(first, other)


def _points_in_fresh_process(algorithm: str, hash_seed: str) -> list[list[float]]:
    code = (
        "import json, sys; sys.path.insert(0, sys.argv[1]); import numpy as np;"
        "from test_optimisers import drive; from walktune.optimisers import make_optimiser, OptimiserSettings;"
        f"o = make_optimiser(OptimiserSettings({algorithm!r}, budget=30, popsize=10, seed=3));"
        "print(json.dumps([p.tolist() for p in drive(o, 30)]))"
    )
    env = {**os.environ, "PYTHONHASHSEED": hash_seed, "PYTHONPATH": os.pathsep.join([SRC, os.environ.get("PYTHONPATH", "")])}
    out = subprocess.run(
        [sys.executable, "-c", code, str(Path(__file__).parent)], env=env, capture_output=True, text=True, timeout=120, check=True
    )
    return json.loads(out.stdout)


@pytest.mark.parametrize("algorithm", ["ga", "de", "tpe"])
def test_same_seed_same_points_across_processes(algorithm: str) -> None:
    here = [p.tolist() for p in drive(make_optimiser(OptimiserSettings(algorithm, budget=30, popsize=10, seed=3)), 30)]
    assert _points_in_fresh_process(algorithm, "1") == here
    assert _points_in_fresh_process(algorithm, "2") == here


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_pickled_state_continues_like_the_original(algorithm: str) -> None:
    original = make_optimiser(OptimiserSettings(algorithm, budget=60, popsize=10, seed=5))
    drive(original, 25)
    restored = pickle.loads(pickle.dumps(original))  # bytes this test just wrote
    assert (restored.n_asked, restored.n_told) == (original.n_asked, original.n_told)
    # Same future: the restored copy asks exactly what the original asks next.
    assert np.array_equal(np.array(drive(restored, 60)), np.array(drive(original, 60)))


def test_ask_n_equals_n_asks_of_one() -> None:
    batched = make_optimiser(OptimiserSettings("cmaes", budget=50, popsize=10, seed=2))
    single = make_optimiser(OptimiserSettings("cmaes", budget=50, popsize=10, seed=2))
    a = [c.unit_vector for c in batched.ask(6)]
    b = [single.ask(1)[0].unit_vector for _ in range(6)]
    assert np.array_equal(np.array(a), np.array(b))


def test_generational_optimisers_wait_for_their_generation() -> None:
    ga = make_optimiser(OptimiserSettings("ga", budget=100, popsize=10, seed=0))
    assert ga.ask_limit() == 10
    first = ga.ask(10)
    assert ga.ask_limit() == 0
    with pytest.raises(RuntimeError):
        ga.ask(1)
    for c in reversed(first):  # any order
        ga.tell(c, score(c.unit_vector))
    # Elitism: the kept members are not evaluated again, as in pygad.
    assert ga.ask_limit() == 9  # 10 % elitism: 1 of 10
    with pytest.raises(RuntimeError, match="already told"):
        ga.tell(first[0], 1.0)


def test_ga_paper_settings_reach_pygad() -> None:
    ga = make_optimiser(OptimiserSettings("ga", budget=1000, seed=0))
    inner = ga._ga
    assert (inner.sol_per_pop, inner.num_parents_mating, inner.K_tournament, inner.keep_elitism) == (100, 100, 4, 10)
    assert inner.crossover_type == "two_points" and inner.mutation_type == "random"
    assert inner.mutation_num_genes == 1  # 10 % of 14 genes
    drive(ga, 100)
    assert ga.ask_limit() == 90


def test_cmaes_initial_sigma_is_sigma0_box_widths() -> None:
    optimiser = make_optimiser(OptimiserSettings("cmaes", budget=1000, popsize=100, seed=0, options={"sigma0": 0.05}))
    first_generation = np.array([c.unit_vector for c in optimiser.ask(100)])
    assert np.allclose(first_generation.mean(axis=0), 0.5, atol=0.02)  # mean at the box centre
    assert np.allclose(first_generation.std(axis=0).mean(), 0.05, rtol=0.1)


def test_scores_must_be_finite() -> None:
    optimiser = make_optimiser(OptimiserSettings("random", budget=5, seed=0))
    (c,) = optimiser.ask(1)
    with pytest.raises(ValueError, match="finite"):
        optimiser.tell(c, float("nan"))


def test_unknown_algorithm_lists_the_valid_names() -> None:
    with pytest.raises(ConfigurationError, match="unknown algorithm 'gaa'; choose one of ga, cmaes, de, es, random"):
        make_optimiser(OptimiserSettings("gaa", budget=10))


def test_unknown_option_lists_the_valid_options() -> None:
    with pytest.raises(ConfigurationError, match=r"unknown option\(s\) \['sigma'\] for 'cmaes'; valid options: elitist, sigma0"):
        make_optimiser(OptimiserSettings("cmaes", budget=10, options={"sigma": 1}))


@pytest.mark.parametrize("budget", [0, -5])
def test_budget_must_be_positive(budget: int) -> None:
    with pytest.raises(ConfigurationError, match="budget must be a positive number"):
        OptimiserSettings("ga", budget=budget)


def test_inverted_bounds_are_refused() -> None:
    lower, upper = LOWER_BOUNDS.copy(), UPPER_BOUNDS.copy()
    lower[7], upper[7] = 0.9, 0.6
    with pytest.raises(ConfigurationError, match=r"bounds of 'k_zmp' are inverted or empty: lower must be < upper, got \[0.9, 0.6\]"):
        SearchSpace(lower, upper)


def test_bounds_outside_table_i_are_refused() -> None:
    upper = UPPER_BOUNDS.copy()
    upper[0] = 200.0
    with pytest.raises(ConfigurationError, match=r"leave its Table I range \[10, 150\]"):
        SearchSpace(None, upper)


def test_search_space_maps_the_unit_cube_onto_the_box() -> None:
    default = SearchSpace()
    u = np.linspace(0, 1, 14)
    assert default.to_gains(u) == Gains.from_normalised(u)
    lower, upper = LOWER_BOUNDS.copy(), UPPER_BOUNDS.copy()
    lower[7], upper[7] = 0.6, 0.8
    custom = SearchSpace(lower, upper)
    assert custom.to_gains(np.zeros(14)).k_zmp == 0.6
    assert custom.to_gains(np.ones(14)).k_zmp == 0.8
    assert custom.to_gains(np.full(14, 0.5)).k_zmp == pytest.approx(0.7)
    assert np.allclose(custom.to_unit(custom.to_gains(u)), u)
    assert GAIN_NAMES[7] in repr(custom)
