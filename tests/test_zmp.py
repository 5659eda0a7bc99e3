import mujoco
import numpy as np
import pytest

from walktune.control.zmp import zmp_from_point_forces, zmp_from_wrenches
from walktune.control.zmp_com import ZmpComGains, zmp_com_velocity


def test_zmp_of_two_equal_vertical_forces_is_their_midpoint():
    points = np.array([[0.1, 0.2, 0.0], [0.3, -0.2, 0.0]])
    forces = np.array([[0, 0, 100.0], [0, 0, 100.0]])
    np.testing.assert_allclose(zmp_from_point_forces(points, forces), [0.2, 0.0])


def test_zmp_follows_the_lever_rule():
    points = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    forces = np.array([[0, 0, 300.0], [0, 0, 100.0]])
    np.testing.assert_allclose(zmp_from_point_forces(points, forces), [0.25, 0.0])


def test_torque_about_the_sensor_shifts_the_zmp():
    # f_z = 200 N at the origin with a pitch torque tau_y = -10 N m: r_x = -tau_y / f_z = 0.05 m.
    zmp = zmp_from_wrenches(np.zeros((1, 3)), np.array([[0, 0, 200.0]]), np.array([[0.0, -10.0, 0.0]]))
    np.testing.assert_allclose(zmp, [0.05, 0.0])
    # a sensor above the ground sees a horizontal force as a torque about the ground point
    zmp = zmp_from_wrenches(np.array([[0, 0, 0.1]]), np.array([[20.0, 0, 200.0]]), np.zeros((1, 3)))
    np.testing.assert_allclose(zmp, [-0.01, 0.0])


def test_no_load_no_zmp():
    assert zmp_from_point_forces(np.zeros((2, 3)), np.zeros((2, 3))) is None


def test_ft_zmp_matches_the_contact_forces_in_simulation(icub):
    from walktune.simulation.measurements import measure

    data = icub.new_data()
    data.ctrl[icub.actuator_indices[icub.joint_names.index("torso_pitch")]] += 0.15  # lean: ZMP moves forward
    mujoco.mj_step(icub.model, data, nstep=1000)
    points, forces = [], []
    for i in range(data.ncon):
        wrench = np.zeros(6)
        mujoco.mj_contactForce(icub.model, data, i, wrench)
        frame = data.contact[i].frame.reshape(3, 3)
        force = frame.T @ wrench[:3]
        if data.contact[i].geom[0] != icub.floor_geom_id:
            force = -force
        points.append(data.contact[i].pos.copy())
        forces.append(force)
    from_contacts = zmp_from_point_forces(np.array(points), np.array(forces))
    measured = measure(icub, data).zmp_m
    assert from_contacts[0] > 0.003
    np.testing.assert_allclose(measured, from_contacts, atol=2e-3)


def test_zmp_com_law():
    gains = ZmpComGains(k_zmp_per_s=0.7, k_com_per_s=4.0)
    ref_v = np.array([0.1, -0.05])
    same = zmp_com_velocity(gains, np.zeros(2), ref_v, np.zeros(2), np.zeros(2), np.zeros(2))
    np.testing.assert_allclose(same, ref_v)  # no error: the feed-forward velocity
    behind = zmp_com_velocity(gains, np.array([0.01, 0]), np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2))
    assert behind[0] == pytest.approx(0.04)  # CoM behind its reference: move forward at K_com * error
    zmp_behind = zmp_com_velocity(gains, np.zeros(2), np.zeros(2), np.array([0.01, 0]), np.zeros(2), np.zeros(2))
    assert zmp_behind[0] == pytest.approx(-0.007)
    assert gains.satisfies_lipm(4.29) is False and ZmpComGains(0.7, 4.5).satisfies_lipm(4.29)


def test_only_the_loaded_wrenches_count():
    points = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    forces = np.array([[0, 0, 300.0], [0, 0, 100.0]])
    np.testing.assert_allclose(zmp_from_wrenches(points, forces, None, np.array([False, True])), [1.0, 0.0])
    assert zmp_from_wrenches(points, forces, None, np.array([False, False])) is None


def test_the_sensing_kernel_zmp_is_zmp_from_wrenches(icub):
    """``measure`` reads the ZMP through a compiled copy of ``zmp_from_wrenches`` (``sensing_kernels.read_sensors``,
    the same terms in the same order): on a leaning robot both give the same point, to the last bits."""
    from walktune.simulation.measurements import CONTACT_FORCE_THRESHOLD_N, foot_wrenches, measure

    data = icub.new_data()
    data.ctrl[icub.actuator_indices[icub.joint_names.index("torso_pitch")]] += 0.15
    mujoco.mj_step(icub.model, data, nstep=500)
    points, forces, torques = foot_wrenches(icub, data)
    loaded = forces[:, 2] > CONTACT_FORCE_THRESHOLD_N
    assert loaded.all()
    np.testing.assert_allclose(measure(icub, data).zmp_m, zmp_from_wrenches(points, forces, torques, loaded),
                               rtol=0, atol=1e-12)
