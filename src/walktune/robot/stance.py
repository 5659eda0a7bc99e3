"""Standing posture: both contact boxes flat on the floor, CoM above the centre of the feet."""

from __future__ import annotations

import mujoco
import numpy as np

from walktune.errors import RobotModelError
from walktune.robot.profile import RobotProfile

_LEG_KEYWORDS = ("hip", "knee", "ankle")


def yaw_quaternion(yaw_rad: float) -> np.ndarray:
    """MuJoCo (w, x, y, z) quaternion of a rotation about world z."""
    return np.array([np.cos(yaw_rad / 2), 0.0, 0.0, np.sin(yaw_rad / 2)])


# vee of the antisymmetric part: e_i = M[a_i, b_i] - M[b_i, a_i]
_VEE_A = np.array([2, 0, 1])
_VEE_B = np.array([1, 2, 0])


def rotation_errors(current: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Small-angle vectors e with target ~= exp(e) current (world frame), for stacks (k, 3, 3) -> (k, 3);
    one batched product (the whole-body QP needs four per tick), no np.cross."""
    m = target @ current.transpose(0, 2, 1)
    return 0.5 * (m[:, _VEE_A, _VEE_B] - m[:, _VEE_B, _VEE_A])


def rotation_error(current: np.ndarray, target: np.ndarray) -> np.ndarray:
    """``rotation_errors`` of one pair of rotation matrices (3, 3) -> (3,)."""
    return rotation_errors(current[None], target[None])[0]


def solve_stance(
    model: mujoco.MjModel,
    profile: RobotProfile,
    qpos_idx: np.ndarray,
    dof_idx: np.ndarray,
    foot_site_ids: list[int],
    iterations: int = 200,
) -> np.ndarray:
    """Damped least squares on the leg joints, base upright at the profile's stance height."""
    data = mujoco.MjData(model)
    qpos = model.qpos0.copy()
    qpos[0:3] = (0.0, 0.0, profile.stance_base_height_m)
    qpos[3:7] = yaw_quaternion(profile.base_yaw_rad)
    names = profile.controlled_joints
    for i, name in enumerate(names):
        value = profile.nominal_posture_rad.get(name)
        for key, seed in profile.leg_seed_rad.items():
            if name.endswith(key):
                value = seed
        if value is not None:
            qpos[qpos_idx[i]] = value
    legs = np.array([i for i, n in enumerate(names) if any(k in n for k in _LEG_KEYWORDS)])
    leg_q, leg_v = qpos_idx[legs], dof_idx[legs]
    lo = model.jnt_range[[model.dof_jntid[d] for d in leg_v], 0]
    hi = model.jnt_range[[model.dof_jntid[d] for d in leg_v], 1]
    half_distance = 0.5 * profile.stance_feet_lateral_distance_m
    flat = np.eye(3)
    jacp = np.zeros((3, model.nv))
    jacr = np.zeros((3, model.nv))
    error_norm = np.inf
    for _ in range(iterations):
        data.qpos[:] = qpos
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        com_x = data.subtree_com[0][0]
        rows, errors = [], []
        for site, y in zip(foot_site_ids, (half_distance, -half_distance)):
            target = np.array([com_x, y, 0.0])
            errors.append(target - data.site_xpos[site])
            errors.append(rotation_error(data.site_xmat[site].reshape(3, 3), flat))
            mujoco.mj_jacSite(model, data, jacp, jacr, site)
            rows += [jacp[:, leg_v].copy(), jacr[:, leg_v].copy()]
        jac = np.vstack(rows)
        err = np.concatenate(errors)
        error_norm = float(np.linalg.norm(err))
        if error_norm < 1e-9:
            break
        step = jac.T @ np.linalg.solve(jac @ jac.T + 1e-6 * np.eye(jac.shape[0]), err)
        qpos[leg_q] = np.clip(qpos[leg_q] + step, lo, hi)
    if error_norm > 1e-5:
        raise RobotModelError(
            f"robot {profile.name!r}: no standing posture at base height {profile.stance_base_height_m} m "
            f"(residual {error_norm:.2e}); lower stance.base_height_m in the profile"
        )
    # Put the centre of the feet at the world origin.
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    centre = 0.5 * (data.site_xpos[foot_site_ids[0]] + data.site_xpos[foot_site_ids[1]])
    qpos[0] -= centre[0]
    qpos[1] -= centre[1]
    qpos[2] += 1e-4  # start a tenth of a millimetre above the floor, not inside it
    return qpos
