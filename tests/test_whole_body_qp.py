import numpy as np
import pytest

from walktune.control.whole_body_qp import FootTarget, IkFailure, QpGains, WholeBodyQP, yaw_rotation
from walktune.robot.stance import rotation_error

GAINS = QpGains(4.0, 5.0, 3.0, 3.0, 5.0)
DT = 0.01


def _targets(qp, dz_left=0.0, dx_right=0.0):
    feet = []
    for foot, (dx, dz) in enumerate(((0.0, dz_left), (dx_right, 0.0))):
        position, rotation = qp.foot_pose(foot)
        feet.append(FootTarget(position + np.array([dx, 0, dz]), rotation, np.zeros(3), np.zeros(3)))
    return feet


def _feet_error(qp, feet):
    return sum(np.linalg.norm(qp.foot_pose(i)[0] - t.position_m) for i, t in enumerate(feet))


def test_fulfilled_tasks_give_no_motion(icub):
    qp = WholeBodyQP(icub, GAINS, icub.stance_qpos)
    before = qp.data.qpos.copy()
    qp.step(DT, np.zeros(2), _targets(qp), 0.0, qp.posture_rad)
    np.testing.assert_allclose(qp.data.qvel, 0.0, atol=1e-6)
    np.testing.assert_allclose(qp.data.qpos, before, atol=1e-8)


def test_a_step_lowers_the_task_errors_within_the_velocity_bounds(icub):
    qp = WholeBodyQP(icub, GAINS, icub.stance_qpos)
    feet = _targets(qp, dz_left=0.02, dx_right=0.01)
    com_target = qp.com_m[:2] + np.array([0.01, 0.0])
    errors = [_feet_error(qp, feet)]
    com_errors = [np.linalg.norm(qp.com_m[:2] - com_target)]
    for _ in range(20):
        qp.step(DT, np.zeros(2), feet, 0.0, qp.posture_rad)
        qp.com_integral_xy_m = com_target.copy()
        errors.append(_feet_error(qp, feet))
        com_errors.append(np.linalg.norm(qp.com_m[:2] - com_target))
        joint_velocity = qp.data.qvel[icub.dof_indices]
        assert np.all(np.abs(joint_velocity) <= icub.velocity_limit_radps + 1e-9)
    assert np.all(np.diff(errors) < 0)  # strictly decreasing
    # first-order task dynamics: e(t) = e0 * (1 - k dt)^n
    assert errors[-1] == pytest.approx(errors[0] * (1 - GAINS.k_foot_linear_per_s * DT) ** 20, rel=0.05)
    assert com_errors[-1] < 0.6 * com_errors[0]


def test_torso_orientation_task_turns_towards_the_heading(icub):
    qp = WholeBodyQP(icub, GAINS, icub.stance_qpos)
    rest = qp.data.xmat[icub.torso_body_id].reshape(3, 3).copy()
    target = yaw_rotation(0.05) @ rest
    start = np.linalg.norm(rotation_error(rest, target))
    for _ in range(10):
        qp.step(DT, np.zeros(2), _targets(qp), 0.05, qp.posture_rad)
    now = np.linalg.norm(rotation_error(qp.data.xmat[icub.torso_body_id].reshape(3, 3), target))
    assert now < 0.9 * start


def test_an_impossible_demand_is_an_ik_failure(icub):
    qp = WholeBodyQP(icub, GAINS, icub.stance_qpos)
    with pytest.raises(IkFailure, match="daqp"):
        qp.step(DT, np.array([50.0, 0.0]), _targets(qp), 0.0, qp.posture_rad)  # 50 m/s CoM with feet fixed


def test_stacked_rotation_errors_equal_the_single_ones():
    from scipy.spatial.transform import Rotation

    from walktune.robot.stance import rotation_errors

    current = Rotation.random(4, random_state=1).as_matrix()
    target = Rotation.random(4, random_state=2).as_matrix()
    stacked = rotation_errors(current, target)
    for i in range(4):
        m = target[i] @ current[i].T  # the vee of the antisymmetric part, one pair at a time
        np.testing.assert_array_equal(stacked[i], 0.5 * np.array([m[2, 1] - m[1, 2], m[0, 2] - m[2, 0], m[1, 0] - m[0, 1]]))
        np.testing.assert_array_equal(rotation_error(current[i], target[i]), stacked[i])
    # a small rotation about z of 0.01 rad reads as (0, 0, 0.01)
    np.testing.assert_allclose(rotation_errors(np.eye(3)[None], yaw_rotation(0.01)[None])[0], [0, 0, 0.01], atol=1e-6)
