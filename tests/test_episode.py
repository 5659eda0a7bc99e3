"""Integration: the real controller walks the real MuJoCo iCub."""

import numpy as np
import pytest

from walktune import Gains, simulate
from walktune.planning import load_trajectory
from walktune.planning.trajectory import TrajectorySpec
from walktune.simulation import FallCriteria
from walktune.simulation.result import Failure


def test_default_gains_walk_a_short_forward_trajectory(icub):
    result = simulate(icub, Gains.default(), "forward", duration_s=6.0, log_signals=True)
    assert result.success, result.failure_detail
    assert result.walked_time_s == 6.0
    signals = result.signals
    assert signals["time_s"].shape[0] == 600
    # Two steps planned in 6 s: left swings in [1, 2] s, right in [3, 4] s. The feet alternate.
    fz = signals["foot_forces_n"][:, [2, 5]]
    t = signals["time_s"]
    left_swing = (t > 1.2) & (t < 1.8)
    right_swing = (t > 3.2) & (t < 3.8)
    weight = icub.mass_kg * 9.81
    assert np.all(fz[left_swing, 0] < 15) and fz[left_swing, 1].mean() > 0.9 * weight
    assert np.all(fz[right_swing, 1] < 15) and fz[right_swing, 0].mean() > 0.9 * weight
    # The left foot moved forward, lifted about the planned swing height, and the CoM followed the plan.
    left = signals["left_foot_m"]
    at_4_5_s = int(4.5 / 0.01)
    assert left[at_4_5_s, 0] - left[0, 0] == pytest.approx(0.05, abs=0.01)  # the first half stride
    assert left[:, 2].max() == pytest.approx(0.03, abs=0.01)
    assert np.abs(signals["com_m"][:, :2] - signals["com_ref_m"][:, :2]).max() < 0.03
    # Honest torques: within the effort limits, the mean norm is what the actuators applied.
    assert np.all(np.abs(signals["joint_torques_nm"]) <= icub.effort_limit_nm + 1e-6)
    assert 5 < result.mean_torque_norm_nm < np.linalg.norm(icub.effort_limit_nm)
    assert result.distance_m > 0.05


def test_standing_still_is_quiet(icub):
    result = simulate(icub, Gains.default(), "standing", duration_s=3.0)
    assert result.success and result.distance_m < 0.005


def test_a_gait_beyond_the_robot_falls_and_says_why(icub):
    # 0.5 m strides with 8 cm swings: past iCub's envelope (README Envelope; 0.44 m strides walk
    # this gait with toe-off, docs/envelope/stride-ceiling.md)
    sprint = TrajectorySpec(name="sprint", duration_s=6, steps=10, stride_m=0.50, initial_double_support_s=0.5,
                            double_support_s=0.1, swing_s=0.4, swing_height_m=0.08)
    result = simulate(icub, Gains.default(), sprint)
    assert not result.success
    assert result.failure in (Failure.TORSO_TILTED, Failure.BASE_TOO_LOW, Failure.SELF_FLOOR_CONTACT, Failure.IK_FAILED)
    assert 0.5 < result.walked_time_s < 6.0
    assert result.failure_detail


def test_fall_criteria_are_applied(icub):
    strict = FallCriteria(min_base_height_fraction=0.9999)  # the base sags a millimetre under load
    result = simulate(icub, Gains.default(), "standing", duration_s=2.0, criteria=strict)
    assert result.failure is Failure.BASE_TOO_LOW and result.walked_time_s < 0.5


def test_gains_change_the_walk(icub):
    spec = load_trajectory("forward")
    a = simulate(icub, Gains.default(), spec, duration_s=4.0)
    other = Gains.from_dict(Gains.default().to_dict() | {"k_com": 3.5, "w_force": 140.0})
    b = simulate(icub, other, spec, duration_s=4.0)
    assert a.mean_torque_norm_nm != b.mean_torque_norm_nm


def test_bad_duration_is_refused(icub):
    from walktune.errors import ConfigurationError

    with pytest.raises(ConfigurationError, match="duration"):
        simulate(icub, Gains.default(), "forward", duration_s=-1.0)


def test_a_diverging_state_is_a_nan_failure_even_after_mujocos_reset(icub):
    """MuJoCo resets mjData when qpos, qvel or qacc go bad, so the state itself looks finite afterwards;
    the fall check reads MuJoCo's bad-state warnings instead, and still catches a NaN base height."""
    import mujoco

    from walktune.simulation.episode import FallCriteria, _body_geom_mask, _check_fall

    body_geoms = _body_geom_mask(icub)
    data = icub.new_data()
    data.qpos[:] = icub.stance_qpos
    mujoco.mj_forward(icub.model, data)
    assert _check_fall(icub, data, FallCriteria(), 0.3, body_geoms) == (Failure.NONE, "")
    data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number = 1
    assert _check_fall(icub, data, FallCriteria(), 0.3, body_geoms)[0] is Failure.NAN
    data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number = 0
    data.qpos[2] = np.nan
    assert _check_fall(icub, data, FallCriteria(), 0.3, body_geoms)[0] is Failure.NAN
