"""The heading loop (``control.heading_loop``): a swing takes back part of the turn its stance foot made, about that
foot; nothing moves when nothing turned; and on a fast walk it keeps the walk on its plan."""

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from walktune.control.heading_loop import HEADING_GAIN, LIFT_BLEND, HeadingLoop
from walktune.control.measurement import Measurement
from walktune.control.walking_controller import ControllerSettings
from walktune.gains import Gains
from walktune.planning import LEFT, RIGHT, WalkingPlan, load_trajectory
from walktune.robot import load_robot
from walktune.simulation.episode import simulate

FEET = np.array([[0.0, 0.068], [0.0, -0.068]])


def _plan() -> WalkingPlan:
    return WalkingPlan(load_trajectory("forward"), FEET, 0.53, 9.81)


def _yaw(rotation: np.ndarray) -> float:
    return math.atan2(rotation[1, 0], rotation[0, 0])


def _flat(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _measured(feet_xy: np.ndarray, feet_yaw: tuple[float, float], loads: tuple[float, float]) -> Measurement:
    forces = np.array([[0.0, 0.0, loads[0]], [0.0, 0.0, loads[1]]])
    return Measurement(time_s=0.0, com_m=np.array([0.0, 0.0, 0.53]), com_velocity_mps=np.zeros(3),
                       angular_momentum=np.zeros(3), zmp_m=None, foot_forces_n=forces, feet_xy_m=feet_xy,
                       feet_yaw_rad=np.array(feet_yaw))


def _swing_targets(turn_rad: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The left foot's QP target past the lift's blend, after the right (stance) foot turned ``turn_rad`` on the
    floor: the plan's target, the loop's target and the stance foot's planned position."""
    plan = _plan()
    step = plan.next_step(LEFT, 0.0)  # the forward walk's first swing
    assert step is not None and plan.next_step(RIGHT, 0.0).lift_s > step.land_s
    loop = HeadingLoop(plan)
    model_mats = np.array([np.eye(3).ravel(), np.eye(3).ravel()])  # the model's feet on the plan's heading
    # the right foot carries the robot, turned on the floor; the model does not know
    loop.observe(_measured(FEET, (0.0, turn_rad), (0.0, 300.0)), FEET, model_mats)
    loop.feet_targets(step.lift_s - 0.01, *_plan_targets(plan, step.lift_s - 0.01))  # both feet down: held
    loop.feet_targets(step.lift_s + 1e-3, *_plan_targets(plan, step.lift_s + 1e-3))  # the left foot lifts
    t = step.lift_s + 0.5 * (step.land_s - step.lift_s)  # past the blend over the first LIFT_BLEND of the swing
    planned = _plan_targets(plan, t)
    return planned, loop.feet_targets(t, *planned), FEET[RIGHT]


def _plan_targets(plan: WalkingPlan, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    positions, yaws, velocities, angular = plan.feet(t)
    return positions, np.array([_flat(y) for y in yaws]), velocities, angular


def test_the_blend_is_shorter_than_half_a_swing():
    assert 0.0 < LIFT_BLEND < 0.5


def test_nothing_moves_when_no_foot_turned():
    planned, out, _ = _swing_targets(0.0)
    for a, b in zip(planned, out):
        np.testing.assert_allclose(b, a, atol=1e-12)


@pytest.mark.parametrize("turn_deg", [-6.0, 4.0])
def test_a_swing_takes_back_its_share_of_the_stance_foot_turn_about_that_foot(turn_deg):
    turn = math.radians(turn_deg)
    (positions, rotations, velocities, _), (out_p, out_r, out_v, _), stance_xy = _swing_targets(turn)
    # the stance foot is turned by +turn in the world, so the model lands the swing turned by -gain * turn
    assert _yaw(out_r[LEFT]) - _yaw(rotations[LEFT]) == pytest.approx(-HEADING_GAIN * turn, abs=1e-9)
    # about the stance foot: the distance to it is kept, the direction turned by the same angle
    before, after = positions[LEFT, :2] - stance_xy, out_p[LEFT, :2] - stance_xy
    assert np.linalg.norm(after) == pytest.approx(np.linalg.norm(before), abs=1e-9)
    angle = math.atan2(before[0] * after[1] - before[1] * after[0], before @ after)
    assert angle == pytest.approx(-HEADING_GAIN * turn, abs=1e-9)
    assert np.linalg.norm(out_v[LEFT]) == pytest.approx(np.linalg.norm(velocities[LEFT]), abs=1e-12)
    # the stance foot itself is held where the model has it
    np.testing.assert_allclose(out_p[RIGHT], positions[RIGHT], atol=1e-12)


@pytest.mark.parametrize("left_deg, right_deg, taken_back_deg", [(3.0, -3.0, 0.0), (2.0, 4.0, 3.0), (-1.0, -1.0, -1.0)])
def test_a_swing_takes_back_the_walks_heading_error_not_the_feet_alternation(left_deg, right_deg, taken_back_deg):
    """Each swing's reaction turns its stance foot the other way from the last, so the feet's errors alternate; the
    loop corrects by the mean of the two feet's last stances (the walk's heading), and an alternation moves nothing."""
    loop = HeadingLoop(_plan())
    loop._model_feet_xy = FEET.copy()
    loop._error[RIGHT] = [math.radians(right_deg) * 300.0, 300.0]  # the stance foot's load-weighted error so far
    loop._last_error[LEFT] = math.radians(left_deg)  # the lifting foot's last stance
    yaw, shift = loop._swing_motion(RIGHT)
    assert math.degrees(yaw) == pytest.approx(HEADING_GAIN * taken_back_deg, abs=1e-9)
    # about the stance foot: it stays where it stands
    np.testing.assert_allclose(_flat(yaw)[:2, :2] @ FEET[RIGHT] + shift, FEET[RIGHT], atol=1e-12)


def test_the_loop_keeps_a_fast_walk_on_its_plan():
    """0.3 s swings and 0.44 m strides: open loop the feet end turned 15 deg and 1.36 m off the plan
    (benchmarks/heading_drift.py); with the loop the walk ends within 0.2 m. ``off_plan_m`` says so, and agrees
    with the signal log's feet."""
    robot = load_robot("icub")
    trajectory = load_trajectory(Path(__file__).resolve().parents[1] / "benchmarks" / "walks" / "edge-0.3-0.1-0.44.yaml")
    settings = ControllerSettings.for_robot(robot)
    open_heading = simulate(robot, Gains.default(), trajectory, settings=dataclasses.replace(settings, heading_loop=False))
    assert open_heading.success and open_heading.off_plan_m > 1.0
    assert settings.heading_loop  # iCub's profile switches it on
    result = simulate(robot, Gains.default(), trajectory, log_signals=True, settings=settings)
    assert result.success and result.off_plan_m < 0.2
    # the CoM tracking is taken against the plan's footholds, not the model's turned feet (it read 1.6 m on
    # perturbed walks before); open loop the same walk tracks to 2.8 cm
    assert result.com_tracking_rms_m < 0.05
    log = result.signals
    feet_off = [np.linalg.norm(log[f"{side}_foot_m"][-1, :2] - log[f"{side}_foot_ref_m"][-1, :2])
                for side in ("left", "right")]
    assert result.off_plan_m == pytest.approx(max(feet_off), abs=0.02)  # the log's last tick is one tick earlier


def test_the_papers_walk_ends_on_its_plan():
    result = simulate(load_robot("icub"), Gains.default(), "forward")
    assert result.success and result.off_plan_m < 0.02
