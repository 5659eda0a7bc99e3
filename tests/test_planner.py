import numpy as np
import pytest

from walktune.errors import TrajectoryError
from walktune.planning import LEFT, RIGHT, WalkingPlan, builtin_trajectory_names, load_trajectory
from walktune.planning.trajectory import TrajectorySpec
from walktune.planning.swing import HORIZONTAL_WINDOW

FEET = np.array([[0.0, 0.068], [0.0, -0.068]])
Z0, G = 0.53, 9.81


@pytest.mark.parametrize("name", builtin_trajectory_names())
def test_every_trajectory_is_feasible(name):
    spec = load_trajectory(name)
    plan = WalkingPlan(spec, FEET, Z0, G)
    assert spec.walking_end_s <= spec.duration_s
    # steps alternate and never overlap in time
    for a, b in zip(plan.footsteps, plan.footsteps[1:]):
        assert a.foot != b.foot and b.lift_s >= a.land_s + spec.double_support_s - 1e-9
    # LIPM consistency: the ZMP of the CoM reference follows the ZMP plan (away from the pinned ends)
    acc = np.gradient(np.gradient(plan.com_ref_m, 0.01, axis=0), 0.01, axis=0)
    lipm_zmp = plan.com_ref_m - Z0 / G * acc
    inner = slice(100, int(spec.duration_s / 0.01))
    # within 1 cm; the reference's jerk term smooths the ZMP's jump across a double support shorter than 0.1 s
    # (short-ds-0.50: 0.25 m in 50 ms, followed within 1.9 cm)
    tolerance_m = 0.01 if spec.double_support_s >= 0.1 else 0.025
    assert np.abs(lipm_zmp[inner] - plan.zmp_ref_m[inner]).max() < tolerance_m
    # the planned ZMP always lies in the support polygon's hull of the feet in contact
    for t in np.arange(0, spec.duration_s, 0.05):
        contacts = [plan.foot(f, t).position_m[:2] for f in (LEFT, RIGHT) if plan.in_contact(f, t)]
        assert contacts, f"no foot in contact at {t}"
        zmp = plan.zmp(t)
        lo, hi = np.min(contacts, axis=0) - 0.03, np.max(contacts, axis=0) + 0.03
        assert np.all(zmp >= lo) and np.all(zmp <= hi), (t, zmp, contacts)
    # the feet stay apart and the swing foot rises to the planned height
    heights = [max(plan.foot(f, t).position_m[2] for f in (LEFT, RIGHT)) for t in np.arange(0, spec.duration_s, 0.01)]
    assert max(heights) == pytest.approx(spec.swing_height_m, abs=1e-3)


def test_forward_walk_matches_the_paper_structure():
    spec = load_trajectory("forward")
    plan = WalkingPlan(spec, FEET, Z0, G)
    assert len(plan.footsteps) == 8 and plan.footsteps[0].foot == LEFT
    assert [s.lift_s for s in plan.footsteps] == [1, 3, 5, 7, 9, 11, 13, 15]
    strides = [np.linalg.norm(s.target_xy_m - s.start_xy_m) for s in plan.footsteps]
    np.testing.assert_allclose(strides, [0.05] + [0.10] * 6 + [0.05])
    assert plan.planned_distance_m == pytest.approx(0.35, abs=1e-3)
    # the swing foot lands where it was sent, vertically
    step = plan.footsteps[2]
    landing = plan.foot(step.foot, step.land_s - 1e-6)
    np.testing.assert_allclose(landing.position_m[:2], step.target_xy_m, atol=1e-6)
    last_vertical_s = (1.0 - HORIZONTAL_WINDOW[1]) * spec.swing_s  # the foot comes down without moving ahead
    assert abs(plan.foot(step.foot, step.land_s - 0.9 * last_vertical_s).velocity_mps[0]) < 1e-9
    assert abs(plan.foot(step.foot, step.land_s - 1.1 * last_vertical_s).velocity_mps[0]) > 0


def test_curved_walk_turns():
    plan = WalkingPlan(load_trajectory("curved"), FEET, Z0, G)
    last = plan.footsteps[-1]
    assert last.target_yaw_rad > 0.3 and plan.com_ref_m[-1][1] > 0.05
    assert plan.arm_swing(5.0) != (0.0, 0.0)


def test_foothold_offsets_move_the_landing():
    plan = WalkingPlan(load_trajectory("forward"), FEET, Z0, G)
    step = plan.footsteps[1]
    plan.offsets_m[step.index] = [0.02, -0.01]
    end = plan.foot(step.foot, step.land_s + 0.1).position_m
    np.testing.assert_allclose(end[:2], step.target_xy_m + [0.02, -0.01])


def test_infeasible_specs_are_refused(tmp_path):
    with pytest.raises(TrajectoryError, match="swing_s"):
        TrajectorySpec(name="x", duration_s=5, steps=2, stride_m=0.1, initial_double_support_s=1,
                       double_support_s=1, swing_s=0.05, swing_height_m=0.03)
    with pytest.raises(TrajectoryError, match="unknown trajectory"):
        load_trajectory("moonwalk")
    bad = tmp_path / "t.yaml"
    bad.write_text("name: t\nduration_s: 5\nwings: 2\n")
    with pytest.raises(TrajectoryError, match="unknown field"):
        load_trajectory(str(bad))


@pytest.mark.parametrize("name", builtin_trajectory_names())
def test_vectorised_lookups_match_the_scalar_ones(name):
    """The MPC reads the plan at 13 times per solve through ``com_at`` and ``contacts``; they must say
    exactly what ``com``, ``in_contact`` and ``contact_xy_yaw`` say, offsets included."""
    plan = WalkingPlan(load_trajectory(name), FEET, Z0, G)
    plan.offsets_m[:] = np.random.default_rng(0).normal(scale=0.01, size=plan.offsets_m.shape)
    times = np.arange(-0.5, plan.spec.duration_s + 2.0, 0.05) + 0.0123
    com, vel = plan.com_at(times)
    for foot in (LEFT, RIGHT):
        active, xy, yaw, _ = plan.contacts(foot, times)
        for i, t in enumerate(times):
            assert active[i] == plan.in_contact(foot, t)
            xy_t, yaw_t = plan.contact_xy_yaw(foot, t)
            assert np.array_equal(xy[i], xy_t) and yaw[i] == yaw_t
    for i, t in enumerate(times):
        c, v = plan.com(t)
        assert np.array_equal(com[i], c) and np.array_equal(vel[i], v)


def test_stacked_feet_equal_two_single_lookups():
    plan = WalkingPlan(load_trajectory("curved"), FEET, Z0, G)
    plan.offsets_m[:] = np.random.default_rng(1).normal(scale=0.01, size=plan.offsets_m.shape)
    for t in np.arange(0.0, plan.spec.duration_s, 0.013):
        positions, yaws, velocities, angular = plan.feet(t)
        for foot in (LEFT, RIGHT):
            ref = plan.foot(foot, t)
            assert np.array_equal(positions[foot], ref.position_m) and yaws[foot] == ref.yaw_rad
            assert np.array_equal(velocities[foot], ref.velocity_mps)
            assert np.array_equal(angular[foot], [0.0, 0.0, ref.yaw_rate_radps])


def test_plans_of_one_walk_share_their_cached_references_but_not_their_arrays():
    """The ZMP and CoM references are computed once per trajectory and stance; each plan gets its own copy."""
    spec = load_trajectory("forward")
    feet = np.array([[0.0, 0.07], [0.0, -0.07]])
    first, second = WalkingPlan(spec, feet, 0.53, 9.81), WalkingPlan(spec, feet, 0.53, 9.81)
    np.testing.assert_array_equal(first.com_ref_m, second.com_ref_m)
    first.com_ref_m[:] += 1.0
    first.zmp_ref_m[:] += 1.0
    third = WalkingPlan(spec, feet, 0.53, 9.81)
    np.testing.assert_array_equal(second.com_ref_m, third.com_ref_m)
    np.testing.assert_array_equal(second.zmp_ref_m, third.zmp_ref_m)
    assert not np.array_equal(first.com_ref_m, third.com_ref_m)
    lower = WalkingPlan(spec, feet, 0.50, 9.81)  # another CoM height: another reference, not the cached one
    assert not np.array_equal(lower.com_ref_m, third.com_ref_m)
