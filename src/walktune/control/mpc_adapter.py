"""Glue between the walking plan and the centroidal MPC: builds each solve's contact schedule and
references from the plan, and turns the solution into the CoM, velocity and ZMP references the
ZMP-CoM layer tracks until the next solve.

Between solves the reference is the centroidal dynamics under the first-knot forces, integrated
exactly (constant force over the 100 ms period, as in the MPC's own discretisation):
c(tau) = c0 + v0 tau + a tau^2 / 2 with a = g + F/m. The desired ZMP is the ZMP of those forces.
Foothold offsets the MPC chooses retarget the swing foot's landing until the swing is
``foothold_freeze_fraction`` along; after that the landing is fixed.
"""

from __future__ import annotations

import math

import numpy as np

from walktune.control.centroidal_mpc import (
    CentroidalMPC,
    CentroidalState,
    ContactSchedule,
    MpcSettings,
    MpcWeights,
)
from walktune.control.centroidal_mpc_kernels import schedule_foot
from walktune.control.measurement import Measurement
from walktune.control.zmp import zmp_from_point_forces
from walktune.gains import Gains
from walktune.planning.plan import WalkingPlan
from walktune.robot.builder import GRAVITY_MPS2
from walktune.robot.model import Robot

GRAVITY = np.array([0.0, 0.0, -GRAVITY_MPS2])


def mpc_settings_for_period(period_s: float) -> MpcSettings:
    """The MPC re-plans every ``period_s`` on knots of that length over the same 1.2 s horizon (as BLF's
    ``sampling_time`` is both); 0.1 s is the default, ``MpcSettings()`` itself."""
    default = MpcSettings()
    if period_s == default.sampling_time_s:
        return default
    horizon_s = default.sampling_time_s * default.horizon_knots
    return MpcSettings(sampling_time_s=period_s, horizon_knots=int(round(horizon_s / period_s)))


class MpcLayer:
    def __init__(self, robot: Robot, gains: Gains, plan: WalkingPlan, settings, mpc_settings: MpcSettings | None = None) -> None:  # noqa: ANN001
        self.plan = plan
        self.settings = settings
        self.mpc_settings = mpc_settings or mpc_settings_for_period(settings.mpc_period_s)
        self.mass_kg = robot.mass_kg
        weights = MpcWeights.from_gains(gains).at_sampling_time(self.mpc_settings.sampling_time_s)
        self.mpc = CentroidalMPC(robot.mass_kg, robot.corner_offsets_m(), self.mpc_settings, weights)
        self.n = self.mpc_settings.horizon_knots
        self.dt = self.mpc_settings.sampling_time_s
        self._knot_times = self.dt * np.arange(self.n + 1)  # from the solve's time: the references' knots
        self._knot_middles = (np.arange(self.n) + 0.5) * self.dt  # the contacts', mid-interval
        self._t0 = 0.0
        # the state the reference is integrated from, as plain floats: reference() runs every tick
        self._c0 = [0.0, 0.0, 0.0]
        self._v0 = [0.0, 0.0, 0.0]
        self._acc = [0.0, 0.0, 0.0]
        self._zmp = np.zeros(2)
        self._angular = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
        self.last_solution = None

    def _schedule(self, t: float) -> ContactSchedule:
        plan, n = self.plan, self.n
        times = t + self._knot_middles
        active = np.empty((n, 2), dtype=bool)
        position = np.zeros((n, 2, 3))  # z stays 0
        yaw = np.empty((n, 2))
        adjustable = np.empty((n, 2), dtype=bool)
        next_steps = []
        for foot in (0, 1):
            step = plan.next_step(foot, t)
            if step is not None and t > step.lift_s:
                progress = (t - step.lift_s) / (step.land_s - step.lift_s)
                if progress >= self.settings.foothold_freeze_fraction:
                    step = None
            next_steps.append(step)
            in_contact, xy, heading, _ = plan.contacts(foot, times)
            if step is None:
                schedule_foot(active, position, yaw, adjustable, foot, in_contact, xy, heading, times, False,
                              0.0, 0.0, 0.0, 0.0)
            else:
                # The landing of the next step, until the foot lifts again (knot 0 is never adjustable), one
                # contiguous run (the schedule checks it), placed where it lands before the MPC's offset (the
                # MPC returns the offset from there).
                following = plan.next_step(foot, step.land_s + 1e-6)
                target_x, target_y = plan.adapted_target_xy(step).tolist()
                schedule_foot(active, position, yaw, adjustable, foot, in_contact, xy, heading, times, True,
                              step.land_s, math.inf if following is None else following.lift_s, target_x, target_y)
        self._next_steps = next_steps
        return ContactSchedule.trusted(active, position, yaw, adjustable)

    def solve(self, t: float, measurement: Measurement) -> None:
        """Plan from the state at time t; raises MpcFailure."""
        if self.settings.mpc_measured_state:
            state = CentroidalState(measurement.com_m, measurement.com_velocity_mps, measurement.angular_momentum)
        elif self.last_solution is None:  # episodes start at rest
            state = CentroidalState(measurement.com_m, np.zeros(3), np.zeros(3))
        else:
            c, v = self._integrated(t)
            state = CentroidalState(c, v, self.last_solution.angular_momentum[1])
        com_ref, vel_ref = self.plan.com_at(t + self._knot_times)
        schedule = self._schedule(t)
        solution = self.mpc.solve(state, com_ref, vel_ref, schedule)
        for foot in (0, 1):
            step = self._next_steps[foot]
            if step is not None and schedule.adjustable[:, foot].any():
                self.plan.offsets_m[step.index] = solution.foothold_offset_m[foot]
        forces = solution.forces_n[0]
        self._t0 = t
        self._c0 = state.com_m.tolist()
        self._v0 = state.com_velocity_mps.tolist()
        self._acc = (GRAVITY + forces.reshape(-1, 3).sum(axis=0) / self.mass_kg).tolist()
        zmp = zmp_from_point_forces(solution.corner_positions_m[0], forces)
        self._zmp = zmp if zmp is not None else self.plan.zmp(t)
        self._angular = solution.angular_momentum[:2].tolist()
        self.last_solution = solution

    def _integrated(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        # plain floats: this runs every control tick, where numpy's per-call cost dominates
        tau = t - self._t0
        c0, v0, acc = self._c0, self._v0, self._acc
        return (np.array([c0[i] + v0[i] * tau + 0.5 * acc[i] * tau * tau for i in range(3)]),
                np.array([v0[i] + acc[i] * tau for i in range(3)]))

    def reference(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """CoM (3,), CoM velocity (3,), desired ZMP (2,), angular momentum (3,) at time t."""
        c, v = self._integrated(t)
        a = min(max((t - self._t0) / self.dt, 0.0), 1.0)
        l0, l1 = self._angular
        return c, v, self._zmp, np.array([(1 - a) * l0[i] + a * l1[i] for i in range(3)])
