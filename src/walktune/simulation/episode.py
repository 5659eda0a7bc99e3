"""One episode: the controller walks the robot along a trajectory in MuJoCo until the end or a fall."""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass

import mujoco
import numpy as np

from walktune.control.walking_controller import ControllerSettings, WalkingController
from walktune.control.whole_body_qp import IkFailure
from walktune.errors import ConfigurationError, WalktuneError
from walktune.gains import Gains
from walktune.planning.plan import WalkingPlan
from walktune.planning.trajectory import TrajectorySpec, load_trajectory
from walktune.robot.builder import GRAVITY_MPS2
from walktune.robot.model import Robot
from walktune.simulation.episode_kernels import (
    FALL_BAD_STATE,
    FALL_BASE_LOW,
    FALL_NONE,
    FALL_NON_FINITE,
    FALL_TILTED,
    fall_code,
    tick_metrics,
)
from walktune.simulation.logging import SignalLog
from walktune.simulation.measurements import measure
from walktune.simulation.result import EpisodeResult, Failure


@dataclass(frozen=True)
class FallCriteria:
    """A fall: the base below a fraction of its standing height, the pelvis tilted too far, or a
    body other than the feet touching the floor."""

    min_base_height_fraction: float = 0.7
    max_tilt_rad: float = 0.6


# MuJoCo's warnings for NaN or huge positions, velocities, accelerations (it then resets the state)
_BAD_STATE_WARNINGS = np.array([int(w) for w in (mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL,
                                                 mujoco.mjtWarning.mjWARN_BADQACC)], dtype=np.int64)
_NO_CONTACTS = np.zeros((0, 2), dtype=np.int32)


def _body_geom_mask(robot: Robot) -> np.ndarray:
    """(ngeom,) True for the geoms whose floor contact is a fall: all but the floor and the foot boxes."""
    mask = np.ones(robot.model.ngeom, dtype=np.bool_)
    mask[[robot.floor_geom_id, *robot.foot_geom_ids]] = False
    return mask


def _check_fall(robot: Robot, data: mujoco.MjData, criteria: FallCriteria, min_base_z: float,
                body_geoms: np.ndarray) -> tuple[Failure, str]:
    """This runs after every control tick: one compiled test (``episode_kernels.fall_code``), the words only
    for a fall. ``body_geoms``: the ``_body_geom_mask``."""
    code, value = fall_code(data.warning.number, _BAD_STATE_WARNINGS, data.qpos, data.xmat, robot.pelvis_body_id,
                            data.contact.geom if data.ncon else _NO_CONTACTS, body_geoms, min_base_z,
                            math.cos(criteria.max_tilt_rad))
    if code == FALL_NONE:
        return Failure.NONE, ""
    if code == FALL_BAD_STATE:
        return Failure.NAN, "non-finite or diverging state (MuJoCo reset it)"
    if code == FALL_NON_FINITE:
        return Failure.NAN, "non-finite state"
    if code == FALL_BASE_LOW:
        return Failure.BASE_TOO_LOW, f"base height {value:.3f} m < {min_base_z:.3f} m"
    if code == FALL_TILTED:
        return Failure.TORSO_TILTED, f"pelvis tilted {math.degrees(math.acos(min(max(value, -1.0), 1.0))):.0f} deg"
    body = robot.model.geom_bodyid[int(value)]
    return Failure.SELF_FLOOR_CONTACT, f"{robot.model.body(body).name} touched the floor"


def _finite_or_zero(value: float) -> float:
    return value if math.isfinite(value) else 0.0


def simulate(
    robot: Robot,
    gains: Gains,
    trajectory: TrajectorySpec | str = "forward",
    duration_s: float | None = None,
    *,
    log_signals: bool = False,
    settings: ControllerSettings | None = None,
    criteria: FallCriteria | None = None,
    perturbation: object | None = None,
    rates: str = "default",
) -> EpisodeResult:
    """Walk ``trajectory`` for ``duration_s`` s of simulated time (default: the trajectory's own). ``rates``:
    ``default`` (10 ms control, 100 ms MPC) or ``robot`` (the profile's, ``ControllerSettings.for_robot``);
    explicit ``settings`` win."""
    wall_start = time.perf_counter()
    spec = load_trajectory(trajectory) if isinstance(trajectory, str) else trajectory
    duration_s = spec.duration_s if duration_s is None else float(duration_s)
    if not np.isfinite(duration_s) or duration_s <= 0 or duration_s > 600:
        raise ConfigurationError(f"duration must be in (0, 600] s, got {duration_s}")
    if not isinstance(gains, Gains):
        raise ConfigurationError("gains must be a walktune.Gains")
    settings = settings or ControllerSettings.for_robot(robot, rates)
    criteria = criteria or FallCriteria()
    if perturbation is not None and getattr(perturbation, "control_period_s", None) not in (None, settings.control_period_s):
        # its sensing stream (latency in ticks, noise drawn per tick) follows the controller's ticks
        perturbation = dataclasses.replace(perturbation, control_period_s=settings.control_period_s)  # type: ignore[type-var]
    model = robot.model
    sensed_robot = robot  # whose model the sensors read: the plant's
    if perturbation is not None:
        # The plant may be a perturbed copy; the controller keeps the nominal ``robot``.
        model = perturbation.apply_model(robot)  # type: ignore[attr-defined]
        if model is not robot.model:
            sensed_robot = dataclasses.replace(robot, model=model)
    data = mujoco.MjData(model)
    data.qpos[:] = robot.stance_qpos
    data.ctrl[robot.actuator_indices] = robot.stance_qpos[robot.qpos_indices]
    mujoco.mj_forward(model, data)

    feet_xy = data.site_xpos[robot.foot_site_ids][:, :2].copy()
    plan = WalkingPlan(spec, feet_xy, float(data.subtree_com[0][2]), GRAVITY_MPS2, settings.toe_off_rad,
                       robot.foot_half_extent_m[0])
    controller = WalkingController(robot, gains, plan, robot.stance_qpos, settings)
    dt_ctrl = settings.control_period_s
    n_sub = max(1, int(round(dt_ctrl / model.opt.timestep)))
    n_ticks = int(round(duration_s / dt_ctrl))
    min_base_z = criteria.min_base_height_fraction * robot.stance_qpos[2]
    log = SignalLog(n_ticks) if log_signals else None
    act = robot.actuator_indices
    if np.array_equal(act, np.arange(model.nu)):
        act = slice(None)  # every actuator: a plain copy instead of a scatter
    com_start = data.subtree_com[0][:2].copy()
    torque_norm_sum = 0.0
    com_error_sq_sum = 0.0  # horizontal CoM tracking error relative to the feet (below), squared, summed
    foot_sites = robot.foot_site_ids
    planned_feet = controller.qp.data  # the QP's kinematic feet follow the plan
    body_geoms = _body_geom_mask(robot)  # geoms other than the floor and the foot boxes
    failure, detail = Failure.NONE, ""
    walked = duration_s
    ticks_done = 0
    physics_s = 0.0
    centroidal = log_signals or settings.mpc_measured_state or settings.step_adapter is not None
    tick_times = [round(tick * dt_ctrl, 9) for tick in range(n_ticks)]
    # the real robot's error model's hooks (encoders, FT sensors, actuation delay); other perturbations lack them
    sensing_data = getattr(perturbation, "sensing_data", None)
    command = getattr(perturbation, "command", None)
    for tick in range(n_ticks):
        t = tick_times[tick]
        noisy_data = sensing_data(model, data) if sensing_data is not None else None
        # the true state (the log keeps it) is measured apart only when the sensors read a noisy copy and a log
        # is kept: a tuning walk measures once a tick
        measurement = measure(sensed_robot, data, centroidal) if noisy_data is None or log is not None else None
        sensed = measurement if noisy_data is None else measure(sensed_robot, noisy_data, centroidal)
        if perturbation is not None:
            # What the controller reads: noisy encoders and FT sensors (above), delayed, noisy.
            sensed = perturbation.corrupt(sensed, t)  # type: ignore[attr-defined]
        try:
            joints = controller.update(sensed)
        except IkFailure as exc:
            failure, detail, walked = Failure.IK_FAILED, str(exc), t
            break
        except WalktuneError as exc:  # the MPC layer raises MpcFailure
            failure, detail, walked = Failure.MPC_FAILED, str(exc), t
            break
        if perturbation is not None:
            perturbation.before_step(data, t)  # type: ignore[attr-defined]
            if command is not None:
                joints = command(joints, t)
        data.ctrl[act] = joints
        physics_start = time.perf_counter()
        mujoco.mj_step(model, data, nstep=n_sub)
        physics_s += time.perf_counter() - physics_start
        # CoM relative to the feet, true against planned (the QP's kinematic feet follow the plan; with the heading
        # loop they stand for the plan's footholds, ``reference_feet_xy``, which the CoM reference is planned on)
        planned_xpos = planned_feet.site_xpos
        if controller.heading is not None:
            planned_xpos = planned_xpos.copy()
            planned_xpos[foot_sites, :2] = controller.reference_feet_xy()
        torque_norm, com_error_sq = tick_metrics(data.actuator_force, data.subtree_com, controller.references.com_m,
                                                 data.site_xpos, planned_xpos, foot_sites)
        torque_norm_sum += torque_norm
        com_error_sq_sum += com_error_sq
        ticks_done += 1
        if log is not None:
            log.record(tick, t, data, robot, measurement, controller,
                       sensed=sensed if perturbation is not None else None)
        failure, detail = _check_fall(robot, data, criteria, min_base_z, body_geoms)
        if failure is not Failure.NONE:
            walked = round(t + dt_ctrl, 9)
            break
    finite = bool(np.all(np.isfinite(data.qpos)))
    distance = float(np.linalg.norm(data.subtree_com[0][:2] - com_start)) if finite else 0.0
    off_plan = 0.0
    if finite:  # the feet where the walk ended against the plan's at that time
        planned_xy = plan.feet(min(ticks_done * dt_ctrl, duration_s))[0][:, :2]
        off_plan = float(np.max(np.linalg.norm(data.site_xpos[foot_sites, :2] - planned_xy, axis=1)))
    return EpisodeResult(
        success=failure is Failure.NONE,
        walked_time_s=float(walked if failure is not Failure.NONE else duration_s),
        duration_s=duration_s,
        failure=failure,
        failure_detail=detail,
        distance_m=distance,
        mean_torque_norm_nm=torque_norm_sum / max(ticks_done, 1),
        com_tracking_rms_m=_finite_or_zero(math.sqrt(com_error_sq_sum / max(ticks_done, 1))),
        off_plan_m=off_plan,
        wall_time_s=time.perf_counter() - wall_start,
        signals=log.arrays() if log is not None else None,
        timings_s=controller.timings_s | {"physics": physics_s},
    )
