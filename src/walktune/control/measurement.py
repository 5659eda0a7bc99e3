"""What the controller reads from the robot each control tick (sensor-level quantities)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Measurement:
    time_s: float
    com_m: np.ndarray  # (3,) world, from leg odometry (encoders, the loaded foot assumed flat)
    com_velocity_mps: np.ndarray  # (3,)
    angular_momentum: np.ndarray  # (3,) about the CoM, kg m^2/s
    zmp_m: np.ndarray | None  # (2,) from the foot FT sensors; None when no foot carries load
    foot_forces_n: np.ndarray  # (2, 3) ground reaction force on each foot, world
    torso_rotation: np.ndarray | None = None  # (3, 3) world, from the IMU / base estimator
    torso_height_m: float | None = None
    pelvis_rotation: np.ndarray | None = None  # (3, 3)
