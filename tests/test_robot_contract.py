"""One contract suite over every registered robot (``walktune.robot.profile.builtin_profile_names``).

What the controller and the simulator assume of any robot: a free floating base with no helpers, torque
actuators with effort limits, a stance whose soles lie flat with the CoM above them, foot sensors that
carry the weight, and a model that steps without NaN. ergoCub's model is not shipped: the suite reads the
copy at ``../shared/models/ergoCub`` (or ``WALKTUNE_ERGOCUB_MODEL``), as ``test_ergocub.py`` does.
"""

from __future__ import annotations

import os
from pathlib import Path

import mujoco
import numpy as np
import pytest

from walktune.robot import load_robot
from walktune.robot.builder import GRAVITY_MPS2
from walktune.robot.profile import builtin_profile_names
from walktune.simulation.measurements import foot_wrenches

MODELS = {"ergocub": os.environ.get("WALKTUNE_ERGOCUB_MODEL")
          or str(Path(__file__).resolve().parents[2] / "shared" / "models" / "ergoCub")}


@pytest.fixture(scope="module", params=builtin_profile_names())
def robot(request):
    model = MODELS.get(request.param)
    if model is not None and not Path(model).exists():  # ergoCub is not on PyPI: only a model you supply
        pytest.skip(f"no {request.param} model at {model}")
    return load_robot(request.param, model)


def test_the_registry_lists_the_shipped_profiles() -> None:
    assert set(builtin_profile_names()) == {"icub", "ergocub"}


def test_a_free_floating_base_without_helpers(robot) -> None:
    m = robot.model
    assert m.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE
    assert m.body_weldid[robot.pelvis_body_id] != 0  # not welded to the world
    assert m.neq == 0  # no equality constraints (welds, connects)
    np.testing.assert_allclose(m.opt.gravity, [0, 0, -GRAVITY_MPS2])
    assert not np.any(m.body_gravcomp)
    assert m.nu == robot.n_joints == len(robot.joint_names)


def test_every_joint_has_a_torque_limit(robot) -> None:
    assert np.all(robot.model.actuator_forcelimited[robot.actuator_indices])
    assert np.all(robot.effort_limit_nm > 0) and robot.effort_limit_nm.shape == (robot.n_joints,)


def test_the_stance_stands_flat_with_the_com_above_the_feet(robot) -> None:
    data = robot.new_data()
    feet = data.site_xpos[robot.foot_site_ids]
    np.testing.assert_allclose(feet[:, 2], 1e-4, atol=1e-6)  # soles on the floor
    for site in robot.foot_site_ids:
        np.testing.assert_allclose(data.site_xmat[site].reshape(3, 3)[:, 2], [0, 0, 1], atol=1e-6)
    np.testing.assert_allclose(data.subtree_com[0][:2], feet.mean(axis=0)[:2], atol=1e-4)
    joints = robot.nominal_joint_positions_rad
    assert np.all(joints >= robot.joint_lower_rad) and np.all(joints <= robot.joint_upper_rad)


def test_standing_foot_sensors_carry_the_weight_above_them(robot) -> None:
    data = robot.new_data()
    mujoco.mj_step(robot.model, data, nstep=500)
    assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))
    _, forces, _ = foot_wrenches(robot, data)
    below = robot.model.body_subtreemass[robot.model.site_bodyid[robot.ft_site_ids]].sum()
    assert forces[:, 2].sum() == pytest.approx((robot.mass_kg - below) * GRAVITY_MPS2, rel=0.01)
    assert forces[0, 2] == pytest.approx(forces[1, 2], rel=0.05)  # a symmetric split
