"""The LIPM answer to a moved foothold: how the CoM, CoM velocity and ZMP references shift when a step
adapter (``control.step_adapter``) moves a touch-down, and every later foothold with it, by Delta.

Per horizontal axis, with omega = sqrt(g / z) and the ZMP offset dp = 0 until the touch-down at T and
dp = Delta after it, the LIPM (c'' = omega^2 (c - p)) gives for the divergent component xi = c + c'/omega
the offset dxi(t) = Delta exp(omega (t - T)) before T and Delta after: the walk re-planned so that its DCM
lands on the new foothold as it landed on the old one. The CoM offset follows dc' = omega (dxi - dc) from
dc(t0) = dc0 (the adaptation time t0):

    t0 <= t <= T:  dc = e^{-omega (t - t0)} dc0 + Delta / 2 (e^{omega (t - T)} - e^{-omega (t - t0)} e^{omega (t0 - T)})
    t > T:         dc = Delta + (dc(T) - Delta) e^{-omega (t - T)}

The model is linear, so shifts decided at different times add up (``ReferenceShifts`` sums them).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def _offsets(t: np.ndarray, w, t0, touchdown, delta: np.ndarray, dc0: np.ndarray):  # noqa: ANN001, ANN202
    """CoM, CoM velocity and ZMP offsets at times ``t`` (n, 1) of one shift (scalars, ``delta``/``dc0`` (2,)) or
    of k at once ((k, 1, 1) and (k, 1, 2): results (k, n, 2)); the same element-wise arithmetic either way."""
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
        return _offsets(t, self.omega_per_s, self.start_s, self.touchdown_s, np.array(self.foothold_shift_xy_m),
                        np.array(self.com_shift_xy_m))

    def dcm_offset(self, times_s: np.ndarray) -> np.ndarray:
        """xi = c + c'/omega offsets (n, 2)."""
        com, velocity, _ = self.offsets(times_s)
        return com + velocity / self.omega_per_s


class ReferenceShifts:
    """The adaptations of one walk, summed at once.

    Why one evaluation for all: a perturbed walk's step adapter acts every few steps and its shifts stay (a
    foothold moved once stays moved), so a late tick sums 10-30 of them at the tick and at every MPC knot. One
    ``ReferenceShift.offsets`` each was 36 % of the CPU time of the defaults' 8 error-model walks of
    ``benchmarks/walks/edge-0.4-0.6-0.48.yaml`` (cProfile; 5 % now, the walks 1.5x as fast). Here the same
    element-wise expressions run over a (shifts, times) array, and the sum runs shift by shift in the order they
    were made, so the result has the same bits as the shift-by-shift loop. A tick asks for its CoM and its ZMP at
    the same time: the last one-time answer is kept (callers do not write into it).
    """

    def __init__(self) -> None:
        self._shifts: list[ReferenceShift] = []
        self._columns: tuple[np.ndarray, ...] | None = None
        self._last: tuple[float, tuple[np.ndarray, np.ndarray, np.ndarray]] | None = None

    def append(self, shift: ReferenceShift) -> None:
        self._shifts.append(shift)
        self._columns = None
        self._last = None

    def __bool__(self) -> bool:
        return bool(self._shifts)

    def __iter__(self):  # noqa: ANN204
        return iter(self._shifts)

    def _parameters(self) -> tuple[np.ndarray, ...]:
        """omega, start, touch-down (k, 1, 1) and Delta, dc0 (k, 1, 2): the shifts as columns (cached)."""
        if self._columns is None:
            shifts = self._shifts
            self._columns = (np.array([s.omega_per_s for s in shifts])[:, None, None],
                             np.array([s.start_s for s in shifts])[:, None, None],
                             np.array([s.touchdown_s for s in shifts])[:, None, None],
                             np.array([s.foothold_shift_xy_m for s in shifts])[:, None, :],
                             np.array([s.com_shift_xy_m for s in shifts])[:, None, :])
        return self._columns

    def offsets(self, times_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The sum of every shift's ``ReferenceShift.offsets`` at ``times_s`` (n,): CoM, velocity, ZMP (n, 2)."""
        t = np.atleast_1d(np.asarray(times_s, dtype=float))[:, None]
        one_time = t.shape[0] == 1
        if one_time and self._last is not None and self._last[0] == t[0, 0]:
            return self._last[1]
        com, velocity, zmp = _offsets(t, *self._parameters())  # with a leading axis of shifts
        out = tuple(np.zeros((t.shape[0], 2)) for _ in range(3))
        for k in range(len(self._shifts)):  # in order, from zero: the loop's additions
            for total, part in zip(out, (com, velocity, zmp)):
                total += part[k]
        if one_time:
            self._last = (float(t[0, 0]), out)
        return out


__all__ = ["ReferenceShift", "ReferenceShifts"]
