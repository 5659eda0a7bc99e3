import mujoco
import numpy as np
import pytest

from walktune.errors import RobotModelError
from walktune.robot import load_robot
from walktune.robot.builder import GRAVITY_MPS2


def test_floating_base_without_helpers(icub):
    m = icub.model
    assert m.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE
    assert m.body_weldid[icub.pelvis_body_id] != 0  # not welded to the world
    assert m.neq == 0  # no equality constraints (welds, connects)
    np.testing.assert_allclose(m.opt.gravity, [0, 0, -9.81])
    assert not np.any(m.body_gravcomp)
    assert m.nu == icub.n_joints == 23


def test_torques_are_limited_to_the_effort_limits(icub):
    m = icub.model
    assert np.all(m.actuator_forcelimited[icub.actuator_indices])
    legs = [i for i, n in enumerate(icub.joint_names) if "hip_pitch" in n]
    np.testing.assert_allclose(icub.effort_limit_nm[legs], 55.5)
    knees = [i for i, n in enumerate(icub.joint_names) if "knee" in n]
    np.testing.assert_allclose(icub.effort_limit_nm[knees], 37.0)
    assert np.all(icub.effort_limit_nm <= 60)


def test_mass_and_stance(icub):
    assert icub.mass_kg == pytest.approx(33.06, abs=0.05)
    data = icub.new_data()
    feet = data.site_xpos[icub.foot_site_ids]
    np.testing.assert_allclose(feet[:, 2], 1e-4, atol=1e-6)  # soles flat on the floor
    for site in icub.foot_site_ids:
        np.testing.assert_allclose(data.site_xmat[site].reshape(3, 3)[:, 2], [0, 0, 1], atol=1e-6)
    centre = feet.mean(axis=0)
    np.testing.assert_allclose(data.subtree_com[0][:2], centre[:2], atol=1e-4)  # CoM above the feet
    joints = icub.nominal_joint_positions_rad
    assert np.all(joints >= icub.joint_lower_rad) and np.all(joints <= icub.joint_upper_rad)


def test_standing_foot_sensors_carry_the_weight(icub):
    from walktune.simulation.measurements import foot_wrenches

    data = icub.new_data()
    mujoco.mj_step(icub.model, data, nstep=500)
    _, forces, _ = foot_wrenches(icub, data)
    # The sensors sit above the sole bodies: they see the weight minus what lies below them.
    below = icub.model.body_subtreemass[icub.model.body_parentid[icub.foot_body_ids]].sum()
    expected = (icub.mass_kg - below) * GRAVITY_MPS2
    assert forces[:, 2].sum() == pytest.approx(expected, rel=0.01)
    assert forces[0, 2] == pytest.approx(forces[1, 2], rel=0.05)  # symmetric split


def test_unknown_robot_is_a_clear_error():
    with pytest.raises(RobotModelError, match="unknown robot 'nao'"):
        load_robot("nao")


def test_the_body_collides_with_the_floor_but_not_with_itself(icub):
    """Only the foot boxes stand on the floor while walking, but a falling knee, hip or hand must meet
    the floor (and end the episode) rather than pass through it."""
    import mujoco

    m = icub.model
    body = [g for g in range(m.ngeom) if m.geom_contype[g] and g not in (icub.floor_geom_id, *icub.foot_geom_ids)]
    assert body, "no collidable body geoms"

    def collide(a: int, b: int) -> bool:
        return bool(m.geom_contype[a] & m.geom_conaffinity[b]) or bool(m.geom_contype[b] & m.geom_conaffinity[a])

    assert all(collide(g, icub.floor_geom_id) for g in body)
    assert not any(collide(a, b) for a in body for b in body)
    assert not any(collide(f, g) for f in icub.foot_geom_ids for g in body)
    # the robot lowered 0.3 m into the floor: its legs, not only its feet, touch it
    data = icub.new_data()
    data.qpos[:] = icub.stance_qpos
    data.qpos[2] -= 0.3
    mujoco.mj_forward(m, data)
    touching = {int(g) for pair in data.contact.geom[: data.ncon] for g in pair}
    assert touching & set(body)


def test_a_profile_sets_whether_the_default_controller_steps_after_pushes(icub):
    """iCub's profile keeps push stepping on, ergoCub's switches it off (measured: it armed at the edge of
    ergoCub's undisturbed envelope); a value that is not a boolean is refused, not read as truthy."""
    import copy

    import yaml
    from importlib import resources

    from walktune.control.walking_controller import ControllerSettings
    from walktune.robot.profile import RobotProfile, load_builtin_profile

    assert icub.profile.push_stepping and ControllerSettings.for_robot(icub).step_adapter is not None
    assert load_builtin_profile("ergocub").push_stepping is False
    data = yaml.safe_load((resources.files("walktune.robot") / "profiles" / "icub.yaml").read_text())
    for bad in ("no", 1, None):
        broken = copy.deepcopy(data)
        broken["controller"] = {"push_stepping": bad}
        with pytest.raises(RobotModelError, match="controller.push_stepping must be true or false"):
            RobotProfile.from_dict(broken, "test")
    broken = copy.deepcopy(data)
    broken["controller"] = "off"
    with pytest.raises(RobotModelError, match="controller must be a mapping"):
        RobotProfile.from_dict(broken, "test")
