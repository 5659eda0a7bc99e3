"""The walking plan the controller follows: contacts, footholds, ZMP and CoM references, swing feet."""

from __future__ import annotations

from dataclasses import dataclass

import bisect
import dataclasses
import math

import numpy as np

from walktune.planning.com_reference import lipm_com_reference
from walktune.planning.footsteps import LEFT, Footstep, plan_footsteps
from walktune.planning.plan_kernels import com_references_at, contacts_at
from walktune.planning.reference_shift import ReferenceShift, ReferenceShifts
from walktune.planning.swing import swing_state, toe_off_pitch, toe_off_start
from walktune.planning.trajectory import TrajectorySpec

PLAN_DT_S = 0.01
PLAN_MARGIN_S = 3.0  # references beyond the duration, for the MPC horizon
_REFERENCES: dict[tuple, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}  # WalkingPlan._references, oldest first
_REFERENCES_KEPT = 16


@dataclass(frozen=True)
class FootReference:
    position_m: np.ndarray  # (3,) contact-centre position, world
    yaw_rad: float
    velocity_mps: np.ndarray  # (3,)
    yaw_rate_radps: float
    in_contact: bool


class WalkingPlan:
    """Built once per episode. Foothold offsets (from the MPC) may move footsteps not yet landed; a step
    adapter (``shift_steps``) moves a touch-down and every later foothold, and re-plans the references.

    ``toe_off_rad`` > 0: the trailing foot lifts its heel (pitches about its toe edge, ``toe_pivot_m`` ahead of
    the contact centre) over the double support before its swing and flattens again in the swing
    (``planning.swing.toe_off_pitch``), so the ankle need not bend past its limit behind a long stride."""

    def __init__(
        self,
        spec: TrajectorySpec,
        initial_feet_xy_m: np.ndarray,
        com_height_m: float,
        gravity_mps2: float,
        toe_off_rad: float = 0.0,
        toe_pivot_m: float = 0.0,
    ) -> None:
        self.spec = spec
        self.toe_off_rad = float(toe_off_rad)
        self.toe_pivot_m = float(toe_pivot_m)
        self.com_height_m = float(com_height_m)
        self.gravity_mps2 = float(gravity_mps2)
        width = float(np.linalg.norm(initial_feet_xy_m[0] - initial_feet_xy_m[1]))
        origin = 0.5 * (initial_feet_xy_m[0] + initial_feet_xy_m[1])
        self.feet_width_m = width
        self.footsteps: list[Footstep] = plan_footsteps(spec, width, origin)
        self.initial_feet_xy_m = np.array(initial_feet_xy_m, dtype=float)
        self._steps_of_foot = [[s for s in self.footsteps if s.foot == f] for f in (0, 1)]
        self._lifts_of_foot = [[s.lift_s for s in steps] for steps in self._steps_of_foot]
        # Contact segments of each foot, for vectorised lookups: [lift_1, land_1, lift_2, land_2, ...]
        self._boundaries_of_foot = [np.array([t for s in steps for t in (s.lift_s, s.land_s)])
                                    for steps in self._steps_of_foot]
        self._step_ids_of_foot = [np.array([s.index for s in steps], dtype=int) for steps in self._steps_of_foot]
        self._nominal_xy = np.array([s.target_xy_m for s in self.footsteps]).reshape(-1, 2)
        self._nominal_xy_list = [tuple(xy) for xy in self._nominal_xy.tolist()]
        self._initial_xy = [tuple(xy) for xy in self.initial_feet_xy_m.tolist()]
        self._target_yaw = np.array([s.target_yaw_rad for s in self.footsteps])
        self.offsets_m = np.zeros((len(self.footsteps), 2))  # the MPC's, from the adapted footholds
        self.adapted_m = np.zeros((len(self.footsteps), 2))  # the step adapter's, from the nominal ones
        self.reference_shifts = ReferenceShifts()
        self._swing_warps: dict[int, tuple[float, float]] = {}  # step index -> (time, phase) of a re-timing
        self.horizon_end_s = spec.duration_s + PLAN_MARGIN_S
        self.times_s = np.arange(0.0, self.horizon_end_s + 1e-9, PLAN_DT_S)
        self.zmp_ref_m, self.com_ref_m, self.com_vel_ref_mps = self._references(gravity_mps2)

    def _references(self, gravity_mps2: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """ZMP, CoM and CoM velocity references (copies: a plan may change its own). Cached per trajectory,
        stance and height: every episode of a study builds the same ones, and they cost 20-30 ms."""
        spec_text = repr(self.spec)  # a spec is data (YAML); "..." would be a summarised array: not a key
        key = (spec_text, self.initial_feet_xy_m.tobytes(), self.com_height_m, float(gravity_mps2))
        references = _REFERENCES.get(key)
        if references is None:
            zmp = np.array([self._nominal_zmp(t) for t in self.times_s])
            com = lipm_com_reference(zmp, PLAN_DT_S, self.com_height_m, gravity_mps2)
            references = (zmp, com, np.gradient(com, PLAN_DT_S, axis=0))
            if "..." not in spec_text:
                if len(_REFERENCES) >= _REFERENCES_KEPT:
                    _REFERENCES.pop(next(iter(_REFERENCES)))
                _REFERENCES[key] = references
        return tuple(array.copy() for array in references)

    # --- footholds ------------------------------------------------------------------------------
    def _stance_before(self, foot: int, t: float) -> tuple[tuple[float, float], float, Footstep | None]:
        """Where ``foot`` stands (or last stood) at time t, as plain floats, and its current swing if any."""
        steps = self._steps_of_foot[foot]
        i = bisect.bisect_right(self._lifts_of_foot[foot], t)  # steps[:i] have lifted by t
        if i == 0:
            return self._initial_xy[foot], 0.0, None
        last = steps[i - 1]
        if t < last.land_s:
            if i == 1:
                return self._initial_xy[foot], 0.0, last
            previous = steps[i - 2]
            return self._target(previous), previous.target_yaw_rad, last
        return self._target(last), last.target_yaw_rad, None

    def _target(self, step: Footstep) -> tuple[float, float]:
        """``target_xy`` as plain floats (it runs every control tick)."""
        (nx, ny), (ox, oy) = self._nominal_xy_list[step.index], self.offsets_m[step.index].tolist()
        if self.reference_shifts:
            ax, ay = self.adapted_m[step.index].tolist()
            return nx + ax + ox, ny + ay + oy
        return nx + ox, ny + oy

    def adapted_target_xy(self, step: Footstep) -> np.ndarray:
        """Where ``step`` lands before the MPC's offset: the nominal foothold moved by the step adapter."""
        return step.target_xy_m + self.adapted_m[step.index]

    def shift_steps(self, step: Footstep, start_s: float, shift_xy_m: np.ndarray,
                    com_shift_xy_m: np.ndarray | None = None) -> ReferenceShift:
        """Move ``step``'s touch-down and every later foothold by ``shift_xy_m`` (the walk goes on from where
        the robot was pushed to), and shift the CoM and ZMP references by the LIPM's answer from ``start_s``
        on (``planning.reference_shift``)."""
        self.adapted_m[step.index:] += np.asarray(shift_xy_m, dtype=float)
        shift = ReferenceShift(float(start_s), float(step.land_s), tuple(float(v) for v in shift_xy_m),
                               float(np.sqrt(self.gravity_mps2 / self.com_height_m)),
                               (0.0, 0.0) if com_shift_xy_m is None else tuple(float(v) for v in com_shift_xy_m))
        self.reference_shifts.append(shift)
        return shift

    def retime_landing(self, step: Footstep, t: float, land_s: float) -> Footstep:
        """Land ``step`` (in the air at t) at ``land_s`` instead: the rest of its swing runs from its phase at t
        to touch-down in the time left; later steps keep their times (the double support grows)."""
        phase = self._swing_phase(step, t)
        self._swing_warps[step.index] = (float(t), phase)
        return self._retimed(step, step.lift_s, land_s)

    def retime_step(self, step: Footstep, lift_s: float, land_s: float) -> Footstep:
        """Lift ``step`` (not yet in the air) at ``lift_s`` and land it at ``land_s`` instead: a step taken sooner
        (its double support shrinks); later steps keep their times."""
        return self._retimed(step, lift_s, land_s)

    def _retimed(self, step: Footstep, lift_s: float, land_s: float) -> Footstep:
        """``step`` with new lift and landing times, in every table the lookups read."""
        new = dataclasses.replace(step, lift_s=float(lift_s), land_s=float(land_s))
        self.footsteps[step.index] = new
        own = self._steps_of_foot[step.foot]
        j = next(k for k, s in enumerate(own) if s.index == step.index)
        own[j] = new
        self._lifts_of_foot[step.foot][j] = new.lift_s
        self._boundaries_of_foot[step.foot][2 * j:2 * j + 2] = (new.lift_s, new.land_s)
        return new

    def _swing_phase(self, swing: Footstep, t: float) -> float:
        """Swing phase tau in [0, 1] at t (a re-timed swing runs its remaining phase over its new time left)."""
        if self._swing_warps and swing.index in self._swing_warps:
            t0, phase0 = self._swing_warps[swing.index]
            if t >= t0:
                return phase0 + (1.0 - phase0) * (t - t0) / (swing.land_s - t0)
        return (t - swing.lift_s) / (swing.land_s - swing.lift_s)

    def _shifted(self, times_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Sum of the reference shifts at ``times_s``: CoM, velocity, ZMP offsets (n, 2) each."""
        return self.reference_shifts.offsets(times_s)

    def target_xy(self, step: Footstep) -> np.ndarray:
        return np.array(self._target(step))

    def next_step(self, foot: int, t: float) -> Footstep | None:
        """The first swing of ``foot`` that has not landed by time t."""
        for step in self._steps_of_foot[foot]:
            if step.land_s > t:
                return step
        return None

    # --- references ------------------------------------------------------------------------------
    def _foot_state(self, foot: int, t: float) -> tuple[float, float, float, float, float, float, float, float, bool]:
        """x, y, z, yaw, vx, vy, vz, yaw rate, in contact: ``foot`` as plain floats."""
        (x, y), yaw, swing = self._stance_before(foot, t)
        if swing is None:
            return x, y, 0.0, float(yaw), 0.0, 0.0, 0.0, 0.0, True
        tau, duration = (t - swing.lift_s) / (swing.land_s - swing.lift_s), swing.land_s - swing.lift_s
        if self._swing_warps and swing.index in self._swing_warps:
            t0, phase0 = self._swing_warps[swing.index]
            if t >= t0:  # the phase rate of the re-timed swing, as the duration of a whole swing at that rate
                tau, duration = self._swing_phase(swing, t), (swing.land_s - t0) / (1.0 - phase0)
        state = swing_state(tau, duration, (x, y), self._target(swing), yaw,
                            swing.target_yaw_rad, self.spec.swing_height_m)
        return (*state, False)

    def foot(self, foot: int, t: float) -> FootReference:
        x, y, z, yaw, vx, vy, vz, yaw_rate, contact = self._foot_state(foot, t)
        if self.toe_off_rad:
            x, y, z, vx, vy, vz = self._tilted(foot, t, x, y, z, yaw, vx, vy, vz)[:6]
        return FootReference(np.array([x, y, z]), yaw, np.array([vx, vy, vz]), yaw_rate, contact)

    def _foot_pitch(self, foot: int, t: float) -> tuple[float, float]:
        """Toe-off pitch (heel up) of ``foot`` at t and its rate: none for the first step (it starts beside
        the other foot, not behind it)."""
        steps = self._steps_of_foot[foot]
        i = bisect.bisect_right(self._lifts_of_foot[foot], t)
        if i > 0 and t < steps[i - 1].land_s:  # in the air
            swing = steps[i - 1]
            if swing.index == 0:
                return 0.0, 0.0
            return toe_off_pitch(self.toe_off_rad, self._swing_phase(swing, t), swing.land_s - swing.lift_s, False)
        if i == len(steps) or steps[i].index == 0:
            return 0.0, 0.0
        lift = steps[i].lift_s
        start = toe_off_start(self.footsteps[steps[i].index - 1].land_s, lift)
        if t <= start:
            return 0.0, 0.0
        if lift - start <= 1e-9:
            return self.toe_off_rad, 0.0
        return toe_off_pitch(self.toe_off_rad, (t - start) / (lift - start), lift - start, True)

    def _tilted(self, foot: int, t: float, x: float, y: float, z: float, yaw: float, vx: float, vy: float,
                vz: float) -> tuple[float, float, float, float, float, float, float, float]:
        """The contact centre's position and velocity with the toe-off pitch about the toe edge, the pitch and
        its rate."""
        pitch, rate = self._foot_pitch(foot, t)
        if pitch == 0.0 and rate == 0.0:
            return x, y, z, vx, vy, vz, 0.0, 0.0
        a, c, s = self.toe_pivot_m, math.cos(yaw), math.sin(yaw)
        cp, sp = math.cos(pitch), math.sin(pitch)
        forward, forward_rate = a * (1.0 - cp), a * sp * rate
        return (x + c * forward, y + s * forward, z + a * sp, vx + c * forward_rate, vy + s * forward_rate,
                vz + a * cp * rate, pitch, rate)

    def feet_tilted(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``feet`` with the toe-off pitch: positions (2, 3), yaws (2,), rotations (2, 3, 3) (yaw, then the
        pitch about the foot's own y axis), linear and angular velocities (2, 3)."""
        rows, rotations = [], np.empty((2, 3, 3))
        for foot in (0, 1):
            x, y, z, yaw, vx, vy, vz, yaw_rate, _ = self._foot_state(foot, t)
            x, y, z, vx, vy, vz, pitch, rate = self._tilted(foot, t, x, y, z, yaw, vx, vy, vz)
            c, s, cp, sp = math.cos(yaw), math.sin(yaw), math.cos(pitch), math.sin(pitch)
            rotations[foot] = ((c * cp, -s, c * sp), (s * cp, c, s * sp), (-sp, 0.0, cp))
            rows.append((x, y, z, yaw, vx, vy, vz, -s * rate, c * rate, yaw_rate))
        both = np.array(rows)
        return both[:, 0:3], both[:, 3], rotations, both[:, 4:7], both[:, 7:10]

    def feet(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Both feet (left, right) stacked: positions (2, 3), yaws (2,), linear velocities (2, 3) and angular
        velocities (2, 3) (the yaw rate about world z). The controller reads this every tick; it equals two
        ``foot`` calls."""
        left, right = self._foot_state(0, t), self._foot_state(1, t)
        both = np.array([(*left[:7], 0.0, 0.0, left[7]), (*right[:7], 0.0, 0.0, right[7])])
        return both[:, 0:3], both[:, 3], both[:, 4:7], both[:, 7:10]

    def in_contact(self, foot: int, t: float) -> bool:
        return self._stance_before(foot, t)[2] is None

    def contact_xy_yaw(self, foot: int, t: float) -> tuple[np.ndarray, float]:
        """Nominal contact location of ``foot`` at t: where it stands, or where it will land."""
        xy, yaw, swing = self._stance_before(foot, t)
        if swing is None:
            return np.array(xy), yaw
        return self.target_xy(swing), swing.target_yaw_rad

    def contacts(self, foot: int, times_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Vectorised ``in_contact`` and ``contact_xy_yaw`` at sorted or unsorted times: in contact (n,) bool,
        contact xy (n, 2), yaw (n,), and the index of the step that placed the contact (n,), -1 for the
        initial stance. A swinging foot reports where it will land."""
        step_ids = self._step_ids_of_foot[foot]
        if step_ids.size == 0:
            n = np.size(times_s)
            return np.ones(n, bool), np.tile(self.initial_feet_xy_m[foot], (n, 1)), np.zeros(n), np.full(n, -1)
        moved = self.offsets_m + self.adapted_m if self.reference_shifts else self.offsets_m
        return contacts_at(self._boundaries_of_foot[foot], step_ids, self._nominal_xy, moved,
                           self.initial_feet_xy_m[foot], self._target_yaw, np.asarray(times_s, dtype=float))

    def _nominal_zmp(self, t: float) -> np.ndarray:
        """Piecewise linear: foot to foot in double support, stance-foot centre in single support."""
        feet = self.initial_feet_xy_m
        centre = 0.5 * (feet[0] + feet[1])
        if not self.footsteps:
            return centre
        positions = [feet[0].copy(), feet[1].copy()]
        first = self.footsteps[0]
        if t < first.lift_s:
            u = t / first.lift_s
            return centre + u * (positions[1 - first.foot] - centre)
        for i, step in enumerate(self.footsteps):
            stance = positions[1 - step.foot]
            if t < step.land_s:
                return stance.copy()
            positions[step.foot] = step.target_xy_m.copy()
            nxt = self.footsteps[i + 1] if i + 1 < len(self.footsteps) else None
            if nxt is None:
                end = 0.5 * (positions[0] + positions[1])
                u = min((t - step.land_s) / self.spec.double_support_s, 1.0)
                return stance + u * (end - stance) if u < 1 else end
            if t < nxt.lift_s:
                u = (t - step.land_s) / (nxt.lift_s - step.land_s)
                return stance + u * (positions[1 - nxt.foot] - stance)
        return 0.5 * (positions[0] + positions[1])

    def _index(self, t: float) -> tuple[int, float]:
        x = min(max(t, 0.0), self.times_s[-1] - 1e-9) / PLAN_DT_S
        i = int(x)
        return i, x - i

    def com(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """CoM position (3,) and velocity (3,) references (constant height)."""
        x, y, vx, vy = self.com_xy(t)
        return np.array([x, y, self.com_height_m]), np.array([vx, vy, 0.0])

    def com_xy(self, t: float) -> tuple[float, float, float, float]:
        """``com``'s horizontal position and velocity as plain floats (the step adapter reads them every control
        tick; the same element-wise arithmetic as numpy's, so the same bits)."""
        i, a = self._index(t)
        (x0, y0), (x1, y1) = self.com_ref_m[i: i + 2].tolist()
        (u0, w0), (u1, w1) = self.com_vel_ref_mps[i: i + 2].tolist()
        x, y, vx, vy = (1 - a) * x0 + a * x1, (1 - a) * y0 + a * y1, (1 - a) * u0 + a * u1, (1 - a) * w0 + a * w1
        if self.reference_shifts:
            dc, dv, _ = self._shifted(np.array([t]))
            (dx, dy), (dvx, dvy) = dc[0].tolist(), dv[0].tolist()
            x, y, vx, vy = x + dx, y + dy, vx + dvx, vy + dvy
        return x, y, vx, vy

    def com_at(self, times_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``com`` at many times: positions (n, 3), velocities (n, 3)."""
        times_s = np.asarray(times_s, dtype=float)
        c, v = com_references_at(self.com_ref_m, self.com_vel_ref_mps, float(self.times_s[-1]), PLAN_DT_S,
                                 float(self.com_height_m), times_s)
        if self.reference_shifts:
            dc, dv, _ = self._shifted(times_s)
            c[:, :2] += dc
            v[:, :2] += dv
        return c, v

    def zmp(self, t: float) -> np.ndarray:
        i, a = self._index(t)
        (x0, y0), (x1, y1) = self.zmp_ref_m[i: i + 2].tolist()  # plain floats: this runs every control tick
        zmp = np.array([(1 - a) * x0 + a * x1, (1 - a) * y0 + a * y1])
        if self.reference_shifts:
            zmp = zmp + self._shifted(np.array([t]))[2][0]
        return zmp

    def arm_swing(self, t: float) -> tuple[float, float]:
        """Shoulder-pitch offsets (left, right), opposite to the legs, zero outside the walk."""
        amp = self.spec.arm_swing_rad
        if amp == 0.0 or not self.footsteps:
            return 0.0, 0.0
        start, end = self.footsteps[0].lift_s, self.footsteps[-1].land_s
        if not start < t < end:
            return 0.0, 0.0
        period = 2.0 * (self.spec.swing_s + self.spec.double_support_s)
        ramp = min(1.0, (t - start) / 1.0, (end - t) / 1.0)
        sign = 1.0 if self.footsteps[0].foot == LEFT else -1.0
        value = sign * amp * ramp * np.sin(2 * np.pi * (t - start) / period)
        return value, -value

    @property
    def planned_distance_m(self) -> float:
        return float(np.linalg.norm(self.com_ref_m[-1] - self.com_ref_m[0]))
