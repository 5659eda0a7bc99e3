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


def test_the_compiled_assembly_equals_the_numpy_products():
    """The kernel's loops against the products they replace (rotation errors, weighted Hessian and gradient,
    posture term), on random data: equal to rounding."""
    from scipy.spatial.transform import Rotation

    from walktune.control.whole_body_qp_kernels import TaskScalars, assemble
    from walktune.robot.stance import rotation_errors

    rng = np.random.default_rng(3)
    nv, nsite = 12, 5
    sites = np.array([1, 3])
    site_xmat = Rotation.random(nsite, random_state=4).as_matrix().reshape(nsite, 9)
    site_xpos, torso, pelvis = rng.normal(size=(nsite, 3)), *Rotation.random(2, random_state=5).as_matrix()
    targets = Rotation.random(4, random_state=6).as_matrix()
    position, velocity, angular = rng.normal(size=(3, 2, 3))
    a_task, weight = rng.normal(size=(9, nv)), rng.uniform(0, 10, size=9)
    qpos, posture, diagonal = rng.normal(size=nv + 1), rng.normal(size=nv - 6), rng.uniform(size=nv)
    joint_qpos, joint_dofs = np.arange(7, nv + 1), np.arange(6, nv)
    scalars = TaskScalars(2.0, 3.0, 4.0, 5.0, 0.5, 0.45, 2.0)
    b_eq, b_task, hessian, gradient, errors = np.zeros(14), np.zeros(9), np.zeros((nv, nv)), np.zeros(nv), np.zeros((4, 3))
    assemble(site_xmat, site_xpos, sites, targets, position, velocity, angular, torso, pelvis, a_task, weight, qpos,
             joint_qpos, posture, joint_dofs, diagonal, scalars, b_eq, b_task, hessian, gradient, errors)
    currents = np.array([*site_xmat[sites].reshape(2, 3, 3), torso, pelvis])
    expected_errors = rotation_errors(currents, targets)
    np.testing.assert_allclose(errors, expected_errors, rtol=0, atol=1e-15)
    feet = b_eq[2:].reshape(2, 2, 3)
    np.testing.assert_allclose(feet[:, 0], velocity - 2.0 * (site_xpos[sites] - position), atol=1e-14)
    np.testing.assert_allclose(feet[:, 1], angular + 3.0 * expected_errors[:2], atol=1e-14)
    expected_b = np.concatenate([[0.0, 0.0, 4.0 * 0.05], -5.0 * expected_errors[2:].reshape(-1)])
    np.testing.assert_allclose(b_task, expected_b, atol=1e-14)
    weighted = a_task.T * weight
    np.testing.assert_allclose(hessian, weighted @ a_task + np.diag(diagonal), rtol=1e-12, atol=1e-12)
    expected_gradient = weighted @ expected_b
    expected_gradient[6:] += 2.0 * (qpos[7:] - posture)
    np.testing.assert_allclose(gradient, expected_gradient, rtol=1e-12, atol=1e-12)


def test_a_joint_pulled_past_its_limit_stops_inside_it(icub):
    """The position limits as a velocity damper: a joint may cover at most rate x dt of what is left of its
    range (less the margin) per tick, so that remainder shrinks by exactly 1 - rate x dt while the pull is
    stronger, and never reaches zero. Without them the same pull runs the joint past its limit."""
    from walktune.control.whole_body_qp import JOINT_LIMIT_MARGIN_RAD, JOINT_LIMIT_RATE_PER_S

    j = icub.joint_names.index("l_elbow")
    upper = icub.joint_upper_rad[j]
    start = icub.stance_qpos.copy()
    start[icub.qpos_indices[j]] = upper - np.radians(2.0)
    runs = {}
    for limits in (True, False):
        qp = WholeBodyQP(icub, GAINS, start, position_limits=limits)
        posture = qp.posture_rad.copy()
        posture[j] = upper + 1.0  # the posture task pulls 1 rad past the limit
        feet = _targets(qp)
        runs[limits] = [qp.joint_positions_rad[j]]
        for _ in range(100):
            qp.step(DT, np.zeros(2), feet, 0.0, posture)
            runs[limits].append(qp.joint_positions_rad[j])
    left = upper - JOINT_LIMIT_MARGIN_RAD - np.array(runs[True])
    assert left[1] == pytest.approx((1 - JOINT_LIMIT_RATE_PER_S * DT) * left[0], rel=1e-6)
    assert np.all(left > 0) and np.all(np.diff(left) < 0)  # approaches, never reaches
    assert max(runs[False]) > upper  # the velocity bounds alone let it through
