"""The simulated robot: a compiled MuJoCo model plus the indices the controller needs."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import mujoco
import numpy as np

from walktune.robot.profile import RobotProfile


@dataclass(frozen=True, eq=False)
class Robot:
    """A built robot. Arrays are read-only; index arrays follow ``joint_names`` order.

    The floating base is MuJoCo's free joint: qpos[0:3] position (world), qpos[3:7] quaternion
    (w, x, y, z); qvel[0:3] linear velocity in world, qvel[3:6] angular velocity in the base frame.
    """

    profile: RobotProfile
    model: mujoco.MjModel
    joint_names: tuple[str, ...]
    qpos_indices: np.ndarray  # (n,) into qpos
    dof_indices: np.ndarray  # (n,) into qvel
    actuator_indices: np.ndarray  # (n,) into ctrl / actuator_force
    joint_lower_rad: np.ndarray
    joint_upper_rad: np.ndarray
    velocity_limit_radps: np.ndarray
    effort_limit_nm: np.ndarray
    foot_site_ids: np.ndarray  # (2,) contact-centre sites, left then right
    foot_body_ids: np.ndarray  # (2,)
    foot_geom_ids: np.ndarray  # (2,) contact boxes
    ft_force_adr: np.ndarray  # (2,) sensordata address of the 3 force components
    ft_torque_adr: np.ndarray  # (2,)
    ft_site_ids: np.ndarray  # (2,)
    torso_body_id: int
    pelvis_body_id: int
    floor_geom_id: int
    foot_half_extent_m: tuple[float, float]  # half length (x) and half width (y) of the contact box
    stance_qpos: np.ndarray  # (nq,) standing posture with both soles flat on the floor
    mass_kg: float

    @cached_property
    def ft_sensor_indices(self) -> np.ndarray:
        """(12,) sensordata indices: left force, left torque, right force, right torque."""
        return np.concatenate([np.arange(a, a + 3) for pair in zip(self.ft_force_adr, self.ft_torque_adr) for a in pair])

    @property
    def name(self) -> str:
        return self.profile.name

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)

    @property
    def timestep_s(self) -> float:
        return float(self.model.opt.timestep)

    @property
    def nominal_joint_positions_rad(self) -> np.ndarray:
        return self.stance_qpos[self.qpos_indices]

    @cached_property
    def leg_servo_lag_s(self) -> float:
        """kv / kp of the servos between the base and the feet (median): the first-order lag of a position
        servo whose damping acts on the joint's own velocity, i.e. how far the legs trail their references."""
        model = self.model
        leg_joints = set()
        for body in self.foot_body_ids.tolist():
            while body > 0:
                start, count = model.body_jntadr[body], model.body_jntnum[body]
                leg_joints.update(range(start, start + count))
                body = model.body_parentid[body]
        lags = [-model.actuator_biasprm[a, 2] / model.actuator_gainprm[a, 0]
                for a in range(model.nu) if model.actuator_trnid[a, 0] in leg_joints and model.actuator_gainprm[a, 0] > 0]
        return float(np.median(lags)) if lags else 0.0

    def corner_offsets_m(self) -> np.ndarray:
        """(4, 2) corners of the contact rectangle in the contact-centre frame."""
        a, b = self.foot_half_extent_m
        return np.array([[a, b], [a, -b], [-a, -b], [-a, b]])

    def new_data(self) -> mujoco.MjData:
        data = mujoco.MjData(self.model)
        data.qpos[:] = self.stance_qpos
        data.ctrl[:] = self.stance_qpos[self.qpos_indices]
        mujoco.mj_forward(self.model, data)
        return data
