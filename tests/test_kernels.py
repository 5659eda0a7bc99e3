"""Every compiled kernel equals its Python twin on the inputs a real walk gives it.

A numba kernel's ``py_func`` is the function as Python runs it (what ``NUMBA_DISABLE_JIT=1`` runs). A
short pushed walk is walked with every kernel wrapped to keep copies of its first calls' arguments; each
call is then replayed through ``py_func`` and must give the same return value and the same in-place
writes (arrays, and the arrays inside named records). Kernels called only from other kernels (``INNER``) are
compared the same way on the calls their callers' twins make. The kernels' formulas themselves are tested
against independent numpy references in ``test_zmp.py`` (ZMP), ``test_whole_body_qp.py`` (the QP assembly),
``test_planner.py`` (contacts, CoM) and here (the estimator's low-pass and Kalman step).
"""

from __future__ import annotations

import contextlib
import copy
import importlib
import os
import pkgutil
import subprocess
import sys
import types
from pathlib import Path

import numba
import numpy as np
import pytest

from walktune import Gains, load_robot, simulate
from walktune.simulation.perturbations import Perturbation

KERNEL_MODULES = (
    "walktune.control.centroidal_mpc_kernels", "walktune.control.state_estimator_kernels",
    "walktune.control.whole_body_qp_kernels", "walktune.planning.plan_kernels",
    "walktune.simulation.episode_kernels", "walktune.simulation.sensing_kernels",
)
CALLS_KEPT = 3  # per kernel: the first calls of a walk (the Python twins are slow)
# Parts of a kernel's return that are not defined on a given call (``read_sensors``: no ZMP without a loaded foot)
# Kernels a walk calls only from inside other kernels: replayed as Python within their callers' twins
INNER = {"walktune.control.state_estimator_kernels." + n for n in ("_low_pass", "fuse_commanded", "lipm_step")} | {
    "walktune.simulation.sensing_kernels." + n for n in ("foot_wrenches_world", "leg_odometry")} | {
    "walktune.control.whole_body_qp_kernels._rotation_error"}
UNDEFINED = {"walktune.simulation.sensing_kernels.read_sensors": lambda result: () if result[3] else (2,)}


def _is_kernel(value, module: str) -> bool:
    """A compiled kernel, or under ``NUMBA_DISABLE_JIT=1`` the plain function it then is."""
    if isinstance(value, numba.core.registry.CPUDispatcher):
        return True
    return numba.config.DISABLE_JIT and isinstance(value, types.FunctionType) and value.__module__ == module


def kernels() -> dict:
    out = {}
    for name in KERNEL_MODULES:
        module = importlib.import_module(name)
        out |= {f"{name}.{k}": v for k, v in vars(module).items() if _is_kernel(v, name)}
    return out


def _copy(value):
    return value.copy() if isinstance(value, np.ndarray) else copy.deepcopy(value)


def _assert_same(a, b, where: str, undefined: tuple[int, ...] = ()) -> None:
    if isinstance(a, tuple):
        assert isinstance(b, tuple) and len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            if i not in undefined:
                _assert_same(x, y, f"{where}[{i}]")
    elif a is None:
        assert b is None, where
    else:
        np.testing.assert_allclose(np.asarray(b, dtype=float), np.asarray(a, dtype=float), rtol=1e-12, atol=1e-12,
                                   err_msg=where)


@pytest.fixture(scope="module")
def recorded() -> dict[str, list]:
    """kernel -> [(arguments before, arguments after, return value)] of its first calls in a pushed walk."""
    found = kernels()
    calls: dict[str, list] = {name: [] for name in found}
    patched = []

    def recording(name, kernel):
        def call(*args):
            before = [_copy(a) for a in args]
            result = kernel(*args)
            if len(calls[name]) < CALLS_KEPT:
                calls[name].append((before, [_copy(a) for a in args], _copy(result)))
            return result
        return call

    wrappers = {id(kernel): recording(name, kernel) for name, kernel in found.items()}
    for package in ("walktune.control", "walktune.planning", "walktune.simulation"):  # the lazily imported too
        for info in pkgutil.iter_modules(importlib.import_module(package).__path__, package + "."):
            importlib.import_module(info.name)
    for module in [m for n, m in sys.modules.items() if n.startswith("walktune.") and m is not None]:
        for attribute, value in list(vars(module).items()):
            if id(value) in wrappers and module.__name__ not in KERNEL_MODULES:
                patched.append((module, attribute, value))
                setattr(module, attribute, wrappers[id(value)])
    try:
        robot = load_robot("icub")
        push = Perturbation.draw("push=120,noise=0.003,latency=0.02", robot, "walk-0.2", duration_s=1.5, seed=1)
        simulate(robot, Gains.default(), "walk-0.2", 1.5, perturbation=push)
    finally:
        for module, attribute, value in patched:
            setattr(module, attribute, value)
    return calls


@contextlib.contextmanager
def python_twins():
    """Every kernel as Python for the duration (a kernel's ``py_func`` then calls the others' too), as under
    ``NUMBA_DISABLE_JIT=1``."""
    saved = []
    for name in KERNEL_MODULES:
        module = importlib.import_module(name)
        for attribute, value in list(vars(module).items()):
            if _is_kernel(value, name):
                saved.append((module, attribute, value))
                setattr(module, attribute, getattr(value, "py_func", value))
    try:
        yield
    finally:
        for module, attribute, value in saved:
            setattr(module, attribute, value)


def test_a_walk_calls_every_kernel(recorded) -> None:
    """Each kernel is called from Python during the walk, or from inside one that is (``INNER``)."""
    assert sorted(name for name, calls in recorded.items() if not calls) == sorted(INNER)


@pytest.mark.parametrize("name", sorted(set(kernels()) - INNER))
def test_the_compiled_kernel_equals_its_python_twin(recorded, name: str) -> None:
    kernel = kernels()[name]
    assert recorded[name], f"{name} was not called"
    for before, after, result in recorded[name]:
        arguments = [_copy(a) for a in before]
        with python_twins():
            twin = getattr(kernel, "py_func", kernel)(*arguments)
        _assert_same(result, twin, f"{name} return", UNDEFINED.get(name, lambda r: ())(result))
        for i, (expected, got) in enumerate(zip(after, arguments)):
            if isinstance(expected, (np.ndarray, tuple)):  # an array, or a named record of arrays
                _assert_same(expected, got, f"{name} argument {i} written in place")


def test_every_inner_kernel_equals_its_python_twin(recorded) -> None:
    """The kernels only other kernels call: while their callers' twins replay the walk's calls, each inner call
    runs compiled and as Python on copies of the same arguments, with the same returns and in-place writes."""
    found = kernels()
    checked: dict[str, int] = {name: 0 for name in INNER}

    def checking(name, kernel):
        def call(*args):
            copies = [_copy(a) for a in args]
            result = kernel(*args)
            twin = getattr(kernel, "py_func", kernel)(*copies)
            _assert_same(result, twin, f"{name} return")
            for i, (got, expected) in enumerate(zip(copies, args)):
                if isinstance(expected, (np.ndarray, tuple)):
                    _assert_same(expected, got, f"{name} argument {i} written in place")
            checked[name] += 1
            return result
        return call

    with python_twins():
        for name in INNER:
            module_name, attribute = name.rsplit(".", 1)
            setattr(importlib.import_module(module_name), attribute, checking(name, found[name]))
        try:
            for name in sorted(set(found) - INNER):
                for before, _, _ in recorded[name]:
                    getattr(found[name], "py_func", found[name])(*[_copy(a) for a in before])
        finally:
            for name in INNER:
                module_name, attribute = name.rsplit(".", 1)
                setattr(importlib.import_module(module_name), attribute, found[name])
    if not numba.config.DISABLE_JIT:
        assert all(checked.values()), f"inner kernels never called: {[n for n, k in checked.items() if not k]}"


def test_the_estimator_step_is_the_kalman_formula() -> None:
    """``lipm_step`` and ``fuse_commanded`` against the textbook formulas in numpy: prediction x- = A x + (0, 0,
    shift), correction x = x- + K (z - H x-); a low-pass y += blend (u - y) set by its first input."""
    from walktune.control.state_estimator import LipmEstimator
    from walktune.control.state_estimator_kernels import EstimatorState, fuse_commanded, lipm_step

    estimator = LipmEstimator(com_height_m=0.5, gravity_mps2=9.81, dt_s=0.01)
    constants = estimator._constants
    rng = np.random.default_rng(3)
    state = EstimatorState.empty()
    x = None
    for tick in range(40):
        com, zmp, shift = rng.normal(0, 0.05, 2), rng.normal(0, 0.05, 2), rng.normal(0, 0.002, 2)
        has_zmp = tick % 3 != 0
        lipm_step(state, constants, *com, has_zmp, *(zmp if has_zmp else (0.0, 0.0)), *shift)
        if x is None:
            x = np.vstack([com, np.zeros(2), zmp if has_zmp else com])
        predicted = constants.transition @ x + np.vstack([np.zeros((2, 2)), shift])
        innovation = np.vstack([com - predicted[0], (zmp - predicted[2]) if has_zmp else np.zeros(2)])
        x = predicted + (constants.gains_both if has_zmp else constants.gains_com) @ innovation
        np.testing.assert_allclose(state.lipm, x, rtol=0, atol=1e-12)
    lagged = offset = None
    for _ in range(20):
        measured, commanded = rng.normal(0, 0.05, 2), rng.normal(0, 0.05, 2)
        fused = np.array(fuse_commanded(state, constants, *measured, *commanded))
        lagged = commanded if lagged is None else lagged + constants.lag_blend * (commanded - lagged)
        offset = measured - lagged if offset is None else offset + constants.offset_blend * (measured - lagged - offset)
        np.testing.assert_allclose(fused, commanded + offset, rtol=0, atol=1e-15)
        np.testing.assert_allclose(state.lagged_commanded_com.xy, lagged, rtol=0, atol=1e-15)


WALK = """
import walktune
from walktune.simulation.perturbations import Perturbation
robot = walktune.load_robot("icub")
push = Perturbation.draw("push=120,noise=0.003,latency=0.02", robot, "walk-0.2", duration_s=1.5, seed=1)
r = walktune.simulate(robot, walktune.Gains.default(), "walk-0.2", 1.5, perturbation=push)
print(repr((r.walked_time_s, r.mean_torque_norm_nm, r.com_tracking_rms_m, r.distance_m)))
"""


def test_a_walk_with_every_kernel_as_python_is_bit_identical() -> None:
    """``NUMBA_DISABLE_JIT=1`` turns each kernel into its Python twin: the walk's figures do not move a bit."""
    src = str(Path(__file__).resolve().parents[1] / "src")

    def walk(disable_jit: str) -> str:
        env = {**os.environ, "PYTHONPATH": src, "NUMBA_DISABLE_JIT": disable_jit}
        return subprocess.run([sys.executable, "-c", WALK], env=env, capture_output=True, text=True, check=True,
                              timeout=600).stdout.strip()

    compiled, python = walk("0"), walk("1")
    assert compiled == python and compiled.startswith("(1.5, ")

