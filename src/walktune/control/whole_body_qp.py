"""Whole-body QP kinematic controller (the paper's third layer).

    min_nu  1/2 ||v*_T - J_T nu||^2_{W_T} + ||sdot - sdot*||^2_Lambda + eps ||nu||^2
    s.t.    J_CoM,xy nu = v*_CoM,     J_F nu = v*_F (both feet, 6D),     sdot- <= sdot <= sdot+,
            r (q- + m - q) <= sdot <= r (q+ - m - q)   (the joints' position limits, a velocity damper)

nu is MuJoCo's qvel of the controller's own model state (base linear velocity in world, angular
in the base frame, then joints). The state is integrated open loop (mj_integratePos) and its
joint positions are sent to the servos: re-seeding it from the measured state loses the
position offsets that hold the robot against gravity (design/walking-experiment.md).
Feedback reaches this layer through v*_CoM, which the ZMP-CoM law computes from the measured
CoM and ZMP. The position limits matter because the state is integrated open loop: without them the
reference of a stance ankle behind a long stride ran up to 25 deg past its joint's limit, the real joint
stopped there and the servo pressed the foot onto its toe edge at its torque limit (docs/robust.md).
Solved by daqp (dense active set; 37 us for this size, see design/cost-floors.md); the
per-tick assembly of its Hessian, gradient and task rhs is one compiled call (``whole_body_qp_kernels``).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import daqp
import mujoco
import numpy as np

from walktune.control.measurement import Measurement
from walktune.control.whole_body_qp_kernels import TaskScalars, assemble, joint_velocity_bounds
from walktune.errors import WalktuneError
from walktune.robot.model import Robot

_DAQP_OK = (1, 2)  # optimal, soft-optimal
_BASE_VELOCITY_BOUND = 1e3
POSTURE_GAIN_PER_S = 2.0  # K_s, fixed: the paper leaves the joint regularisation out of xi
TORSO_WEIGHT = 10.0
POSTURE_WEIGHT = 1.0
REGULARISATION = 1e-4
# The joints' position limits in the QP: each joint stays JOINT_LIMIT_MARGIN_RAD inside its range and may cover
# at most JOINT_LIMIT_RATE_PER_S x dt of what is left of it per tick (mink's ConfigurationLimit, as a rate so it
# means the same at any control period). Chosen by measurement (docs/robust.md "Measured", the two structural fixes).
JOINT_LIMIT_MARGIN_RAD = math.radians(0.5)
JOINT_LIMIT_RATE_PER_S = 20.0


class IkFailure(WalktuneError, RuntimeError):
    """The whole-body QP has no solution (infeasible constraints or a numerical failure)."""

    def __init__(self, message: str, exitflag: int | None = None) -> None:
        super().__init__(message)
        self.exitflag = exitflag


@dataclass(frozen=True)
class QpGains:
    k_foot_linear_per_s: float
    k_foot_angular_per_s: float
    k_com_per_s: float
    k_torso_height_per_s: float
    k_torso_angular_per_s: float


def _as_slice(indices: np.ndarray) -> slice | np.ndarray:
    """``indices`` as the slice that picks the same entries when they are consecutive, else unchanged."""
    if indices.size and np.array_equal(indices, np.arange(indices[0], indices[0] + indices.size)):
        return slice(int(indices[0]), int(indices[0]) + indices.size)
    return indices


@functools.lru_cache(maxsize=64)
def yaw_rotation(yaw_rad: float) -> np.ndarray:
    """Rotation about world z (read-only; cached: headings repeat tick after tick)."""
    c, s = np.cos(yaw_rad), np.sin(yaw_rad)
    out = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    out.setflags(write=False)
    return out


@functools.lru_cache(maxsize=64)
def feet_rotations(left_yaw_rad: float, right_yaw_rad: float) -> np.ndarray:
    """(2, 3, 3) ``yaw_rotation`` of both feet (read-only; cached: the feet's yaws repeat tick after tick)."""
    out = np.array([yaw_rotation(left_yaw_rad), yaw_rotation(right_yaw_rad)])
    out.setflags(write=False)
    return out


@dataclass
class FootTarget:
    position_m: np.ndarray
    rotation: np.ndarray
    velocity_mps: np.ndarray
    angular_velocity_radps: np.ndarray


@dataclass
class FeetTargets:
    """Both soles' targets stacked (left, right): what ``WholeBodyQP.step`` reads."""

    position_m: np.ndarray  # (2, 3)
    rotation: np.ndarray  # (2, 3, 3)
    velocity_mps: np.ndarray  # (2, 3)
    angular_velocity_radps: np.ndarray  # (2, 3)

    @classmethod
    def of(cls, left: FootTarget, right: FootTarget) -> FeetTargets:
        return cls(np.array([left.position_m, right.position_m], dtype=float),
                   np.array([left.rotation, right.rotation], dtype=float),
                   np.array([left.velocity_mps, right.velocity_mps], dtype=float),
                   np.array([left.angular_velocity_radps, right.angular_velocity_radps], dtype=float))


class WholeBodyQP:
    """Holds the controller's kinematic state and one QP per control tick."""

    def __init__(self, robot: Robot, gains: QpGains, qpos: np.ndarray, position_limits: bool = True) -> None:
        """``position_limits``: bound the joints' positions too (False: velocities only, the controller before it
        bounded positions)."""
        self.robot = robot
        self.model = robot.model
        self.data = mujoco.MjData(robot.model)
        self.gains = gains
        nv = self.model.nv
        self.nv = nv
        self._jacp = np.zeros((3, nv))
        self._joint_dofs = np.asarray(robot.dof_indices)
        upper = np.full(nv, _BASE_VELOCITY_BOUND)
        upper[self._joint_dofs] = robot.velocity_limit_radps
        self._upper = np.concatenate([upper, np.zeros(14)])
        self._lower = -self._upper.copy()
        self._position_limits = bool(position_limits)
        self._limit_lower_rad = np.asarray(robot.joint_lower_rad, dtype=float) + JOINT_LIMIT_MARGIN_RAD
        self._limit_upper_rad = np.asarray(robot.joint_upper_rad, dtype=float) - JOINT_LIMIT_MARGIN_RAD
        self._velocity_limit_radps = np.asarray(robot.velocity_limit_radps, dtype=float)
        self._sense = np.zeros(nv + 14, dtype=np.int32)
        self._sense[nv:] = 5  # equalities
        self._a_eq = np.zeros((14, nv))
        self._b_eq = np.zeros(14)
        self._a_task = np.zeros((9, nv))
        self._b_task = np.zeros(9)
        self._task_weight = TORSO_WEIGHT * np.array([0, 0, 1, 1, 1, 1, 1, 1, 1], dtype=float)
        self._posture_weight = np.zeros(nv)
        self._posture_weight[self._joint_dofs] = POSTURE_WEIGHT
        self._joint_qpos = np.asarray(robot.qpos_indices)
        # the joints' qpos as a slice where they are contiguous: a slice costs a third of an index array
        self._joint_qpos_at = _as_slice(self._joint_qpos)
        self._references_copied = isinstance(self._joint_qpos_at, np.ndarray)  # an index array copies already
        self._rotation_targets = np.zeros((4, 3, 3))
        # Views made once: each slice costs a Python-level call per tick otherwise.
        a_eq, a_task = self._a_eq, self._a_task
        self._jac_rows = ((a_eq[2:5], a_eq[5:8]), (a_eq[8:11], a_eq[11:14]), (a_task[0:3], a_task[3:6]),
                          (self._jacp, a_task[6:9]))
        self._com_rows_and_next = a_eq[0:3]
        self._feet_sites = np.asarray(robot.foot_site_ids, dtype=np.int64)
        self._eq_upper, self._eq_lower = self._upper[nv:], self._lower[nv:]
        # what the compiled assembly reads and writes (``whole_body_qp_kernels.assemble``)
        self._joint_qpos_int = self._joint_qpos.astype(np.int64)
        self._joint_dofs_int = self._joint_dofs.astype(np.int64)
        self._hessian_diagonal = self._posture_weight + REGULARISATION  # posture weights + regulariser
        self._hessian = np.zeros((nv, nv))
        self._gradient = np.zeros(nv)
        self._errors = np.zeros((4, 3))
        self.reset(qpos)

    def reset(self, qpos: np.ndarray) -> None:
        self.data.qpos[:] = qpos
        self.data.qvel[:] = 0.0
        self._update_kinematics()
        self.com_integral_xy_m = self.com_m[:2].copy()
        robot = self.robot
        self.torso_height_m = float(self.data.xpos[robot.torso_body_id][2])
        # Torso and pelvis orientation references are their stance orientations, turned by the heading.
        self._torso_rest = self.data.xmat[robot.torso_body_id].reshape(3, 3).copy()
        self._pelvis_rest = self.data.xmat[robot.pelvis_body_id].reshape(3, 3).copy()
        self.posture_rad = self.data.qpos[robot.qpos_indices].copy()
        self._heading_rad = None  # no cached torso/pelvis references

    def _update_kinematics(self) -> None:
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_comPos(self.model, self.data)

    @property
    def com_m(self) -> np.ndarray:
        return self.data.subtree_com[0]

    @property
    def joint_positions_rad(self) -> np.ndarray:
        return self.data.qpos[self.robot.qpos_indices]

    def foot_pose(self, foot: int) -> tuple[np.ndarray, np.ndarray]:
        site = self.robot.foot_site_ids[foot]
        return self.data.site_xpos[site].copy(), self.data.site_xmat[site].reshape(3, 3).copy()

    def _set_heading_targets(self, heading_rad: float) -> None:
        """Torso and pelvis orientation references for a heading (kept until the heading changes)."""
        if heading_rad != self._heading_rad:
            heading = yaw_rotation(heading_rad)
            self._heading_rad = heading_rad
            self._rotation_targets[2] = heading @ self._torso_rest
            self._rotation_targets[3] = heading @ self._pelvis_rest

    def step(
        self,
        dt_s: float,
        com_velocity_xy_mps: np.ndarray,
        feet: FeetTargets | tuple[FootTarget, FootTarget],
        heading_rad: float,
        posture_rad: np.ndarray,
        measured: Measurement | None = None,
    ) -> np.ndarray:
        """Solve one QP, integrate the state over dt_s, return the joint position references.

        With ``measured``, the CoM and torso errors are taken from the measured state (the paper's
        v*_CoM = xdot* - K_CoM (x - x*) with x the measured CoM); otherwise from the QP's own state.
        """
        if not isinstance(feet, FeetTargets):
            feet = FeetTargets.of(*feet)
        g = self.gains
        m, d, robot = self.model, self.data, self.robot
        self._set_heading_targets(heading_rad)
        targets = self._rotation_targets
        targets[:2] = feet.rotation
        if measured is None:
            com_xy = self.com_m[:2]
            torso, pelvis = (d.xmat[robot.torso_body_id].reshape(3, 3), d.xmat[robot.pelvis_body_id].reshape(3, 3))
            torso_height = d.xpos[robot.torso_body_id, 2]
        else:
            com_xy = measured.com_m[:2]
            torso, pelvis = measured.torso_rotation, measured.pelvis_rotation
            torso_height = measured.torso_height_m
        # --- equality constraints: CoM xy and both feet ------------------------------------
        # Jacobians are written straight into preallocated rows (contiguous (3, nv) views).
        (left_p, left_r), (right_p, right_r), (torso_p, torso_r), (pelvis_p, pelvis_r) = self._jac_rows
        sites = self._feet_sites
        # the CoM Jacobian's rows go to rows 0-2 of A_eq; its z row (2) is then overwritten by the left foot's
        mujoco.mj_jacSubtreeCom(m, d, self._com_rows_and_next, 0)
        (vx, vy), (cx, cy) = np.asarray(com_velocity_xy_mps, dtype=float)[:2].tolist(), com_xy[:2].tolist()
        ix, iy = self.com_integral_xy_m.tolist()
        b_eq, k_com = self._b_eq, g.k_com_per_s
        b_eq[0], b_eq[1] = vx - k_com * (cx - ix), vy - k_com * (cy - iy)
        mujoco.mj_jacSite(m, d, left_p, left_r, sites[0])
        mujoco.mj_jacSite(m, d, right_p, right_r, sites[1])
        # --- weighted tasks: torso height and orientation, pelvis orientation, posture -----
        # rows 0-2 torso position (only z weighted), 3-5 torso rotation, 6-8 pelvis rotation
        mujoco.mj_jacBody(m, d, torso_p, torso_r, robot.torso_body_id)
        mujoco.mj_jacBody(m, d, pelvis_p, pelvis_r, robot.pelvis_body_id)
        scalars = TaskScalars(*map(float, (g.k_foot_linear_per_s, g.k_foot_angular_per_s, g.k_torso_height_per_s,
                                           g.k_torso_angular_per_s, torso_height, self.torso_height_m,
                                           POSTURE_WEIGHT * POSTURE_GAIN_PER_S)))
        hessian, gradient = self._hessian, self._gradient
        assemble(d.site_xmat, d.site_xpos, sites, targets, feet.position_m, feet.velocity_mps,
                 feet.angular_velocity_radps, torso, pelvis, self._a_task, self._task_weight, d.qpos,
                 self._joint_qpos_int, posture_rad, self._joint_dofs_int, self._hessian_diagonal, scalars, b_eq,
                 self._b_task, hessian, gradient, self._errors)
        self._eq_upper[:] = b_eq
        self._eq_lower[:] = b_eq
        if self._position_limits:
            joint_velocity_bounds(d.qpos, self._joint_qpos_int, self._joint_dofs_int, self._limit_lower_rad,
                                  self._limit_upper_rad, self._velocity_limit_radps, JOINT_LIMIT_RATE_PER_S,
                                  self._upper, self._lower)
        nu, _, exitflag, _ = daqp.solve(hessian, gradient, self._a_eq, self._upper, self._lower, self._sense)
        if exitflag not in _DAQP_OK or not math.isfinite(nu.sum()):  # NaN or inf anywhere
            raise IkFailure(f"whole-body QP failed (daqp exitflag {exitflag})", exitflag)
        # --- integrate ------------------------------------------------------------------------
        self.com_integral_xy_m = np.array([ix + dt_s * vx, iy + dt_s * vy])
        mujoco.mj_integratePos(m, d.qpos, nu, dt_s)
        d.qvel[:] = nu
        self._update_kinematics()
        joints = d.qpos[self._joint_qpos_at]
        return joints if self._references_copied else joints.copy()
