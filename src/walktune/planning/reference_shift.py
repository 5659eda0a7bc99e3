"""The LIPM answer to a moved foothold: how the CoM, CoM velocity and ZMP references shift when a step
adapter (``control.step_adapter``) moves a touch-down, and every later foothold with it, by Delta.

Per horizontal axis, with omega = sqrt(g / z) and the ZMP offset dp = 0 until the touch-down at T and
dp = Delta after it, the LIPM (c'' = omega^2 (c - p)) gives for the divergent component xi = c + c'/omega
the offset dxi(t) = Delta exp(omega (t - T)) before T and Delta after: the walk re-planned so that its DCM
lands on the new foothold as it landed on the old one. The CoM offset follows dc' = omega (dxi - dc) from
dc(t0) = dc0 (the adaptation time t0):

    t0 <= t <= T:  dc = e^{-omega (t - t0)} dc0 + Delta / 2 (e^{omega (t - T)} - e^{-omega (t - t0)} e^{omega (t0 - T)})
    t > T:         dc = Delta + (dc(T) - Delta) e^{-omega (t - T)}

The model is linear, so shifts decided at different times add up (``WalkingPlan`` sums them).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ReferenceShift:
    """One adaptation: decided at ``start_s``, the foothold landing at ``touchdown_s`` moves by
    ``foothold_shift_xy_m``; ``com_shift_xy_m`` is the CoM reference's offset at ``start_s`` (dc0)."""

    start_s: float
    touchdown_s: float
    foothold_shift_xy_m: tuple[float, float]
    omega_per_s: float
    com_shift_xy_m: tuple[float, float] = (0.0, 0.0)

    def offsets(self, times_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """CoM (n, 2), CoM velocity (n, 2) and ZMP (n, 2) offsets at ``times_s`` (n,); zero before ``start_s``."""
        t = np.atleast_1d(np.asarray(times_s, dtype=float))[:, None]
        w, t0, touchdown = self.omega_per_s, self.start_s, self.touchdown_s
        delta, dc0 = np.array(self.foothold_shift_xy_m), np.array(self.com_shift_xy_m)
        before = np.minimum(t, touchdown)  # the pre-touch-down branch, evaluated up to T
        decay = np.exp(-w * (before - t0))
        growth, growth0 = np.exp(w * (before - touchdown)), np.exp(w * (t0 - touchdown))
        com = decay * dc0 + 0.5 * delta * (growth - decay * growth0)
        velocity = -w * decay * dc0 + 0.5 * w * delta * (growth + decay * growth0)
        landed = t > touchdown
        settle = np.exp(-w * np.maximum(t - touchdown, 0.0))
        com = np.where(landed, delta + (com - delta) * settle, com)
        velocity = np.where(landed, -w * (com - delta), velocity)
        zmp = np.where(landed, delta, 0.0) * np.ones_like(com)
        active = t >= t0
        return com * active, velocity * active, zmp * active

    def dcm_offset(self, times_s: np.ndarray) -> np.ndarray:
        """xi = c + c'/omega offsets (n, 2)."""
        com, velocity, _ = self.offsets(times_s)
        return com + velocity / self.omega_per_s


__all__ = ["ReferenceShift"]
