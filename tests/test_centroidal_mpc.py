"""Centroidal MPC: physical properties of the solutions, with the real solvers (no mocks)."""

from __future__ import annotations

import numpy as np
import pytest

from walktune.control.centroidal_mpc import (
    DEFAULT_CORNER_OFFSETS_M,
    GRAVITY_MPS2,
    CentroidalMPC,
    CentroidalState,
    ContactSchedule,
    MpcFailure,
    MpcSettings,
    MpcWeights,
)
from walktune.errors import ConfigurationError
from walktune.gains import Gains

MASS_KG = 33.0
WEIGHT_N = MASS_KG * GRAVITY_MPS2
N = 12
DT_S = 0.1
HEIGHT_M = 0.53
LEFT_M = np.array([0.0, 0.1, 0.0])
RIGHT_M = np.array([0.0, -0.1, 0.0])


def make_mpc(solver: str = "osqp", **weights) -> CentroidalMPC:
    return CentroidalMPC(MASS_KG, DEFAULT_CORNER_OFFSETS_M, MpcSettings(solver=solver), MpcWeights(**weights))


def at_rest(com_m) -> tuple[CentroidalState, np.ndarray, np.ndarray]:
    com = np.asarray(com_m, float)
    return CentroidalState(com, np.zeros(3), np.zeros(3)), np.tile(com, (N + 1, 1)), np.zeros((N + 1, 3))


def solve_repeatedly(mpc, state, c_ref, v_ref, schedule, times=3):
    """The same problem a few times, as the receding horizon would at rest (lets the linearisation settle)."""
    for _ in range(times):
        sol = mpc.solve(state, c_ref, v_ref, schedule)
    return sol


def swing_then_land_schedule(landing_knot: int) -> ContactSchedule:
    """Left foot in stance; the right foot swings and lands (adjustable) at ``landing_knot`` 0.2 m ahead."""
    active = np.ones((N, 2), bool)
    active[:landing_knot, 1] = False
    position = np.zeros((N, 2, 3))
    position[:, 0] = LEFT_M
    position[:, 1] = RIGHT_M + [0.2, 0.0, 0.0]
    adjustable = np.zeros((N, 2), bool)
    adjustable[landing_knot:, 1] = True
    return ContactSchedule(active, position, np.zeros((N, 2)), adjustable)


def test_static_double_support_follows_the_lever_rule():
    left, right = np.array([0.05, 0.1, 0.0]), np.array([-0.05, -0.1, 0.0])
    share_left = 0.65
    com = share_left * left + (1 - share_left) * right + [0.0, 0.0, HEIGHT_M]
    schedule = ContactSchedule.fixed(N, left, right)
    sol = solve_repeatedly(make_mpc(), *at_rest(com), schedule)
    feet = sol.foot_forces_n  # (2, 3)
    total = feet.sum(axis=0)
    assert total[2] == pytest.approx(WEIGHT_N, rel=0.01)
    assert np.abs(total[:2]).max() < 0.01 * WEIGHT_N
    assert feet[0, 2] / total[2] == pytest.approx(share_left, abs=0.01)
    # moment balance: the centre of pressure of all corners lies under the CoM
    corners = sol.corner_positions_m[0]
    cop = (corners[..., :2] * sol.forces_n[0][..., 2:3]).sum(axis=(0, 1)) / sol.forces_n[0][..., 2].sum()
    np.testing.assert_allclose(cop, com[:2], atol=2e-3)


def test_foot_not_in_contact_gets_zero_force():
    schedule = ContactSchedule.fixed(N, LEFT_M, RIGHT_M, active=(True, False))
    sol = solve_repeatedly(make_mpc(), *at_rest(LEFT_M + [0.0, 0.0, HEIGHT_M]), schedule)
    assert np.abs(sol.forces_n[:, 1]).max() < 1e-6
    assert sol.foot_forces_n[0, 2] == pytest.approx(WEIGHT_N, rel=0.01)


def test_friction_cone_and_normal_force_bounds_hold_at_every_knot():
    mpc = make_mpc()
    state = CentroidalState([0.0, 0.0, HEIGHT_M], [0.0, 0.3, 0.0], [0.0, 0.0, 0.0])  # lateral push
    c_ref = np.tile([0.0, 0.0, HEIGHT_M], (N + 1, 1))
    sol = mpc.solve(state, c_ref, np.zeros((N + 1, 3)), swing_then_land_schedule(6))
    f = sol.forces_n
    mu, tol = mpc.settings.friction_coefficient, 1e-3 * mpc.qp.f_nom
    assert f[..., 2].min() > -tol
    assert f[..., 2].max() < mpc.qp.fz_max_n + tol
    # inner pyramid: each tangential component within mu / sqrt(2) of the normal force (feet have yaw 0 here)
    assert (np.abs(f[..., :2]) - mu / np.sqrt(2) * f[..., 2:3]).max() < tol
    assert np.linalg.norm(f[..., :2], axis=-1).max() > 1.0  # the push needs tangential force, so the test bites


def test_reference_moving_forward_pushes_forward():
    schedule = ContactSchedule.fixed(N, LEFT_M, RIGHT_M)
    state, _, _ = at_rest([0.0, 0.0, HEIGHT_M])
    t = DT_S * np.arange(N + 1)
    speed = 0.2  # m/s, reached over the horizon
    c_ref = np.column_stack([0.5 * speed * t**2 / t[-1], np.zeros(N + 1), np.full(N + 1, HEIGHT_M)])
    v_ref = np.column_stack([speed * t / t[-1], np.zeros(N + 1), np.zeros(N + 1)])
    sol = make_mpc().solve(state, c_ref, v_ref, schedule)
    net = sol.foot_forces_n.sum(axis=0)
    assert net[0] > 1.0
    assert abs(net[1]) < 0.2 * net[0]
    assert sol.com_m[-1, 0] > 0.05


def test_contact_position_weight_is_live():
    state = CentroidalState([0.0, 0.08, HEIGHT_M], [0.15, -0.25, 0.0], [0.0, 0.0, 0.0])
    c_ref = np.tile([0.1, 0.0, HEIGHT_M], (N + 1, 1))
    schedule = swing_then_land_schedule(4)
    offsets = {}
    for w in (10.0, 150.0):
        sol = make_mpc(w_contact_position=w).solve(state, c_ref, np.zeros((N + 1, 3)), schedule)
        offsets[w] = sol.foothold_offset_m
    assert np.abs(offsets[10.0][1]).max() > 2e-3  # the landing foot moves
    assert np.linalg.norm(offsets[150.0][1]) < 0.5 * np.linalg.norm(offsets[10.0][1])
    np.testing.assert_array_equal(offsets[10.0][0], 0.0)  # the stance foot is fixed
    box = MpcSettings().foothold_box_m
    assert np.all(np.abs(offsets[10.0][1]) <= np.asarray(box) + 1e-6)


def test_weights_from_default_gains_build_and_solve():
    weights = MpcWeights.from_gains(Gains.default())
    assert weights.w_linear_momentum_z == Gains.default().w_linear_momentum_z
    mpc = CentroidalMPC(MASS_KG, DEFAULT_CORNER_OFFSETS_M, MpcSettings(), weights)
    sol = mpc.solve(*at_rest([0.0, 0.0, HEIGHT_M]), ContactSchedule.fixed(N, LEFT_M, RIGHT_M))
    assert sol.forces_n.shape == (N, 2, 4, 3) and sol.com_m.shape == (N + 1, 3)
    assert sol.status == "solved"


def test_prediction_matches_integrating_the_planned_forces():
    """CoM and velocity are integrated exactly for piecewise-constant forces (zero-order hold)."""
    state = CentroidalState([0.0, 0.02, HEIGHT_M], [0.1, 0.0, 0.0], [0.0, 0.0, 0.0])
    c_ref = np.tile([0.05, 0.0, HEIGHT_M], (N + 1, 1))
    sol = make_mpc().solve(state, c_ref, np.zeros((N + 1, 3)), ContactSchedule.fixed(N, LEFT_M, RIGHT_M))
    c, v = state.com_m.copy(), state.com_velocity_mps.copy()
    g = np.array([0.0, 0.0, -GRAVITY_MPS2])
    for k in range(N):
        a = g + sol.forces_n[k].sum(axis=(0, 1)) / MASS_KG
        c, v = c + DT_S * v + 0.5 * DT_S**2 * a, v + DT_S * a
    # to the solver's equality tolerance (OSQP eps_abs on the scaled rows)
    np.testing.assert_allclose(sol.com_m[-1], c, atol=1e-4)
    np.testing.assert_allclose(sol.com_velocity_mps[-1], v, atol=1e-4)


def test_bad_inputs_and_unsolved_problems_raise_mpc_failure():
    mpc = make_mpc()
    state, c_ref, v_ref = at_rest([0.0, 0.0, HEIGHT_M])
    schedule = ContactSchedule.fixed(N, LEFT_M, RIGHT_M)
    with pytest.raises(MpcFailure, match="NaN") as info:
        mpc.solve(CentroidalState([np.nan, 0.0, HEIGHT_M], [0, 0, 0]), c_ref, v_ref, schedule)
    assert info.value.status == "invalid input"
    with pytest.raises(MpcFailure, match="shape"):
        mpc.solve(state, c_ref[:-1], v_ref, schedule)
    with pytest.raises(MpcFailure, match="adjustable"):
        ContactSchedule(np.zeros((N, 2), bool), np.zeros((N, 2, 3)), np.zeros((N, 2)), np.ones((N, 2), bool))
    starved = CentroidalMPC(MASS_KG, DEFAULT_CORNER_OFFSETS_M,
                            MpcSettings(max_iterations=1, accept_inaccurate=False), MpcWeights())
    with pytest.raises(MpcFailure) as info:
        starved.solve(state, c_ref, v_ref, swing_then_land_schedule(3))
    assert "maximum iterations" in info.value.status
    with pytest.raises(ConfigurationError):
        MpcSettings(friction_coefficient=-0.1)


def test_osqp_and_piqp_agree():
    state = CentroidalState([0.0, 0.05, HEIGHT_M], [0.1, -0.1, 0.0], [0.0, 0.0, 0.0])
    c_ref = np.tile([0.05, 0.0, HEIGHT_M], (N + 1, 1))
    schedule = swing_then_land_schedule(5)
    a = make_mpc("osqp").solve(state, c_ref, np.zeros((N + 1, 3)), schedule)
    b = make_mpc("piqp").solve(state, c_ref, np.zeros((N + 1, 3)), schedule)
    np.testing.assert_allclose(a.foot_forces_n, b.foot_forces_n, atol=0.5)  # N
    np.testing.assert_allclose(a.com_m, b.com_m, atol=1e-4)


def test_qp_agrees_with_the_exact_nonlinear_problem_in_double_support():
    from walktune.control.centroidal_mpc_nlp import solve_nlp

    mpc = make_mpc("piqp")
    left, right = np.array([0.1, 0.1, 0.0]), np.array([-0.1, -0.1, 0.0])
    schedule = ContactSchedule.fixed(N, left, right)
    speed = np.array([0.1, 0.05, 0.0])

    def references(t0):
        t = t0 + DT_S * np.arange(N + 1)
        return np.array([-0.05, -0.03, HEIGHT_M]) + t[:, None] * speed, np.tile(speed, (N + 1, 1))

    state = CentroidalState([-0.06, -0.02, HEIGHT_M], [0.2, 0.1, 0.0], [0.0, 0.0, 0.0])
    for i in range(3):  # receding horizon: the linearisation point is the previous plan shifted one knot
        sol = mpc.solve(state, *references(i * DT_S), schedule)
        state = CentroidalState(sol.com_m[1], sol.com_velocity_mps[1], sol.angular_momentum[1])
    c_ref, v_ref = references(3 * DT_S)
    c_bar, f_bar, delta_bar = mpc.linearisation_point(state, c_ref, schedule)
    u_prev = mpc._previous.forces_n[0].reshape(-1) / mpc.qp.f_nom
    qp = mpc.solve(state, c_ref, v_ref, schedule)
    nlp = solve_nlp(mpc.qp, state, c_ref, v_ref, schedule, u_prev, c_bar, f_bar, delta_bar)
    # tolerance: the linearisation error of the lever arm, measured 1.7 N here and 0.5-1.5 N on the benchmark walk
    np.testing.assert_allclose(qp.foot_forces_n, nlp.foot_forces_n, atol=3.0)
    np.testing.assert_allclose(qp.com_m, nlp.com_m, atol=1e-3)


@pytest.fixture(scope="module")
def walk_qps(icub):
    """The QPs the MPC solves during a real 4 s forward walk (the first lift-off and landing included)."""
    import copy

    import walktune as w
    from walktune.control import mpc_qp_backends

    recorded = []
    original = mpc_qp_backends.OsqpBackend.solve

    def recording(self, data):
        recorded.append(copy.deepcopy(data))
        return original(self, data)

    mpc_qp_backends.OsqpBackend.solve = recording
    try:
        assert w.simulate(icub, Gains.default(), "forward", 4.0).success
    finally:
        mpc_qp_backends.OsqpBackend.solve = original
    return recorded


def test_osqp_speed_ups_keep_the_solutions(walk_qps):
    """The product back-end (fixed constraint types + shifted warm start) against plain OSQP updates on
    the QPs of a real 4 s walk: the first lift-off and landing switch constraint types, the forces agree."""
    import copy

    from walktune.control import mpc_qp_backends

    recorded = walk_qps
    b0 = recorded[0].n_eq + recorded[0].n_friction
    pinned = [tuple(d.l[b0:] == d.u[b0:]) for d in recorded]
    assert len(set(pinned)) > 2  # the contact pattern changes within the horizon
    product = mpc_qp_backends.OsqpBackend(MpcSettings())
    plain = mpc_qp_backends.OsqpBackend(MpcSettings(), fixed_types=False, shifted_warm_start=False)
    for data in recorded:
        a, b = product.solve(copy.deepcopy(data)), plain.solve(copy.deepcopy(data))
        assert a.ok and b.ok
        np.testing.assert_allclose(a.x[:24].reshape(2, 4, 3).sum(axis=1), b.x[:24].reshape(2, 4, 3).sum(axis=1),
                                   atol=0.05)  # in units of the nominal corner force (about 2 N)
        in_air = data.u[b0:b0 + 8].reshape(2, 4) == 0  # knot 0's corners with a zero normal-force bound
        np.testing.assert_allclose(a.x[:24].reshape(2, 4, 3)[in_air], 0.0, atol=1e-3)


def test_osqp_compiled_solver_object_path_equals_the_public_interface(walk_qps, monkeypatch):
    """The back-end updates and solves through ``osqp.OSQP``'s compiled object (skipping the wrapper's
    bookkeeping); where that object is missing it uses the public ``update``/``warm_start``/``solve``.
    Both must give the same iterates, bit for bit, on a real walk's QPs: if a new osqp release changed
    what the private object does, this fails instead of the walks silently changing."""
    import copy

    from walktune.control import mpc_qp_backends

    direct = mpc_qp_backends.OsqpBackend(MpcSettings())
    direct.solve(copy.deepcopy(walk_qps[0]))
    assert direct._core is not None, "osqp's compiled solver object was not found: the fast path is unused"
    monkeypatch.setattr(mpc_qp_backends, "_osqp_core", lambda solver: None)
    public = mpc_qp_backends.OsqpBackend(MpcSettings())
    public.solve(copy.deepcopy(walk_qps[0]))
    assert public._core is None
    for data in walk_qps[1:]:
        a, b = direct.solve(copy.deepcopy(data)), public.solve(copy.deepcopy(data))
        assert a.ok and b.ok and a.iterations == b.iterations
        np.testing.assert_array_equal(a.x, b.x)


def test_mpcs_sharing_a_cached_constraint_layout_do_not_disturb_each_other():
    """Every MPC of a mass and settings takes its constraint pattern from one per-process cache: two of them
    solving in turn (different weights, different problems) give what each gives alone."""
    state, c_ref, v_ref = at_rest([0.0, 0.0, HEIGHT_M])
    moving = c_ref + np.linspace(0.0, 0.05, N + 1)[:, None] * [1.0, 0.0, 0.0]
    double = ContactSchedule.fixed(N, LEFT_M, RIGHT_M)
    landing = swing_then_land_schedule(4)
    alone = [make_mpc().solve(state, c_ref, v_ref, double).forces_n,
             make_mpc(w_force=5.0).solve(state, moving, v_ref, landing).forces_n]
    first, second = make_mpc(), make_mpc(w_force=5.0)
    in_turn = [first.solve(state, c_ref, v_ref, double).forces_n,
               second.solve(state, moving, v_ref, landing).forces_n]
    assert not np.allclose(alone[0], alone[1])  # the two problems differ
    for lone, shared in zip(alone, in_turn):
        np.testing.assert_array_equal(lone, shared)
    # a third, built after both solved, starts from the same pattern values as the first did
    np.testing.assert_array_equal(make_mpc().solve(state, c_ref, v_ref, double).forces_n, alone[0])
