"""Centroidal state estimator: what the feedback layers read instead of the raw sensors.

The raw leg-odometry CoM and the foot-sensor ZMP carry what feedback must not act on: sensor noise, the
servos' lag behind the commanded posture (kv/kp = 33 ms on iCub's legs; feedback on it adds speed to a
body that is merely late, and the robot overshoots sideways onto a foot edge), and the fast modes of the
stiff body on its soles (the ZMP follows the CoM acceleration, p = c - c''/omega^2, so a 5 Hz rocking
enters it 50x amplified). Two stages, both Kalman filters with stationary gains:

1. **CoM offset.** The measured CoM is the commanded (whole-body QP) CoM, delayed by the servos' first-order
   lag (kv/kp), plus an offset d modelled as a random walk (a push, compliance under load, drift): its
   stationary filter is a first-order low-pass of (measured - lagged commanded) with time constant
   ``com_offset_time_s``. The fused CoM is commanded + d: where the body would be without the servo lag.
2. **LIPM**, per horizontal axis (the axes are identical and decoupled, one 3x3 filter serves both):

       state   s = (c, c', p)        CoM position (m), velocity (m/s), ZMP (m)
       model   c'' = omega^2 (c - p) + w_a,     p' = p'_plan + w_p   (the ZMP leaves its plan as a random walk)
       sensed  c (stage 1), p (foot FT sensors, when a foot carries load)

   discretised exactly for a ZMP held over one control period; the planned ZMP's motion is the input.
   When no foot is loaded only the CoM is fused. Gains from the discrete Riccati equation, computed once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from scipy.linalg import solve_discrete_are

from walktune.control.measurement import Measurement


@dataclass(frozen=True)
class EstimatorSettings:
    """Noise levels (one standard deviation): what the sensors and the LIPM get wrong."""

    com_noise_m: float = 0.003
    zmp_noise_m: float = 0.02
    acceleration_noise_mps2: float = 1.0  # unmodelled CoM acceleration (angular momentum, swing leg)
    zmp_rate_noise_mps: float = 0.1  # how fast the ZMP may leave its plan
    com_offset_time_s: float = 0.3  # stage 1: how slowly the measured CoM may leave the (lagged) commanded one
    # stage 1: the servos' lag behind the commanded posture (first order); None: kv / kp of the leg servos
    servo_lag_s: float | None = None


@dataclass(frozen=True)
class CentroidalEstimate:
    com_xy_m: tuple[float, float]
    com_velocity_xy_mps: tuple[float, float]
    zmp_xy_m: tuple[float, float]


def _lipm_transition(omega: float, dt: float) -> np.ndarray:
    """Exact transition of (c, c', p) over dt with p held constant."""
    ch, sh = math.cosh(omega * dt), math.sinh(omega * dt)
    return np.array([[ch, sh / omega, 1.0 - ch],
                     [omega * sh, ch, -omega * sh],
                     [0.0, 0.0, 1.0]])


def _process_noise(settings: EstimatorSettings, dt: float) -> np.ndarray:
    """Discrete process noise of a white acceleration (on c) and a white ZMP rate (on p)."""
    qa = settings.acceleration_noise_mps2 ** 2
    qp = settings.zmp_rate_noise_mps ** 2
    return np.array([[qa * dt ** 3 / 3, qa * dt ** 2 / 2, 0.0],
                     [qa * dt ** 2 / 2, qa * dt, 0.0],
                     [0.0, 0.0, qp * dt]])


class LipmEstimator:
    """Filters the measured CoM and ZMP; ``update`` returns the measurement with the estimates in it."""

    def __init__(self, com_height_m: float, gravity_mps2: float, dt_s: float,
                 settings: EstimatorSettings | None = None, servo_lag_s: float = 0.0) -> None:
        """``servo_lag_s`` is used where ``settings.servo_lag_s`` is None (the robot's own kv / kp)."""
        self.settings = settings or EstimatorSettings()
        self.omega_per_s = math.sqrt(gravity_mps2 / com_height_m)
        self.dt_s = dt_s
        self.transition = _lipm_transition(self.omega_per_s, dt_s)
        q = _process_noise(self.settings, dt_s)
        # two sensor sets: CoM and ZMP (a foot loaded), CoM only
        self._gains = {}
        self.posterior_covariance: dict[str, np.ndarray] = {}  # stationary, per sensor set
        for name, rows, noise in (("both", [0, 2], [self.settings.com_noise_m, self.settings.zmp_noise_m]),
                                  ("com", [0], [self.settings.com_noise_m])):
            h = np.eye(3)[rows]
            r = np.diag(np.square(noise))
            p = solve_discrete_are(self.transition.T, h.T, q, r)  # prior covariance
            gain = p @ h.T @ np.linalg.inv(h @ p @ h.T + r)
            self._gains[name] = (h, gain)
            self.posterior_covariance[name] = (np.eye(3) - gain @ h) @ p
        self._offset_blend = dt_s / (self.settings.com_offset_time_s + dt_s)
        self.com_offset_xy_m: np.ndarray | None = None  # stage 1
        self._lagged: np.ndarray | None = None
        lag = self.settings.servo_lag_s if self.settings.servo_lag_s is not None else servo_lag_s
        self.servo_lag_s = float(lag)
        self._lag_blend = dt_s / (self.servo_lag_s + dt_s)
        self.state: np.ndarray | None = None  # (3, 2): rows c, c', p; columns x, y

    @property
    def gains(self) -> dict[str, np.ndarray]:
        return {name: gain for name, (_, gain) in self._gains.items()}

    def reset(self, com_xy_m: np.ndarray, zmp_xy_m: np.ndarray | None = None) -> None:
        state = np.zeros((3, 2))
        state[0] = com_xy_m[:2]
        state[2] = com_xy_m[:2] if zmp_xy_m is None else zmp_xy_m[:2]
        self.state = state

    def step(self, com_xy_m: np.ndarray, zmp_xy_m: np.ndarray | None,
             zmp_shift_xy_m: np.ndarray | None = None) -> CentroidalEstimate:
        """Predict over one period, then correct with this tick's sensors. ``zmp_shift_xy_m`` is how far the
        planned ZMP moves over the period: the ZMP's random walk then models only its deviation from the plan."""
        if self.state is None:
            self.reset(com_xy_m, zmp_xy_m)
        predicted = self.transition @ self.state
        if zmp_shift_xy_m is not None:
            predicted[2] += zmp_shift_xy_m[:2]
        if zmp_xy_m is not None and np.all(np.isfinite(zmp_xy_m[:2])):
            h, gain = self._gains["both"]
            sensed = np.array([com_xy_m[:2], zmp_xy_m[:2]])
        else:
            h, gain = self._gains["com"]
            sensed = np.asarray(com_xy_m[:2], dtype=float).reshape(1, 2)
        self.state = predicted + gain @ (sensed - h @ predicted)
        (cx, cy), (vx, vy), (px, py) = self.state.tolist()
        return CentroidalEstimate((cx, cy), (vx, vy), (px, py))

    def fuse_commanded(self, measured_com_xy_m: np.ndarray, commanded_com_xy_m: np.ndarray) -> np.ndarray:
        """Stage 1: the commanded CoM plus the low-passed offset of the measured one from it."""
        commanded = np.asarray(commanded_com_xy_m[:2], dtype=float)
        if self._lagged is None:
            self._lagged = commanded.copy()
        else:
            self._lagged += self._lag_blend * (commanded - self._lagged)
        offset = np.subtract(measured_com_xy_m[:2], self._lagged)
        if self.com_offset_xy_m is None:
            self.com_offset_xy_m = offset
        else:
            self.com_offset_xy_m += self._offset_blend * (offset - self.com_offset_xy_m)
        return commanded_com_xy_m[:2] + self.com_offset_xy_m

    def update(self, measurement: Measurement, commanded_com_xy_m: np.ndarray | None = None,
               zmp_shift_xy_m: np.ndarray | None = None) -> Measurement:
        """The measurement with the estimated CoM (x, y), CoM velocity (x, y) and ZMP in place of the raw ones.
        ``commanded_com_xy_m`` (the whole-body QP's CoM) enables stage 1; ``zmp_shift_xy_m`` is the planned
        ZMP's motion over the period."""
        com = measurement.com_m
        if commanded_com_xy_m is not None:
            com = np.array([*self.fuse_commanded(com, commanded_com_xy_m), com[2]])
        estimate = self.step(com, measurement.zmp_m, zmp_shift_xy_m)
        com = np.array([*estimate.com_xy_m, measurement.com_m[2]])
        vz = float(measurement.com_velocity_mps[2]) if measurement.com_velocity_mps is not None else 0.0
        velocity = np.array([*estimate.com_velocity_xy_mps, vz if math.isfinite(vz) else 0.0])
        return replace(measurement, com_m=com, com_velocity_mps=velocity, zmp_m=np.array(estimate.zmp_xy_m))


__all__ = ["CentroidalEstimate", "EstimatorSettings", "LipmEstimator"]
