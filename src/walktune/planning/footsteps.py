"""Footstep sequence along a path: which foot lands where and when."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from walktune.planning.trajectory import TrajectorySpec

LEFT, RIGHT = 0, 1


@dataclass(frozen=True)
class Footstep:
    """One swing: ``foot`` leaves ``start`` at ``lift_s`` and lands on ``target`` at ``land_s``."""

    index: int
    foot: int
    lift_s: float
    land_s: float
    start_xy_m: np.ndarray
    start_yaw_rad: float
    target_xy_m: np.ndarray
    target_yaw_rad: float


def path_pose(spec: TrajectorySpec, s_m: float, total_m: float) -> tuple[np.ndarray, float]:
    """Point and heading of the path at arc parameter s (x forward, y left)."""
    kind = spec.path.get("kind", "straight")
    if kind == "parabola" and total_m > 0:
        lateral = float(spec.path.get("lateral_m", 0.0))
        u = s_m / total_m
        y = lateral * u * u
        dy_dx = 2.0 * lateral * u / total_m
        return np.array([s_m, y]), float(np.arctan(dy_dx))
    return np.array([s_m, 0.0]), 0.0


def foot_pose_on_path(spec: TrajectorySpec, s_m: float, total_m: float, foot: int, width_m: float) -> tuple[np.ndarray, float]:
    point, yaw = path_pose(spec, s_m, total_m)
    side = 0.5 * width_m if foot == LEFT else -0.5 * width_m
    normal = np.array([-np.sin(yaw), np.cos(yaw)])
    return point + side * normal, yaw


def plan_footsteps(spec: TrajectorySpec, feet_width_m: float, origin_xy_m: np.ndarray) -> list[Footstep]:
    """Half stride first, full strides, and a last step that closes the feet (as in the paper)."""
    n = spec.steps
    half = 0.5 * spec.stride_m
    total = half * max(n - 1, 0)
    s_of_foot = [0.0, 0.0]
    first = LEFT if spec.first_swing_foot == "left" else RIGHT
    steps = []
    for i in range(n):
        foot = first if i % 2 == 0 else 1 - first
        s_new = total if i == n - 1 else half * (i + 1)
        start, start_yaw = foot_pose_on_path(spec, s_of_foot[foot], total, foot, feet_width_m)
        target, target_yaw = foot_pose_on_path(spec, s_new, total, foot, feet_width_m)
        lift = spec.initial_double_support_s + i * (spec.swing_s + spec.double_support_s)
        steps.append(
            Footstep(i, foot, lift, lift + spec.swing_s, start + origin_xy_m, start_yaw, target + origin_xy_m, target_yaw)
        )
        s_of_foot[foot] = s_new
    return steps
