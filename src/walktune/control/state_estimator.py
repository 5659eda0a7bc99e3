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

import functools
import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_discrete_are

from walktune.control.measurement import Measurement
from walktune.control.state_estimator_kernels import (
    EstimatorConstants,
    EstimatorState,
    estimate,
    fuse_commanded,
    lipm_step,
)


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


@functools.lru_cache(maxsize=16)
def _stationary_filters(settings: EstimatorSettings, omega: float, dt: float
                        ) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """The Kalman gain and the posterior covariance of each sensor set; cached: every episode of a study asks
    the same."""
    transition, q = _lipm_transition(omega, dt), _process_noise(settings, dt)
    gains, covariances = {}, {}
    for name, rows, noise in (("both", [0, 2], [settings.com_noise_m, settings.zmp_noise_m]),
                              ("com", [0], [settings.com_noise_m])):
        h = np.eye(3)[rows]
        r = np.diag(np.square(noise))
        p = solve_discrete_are(transition.T, h.T, q, r)  # prior covariance
        gain = p @ h.T @ np.linalg.inv(h @ p @ h.T + r)
        gains[name] = gain
        covariances[name] = (np.eye(3) - gain @ h) @ p
    return gains, covariances


class LipmEstimator:
    """Filters the measured CoM and ZMP; ``update`` returns the measurement with the estimates in it."""

    def __init__(self, com_height_m: float, gravity_mps2: float, dt_s: float,
                 settings: EstimatorSettings | None = None, servo_lag_s: float = 0.0) -> None:
        """``servo_lag_s`` is used where ``settings.servo_lag_s`` is None (the robot's own kv / kp)."""
        self.settings = settings or EstimatorSettings()
        self.omega_per_s = math.sqrt(gravity_mps2 / com_height_m)
        self.dt_s = dt_s
        self.transition = _lipm_transition(self.omega_per_s, dt_s)
        # two sensor sets: CoM and ZMP (a foot loaded), CoM only; stationary, per sensor set
        gains, self.posterior_covariance = _stationary_filters(self.settings, round(self.omega_per_s, 9), dt_s)
        lag = self.settings.servo_lag_s if self.settings.servo_lag_s is not None else servo_lag_s
        self.servo_lag_s = float(lag)
        # what the compiled stages read (``state_estimator_kernels``): the filters, and what they carry between
        # ticks (the lagged commanded CoM and the CoM offset of stage 1, the LIPM state of stage 2)
        self._constants = EstimatorConstants(
            transition=np.ascontiguousarray(self.transition, dtype=float),
            gains_both=np.ascontiguousarray(gains["both"], dtype=float),
            gains_com=np.hstack([gains["com"], np.zeros((3, 1))]),
            lag_blend=dt_s / (self.servo_lag_s + dt_s),
            offset_blend=dt_s / (self.settings.com_offset_time_s + dt_s),
        )
        self._state = EstimatorState.empty()

    def reset(self, com_xy_m: np.ndarray, zmp_xy_m: np.ndarray | None = None) -> None:
        state = np.zeros((3, 2))
        state[0] = np.asarray(com_xy_m, dtype=float)[:2]
        state[2] = state[0] if zmp_xy_m is None else np.asarray(zmp_xy_m, dtype=float)[:2]
        self.state = state

    def step(self, com_xy_m, zmp_xy_m, zmp_shift_xy_m=None) -> CentroidalEstimate:  # noqa: ANN001
        """Predict over one period, then correct with this tick's sensors (x, y pairs; ``zmp_xy_m`` None when no
        foot is loaded). ``zmp_shift_xy_m`` is how far the planned ZMP moves over the period: the ZMP's random
        walk then models only its deviation from the plan."""
        shift = (0.0, 0.0) if zmp_shift_xy_m is None else (float(zmp_shift_xy_m[0]), float(zmp_shift_xy_m[1]))
        has_zmp = zmp_xy_m is not None
        zmp = (float(zmp_xy_m[0]), float(zmp_xy_m[1])) if has_zmp else (0.0, 0.0)
        lipm_step(self._state, self._constants, float(com_xy_m[0]), float(com_xy_m[1]), has_zmp, *zmp, *shift)
        (cx, cy), (vx, vy), (px, py) = self._state.lipm.tolist()
        return CentroidalEstimate((cx, cy), (vx, vy), (px, py))

    @property
    def state(self) -> np.ndarray | None:
        """(3, 2): rows c, c', p; columns x, y."""
        return self._state.lipm.copy() if self._state.lipm_is_set[0] else None

    @state.setter
    def state(self, value: np.ndarray | None) -> None:
        if value is None:
            self._state.lipm_is_set[0] = False
        else:
            self._state.lipm[:] = np.asarray(value, dtype=float).reshape(3, 2)
            self._state.lipm_is_set[0] = True

    def fuse_commanded(self, measured_com_xy_m, commanded_com_xy_m) -> tuple[float, float]:  # noqa: ANN001
        """Stage 1: the commanded CoM plus the low-passed offset of the measured one from the lagged commanded one."""
        return fuse_commanded(self._state, self._constants, float(measured_com_xy_m[0]), float(measured_com_xy_m[1]),
                              float(commanded_com_xy_m[0]), float(commanded_com_xy_m[1]))

    def resync_velocity(self, velocity_xy_mps) -> None:  # noqa: ANN001
        """Take the sensed CoM velocity as the estimate (the step adapter, after a push: the filter's CoM-offset
        stage takes ~0.3 s to let a push through, the floating-base velocity shows it at once)."""
        if self._state.lipm_is_set[0]:
            self._state.lipm[1] = float(velocity_xy_mps[0]), float(velocity_xy_mps[1])

    def update(self, measurement: Measurement, commanded_com_xy_m: np.ndarray | None = None,
               zmp_shift_xy_m: np.ndarray | None = None, anchor_xy_m: tuple[float, float] = (0.0, 0.0)) -> Measurement:
        """The measurement with the estimated CoM (x, y), CoM velocity (x, y) and ZMP in place of the raw ones.
        ``commanded_com_xy_m`` (the whole-body QP's CoM) enables stage 1; ``zmp_shift_xy_m`` is the planned
        ZMP's motion over the period; ``anchor_xy_m`` moves the measured CoM and ZMP first
        (``control.measurement.anchor_shift``). One compiled call (``state_estimator_kernels.estimate``)."""
        zmp = measurement.zmp_m
        vz = float(measurement.com_velocity_mps[2]) if measurement.com_velocity_mps is not None else 0.0
        shift_x, shift_y = (0.0, 0.0) if zmp_shift_xy_m is None else (float(zmp_shift_xy_m[0]),
                                                                      float(zmp_shift_xy_m[1]))
        com, velocity, zmp_estimate = estimate(
            self._state, self._constants, np.asarray(measurement.com_m, dtype=float), zmp is not None,
            _NO_ZMP if zmp is None else np.asarray(zmp, dtype=float), float(anchor_xy_m[0]), float(anchor_xy_m[1]),
            commanded_com_xy_m is not None,
            _NO_ZMP if commanded_com_xy_m is None else np.asarray(commanded_com_xy_m, dtype=float),
            shift_x, shift_y, vz if math.isfinite(vz) else 0.0)
        return measurement.replaced(com_m=com, com_velocity_mps=velocity, zmp_m=zmp_estimate)


_NO_ZMP = np.zeros(2)


__all__ = ["CentroidalEstimate", "EstimatorSettings", "LipmEstimator"]
