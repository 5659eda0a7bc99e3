"""The heading loop: each swing takes back part of the turn the feet made on the floor, the walk's heading error.

The whole-body QP integrates its own model open loop and sends its joints to the servos, so the real robot repeats
the model's motion relative to its real stance foot. Without a loop a stance foot that turns on the floor (the
swing leg's reaction; 15 deg over 20 s at 0.55 m/s, ``benchmarks/heading_drift.py``) turns every later step with
it, and the walk strays from its plan while the pelvis, held by the IMU, keeps its heading.

With the loop every foot has a planar rigid motion ``S_f`` (yaw, then a translation) that carries the plan's targets
into the QP model's frame. A stance foot's ``S_f`` is frozen: the model holds the foot where it landed. When a foot
lifts, its ``S_f`` becomes the stance foot's, turned about that foot by ``HEADING_GAIN`` times the stance foot's
heading error (plan minus measured: the IMU's orientation through the legs, so a real robot has it too), averaged
over its stance weighted by its load (its heading rocks by several degrees within a step; the mean is what stays)
and then with the lifting foot's own last stance, blended in over the first ``LIFT_BLEND`` of the swing. So the
real foot lands nearer the plan's heading, about where the stance foot stands.

Why two stances: each swing's reaction turns its stance foot, the left stance one way and the right the other, so
the feet's errors alternate step by step (+0.2 to +3.1 deg on the left, mostly -1.7 to -5.1 deg on the right, on
the nominal ``edge-0.5-0.4-0.50``). One stance's error fed that alternation back into the next swing, it grew to
4-5 deg, and the default gains' walk fell there at 12.9 s. The mean of the two feet's last stances is the walk's
heading, which is what the loop is for; with it that walk completes (``docs/robust.md``, the heading loop).

The references stay in the plan's frame. The measured CoM and ZMP are anchored to the feet's planned positions (the
model's feet with their ``S_f`` undone) instead of the model's own, and the QP receives its inputs (the CoM
velocity command, its measured CoM, torso and pelvis, the torso's heading) carried into its frame by ``U``, the loaded
feet's ``S_f`` blended by their normal forces; the estimator gets the QP's CoM carried back by ``U``. With every
``S_f`` the identity this is the translation-only anchoring (``control.measurement.anchor_shift``) exactly.
"""

from __future__ import annotations

import math

import numpy as np

from walktune.control.measurement import Measurement
from walktune.planning.plan import WalkingPlan

LIFT_BLEND = 0.3  # share of a swing over which a foot's frozen motion blends into the live one
# Share of the stance foot's heading error a swing takes back. The full error (1) overshoots: the correction's own
# reaction turns the next stance foot the other way, and the walk turned 40 deg and fell at 4.9 s on
# edge-0.3-0.1-0.44; 0.5 and 0.25 walk it, with 12 and 13 of 20 held-out draws (the open heading: 9).
HEADING_GAIN = 0.5


def _yaw_matrix(yaw_rad: float) -> np.ndarray:
    """Rotation about z (not ``whole_body_qp.yaw_rotation``: its cache is for the few headings the QP repeats, and
    these turns change every tick)."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _wrap(angle_rad: float) -> float:
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi


def _undo(yaw_rad: float, shift_xy_m: np.ndarray, point_xy_m: np.ndarray) -> tuple[float, float]:
    """(x, y) of a planar motion's preimage: R(-yaw) (point - shift)."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    dx, dy = point_xy_m[0] - shift_xy_m[0], point_xy_m[1] - shift_xy_m[1]
    return c * dx + s * dy, -s * dx + c * dy


class HeadingLoop:
    """Each foot's ``S_f`` and their blend ``U`` (see the module)."""

    def __init__(self, plan: WalkingPlan) -> None:
        self.plan = plan
        self.yaw_rad = 0.0  # U's rotation
        self.shift_xy_m = np.zeros(2)  # U's translation: U(x) = R(yaw) x + shift
        self._feet = [[0.0, np.zeros(2)], [0.0, np.zeros(2)]]  # S_f: yaw, translation
        self._frozen = [True, True]
        self._lift = [None, None]  # (S_f at the lift, lift time, land time) while blending
        self._target = [(0.0, np.zeros(2)), (0.0, np.zeros(2))]  # S_f's value for the swing under way
        self._error = [[0.0, 0.0], [0.0, 0.0]]  # per stance foot: load-weighted sum of its heading error, of the load
        self._model_feet_xy = np.zeros((2, 2))
        self._last_error: list[float | None] = [None, None]  # per foot: the mean heading error of its last stance

    def observe(self, measurement: Measurement, model_feet_xy_m: np.ndarray, model_feet_mats: np.ndarray) -> None:
        """Read the stance feet's heading errors and update ``U`` (kept as it was when no foot carries load or the
        soles' headings are not measured)."""
        yaws, feet_xy = measurement.feet_yaw_rad, measurement.feet_xy_m
        self._model_feet_xy = np.asarray(model_feet_xy_m, dtype=float).copy()
        if yaws is None or feet_xy is None:
            return
        weights = np.maximum(np.asarray(measurement.foot_forces_n, dtype=float)[:, 2], 0.0)
        total = float(weights.sum())
        if total <= 0.0:
            return
        # model heading - measured heading of each sole; less S_f's turn, the error against the plan
        # math.atan2 row by row (not measurement.sole_yaw_rad's np.arctan2): the loop was measured so, and the two
        # differ in the last bits
        turns = [_wrap(math.atan2(model_feet_mats[f][3], model_feet_mats[f][0]) - float(yaws[f])) for f in (0, 1)]
        for f in (0, 1):
            if self._frozen[f] and weights[f] > 0.0:  # a stance foot: its heading error against the plan, plan - real
                self._error[f][0] += weights[f] * _wrap(turns[f] - self._feet[f][0])
                self._error[f][1] += weights[f]
        # U, the plan's world into the model: each loaded foot's S_f, blended by its normal force
        yaw = (weights[0] * self._feet[0][0] + weights[1] * self._feet[1][0]) / total
        shift = (weights[0] * self._feet[0][1] + weights[1] * self._feet[1][1]) / total
        self.yaw_rad, self.shift_xy_m = float(yaw), shift

    def planned_feet_xy(self, model_feet_xy_m: np.ndarray) -> np.ndarray:
        """Where the plan has the feet the QP model has at ``model_feet_xy_m`` (2, 2): each foot's S_f undone. The
        measurement is anchored to these: the world positions the references assume for the loaded feet."""
        return np.array([_undo(*self._feet[foot], model_feet_xy_m[foot]) for foot in (0, 1)])

    def to_world(self, model_point_m: np.ndarray) -> np.ndarray:
        """A point of the QP model's frame (x, y, ...) in the plan's: U^-1 on x and y."""
        out = np.array(model_point_m, dtype=float)
        out[0], out[1] = _undo(self.yaw_rad, self.shift_xy_m, model_point_m)
        return out

    def to_model(self, world_point_m: np.ndarray) -> np.ndarray:
        """A point of the plan's frame (x, y, ...) in the QP model's: U on x and y."""
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        out = np.array(world_point_m, dtype=float)
        x, y = out[0], out[1]
        out[0], out[1] = c * x - s * y + self.shift_xy_m[0], s * x + c * y + self.shift_xy_m[1]
        return out

    def rotate(self, vector_xy: np.ndarray) -> np.ndarray:
        """A vector (x, y) of the plan's frame turned into the QP model's."""
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        return np.array([c * vector_xy[0] - s * vector_xy[1], s * vector_xy[0] + c * vector_xy[1]])

    def measurement_in_model(self, measurement: Measurement) -> Measurement:
        """What the QP's feedback reads (its CoM, torso and pelvis), in its model's frame."""
        turn = _yaw_matrix(self.yaw_rad)
        rotations = {name: None if getattr(measurement, name) is None else turn @ getattr(measurement, name)
                     for name in ("torso_rotation", "pelvis_rotation")}
        return measurement.replaced(com_m=self.to_model(measurement.com_m), **rotations)

    def _stance_error(self, foot: int) -> float | None:
        """The foot's load-weighted mean heading error over its stance so far (None: it carried no load)."""
        total_error, total_load = self._error[foot]
        return total_error / total_load if total_load > 0.0 else None

    def _swing_motion(self, stance: int) -> tuple[float, np.ndarray]:
        """S for a swing that lifts now: the stance foot's S_f turned, about that foot, by the walk's heading error: the
        mean of the stance foot's error over its stance so far and the lifting foot's over its last (see the module)."""
        # a stance that carried no load has no error read and counts as 0 here, which halves the other's; leaving it out
        # of the mean instead changed 11 of the 297 perturbed walks of one robust study (2 outcomes, one each way), so it
        # waits for a measurement on held-out draws
        error = self._stance_error(stance) or 0.0
        if (last := self._last_error[1 - stance]) is not None:
            error = 0.5 * (error + last)
        yaw_s, shift_s = self._feet[stance]
        planned = np.array(_undo(yaw_s, shift_s, self._model_feet_xy[stance]))  # the stance foot in the plan
        yaw = yaw_s + HEADING_GAIN * error
        return yaw, self._model_feet_xy[stance] - _yaw_matrix(yaw)[:2, :2] @ planned

    def _foot_motion(self, foot: int, t: float) -> tuple[float, np.ndarray]:
        """``S_f`` at t (see the module)."""
        if self.plan.in_contact(foot, t):
            if not self._frozen[foot]:  # touched down: a new stance, a new mean error
                self._error[foot] = [0.0, 0.0]
            self._frozen[foot], self._lift[foot] = True, None
            return self._feet[foot][0], self._feet[foot][1]
        if self._frozen[foot]:  # lifted this tick
            self._last_error[foot] = self._stance_error(foot)
            step = self.plan.next_step(foot, t)
            land = step.land_s if step is not None else t
            self._lift[foot] = (self._feet[foot][0], self._feet[foot][1].copy(), t, land)
            self._target[foot] = self._swing_motion(1 - foot)
            self._frozen[foot] = False
        # fixed at the lift, not live: a target that turned with the stance foot during the swing would turn the
        # stance foot further, by the swing leg's reaction
        yaw, shift = self._target[foot]
        if self._lift[foot] is not None:
            yaw0, shift0, lift, land = self._lift[foot]
            progress = (t - lift) / max(land - lift, 1e-9) / LIFT_BLEND
            if progress >= 1.0:
                self._lift[foot] = None
            else:
                b = progress * progress * (3.0 - 2.0 * progress)  # smoothstep
                yaw = yaw0 + b * _wrap(yaw - yaw0)
                shift = shift0 + b * (shift - shift0)
        self._feet[foot] = [float(yaw), np.array(shift, dtype=float)]
        return self._feet[foot][0], self._feet[foot][1]

    def feet_targets(self, t: float, positions: np.ndarray, rotations: np.ndarray, velocities: np.ndarray,
                     angular: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The plan's targets for both feet at t (world) carried into the QP model's frame by each foot's ``S_f``."""
        positions, rotations = np.array(positions, dtype=float), np.array(rotations, dtype=float)
        velocities, angular = np.array(velocities, dtype=float), np.array(angular, dtype=float)
        for foot in (0, 1):
            yaw, shift = self._foot_motion(foot, t)
            turn = _yaw_matrix(yaw)
            positions[foot, :2] = turn[:2, :2] @ positions[foot, :2] + shift
            rotations[foot] = turn @ rotations[foot]
            velocities[foot] = turn @ velocities[foot]
            angular[foot] = turn @ angular[foot]
        return positions, rotations, velocities, angular


__all__ = ["HEADING_GAIN", "LIFT_BLEND", "HeadingLoop"]
