import pytest

from walktune.objectives import MIN_REMAINING_TIME_S, W1, W2, g1, g2, get_objective
from walktune.errors import ConfigurationError
from walktune.simulation.result import EpisodeResult, Failure


def _result(walked, success=False, torque=25.0):
    return EpisodeResult(success=success, walked_time_s=walked, duration_s=20.0,
                         failure=Failure.NONE if success else Failure.BASE_TOO_LOW,
                         distance_m=0.1, mean_torque_norm_nm=torque, wall_time_s=1.0)


def test_g1_is_the_inverse_of_the_time_left():
    assert g1(_result(15.0)) == pytest.approx(1 / 5.0)
    assert g1(_result(19.0)) > g1(_result(18.0))


def test_g2_weights_time_and_torque():
    assert g2(_result(15.0, torque=40.0)) == pytest.approx(1 / (W1 * 5.0 + W2 * 40.0))
    assert (W1, W2) == (100.0, 0.001)


def test_complete_walks_have_a_finite_documented_value():
    done = _result(20.0, success=True, torque=24.0)
    assert g1(done) == pytest.approx(1 / MIN_REMAINING_TIME_S) == pytest.approx(500.0)
    assert g2(done) == pytest.approx(1 / (W1 * 0.002 + W2 * 24.0))
    assert g2(_result(20.0, success=True, torque=20.0)) > g2(done)  # less torque ranks higher
    assert g1(_result(19.9999)) <= g1(done)


def test_unknown_objective():
    with pytest.raises(ConfigurationError, match="unknown objective 'g3'"):
        get_objective("g3")
