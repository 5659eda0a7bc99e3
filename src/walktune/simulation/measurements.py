"""Sensor readings from the MuJoCo state: foot FT wrenches, measured ZMP, centroidal quantities."""

from __future__ import annotations

import mujoco
import numpy as np

from walktune.control.measurement import Measurement, sole_yaw_rad
from walktune.control.zmp import MIN_NORMAL_FORCE_N
from walktune.robot.model import Robot
from walktune.simulation.sensing_kernels import foot_wrenches_world, leg_odometry, read_sensors

CONTACT_FORCE_THRESHOLD_N = 10.0
_NAN3 = np.full(3, np.nan)
_NAN3.setflags(write=False)


def foot_wrenches(robot: Robot, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sensor points (2,3), ground-reaction forces (2,3) and torques about the sensor (2,3), world.

    MuJoCo's force/torque sensors give the wrench the leg above exerts on the foot, in the sensor
    site's frame; with the foot's small mass neglected, the ground reaction is its opposite.
    """
    forces, torques = foot_wrenches_world(data.site_xmat, data.sensordata, robot.ft_site_ids, robot.ft_sensor_indices)
    return data.site_xpos[robot.ft_site_ids], forces, torques


def leg_odometry_com(robot: Robot, data: mujoco.MjData, normal_forces_n: list[float]) -> np.ndarray:
    """The CoM a real robot computes from its joint encoders, with the base placed so that the loaded foot
    lies flat on the floor where it stands (no foot tilt, sole at z = 0): the whole-body CoM moved by the
    rigid motion that flattens that foot. Two loaded feet are blended by their normal forces.

    A foot rolling on its edge tilts the whole robot; leg odometry does not see that tilt, the true CoM
    does. Feedback on the true CoM then moves the body against a rotation it cannot undo, and rolls
    the foot further (see the Envelope notes in the README)."""
    return leg_odometry(data.site_xpos, data.site_xmat, robot.foot_site_ids, data.subtree_com,
                        float(normal_forces_n[0]), float(normal_forces_n[1]), CONTACT_FORCE_THRESHOLD_N)


def measure(robot: Robot, data: mujoco.MjData, centroidal: bool = True) -> Measurement:
    """``centroidal=False`` skips the CoM velocity and angular momentum (left as NaN): only the
    MPC in measured-state mode and the signal log read them. One compiled call reads the sensors
    (``sensing_kernels.read_sensors``: the arithmetic of ``foot_wrenches``, the ZMP and ``leg_odometry_com``)."""
    if centroidal:
        mujoco.mj_subtreeVel(robot.model, data)
    forces, com, zmp, has_zmp, torso_and_pelvis, feet_xy = read_sensors(
        data.site_xpos, data.site_xmat, data.sensordata, robot.ft_site_ids, robot.ft_sensor_indices,
        robot.foot_site_ids, data.subtree_com, data.xmat, robot.torso_body_id, robot.pelvis_body_id,
        CONTACT_FORCE_THRESHOLD_N, MIN_NORMAL_FORCE_N)
    return Measurement.of(
        time_s=data.time,
        com_m=com,
        com_velocity_mps=data.subtree_linvel[0].copy() if centroidal else _NAN3,
        angular_momentum=data.subtree_angmom[0].copy() if centroidal else _NAN3,
        zmp_m=zmp if has_zmp else None,
        foot_forces_n=forces,
        torso_rotation=torso_and_pelvis[0],
        torso_height_m=data.xpos[robot.torso_body_id, 2],
        pelvis_rotation=torso_and_pelvis[1],
        feet_xy_m=feet_xy,
        feet_yaw_rad=feet_yaw(robot, data),
    )


def feet_yaw(robot: Robot, data: mujoco.MjData) -> np.ndarray:
    """Each sole's heading (2,): the yaw of its frame's x axis."""
    return sole_yaw_rad(data.site_xmat[robot.foot_site_ids])
