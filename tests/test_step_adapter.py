"""The DCM step adapter and the LIPM reference shift it plans with, against hand-derived values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from walktune.control.step_adapter import StepAdapter, StepAdapterSettings, foothold_shift
from walktune.errors import ConfigurationError
from walktune.planning.plan import WalkingPlan
from walktune.planning.reference_shift import ReferenceShift
from walktune.planning.trajectory import load_trajectory

G, Z = 9.81, 0.5
OMEGA = math.sqrt(G / Z)
SOLE = (0.08, 0.036)  # half length, half width (m)
FEET = np.array([[0.0, 0.066], [0.0, -0.066]])  # left, right: 0.132 m apart


def _plan() -> WalkingPlan:
    return WalkingPlan(load_trajectory("forward"), FEET, Z, G)  # first swing: left foot, 1.0 -> 2.0 s


def test_no_error_or_one_the_ankle_holds_moves_no_foothold():
    assert np.array_equal(foothold_shift([0.0, 0.0], [0.04, 0.018], OMEGA, 0.5), [0.0, 0.0])
    assert np.array_equal(foothold_shift([-0.039, 0.018], [0.04, 0.018], OMEGA, 0.5), [0.0, 0.0])


def test_the_excess_over_the_ankle_grows_to_the_touch_down():
    """Delta = sign(e) (|e| - a) e^{omega tau}: 7 mm beyond the ankle, 0.5 s before touch-down, 9.2x."""
    shift = foothold_shift([-0.05, 0.025], [0.04, 0.018], OMEGA, 0.5)
    growth = math.exp(OMEGA * 0.5)
    assert shift == pytest.approx([-0.010 * growth, 0.007 * growth])
    assert growth == pytest.approx(9.16, abs=0.01)  # e^{4.43 * 0.5}


def test_the_reference_shift_lands_the_dcm_on_the_moved_foothold():
    shift = ReferenceShift(1.2, 2.0, (0.02, 0.06), OMEGA, com_shift_xy_m=(0.005, -0.01))
    t = np.array([1.0, 1.2, 1.5, 2.0, 2.5, 4.0])
    dxi = shift.dcm_offset(t)
    growth = np.exp(OMEGA * (np.minimum(t, 2.0) - 2.0))[:, None]
    expected = np.where((t > 2.0)[:, None], [0.02, 0.06], growth * [0.02, 0.06]) * (t >= 1.2)[:, None]
    assert dxi == pytest.approx(expected, abs=1e-12)
    com, _, zmp = shift.offsets(t)
    assert com[1] == pytest.approx([0.005, -0.01])  # starts at dc0
    assert com[-1] == pytest.approx([0.02, 0.06], abs=1e-3)  # and settles on the moved foothold
    assert np.array_equal(zmp[:4], np.zeros((4, 2))) and zmp[4:] == pytest.approx(np.array([[0.02, 0.06]] * 2))


def test_the_reference_shift_obeys_the_lipm():
    """c'' = omega^2 (c - p) and c' its derivative, by finite differences, on both sides of the touch-down."""
    shift = ReferenceShift(1.0, 2.0, (0.03, -0.05), OMEGA, com_shift_xy_m=(0.01, 0.0))
    h = 1e-4
    for t in (1.3, 1.9, 2.2, 3.0):
        (c0, c1, c2), (_, v1, _), (_, p1, _) = shift.offsets(np.array([t - h, t, t + h]))
        assert (c2 - c0) / (2 * h) == pytest.approx(v1, abs=1e-6)
        assert (c2 - 2 * c1 + c0) / h**2 == pytest.approx(OMEGA**2 * (c1 - p1), abs=1e-4)


def test_below_the_threshold_the_plan_is_untouched():
    plan = _plan()
    before = plan.com_at(np.arange(0.0, 20.0, 0.05))
    adapter = StepAdapter(StepAdapterSettings(), plan, SOLE)
    com, velocity = plan.com(1.5)
    assert not adapter.update(1.5, com[:2], velocity[:2] + [0.0, 0.029 * OMEGA])  # 29 mm < 30 mm
    assert not plan.reference_shifts and not plan.adapted_m.any()
    after = plan.com_at(np.arange(0.0, 20.0, 0.05))
    assert all(np.array_equal(a, b) for a, b in zip(before, after))


def test_a_sideways_dcm_error_moves_the_swing_foot_and_every_later_one_outward():
    plan = _plan()
    adapter = StepAdapter(StepAdapterSettings(dcm_error_threshold_m=0.02, max_outward_shift_m=0.12), plan, SOLE)
    t = 1.5  # the left foot is half way, lands at 2.0 s; stance: right foot (yaw 0, world = foot frame)
    com, velocity = plan.com(t)
    assert adapter.update(t, com[:2], velocity[:2] + [0.0, 0.025 * OMEGA])  # DCM 25 mm to the left
    delta = 0.007 * math.exp(OMEGA * 0.5)  # 25 - 18 mm beyond the ankle
    assert plan.adapted_m == pytest.approx(np.tile([0.0, delta], (len(plan.footsteps), 1)))
    assert plan.foot(0, 2.5).position_m[:2] == pytest.approx(plan.footsteps[0].target_xy_m + [0.0, delta])
    # the re-planned DCM reference took the excess: what is left is what the ankle holds
    assert adapter.dcm_error(t, com[:2], velocity[:2] + [0.0, 0.025 * OMEGA]) == pytest.approx([0.0, 0.018])


def test_a_move_out_of_reach_lands_sooner_where_the_reach_suffices():
    """With 30 mm of reach the 7 mm excess may grow for ln(30 / 7) / omega = 0.33 s, not the 0.5 s left."""
    plan = _plan()
    adapter = StepAdapter(StepAdapterSettings(dcm_error_threshold_m=0.02, max_outward_shift_m=0.03), plan, SOLE)
    t = 1.5
    com, velocity = plan.com(t)
    foot_before = plan.foot(0, t).position_m
    assert adapter.update(t, com[:2], velocity[:2] + [0.0, 0.025 * OMEGA])
    land = t + math.log(0.03 / 0.007) / OMEGA
    assert plan.footsteps[0].land_s == pytest.approx(land) and land == pytest.approx(1.828, abs=1e-3)
    assert plan.adapted_m[0] == pytest.approx([0.0, 0.03])
    assert plan.foot(0, t).position_m[2] == pytest.approx(foot_before[2])  # the swing goes on from its height
    assert not plan.in_contact(0, land - 0.01) and plan.in_contact(0, land + 0.01)
    assert plan.foot(0, land).position_m == pytest.approx([*plan.footsteps[0].target_xy_m + [0.0, 0.03], 0.0])


def test_the_swing_foot_never_crosses_the_stance_foot():
    plan = _plan()
    adapter = StepAdapter(StepAdapterSettings(), plan, SOLE)
    com, velocity = plan.com(1.5)
    assert adapter.update(1.5, com[:2], velocity[:2] + [0.0, -0.1 * OMEGA])  # falling towards the stance side
    assert plan.adapted_m[0] == pytest.approx([0.0, -(0.132 - 0.10)])  # inward only to the minimum width
    assert not adapter.update(1.5, com[:2], velocity[:2] + [0.0, -0.1 * OMEGA])  # no room left


def test_no_adaptation_in_double_support_or_late_in_a_swing():
    plan = _plan()
    adapter = StepAdapter(StepAdapterSettings(), plan, SOLE)
    for t in (0.5, 1.8, 2.5):  # initial double support, 80 % of the swing, double support
        com, velocity = plan.com(t)
        assert not adapter.update(t, com[:2], velocity[:2] + [0.0, 0.2 * OMEGA])
    assert not plan.adapted_m.any()


@pytest.mark.parametrize("field, value", [("dcm_error_threshold_m", -0.01), ("ankle_fraction", 1.5),
                                          ("max_outward_shift_m", float("nan")), ("freeze_fraction", -0.1)])
def test_bad_settings_are_refused(field, value):
    with pytest.raises(ConfigurationError, match=field):
        StepAdapterSettings(**{field: value})


def test_an_undisturbed_walk_is_bit_identical_with_the_adapter_on(icub):
    from walktune import Gains, simulate
    from walktune.control.walking_controller import ControllerSettings

    off = simulate(icub, Gains.default(), "forward", 3.0)
    on = simulate(icub, Gains.default(), "forward", 3.0, settings=ControllerSettings(step_adapter=StepAdapterSettings()))
    assert on.success and (on.walked_time_s, on.mean_torque_norm_nm, on.distance_m) == (
        off.walked_time_s, off.mean_torque_norm_nm, off.distance_m)
