"""The three-layer walking controller: centroidal MPC -> ZMP-CoM -> whole-body QP.

Rates follow the paper's code: MPC every 100 ms over a 1.2 s horizon, ZMP-CoM and QP every 10 ms
(``ControllerSettings.for_robot(robot, rates="robot")``: the real robot's, from its profile).
Between MPC solves, the CoM reference is the centroidal dynamics integrated under the MPC's
first-knot forces; the desired ZMP is the ZMP of those forces.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np

from walktune.control.heading_loop import HeadingLoop
from walktune.control.measurement import Measurement, anchor_shift, anchored
from walktune.control.state_estimator import EstimatorSettings, LipmEstimator
from walktune.control.step_adapter import StepAdapter, StepAdapterSettings
from walktune.control.whole_body_qp import FeetTargets, QpGains, WholeBodyQP, feet_rotations
from walktune.control.zmp_com import ZmpComGains, zmp_com_velocity
from walktune.errors import ConfigurationError
from walktune.gains import Gains
from walktune.planning.plan import WalkingPlan
from walktune.robot.builder import GRAVITY_MPS2
from walktune.robot.model import Robot


RATES = ("default", "robot")


@dataclass(frozen=True)
class ControllerSettings:
    control_period_s: float = 0.01
    mpc_period_s: float = 0.1
    use_mpc: bool = True
    # The MPC starts each solve from the estimated CoM state (True: the loop is closed at 10 Hz, a push
    # moves the plan) or from its own integrated state (False: the paper's code).
    mpc_measured_state: bool = True
    # The QP's CoM and torso errors use the measured state (True) or the QP's own state.
    qp_measured_feedback: bool = True
    # The QP bounds the joints' positions as well as their velocities (``control.whole_body_qp``); False is the
    # controller before issue 17, whose stance ankle ran past its limit behind long strides.
    qp_position_limits: bool = True
    # Footholds the MPC moves stop moving once the swing is this far along.
    foothold_freeze_fraction: float = 0.6
    # The LIPM Kalman filter between the sensors and every feedback layer: None feeds the raw readings.
    estimator: EstimatorSettings | None = EstimatorSettings()
    anchor_to_kinematic_feet: bool = True
    # The heading loop (``control.heading_loop``): each swing takes back part of the walk's heading error (the feet's
    # turns on the floor), the measurement is anchored to the plan's footholds and the QP gets its inputs in its model's
    # frame. False: the open heading (a foot that turns turns the rest of the walk with it).
    heading_loop: bool = False
    # Push recovery by stepping (``control.step_adapter``): armed only by a push, so undisturbed walks are
    # bit-identical to None, which leaves every touch-down where the plan and the MPC put it.
    step_adapter: StepAdapterSettings | None = StepAdapterSettings()
    # Toe-off (``planning.plan.WalkingPlan``): the heel-up pitch of the trailing foot before and after its
    # lift, rad; 0 keeps both feet flat. Behind a long stride the ankle otherwise bends past its joint limit.
    toe_off_rad: float = 0.0

    @classmethod
    def for_robot(cls, robot: Robot, rates: str = "default") -> ControllerSettings:
        """The defaults for a robot: its profile may switch push stepping off (``controller.push_stepping``), set
        the toe-off pitch (``controller.toe_off_rad``) and switch the heading loop on (``controller.heading_loop``).
        ``rates``: ``default`` (10 ms control, 100 ms MPC: the paper's, every walk walktune scores) or ``robot`` (the
        real robot's, ``controller.robot_rates`` of its profile). Every gain is per second (or a cost over time,
        ``MpcWeights.at_sampling_time``), so a gain means the same at either."""
        if rates not in RATES:
            raise ConfigurationError(f"unknown rates {rates!r}; choose one of {', '.join(RATES)}")
        toe_off = robot.profile.toe_off_rad
        settings = cls(toe_off_rad=toe_off, heading_loop=robot.profile.heading_loop)
        if not robot.profile.push_stepping:
            settings = replace(settings, step_adapter=None)
        if rates == "robot":
            profile = robot.profile
            control, mpc = profile.robot_control_period_s, profile.robot_mpc_period_s
            steps = control / robot.model.opt.timestep
            if steps < 1 - 1e-9 or abs(steps - round(steps)) > 1e-9:
                raise ConfigurationError(f"robot {profile.name!r}: its whole-body period {control:g} s is not a whole "
                                         f"number of physics steps of {robot.model.opt.timestep:g} s")
            settings = replace(settings, control_period_s=control, mpc_period_s=mpc)
        return settings


@dataclass
class ControllerReferences:
    """The references of the last tick, for logging."""

    com_m: np.ndarray
    com_velocity_mps: np.ndarray
    zmp_m: np.ndarray
    com_velocity_command_xy_mps: np.ndarray
    angular_momentum: np.ndarray


class WalkingController:
    def __init__(self, robot: Robot, gains: Gains, plan: WalkingPlan, qpos: np.ndarray,
                 settings: ControllerSettings | None = None) -> None:
        self.robot = robot
        self.gains = gains
        self.plan = plan
        self.settings = settings or ControllerSettings.for_robot(robot)
        self.zmp_com_gains = ZmpComGains(gains.k_zmp, gains.k_com)
        self.qp = WholeBodyQP(
            robot,
            QpGains(gains.k_foot_linear, gains.k_foot_angular, gains.k_com_qp, gains.k_torso_height, gains.k_torso_angular),
            qpos,
            position_limits=self.settings.qp_position_limits,
        )
        self.mass_kg = robot.mass_kg
        self._ticks_per_mpc = int(round(self.settings.mpc_period_s / self.settings.control_period_s))
        self._tick = 0
        self._posture = self.qp.posture_rad.copy()
        self._arm_pitch = [robot.joint_names.index(n) for n in ("l_shoulder_pitch", "r_shoulder_pitch")
                           if n in robot.joint_names]
        self.mpc = None
        if self.settings.use_mpc:
            from walktune.control.mpc_adapter import MpcLayer

            self.mpc = MpcLayer(robot, gains, plan, self.settings)
        self.estimator = (LipmEstimator(plan.com_height_m, GRAVITY_MPS2, self.settings.control_period_s,
                                        self.settings.estimator, robot.leg_servo_lag_s)
                          if self.settings.estimator is not None else None)
        self.step_adapter = None
        if self.settings.step_adapter is not None:
            self.step_adapter = StepAdapter(self.settings.step_adapter, plan, robot.foot_half_extent_m,
                                            self.settings.control_period_s)
        self._foot_sites = robot.foot_site_ids
        self.heading = HeadingLoop(plan) if self.settings.heading_loop else None
        self._planned_zmp: np.ndarray | None = None
        self.references: ControllerReferences | None = None
        self.timings_s = {"mpc": 0.0, "qp": 0.0}

    def reference_feet_xy(self) -> np.ndarray:
        """Where the references assume the feet are now (2, 2): the QP model's feet, which follow the plan; with the
        heading loop the plan's footholds those feet stand for (``HeadingLoop.planned_feet_xy``)."""
        return self._reference_feet(self.qp.data.site_xpos[self._foot_sites, :2])

    def _reference_feet(self, model_feet_xy_m: np.ndarray) -> np.ndarray:
        return model_feet_xy_m if self.heading is None else self.heading.planned_feet_xy(model_feet_xy_m)

    def update(self, measurement: Measurement) -> np.ndarray:
        """One control tick: joint position references (n_joints,) in rad."""
        t = measurement.time_s
        dt = self.settings.control_period_s
        heading = self.heading
        model_feet = self.qp.data.site_xpos[self._foot_sites, :2]
        # the loaded feet are anchored onto where the references assume them: the model's (the QP's frame), or with
        # the heading loop the plan's footholds (the world)
        feet = self._reference_feet(model_feet) if self.settings.anchor_to_kinematic_feet else None
        sensed_velocity = measurement.com_velocity_mps  # the floating-base estimate (IMU and kinematics)
        if heading is not None:
            heading.observe(measurement, model_feet, self.qp.data.site_xmat[self._foot_sites])
        if self.estimator is not None:
            shift = (0.0, 0.0) if feet is None else anchor_shift(measurement, feet)
            planned_zmp = self.plan.zmp(t)
            zmp_shift = planned_zmp - (self._planned_zmp if self._planned_zmp is not None else self.plan.zmp(t - dt))
            self._planned_zmp = planned_zmp
            commanded = self.qp.com_m if heading is None else heading.to_world(self.qp.com_m)
            measurement = self.estimator.update(measurement, commanded, zmp_shift, shift)
        elif feet is not None:
            measurement = anchored(measurement, feet)
        adapted = False
        if self.step_adapter is not None:
            adapted = self.step_adapter.update(t, measurement.com_m, sensed_velocity)
            if adapted and self.settings.step_adapter.resync_estimator and self.estimator is not None:
                # the push is real motion, not servo lag: every layer now reads the sensed velocity
                self.estimator.resync_velocity(sensed_velocity)
                measurement = replace(measurement, com_velocity_mps=np.array([*sensed_velocity[:2],
                                                                              measurement.com_velocity_mps[2]]))
        if self.mpc is not None:
            if self._tick % self._ticks_per_mpc == 0 or (adapted and self.settings.step_adapter.replan_mpc):
                start = time.perf_counter()
                self.mpc.solve(t, measurement)
                self.timings_s["mpc"] += time.perf_counter() - start
            com_ref, com_vel_ref, zmp_ref, ang_mom = self.mpc.reference(t)
        else:
            com_ref, com_vel_ref = self.plan.com(t)
            zmp_ref = self.plan.zmp(t)
            ang_mom = np.zeros(3)
        zmp = measurement.zmp_m if measurement.zmp_m is not None else zmp_ref
        command = zmp_com_velocity(self.zmp_com_gains, com_ref, com_vel_ref, zmp_ref, measurement.com_m, zmp)
        if self.plan.toe_off_rad:
            positions, yaws, rotations, velocities, angular = self.plan.feet_tilted(t + dt)
            left_yaw, right_yaw = yaws.tolist()
        else:
            positions, yaws, velocities, angular = self.plan.feet(t + dt)
            left_yaw, right_yaw = yaws.tolist()
            rotations = feet_rotations(left_yaw, right_yaw)
        torso_heading = 0.5 * (left_yaw + right_yaw)  # the torso faces the mean of the feet yaws
        qp_measurement = measurement if self.settings.qp_measured_feedback else None
        if heading is not None:  # into the QP model's frame
            positions, rotations, velocities, angular = heading.feet_targets(t + dt, positions, rotations, velocities,
                                                                            angular)
            command = heading.rotate(command)
            torso_heading += heading.yaw_rad
            if qp_measurement is not None:
                qp_measurement = heading.measurement_in_model(qp_measurement)
        feet = FeetTargets(positions, rotations, velocities, angular)
        posture = self._posture
        if self._arm_pitch:
            swing = self.plan.arm_swing(t)
            if swing[0] or swing[1]:
                posture = posture.copy()
                for index, offset in zip(self._arm_pitch, swing):
                    posture[index] += offset
        start = time.perf_counter()
        joints = self.qp.step(dt, command, feet, torso_heading, posture, qp_measurement)
        self.timings_s["qp"] += time.perf_counter() - start
        self.references = ControllerReferences(com_ref, com_vel_ref, zmp_ref, command, ang_mom)
        self._tick += 1
        return joints
