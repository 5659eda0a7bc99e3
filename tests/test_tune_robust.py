"""The robust objective wired into tuning: K perturbed walks per gain set, the same K for every set."""

import pytest

from walktune import Gains, load_robot
from walktune.errors import ConfigurationError
from walktune.execution.evaluation import EvaluationSpec, worker_context
from walktune.simulation.perturbations import robust_episode


def test_robust_evaluation_scores_the_mean_of_k_perturbed_walks():
    spec = EvaluationSpec(duration_s=3.0, trials=2, trials_perturb="mass=0.2")
    gains = Gains.default()
    outcome = worker_context(spec).evaluate(0, gains.to_vector())
    expected = robust_episode(load_robot("icub"), gains, "forward", 3.0, "mass=0.2", 2, seed=0)
    assert outcome.error is None
    assert outcome.walk.mean_torque_norm_nm == pytest.approx(expected.mean_torque_norm_nm)
    assert outcome.walk.walked_time_s == pytest.approx(expected.walked_time_s)
    nominal = worker_context(EvaluationSpec(duration_s=3.0)).evaluate(1, gains.to_vector())
    assert nominal.walk.mean_torque_norm_nm != pytest.approx(outcome.walk.mean_torque_norm_nm, rel=1e-6)


def test_bad_robust_settings_are_refused():
    with pytest.raises(ConfigurationError, match="--trials K"):
        EvaluationSpec(trials=-1)
    with pytest.raises(ConfigurationError):
        EvaluationSpec(trials=2, trials_perturb="gravity=3")
