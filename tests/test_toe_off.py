"""Toe-off: the trailing foot lifts its heel about its toe edge before its swing (``WalkingPlan(toe_off_rad=...)``,
``ControllerSettings.toe_off_rad``), so a long stride does not bend the trailing ankle past its joint limit."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from walktune.planning import WalkingPlan, load_trajectory
from walktune.planning.swing import TOE_OFF_RAMP_S, TOE_OFF_RELEASE

FEET = np.array([[0.0, 0.068], [0.0, -0.068]])
Z0, G = 0.53, 9.81
PIVOT = 0.08  # iCub's sole half length
PITCH = 0.3


def _spec():
    return dataclasses.replace(load_trajectory("walk-0.3"), stride_m=0.36, swing_s=0.3)


def _plans():
    spec = _spec()
    return WalkingPlan(spec, FEET, Z0, G), WalkingPlan(spec, FEET, Z0, G, PITCH, PIVOT)


def _pitch(rotation):
    """Heel-up pitch of a foot rotation: the angle its x axis points below the floor."""
    return float(np.arcsin(-rotation[2, 0]))


def test_toe_off_keeps_the_toe_on_the_floor_and_lands_flat():
    flat, tilted = _plans()
    steps = tilted.footsteps
    for step in steps[1:6]:
        before = step.lift_s - TOE_OFF_RAMP_S
        for t in np.linspace(before, step.lift_s, 9):
            positions, _, rotations, _, _ = tilted.feet_tilted(t)
            flat_position = flat.feet(t)[0][step.foot]
            pitch = _pitch(rotations[step.foot])
            assert 0.0 <= pitch <= PITCH + 1e-12
            # the toe edge stays where the flat foot's toe edge is: on the floor, not moving
            toe = positions[step.foot] + rotations[step.foot] @ np.array([PIVOT, 0.0, 0.0])
            assert toe == pytest.approx(flat_position + np.array([PIVOT, 0.0, 0.0]), abs=1e-12)
        assert _pitch(tilted.feet_tilted(step.lift_s)[2][step.foot]) == pytest.approx(PITCH, abs=1e-9)
        release = step.lift_s + TOE_OFF_RELEASE * (step.land_s - step.lift_s)
        for t in (release + 1e-6, 0.5 * (release + step.land_s), step.land_s):
            positions, _, rotations, _, _ = tilted.feet_tilted(t)
            assert rotations[step.foot] == pytest.approx(np.eye(3), abs=1e-9)  # flat before it lands
            assert positions[step.foot] == pytest.approx(flat.feet(t)[0][step.foot], abs=1e-12)
        # the other foot (the stance foot) stays flat meanwhile
        mid = 0.5 * (step.lift_s + step.land_s)
        assert tilted.feet_tilted(mid)[2][1 - step.foot] == pytest.approx(np.eye(3), abs=1e-12)
    # the first step starts beside the other foot: no toe-off
    first = steps[0]
    assert tilted.feet_tilted(first.lift_s)[2][first.foot] == pytest.approx(np.eye(3), abs=1e-12)


def test_toe_off_velocities_are_the_derivatives_of_the_poses():
    _, tilted = _plans()
    step = tilted.footsteps[3]
    dt = 1e-6
    for t in np.linspace(step.lift_s - 0.15, step.lift_s + 0.15, 13):
        p0, _, r0, v, w = tilted.feet_tilted(t)
        p1, _, r1, _, _ = tilted.feet_tilted(t + dt)
        assert (p1 - p0) / dt == pytest.approx(v, abs=2e-4)
        for foot in (0, 1):
            skew = (r1[foot] - r0[foot]) / dt @ r0[foot].T  # [w]x in the world frame
            assert np.array([skew[2, 1], skew[0, 2], skew[1, 0]]) == pytest.approx(w[foot], abs=2e-4)


def test_zero_toe_off_is_the_flat_plan():
    flat, _ = _plans()
    spec = _spec()
    zero = WalkingPlan(spec, FEET, Z0, G, 0.0, PIVOT)
    for t in np.arange(0.0, spec.duration_s, 0.037):
        positions, yaws, rotations, velocities, angular = zero.feet_tilted(t)
        expected = flat.feet(t)
        assert np.array_equal(positions, expected[0]) and np.array_equal(velocities, expected[2])
        assert np.array_equal(angular, expected[3]) and np.array_equal(yaws, expected[1])
        assert np.allclose(rotations[:, 2], [[0, 0, 1], [0, 0, 1]])


def test_the_profile_sets_the_default_toe_off_and_refuses_nonsense(icub):
    """iCub's profile turns toe-off on (0.2 rad), ergoCub's leaves its feet flat (measured: 0.2 rad lost a
    0.36 m-stride gait there); a pitch outside [0, 0.5] rad or not a number is refused in one line."""
    import copy
    from importlib import resources

    import yaml

    from walktune.control.walking_controller import ControllerSettings
    from walktune.errors import RobotModelError
    from walktune.robot.profile import RobotProfile, load_builtin_profile

    assert icub.profile.toe_off_rad == 0.2 and ControllerSettings.for_robot(icub).toe_off_rad == 0.2
    assert ControllerSettings().toe_off_rad == 0.0  # explicit settings: flat feet unless asked
    assert load_builtin_profile("ergocub").toe_off_rad == 0.0
    data = yaml.safe_load((resources.files("walktune.robot") / "profiles" / "icub.yaml").read_text())
    for bad in (-0.1, 0.6, "high", True):
        broken = copy.deepcopy(data)
        broken["controller"] = {"toe_off_rad": bad}
        with pytest.raises(RobotModelError):
            RobotProfile.from_dict(broken, "test")


@pytest.mark.slow
def test_default_gains_walk_036_m_strides_at_045_mps(icub):
    """The issue's must: a straight walk with 0.36 m strides at 0.45 m/s or more (0.3 s swing, 0.05 s double
    support: 0.505 m/s measured), default gains, 20 s. With flat feet it fell (at 8.8 s) until the swing foot moved
    over 90 % of its swing; now flat feet walk it too (the next test has a gait that still needs the toe-off)."""
    from walktune import Gains, simulate

    base = load_trajectory("forward")
    spec = dataclasses.replace(base, steps=45, swing_s=0.3, double_support_s=0.05, stride_m=0.36)
    walking_s = spec.walking_end_s - spec.initial_double_support_s
    result = simulate(icub, Gains.default(), spec)
    assert result.success, result.failure_detail
    assert result.distance_m / walking_s >= 0.45


@pytest.mark.slow
def test_the_longest_strides_walk_only_with_toe_off(icub):
    """0.48 m strides, 0.6 s swings, 0.2 s double supports: with toe-off the defaults walk 20 s, with flat feet
    they fall (15.3 s measured)."""
    from walktune import Gains, simulate
    from walktune.control.walking_controller import ControllerSettings

    spec = load_trajectory(str(Path(__file__).resolve().parents[1] / "benchmarks" / "walks" / "edge-0.6-0.2-0.48.yaml"))
    result = simulate(icub, Gains.default(), spec)
    assert result.success, result.failure_detail
    flat = dataclasses.replace(ControllerSettings.for_robot(icub), toe_off_rad=0.0)
    fallen = simulate(icub, Gains.default(), spec, settings=flat)
    assert not fallen.success and fallen.walked_time_s < 17.0


@pytest.mark.parametrize("double_support_s, waits_s", [(0.05, 0.0), (0.1, 0.0), (0.15, 0.05), (0.2, 0.1), (0.3, 0.1),
                                                       (0.6, 0.4), (1.0, 0.8)])
def test_the_heel_waits_for_the_landing_foot_then_rises_over_at_most_the_last_ramp(double_support_s, waits_s):
    """The heel rises over the last 0.2 s before the lift, but not within 0.1 s of the other foot's touch-down while
    that leaves 0.1 s to rise; a double support of 0.1 s or less rises from the touch-down."""
    from walktune.planning.swing import toe_off_start

    touch_down = 3.0
    assert toe_off_start(touch_down, touch_down + double_support_s) - touch_down == pytest.approx(waits_s, abs=1e-12)
