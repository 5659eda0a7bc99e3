import pytest

from walktune.errors import ConfigurationError
from walktune.objectives import MIN_REMAINING_TIME_S, W1, W2, g1, g2, get_objective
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


# --- success: trials walked, then walked time, then torque and tracking ------------------------------
def _trial(walked: float, torque: float = 30.0, tracking: float = 0.01) -> EpisodeResult:
    complete = walked >= 20.0
    return EpisodeResult(success=complete, walked_time_s=min(walked, 20.0), duration_s=20.0,
                         failure=Failure.NONE if complete else Failure.BASE_TOO_LOW, distance_m=0.3,
                         mean_torque_norm_nm=torque, wall_time_s=1.0, com_tracking_rms_m=tracking)


def _task_result(*trials: EpisodeResult) -> EpisodeResult:
    from walktune.simulation.result import combine_results

    return combine_results(list(trials))


def test_success_one_more_complete_trial_beats_any_walked_time_torque_or_tracking() -> None:
    from walktune.objectives import success

    worst_complete = _task_result(_trial(20, torque=99.0, tracking=0.049), _trial(0.01), _trial(0.01))
    best_incomplete = _task_result(_trial(20, torque=1.0, tracking=0.0), _trial(19.99), _trial(19.99))
    assert success(worst_complete) > 1 and success(best_incomplete) < 2
    two = _task_result(_trial(20, torque=99.0, tracking=0.049), _trial(20, torque=99.0, tracking=0.049), _trial(0.01))
    assert success(two) > success(best_incomplete)


def test_success_orders_walked_time_then_torque_and_tracking() -> None:
    from walktune.objectives import success

    assert success(_task_result(_trial(20), _trial(12.0))) > success(_task_result(_trial(20), _trial(8.0)))
    assert success(_task_result(_trial(20, torque=25.0))) > success(_task_result(_trial(20, torque=35.0)))
    assert success(_task_result(_trial(20, tracking=0.005))) > success(_task_result(_trial(20, tracking=0.02)))
    # a single walk is its own only trial: 1 + 0.5 + 0.3 (1 - tau / 100) + 0.19 (1 - e / 0.05)
    assert success(_trial(20, torque=30.0, tracking=0.01)) == pytest.approx(1.5 + 0.3 * 0.7 + 0.19 * 0.8)
    assert success(_trial(5.0)) == pytest.approx(0.5 * 0.25)  # a fall: half its walked fraction
