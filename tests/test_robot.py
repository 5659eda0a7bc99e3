import mujoco
import numpy as np
import pytest

from walktune.errors import RobotModelError
from walktune.robot import load_robot


def test_torques_are_limited_to_the_effort_limits(icub):
    m = icub.model
    assert np.all(m.actuator_forcelimited[icub.actuator_indices])
    legs = [i for i, n in enumerate(icub.joint_names) if "hip_pitch" in n]
    np.testing.assert_allclose(icub.effort_limit_nm[legs], 55.5)
    knees = [i for i, n in enumerate(icub.joint_names) if "knee" in n]
    np.testing.assert_allclose(icub.effort_limit_nm[knees], 37.0)
    assert np.all(icub.effort_limit_nm <= 60)


def test_mass_and_joints(icub):
    """iCub's own figures; what every robot must satisfy is ``test_robot_contract.py``."""
    assert icub.mass_kg == pytest.approx(33.06, abs=0.05)
    assert icub.model.nu == icub.n_joints == 23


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
