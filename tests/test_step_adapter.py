"""The DCM step adapter and the LIPM reference shift it plans with, against hand-derived values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from walktune.control.step_adapter import (StepAdapter, StepAdapterSettings, distance_outside_soles, disturbance,
                                           foothold_shift)
from walktune.errors import ConfigurationError
from walktune.planning.plan import WalkingPlan
from walktune.planning.reference_shift import ReferenceShift, ReferenceShifts
from walktune.planning.trajectory import load_trajectory

G, Z = 9.81, 0.5
OMEGA = math.sqrt(G / Z)
SOLE = (0.08, 0.036)  # half length, half width (m)
FEET = np.array([[0.0, 0.066], [0.0, -0.066]])  # left, right: 0.132 m apart
ARMED = {"disturbance_sole_fraction": 0.0}  # acts on the DCM error alone: the geometry tests below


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


def test_the_shifts_summed_at_once_are_the_loop_over_them_bit_for_bit():
    """``ReferenceShifts`` evaluates all shifts in one array expression; the sum must keep the loop's bits (walks
    stay bit-identical), before, across and after the touch-downs, and after a later shift joins."""
    rng = np.random.default_rng(3)
    shifts = ReferenceShifts()
    times = np.sort(rng.uniform(0.0, 20.0, 40))
    for _ in range(25):
        start = float(rng.uniform(0.0, 18.0))
        shifts.append(ReferenceShift(start, start + float(rng.uniform(0.1, 1.0)), tuple(rng.normal(0.0, 0.03, 2)),
                                     OMEGA, tuple(rng.normal(0.0, 0.01, 2))))
        for query in (times, times[7:8], times[7:8]):  # the one-time query twice: its kept answer
            loop = [np.zeros((query.size, 2)) for _ in range(3)]
            for shift in shifts:
                for total, part in zip(loop, shift.offsets(query)):
                    total += part
            assert all(np.array_equal(a, b) for a, b in zip(shifts.offsets(query), loop))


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
    settings = StepAdapterSettings(dcm_error_threshold_m=0.02, max_outward_shift_m=0.12, **ARMED)
    adapter = StepAdapter(settings, plan, SOLE)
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
    settings = StepAdapterSettings(dcm_error_threshold_m=0.02, max_outward_shift_m=0.03, **ARMED)
    adapter = StepAdapter(settings, plan, SOLE)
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
    adapter = StepAdapter(StepAdapterSettings(**ARMED), plan, SOLE)
    com, velocity = plan.com(1.5)
    assert adapter.update(1.5, com[:2], velocity[:2] + [0.0, -0.1 * OMEGA])  # falling towards the stance side
    assert plan.adapted_m[0] == pytest.approx([0.0, -(0.132 - 0.10)])  # inward only to the minimum width
    assert not adapter.update(1.5, com[:2], velocity[:2] + [0.0, -0.1 * OMEGA])  # no room left


def test_without_stepping_sooner_no_adaptation_in_double_support_or_late_in_a_swing():
    plan = _plan()
    adapter = StepAdapter(StepAdapterSettings(**ARMED), plan, SOLE)
    for t in (0.5, 1.8, 2.5):  # initial double support, 80 % of the swing, double support
        com, velocity = plan.com(t)
        assert not adapter.update(t, com[:2], velocity[:2] + [0.0, 0.2 * OMEGA])
    assert not plan.adapted_m.any()


def test_the_disturbance_is_the_error_jump_beyond_the_plans_own_dcm_motion():
    """|de| - |dxi_ref| per axis, floored at zero: 6 cm of error jump while the plan moved 2 cm leaves 4 cm."""
    assert disturbance([0.01, 0.07], [0.01, 0.01], [0.0, 0.02], [0.0, 0.0]) == pytest.approx(0.04)
    assert disturbance([0.03, 0.04], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]) == pytest.approx(0.05)  # a 3-4-5 jump
    assert disturbance([0.05, 0.0], [0.0, 0.0], [-0.06, 0.0], [0.0, 0.0]) == 0.0  # the plan moved more


def _feed(adapter: StepAdapter, plan: WalkingPlan, times: np.ndarray, dcm_offset) -> list[bool]:  # noqa: ANN001
    """Feed the plan's own CoM with the velocity moved so that the DCM is ``dcm_offset(t)`` off the plan."""
    out = []
    for t in times:
        com, velocity = plan.com(float(t))
        out.append(adapter.update(float(t), com[:2], velocity[:2] + OMEGA * np.asarray(dcm_offset(t))))
    return out


def test_a_steady_error_however_large_never_arms_the_adapter_a_jump_does():
    """The fast rungs' nominal DCM error (3-7 cm) is tracking lag, not a push: it builds while the plan's DCM
    moves. A 9 cm error held for 1.5 s moves nothing; the same error appearing within 0.1 s does."""
    plan = _plan()
    adapter = StepAdapter(StepAdapterSettings(), plan, SOLE)
    times = np.round(np.arange(0.0, 1.5, 0.01), 9)
    assert not any(_feed(adapter, plan, times, lambda t: [0.0, 0.09]))
    assert not plan.reference_shifts and adapter.largest_disturbance_m == 0.0
    pushed = StepAdapter(StepAdapterSettings(), _plan(), SOLE)
    outcome = _feed(pushed, pushed.plan, np.round(np.arange(1.0, 1.5, 0.01), 9),
                    lambda t: [0.0, 0.0] if t < 1.2 else [0.0, 0.09])
    assert not any(outcome[:20]) and outcome[20]  # armed at 1.2 s: 9 cm more than 0.1 s before
    assert pushed.largest_disturbance_m == pytest.approx(0.09, abs=1e-3)  # less the plan DCM's own 0.3 mm
    assert pushed.adaptations >= 1


def test_the_distance_outside_the_soles_is_signed():
    """Two 16 x 7.2 cm soles side by side, 13.2 cm apart: the hull spans y in [-0.102, 0.102], x in [-0.08, 0.08]."""
    feet, yaws = FEET, np.zeros(2)
    assert distance_outside_soles([0.0, -0.122], feet, yaws, SOLE) == pytest.approx(0.02)
    assert distance_outside_soles([0.10, 0.0], feet, yaws, SOLE) == pytest.approx(0.02)
    assert distance_outside_soles([0.0, 0.0], feet, yaws, SOLE) == pytest.approx(-0.08)  # nearest: the toe line
    turned = distance_outside_soles([0.0, 0.0], np.array([[0.0, 0.0]]), [math.pi / 2], SOLE)
    assert turned == pytest.approx(-0.036)  # one sole turned 90 degrees: its half width lies along x


def _dcm_beyond_the_right_sole(plan: WalkingPlan, t: float, beyond_m: float) -> tuple[np.ndarray, np.ndarray]:
    """The plan's CoM at t with a velocity that puts the DCM ``beyond_m`` outside the right sole's outer edge."""
    com, velocity = plan.com(t)
    right_xy, _ = plan.contact_xy_yaw(1, t)
    dcm = np.array([right_xy[0], right_xy[1] - SOLE[1] - beyond_m])
    return com[:2], (dcm - com[:2]) * OMEGA


def test_in_double_support_the_next_swing_lifts_now_and_lands_where_the_lipm_needs_it():
    """Double support 2.0-3.0 s, the right foot lifts next (at 3.0 s). With the DCM 2 cm beyond the right sole's
    outer edge, the double support cannot hold it: the right foot lifts now (2.5 s) for a swing of at most 0.5 s.
    The lateral error is more than 5 cm beyond the ankle (half the half width, 18 mm) and would need
    excess e^{omega 0.5} (9x), out of the 12 cm outward reach of a step taken sooner: it lands as soon as allowed
    (0.2 s, since the excess already exceeds 12 cm / e^{omega 0.2}), at 2.7 s, moved the full 12 cm outward."""
    plan = _plan()
    adapter = StepAdapter(StepAdapterSettings(step_sooner=True, **ARMED), plan, SOLE)
    assert plan.footsteps[1].foot == 1 and plan.footsteps[1].lift_s == pytest.approx(3.0)
    com, velocity = _dcm_beyond_the_right_sole(plan, 2.5, 0.02)
    error = adapter.dcm_error(2.5, com, velocity)
    assert -error[1] - 0.018 > 0.12 / math.exp(OMEGA * 0.2) and abs(error[0]) < 0.04  # no forward move
    assert adapter.update(2.5, com, velocity)
    step = plan.footsteps[1]
    assert (step.lift_s, step.land_s) == pytest.approx((2.5, 2.7))
    assert plan.adapted_m[1] == pytest.approx([0.0, -0.12]) and not plan.adapted_m[0].any()
    assert not plan.in_contact(1, 2.6) and plan.in_contact(1, 2.71) and plan.in_contact(0, 2.6)
    assert plan.foot(1, 2.7).position_m[:2] == pytest.approx(plan.footsteps[1].target_xy_m + [0.0, -0.12])
    assert adapter.steps_sooner == 1


def test_in_double_support_a_dcm_the_feet_still_hold_takes_no_step():
    plan = _plan()
    adapter = StepAdapter(StepAdapterSettings(step_sooner=True, **ARMED), plan, SOLE)
    com, velocity = _dcm_beyond_the_right_sole(plan, 2.5, -0.01)  # 1 cm inside the outer edge
    assert np.hypot(*adapter.dcm_error(2.5, com, velocity)) > 0.05  # far off the plan, but held
    assert not adapter.update(2.5, com, velocity) and plan.footsteps[1].lift_s == pytest.approx(3.0)


def test_late_in_a_swing_the_next_swing_lifts_after_the_shortest_double_support():
    """At 80 % of the left swing (lands at 2.0 s), the DCM beyond the right sole: the right foot's swing (planned
    3.0-4.0 s) is taken at 2.0 + 0.1 s, for 0.5 s."""
    plan = _plan()
    adapter = StepAdapter(StepAdapterSettings(step_sooner=True, **ARMED), plan, SOLE)
    assert adapter.update(1.8, *_dcm_beyond_the_right_sole(plan, 1.8, 0.02))
    assert (plan.footsteps[1].lift_s, plan.footsteps[1].land_s) == pytest.approx((2.1, 2.6))
    assert plan.footsteps[0].land_s == pytest.approx(2.0) and plan.in_contact(1, 2.05) and not plan.in_contact(1, 2.2)


def test_no_step_sooner_that_would_lift_the_foot_the_dcm_falls_over():
    """The DCM beyond the left sole in double support while the right foot lifts next: lifting it would leave the
    robot on the foot it falls over (it cannot cross), so nothing moves."""
    plan = _plan()
    adapter = StepAdapter(StepAdapterSettings(step_sooner=True, **ARMED), plan, SOLE)
    com, velocity = plan.com(2.5)
    left_xy, _ = plan.contact_xy_yaw(0, 2.5)
    dcm = np.array([left_xy[0], left_xy[1] + SOLE[1] + 0.02])
    assert not adapter.update(2.5, com[:2], (dcm - com[:2]) * OMEGA)
    assert plan.footsteps[1].lift_s == pytest.approx(3.0) and not plan.reference_shifts


@pytest.mark.parametrize("field, value", [("dcm_error_threshold_m", -0.01), ("ankle_fraction", 1.5),
                                          ("max_outward_shift_m", float("nan")), ("freeze_fraction", -0.1),
                                          ("disturbance_sole_fraction", -0.05), ("armed_s", 0.0),
                                          ("early_swing_s", float("inf"))])
def test_bad_settings_are_refused(field, value):
    with pytest.raises(ConfigurationError, match=field):
        StepAdapterSettings(**{field: value})


@pytest.mark.parametrize("trajectory, duration_s, error_alone_steps",
                         [("forward", 3.0, False), ("walk-0.3", 4.0, True)])
def test_an_undisturbed_walk_is_bit_identical_with_the_adapter_on(icub, trajectory, duration_s, error_alone_steps):
    """No push arms the adapter. On walk-0.3 the DCM error to the plan alone (the trigger off) would step: its
    lower layers' nominal tracking error exceeds the 3 cm the adapter acts on (7 cm over 20 s)."""
    from walktune import Gains, simulate
    from walktune.control.walking_controller import ControllerSettings

    def walk(settings: StepAdapterSettings | None):  # noqa: ANN202
        result = simulate(icub, Gains.default(), trajectory, duration_s,
                          settings=ControllerSettings(step_adapter=settings))
        return result.success, result.walked_time_s, result.mean_torque_norm_nm, result.distance_m

    off, on = walk(None), walk(StepAdapterSettings())
    assert on[0] and on == off
    assert (walk(StepAdapterSettings(disturbance_sole_fraction=0.0)) != off) == error_alone_steps
