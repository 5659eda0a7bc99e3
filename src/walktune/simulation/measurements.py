"""Sensor readings from the MuJoCo state: foot FT wrenches, measured ZMP, centroidal quantities."""

from __future__ import annotations

import math

import mujoco
import numpy as np

from walktune.control.measurement import Measurement
from walktune.control.zmp import zmp_from_wrenches
from walktune.robot.model import Robot

CONTACT_FORCE_THRESHOLD_N = 10.0
_NAN3 = np.full(3, np.nan)
_NAN3.setflags(write=False)


def foot_wrenches(robot: Robot, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sensor points (2,3), ground-reaction forces (2,3) and torques about the sensor (2,3), world.

    MuJoCo's force/torque sensors give the wrench the leg above exerts on the foot, in the sensor
    site's frame; with the foot's small mass neglected, the ground reaction is its opposite.
    """
    points = data.site_xpos[robot.ft_site_ids]
    rotations = data.site_xmat[robot.ft_site_ids].reshape(2, 3, 3)
    # one product for both: columns (force, torque) of each foot, sensor frame -> world
    sensed = data.sensordata[robot.ft_sensor_indices].reshape(2, 2, 3).transpose(0, 2, 1)
    world = -(rotations @ sensed)  # (foot, xyz, force|torque)
    return points, world[:, :, 0], world[:, :, 1]


def leg_odometry_com(robot: Robot, data: mujoco.MjData, normal_forces_n: list[float]) -> np.ndarray:
    """The CoM a real robot computes from its joint encoders, with the base placed so that the loaded foot
    lies flat on the floor where it stands (no foot tilt, sole at z = 0): the whole-body CoM moved by the
    rigid motion that flattens that foot. Two loaded feet are blended by their normal forces.

    A foot rolling on its edge tilts the whole robot; leg odometry does not see that tilt, the true CoM
    does. Feedback on the true CoM then moves the body against a rotation it cannot undo, and rolls
    the foot further (see the Envelope notes in the README)."""
    weights = [max(f, 0.0) for f in normal_forces_n]
    total = weights[0] + weights[1]
    if total < 2 * CONTACT_FORCE_THRESHOLD_N:
        return data.subtree_com[0].copy()
    # plain floats: this runs every control tick, where numpy's per-call cost dominates
    cx, cy, cz = data.subtree_com[0].tolist()
    out = [0.0, 0.0, 0.0]
    positions, rotations = data.site_xpos[robot.foot_site_ids].tolist(), data.site_xmat[robot.foot_site_ids].tolist()
    for foot, weight in enumerate(weights):
        if weight <= 0.0:
            continue
        (px, py, pz), (r00, r01, r02, r10, r11, r12, r20, r21, r22) = positions[foot], rotations[foot]
        dx, dy, dz = cx - px, cy - py, cz - pz
        lx, ly, lz = r00 * dx + r10 * dy + r20 * dz, r01 * dx + r11 * dy + r21 * dz, r02 * dx + r12 * dy + r22 * dz
        yaw = math.atan2(r10, r00)
        c, s = math.cos(yaw), math.sin(yaw)
        w = weight / total  # T_flat * T_foot^-1 applied to the CoM
        out[0] += w * (c * lx - s * ly + px)
        out[1] += w * (s * lx + c * ly + py)
        out[2] += w * lz
    return np.array(out)


def measure(robot: Robot, data: mujoco.MjData, centroidal: bool = True) -> Measurement:
    """``centroidal=False`` skips the CoM velocity and angular momentum (left as NaN): only the
    MPC in measured-state mode and the signal log read them."""
    if centroidal:
        mujoco.mj_subtreeVel(robot.model, data)
    points, forces, torques = foot_wrenches(robot, data)
    rows = forces.tolist()
    loaded = (rows[0][2] > CONTACT_FORCE_THRESHOLD_N, rows[1][2] > CONTACT_FORCE_THRESHOLD_N)
    zmp = (zmp_from_wrenches(points.tolist(), rows, torques.tolist(), loaded) if loaded[0] or loaded[1]
           else None)
    torso_and_pelvis = data.xmat[[robot.torso_body_id, robot.pelvis_body_id]].reshape(2, 3, 3)  # a copy
    return Measurement(
        time_s=data.time,
        com_m=leg_odometry_com(robot, data, [rows[0][2], rows[1][2]]),
        com_velocity_mps=data.subtree_linvel[0].copy() if centroidal else _NAN3,
        angular_momentum=data.subtree_angmom[0].copy() if centroidal else _NAN3,
        zmp_m=zmp,
        foot_forces_n=forces,
        torso_rotation=torso_and_pelvis[0],
        torso_height_m=data.xpos[robot.torso_body_id, 2],
        pelvis_rotation=torso_and_pelvis[1],
        feet_xy_m=data.site_xpos[robot.foot_site_ids, :2],
    )
