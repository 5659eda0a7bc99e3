"""DCM step adapter: push recovery by moving the swing foot's touch-down where the measured state needs it.

The divergent component of motion (DCM, capture point) xi = c + c'/omega of the LIPM obeys
xi' = omega (xi - p): an error e between the measured and the planned DCM grows as e^{omega t} unless the
ZMP p leaves its plan by as much. The stance foot can hold a part ``a`` of it (the ZMP moves inside the sole);
the rest, grown until the touch-down tau seconds away, is what the next foothold must absorb
(Englsberger et al. 2015; Khadiv et al. 2016, without the timing):

    Delta = sign(e) max(|e| - a, 0) e^{omega tau}        per axis of the stance foot's frame,

clipped to what the legs reach. When the clipped move is less than Delta, the foot lands sooner: at the
time-to-touch-down in which the excess grows only to the reach, tau' = ln(reach / excess) / omega (step
timing adaptation, Khadiv et al. 2016). The plan then moves that touch-down and every later foothold by
Delta and shifts its CoM and ZMP references by the LIPM's answer (``planning.reference_shift``), so the
ZMP-CoM law, the MPC (which moves footholds further, W_p) and the swing foot all follow the new step.

The DCM is measured from the estimated CoM and the sensed CoM velocity (``Measurement.com_velocity_mps``,
the floating-base velocity an IMU and the joint encoders give): the estimator's CoM velocity goes through
its slow CoM-offset stage, which hides a push for ~0.3 s, and leg odometry alone cannot see a stance foot
rolling on its edge, which is how a sideways push topples iCub.

It acts only after a push. The error to the plan alone cannot tell one: undisturbed walks on the fast rungs
reach 3-8 cm of it (tracking lag; the paper's walk 16 mm). A push is a *jump*: the DCM error moves by
F dt / (m omega) within the push while the plan's DCM stays put, where the lower layers' nominal error changes
by at most about what the plan's DCM moved (``disturbance``: over 0.1 s, at most 4.8 cm beyond it on every
shipped rung and gain set, measured; 100 N for 0.1 s: 4-7 cm, 150 N: 7-11 cm). Above
``disturbance_sole_fraction`` of the sole's half length the adapter is armed for ``armed_s``, and moves steps while the DCM error exceeds
``dcm_error_threshold_m``. Unarmed it changes nothing: undisturbed walks stay bit-identical, which is why it is
on by default (``ControllerSettings.step_adapter``).

``step_sooner`` (off: it changed no outcome on 90 measured draws, README) also lifts the next swing sooner in
double support or late in a swing, when the DCM has left both soles' hull (Khadiv et al. 2016; Griffin et al.
2017).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull

from walktune.errors import ConfigurationError
from walktune.planning.footsteps import Footstep
from walktune.planning.plan import WalkingPlan


@dataclass(frozen=True)
class StepAdapterSettings:
    # The adapter acts when the measured DCM is this far from the planned one ...
    dcm_error_threshold_m: float = 0.03
    # ... and only after a push: the DCM error jumped by this share of the sole's half length within
    # ``disturbance_window_s`` beyond what the plan's own DCM moved in that time (``disturbance``), and for
    # ``armed_s`` after it. 0: on the error alone. A share of the sole because a larger sole holds a larger jump
    # and a larger robot's lower layers lag more: 11/16 is 5.5 cm on iCub (half length 0.08 m; undisturbed
    # walks: at most 4.8 cm on every shipped rung and gain set, walk-0.3 under 1 cm CoM noise 4.75 cm; 100 N for
    # 0.1 s on the chest: 4-7 cm, 150 N: 7-11 cm; 5 cm and 5.5 cm recover the same 120 draws, 6 cm two fewer)
    # and 8.1 cm on ergoCub (0.118 m; its undisturbed walk-0.3 reaches 6.35 cm, which a 5.5 cm threshold armed
    # and felled).
    disturbance_sole_fraction: float = 11 / 16
    disturbance_window_s: float = 0.1
    armed_s: float = 2.0
    # The share of the sole's half length / half width the ZMP may use to hold a DCM error without a step.
    ankle_fraction: float = 0.5
    # How far a touch-down may move from its nominal foothold, in the stance foot's frame.
    max_forward_shift_m: float = 0.04  # measured: 0.12 m (the first choice) and 0.06 m overstepped forward pushes
    max_backward_shift_m: float = 0.10
    max_outward_shift_m: float = 0.06  # measured: 0.12 m steps fell on the next swing more often (see README)
    # The swing foot keeps at least this lateral distance from the stance foot (no crossing, no collision).
    min_feet_width_m: float = 0.10
    # The touch-down stops moving once this share of the swing's (current) time has passed.
    freeze_fraction: float = 0.7
    # When the move the DCM needs is out of reach, land sooner (Khadiv et al.): at most this close to now.
    adapt_timing: bool = True
    min_time_to_touchdown_s: float = 0.2
    # In double support or late in a swing, the next swing lifts sooner (after at least ``min_double_support_s``
    # of double support) and lasts at most ``early_swing_s``; its touch-down moves where the DCM needs it.
    step_sooner: bool = False
    early_swing_s: float = 0.5
    min_double_support_s: float = 0.1
    # ... only when the measured DCM is beyond the support polygon of both feet (where they stand or land) by
    # more than this (m; negative: that close to its edge): inside it the double support holds the DCM.
    step_sooner_margin_m: float = 0.0
    # A step taken sooner may move this far outward (the DCM has left the support polygon sideways).
    sooner_max_outward_shift_m: float = 0.12
    # Moves smaller than this are not made (no re-plan for a millimetre).
    min_shift_m: float = 0.002
    # On a move, the estimator takes the fast estimate (the push is motion, not servo lag) ...
    resync_estimator: bool = True
    # ... and the MPC re-plans at once instead of at its next 100 ms tick.
    replan_mpc: bool = True

    def __post_init__(self) -> None:
        for name in ("dcm_error_threshold_m", "max_forward_shift_m", "max_backward_shift_m", "max_outward_shift_m",
                     "sooner_max_outward_shift_m", "min_feet_width_m", "min_shift_m", "min_time_to_touchdown_s"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ConfigurationError(f"step adapter {name} must be a finite length >= 0 m, got {value!r}")
        share = self.disturbance_sole_fraction
        if not (isinstance(share, (int, float)) and math.isfinite(share) and share >= 0):
            raise ConfigurationError(f"step adapter disturbance_sole_fraction must be a finite share >= 0 of the "
                                     f"sole's half length, got {self.disturbance_sole_fraction!r}")
        if not (isinstance(self.step_sooner_margin_m, (int, float)) and math.isfinite(self.step_sooner_margin_m)):
            raise ConfigurationError(f"step adapter step_sooner_margin_m must be a finite length, got "
                                     f"{self.step_sooner_margin_m!r}")
        for name in ("disturbance_window_s", "armed_s", "early_swing_s", "min_double_support_s"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ConfigurationError(f"step adapter {name} must be a finite time > 0 s, got {value!r}")
        for name in ("ankle_fraction", "freeze_fraction"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and 0 <= value <= 1):
                raise ConfigurationError(f"step adapter {name} must be in [0, 1], got {value!r}")


def foothold_shift(dcm_error_xy_m: np.ndarray, ankle_capacity_xy_m: np.ndarray, omega_per_s: float,
                   time_to_touchdown_s: float) -> np.ndarray:
    """Delta (2,): the part of the DCM error the stance foot cannot hold, grown to the touch-down.
    Both vectors in the stance foot's frame."""
    error = np.asarray(dcm_error_xy_m, dtype=float)
    excess = np.maximum(np.abs(error) - np.asarray(ankle_capacity_xy_m, dtype=float), 0.0)
    return np.sign(error) * excess * math.exp(omega_per_s * max(time_to_touchdown_s, 0.0))


def disturbance(error_xy_m: np.ndarray, earlier_error_xy_m: np.ndarray, plan_dcm_xy_m: np.ndarray,
                earlier_plan_dcm_xy_m: np.ndarray) -> float:
    """How far the DCM error moved beyond what the plan's DCM moved over the same time (m): the norm of
    max(|e - e_earlier| - |xi_ref - xi_ref_earlier|, 0) per axis. The lower layers follow a moving DCM reference
    with a lag, so its motion bounds how fast their nominal error changes; a push moves the measured DCM by
    F dt / (m omega) without moving the plan."""
    (ex, ey), (fx, fy) = error_xy_m, earlier_error_xy_m  # plain floats: this runs every control tick
    (px, py), (qx, qy) = plan_dcm_xy_m, earlier_plan_dcm_xy_m
    return float(np.hypot(max(abs(ex - fx) - abs(px - qx), 0.0), max(abs(ey - fy) - abs(py - qy), 0.0)))


def distance_outside_soles(point_xy_m: np.ndarray, feet_xy_m: np.ndarray, feet_yaw_rad: np.ndarray,
                           sole_half_extent_m: tuple[float, float]) -> float:
    """Signed distance (m) of a point beyond the convex hull of the soles (rectangles of half extent
    ``sole_half_extent_m`` centred on ``feet_xy_m`` (n, 2), turned by ``feet_yaw_rad`` (n,)): > 0 outside,
    < 0 inside (the distance to the nearest edge line)."""
    hx, hy = sole_half_extent_m
    box = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
    corners = np.vstack([np.asarray(xy, dtype=float) + box @ _rotation(yaw).T
                         for xy, yaw in zip(feet_xy_m, feet_yaw_rad)])
    hull = ConvexHull(corners)
    return float(np.max(hull.equations[:, :2] @ np.asarray(point_xy_m, dtype=float) + hull.equations[:, 2]))


def _rotation(yaw_rad: float) -> np.ndarray:
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    return np.array([[c, -s], [s, c]])


class StepAdapter:
    """Decides, every control tick, whether and how far the swinging foot's touch-down moves, and whether the
    next swing lifts sooner."""

    def __init__(self, settings: StepAdapterSettings, plan: WalkingPlan, sole_half_extent_m: tuple[float, float],
                 control_period_s: float = 0.01) -> None:
        self.settings = settings
        self.plan = plan
        self.omega_per_s = math.sqrt(plan.gravity_mps2 / plan.com_height_m)
        self.sole_half_extent_m = (float(sole_half_extent_m[0]), float(sole_half_extent_m[1]))
        self.ankle_capacity_xy_m = settings.ankle_fraction * np.asarray(sole_half_extent_m, dtype=float)
        self.disturbance_threshold_m = settings.disturbance_sole_fraction * self.sole_half_extent_m[0]
        self.largest_dcm_error_m = 0.0  # over the episode, for choosing the thresholds
        self.largest_disturbance_m = 0.0
        self.adaptations = 0
        self.steps_sooner = 0
        self._own_shift_m: dict[int, np.ndarray] = {}  # per step: what this swing's adaptations moved it (world)
        self._hastened: set[int] = set()  # steps lifted sooner
        window = max(1, int(round(settings.disturbance_window_s / control_period_s)))
        # (error, plan DCM) per tick, as plain floats
        self._history: deque[tuple[tuple[float, float], tuple[float, float]]] = deque(maxlen=window + 1)
        self._armed_until_s = -math.inf

    def dcm_error(self, t: float, com_xy_m: np.ndarray, com_velocity_xy_mps: np.ndarray) -> np.ndarray:
        """Measured minus planned DCM (2,), world."""
        return np.array(self._error_and_plan_dcm(t, com_xy_m, com_velocity_xy_mps)[0])

    def _error_and_plan_dcm(self, t: float, com_xy_m: np.ndarray, com_velocity_xy_mps: np.ndarray
                            ) -> tuple[tuple[float, float], tuple[float, float]]:
        """The DCM error and the plan's DCM, (x, y) each, as plain floats (this runs every control tick; the
        same element-wise arithmetic as the numpy vectors', so the same bits)."""
        x, y, vx, vy = self.plan.com_xy(t)
        w = self.omega_per_s
        px, py = x + vx / w, y + vy / w
        (cx, cy), (ux, uy) = np.asarray(com_xy_m)[:2].tolist(), np.asarray(com_velocity_xy_mps)[:2].tolist()
        return ((cx + ux / w) - px, (cy + uy / w) - py), (px, py)

    def _swinging(self, t: float) -> tuple[Footstep, int] | None:
        """The step in the air at t (before ``freeze_fraction``) and its stance foot."""
        for foot in (0, 1):
            step = self.plan.next_step(foot, t)
            if step is not None and step.lift_s <= t < step.land_s:
                if (t - step.lift_s) / (step.land_s - step.lift_s) < self.settings.freeze_fraction:
                    return step, 1 - foot
        return None

    def _armed(self, t: float, error: tuple[float, float], planned: tuple[float, float]) -> bool:
        """Whether a push came within the last ``armed_s`` (see ``disturbance``); always with a zero threshold."""
        if self.disturbance_threshold_m == 0:
            return True
        history = self._history
        if len(history) == history.maxlen:
            earlier_error, earlier_planned = history[0]
            jump = disturbance(error, earlier_error, planned, earlier_planned)
            self.largest_disturbance_m = max(self.largest_disturbance_m, jump)
            if jump >= self.disturbance_threshold_m:
                self._armed_until_s = t + self.settings.armed_s
        history.append((error, planned))
        return t < self._armed_until_s

    def update(self, t: float, com_xy_m: np.ndarray, com_velocity_xy_mps: np.ndarray) -> bool:
        """Adapt the plan to the fast estimate; True when it moved or re-timed a step (the references changed)."""
        error, planned = self._error_and_plan_dcm(t, com_xy_m, com_velocity_xy_mps)
        size = float(math.hypot(error[0], error[1]))
        self.largest_dcm_error_m = max(self.largest_dcm_error_m, size)
        if not self._armed(t, error, planned) or size < self.settings.dcm_error_threshold_m:
            return False
        error, planned = np.array(error), np.array(planned)
        swinging = self._swinging(t)
        if swinging is None:
            return self.settings.step_sooner and self._step_sooner(t, error, error + planned)
        step, stance = swinging
        if self._move_touchdown(t, step, stance, error):
            self.adaptations += 1
            return True
        return False

    def _step_sooner(self, t: float, error: np.ndarray, dcm_xy_m: np.ndarray) -> bool:
        """In double support or late in a swing, with the DCM beyond both feet: lift the next step sooner (once
        per step) and place it."""
        s = self.settings
        feet = [self.plan.contact_xy_yaw(foot, t) for foot in (0, 1)]
        outside = distance_outside_soles(dcm_xy_m, [xy for xy, _ in feet], [yaw for _, yaw in feet],
                                         self.sole_half_extent_m)
        if outside <= s.step_sooner_margin_m:
            return False
        next_steps = [step for step in (self.plan.next_step(foot, t) for foot in (0, 1)) if step is not None]
        upcoming = [step for step in next_steps if step.lift_s > t]
        if not upcoming:
            return False
        step = min(upcoming, key=lambda candidate: candidate.lift_s)
        if step.index in self._hastened:
            return False
        in_air = [other.land_s for other in next_steps if other.lift_s <= t < other.land_s]
        lift = max([t, *(land + s.min_double_support_s for land in in_air)])
        if lift >= step.lift_s - s.min_double_support_s:
            return False  # it lifts soon anyway
        stance_xy, stance_yaw = self.plan.contact_xy_yaw(1 - step.foot, t)
        to_foot = _rotation(stance_yaw)
        side = 1.0 if (to_foot.T @ (self.plan.adapted_target_xy(step) - stance_xy))[1] >= 0 else -1.0
        if side * (to_foot.T @ error)[1] < -self.ankle_capacity_xy_m[1]:
            return False  # the DCM leaves over the stance foot's far edge: lifting the other foot would drop it
        self._hastened.add(step.index)
        step = self.plan.retime_step(step, lift, lift + min(s.early_swing_s, step.land_s - step.lift_s))
        self._move_touchdown(t, step, 1 - step.foot, error)
        self.steps_sooner += 1
        return True

    def _move_touchdown(self, t: float, step: Footstep, stance: int, error: np.ndarray) -> bool:
        """Move ``step``'s touch-down (and land it sooner, when out of reach) for the DCM error; True if it moved."""
        stance_xy, stance_yaw = self.plan.contact_xy_yaw(stance, t)
        to_foot = _rotation(stance_yaw)  # foot frame -> world
        error_foot = to_foot.T @ error
        wanted = foothold_shift(error_foot, self.ankle_capacity_xy_m, self.omega_per_s, step.land_s - t)
        # clip this swing's total move of the touch-down (foot frame); earlier steps' moves it inherits stay
        own = self._own_shift_m.get(step.index, np.zeros(2))
        landing = self.plan.adapted_target_xy(step) - own  # where it would land without this swing's moves
        nominal = to_foot.T @ (landing - np.asarray(stance_xy))
        before = to_foot.T @ own
        outward = self.settings.sooner_max_outward_shift_m if step.index in self._hastened else None
        total = self._reachable(nominal, before + wanted, outward)
        if self.settings.adapt_timing and t >= step.lift_s:
            sooner = self._time_to_touchdown(error_foot, total - before, wanted, step.land_s - t)
            if sooner is not None:
                step = self.plan.retime_landing(step, t, t + sooner)
                wanted = foothold_shift(error_foot, self.ankle_capacity_xy_m, self.omega_per_s, sooner)
                total = self._reachable(nominal, before + wanted, outward)
        change = to_foot @ (total - before)
        if float(np.hypot(*change)) < self.settings.min_shift_m:
            return False
        self._own_shift_m[step.index] = own + change
        self.plan.shift_steps(step, t, change)
        return True

    def _time_to_touchdown(self, error_foot: np.ndarray, room_foot: np.ndarray, wanted_foot: np.ndarray,
                           time_left_s: float) -> float | None:
        """A shorter time to touch-down where the reachable move ``room_foot`` is less than the DCM needs by then
        (``wanted_foot``): the time in which the excess over the ankle grows only to the room, per axis (the
        shortest; no room left: at once), at least ``min_time_to_touchdown_s``; None when nothing is clipped."""
        excess = np.maximum(np.abs(error_foot) - self.ankle_capacity_xy_m, 0.0)
        times = []
        for i in (0, 1):
            if excess[i] > 0 and abs(room_foot[i]) < abs(wanted_foot[i]) - 1e-9:
                room = max(math.copysign(1.0, error_foot[i]) * room_foot[i], 0.0)
                times.append(math.log(room / excess[i]) / self.omega_per_s if room > excess[i] else 0.0)
        if not times:
            return None
        sooner = max(min(times), self.settings.min_time_to_touchdown_s)
        return sooner if sooner < time_left_s - 0.01 else None

    def _reachable(self, nominal: np.ndarray, shift_foot_m: np.ndarray, max_outward_m: float | None = None
                   ) -> np.ndarray:
        """The move (stance foot frame) clipped to the step limits and to the minimum distance from the stance
        foot; ``nominal`` is the landing without it, relative to the stance foot."""
        s = self.settings
        x = min(max(shift_foot_m[0], -s.max_backward_shift_m), s.max_forward_shift_m)
        side = 1.0 if nominal[1] >= 0 else -1.0  # which side of the stance foot the swing foot lands on
        outward = side * shift_foot_m[1]
        inward_room = max(abs(nominal[1]) - s.min_feet_width_m, 0.0)
        y = side * min(max(outward, -inward_room), s.max_outward_shift_m if max_outward_m is None else max_outward_m)
        return np.array([x, y])


__all__ = ["StepAdapter", "StepAdapterSettings", "disturbance", "distance_outside_soles", "foothold_shift"]
