"""What the controller reads from the robot each control tick (sensor-level quantities)."""

from __future__ import annotations

from dataclasses import dataclass, replace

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
    feet_xy_m: np.ndarray | None = None  # (2, 2) where the feet's contact centres are (the frame odometry anchors to)
    feet_yaw_rad: np.ndarray | None = None  # (2,) the soles' headings (the IMU's orientation through the legs)

    @classmethod
    def of(cls, **fields: object) -> Measurement:
        """The constructor without the frozen dataclass's per-field ``__setattr__`` (three times as slow; the
        sensors make one every control tick). Unchecked: every field, by name."""
        measurement = object.__new__(cls)
        measurement.__dict__.update(fields)
        return measurement

    def replaced(self, **changes: object) -> Measurement:
        """``dataclasses.replace`` without its per-call field introspection (ten times as slow; the estimator
        replaces three fields every control tick). Unchecked: only for names of fields."""
        twin = object.__new__(type(self))
        twin.__dict__.update(self.__dict__, **changes)
        return twin


def sole_yaw_rad(site_xmat_rows: np.ndarray) -> np.ndarray:
    """The heading of each sole frame (n,) from its rotation rows (n, 9): the yaw of its x axis."""
    mats = np.asarray(site_xmat_rows)
    return np.arctan2(mats[:, 3], mats[:, 0])


def anchor_shift(measurement: Measurement, feet_xy_m: np.ndarray) -> tuple[float, float]:
    """How far to move the measured CoM and ZMP so that the loaded feet sit at ``feet_xy_m`` (2, 2), where
    the controller's kinematic model has them: the plan's world, in which every reference is expressed.
    The feet's offsets weighted by their normal forces; (0, 0) when no foot is loaded.

    A real robot's leg odometry is anchored the same way. Without it the real footholds drift from the
    planned ones (6 cm in 10 s at 0.1 m/s on iCub) and the ZMP feedback reads that drift as a ZMP error."""
    if measurement.feet_xy_m is None:
        return 0.0, 0.0
    (lz, rz) = measurement.foot_forces_n[:, 2].tolist()
    wl, wr = max(lz, 0.0), max(rz, 0.0)
    total = wl + wr
    if total <= 0.0:
        return 0.0, 0.0
    (kl, kr), (ml, mr) = np.asarray(feet_xy_m, dtype=float).tolist(), measurement.feet_xy_m.tolist()
    return ((wl * (kl[0] - ml[0]) + wr * (kr[0] - mr[0])) / total,
            (wl * (kl[1] - ml[1]) + wr * (kr[1] - mr[1])) / total)


def anchored(measurement: Measurement, feet_xy_m: np.ndarray) -> Measurement:
    """The measurement with its CoM and ZMP moved by ``anchor_shift``."""
    sx, sy = anchor_shift(measurement, feet_xy_m)
    com = measurement.com_m.copy()
    com[0] += sx
    com[1] += sy
    zmp = None if measurement.zmp_m is None else measurement.zmp_m + np.array([sx, sy])
    return replace(measurement, com_m=com, zmp_m=zmp, feet_xy_m=np.asarray(feet_xy_m, dtype=float))
