"""ergoCub from a model the user supplies (issue 6).

The model is not shipped with walktune. These tests read the copy at ``../shared/models/ergoCub``
(next to the repository) or the folder named by WALKTUNE_ERGOCUB_MODEL, and skip the tests that need
it, with the reason, when neither exists. The error tests need no model files.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from walktune import Gains, load_trajectory, simulate
from walktune.errors import RobotModelError
from walktune.robot import load_robot
from walktune.robot.builder import GRAVITY_MPS2, build_robot
from walktune.robot.profile import load_builtin_profile
from walktune.robot.urdf_source import resolve_urdf_path

SHARED_ERGOCUB = Path(__file__).resolve().parents[2] / "shared" / "models" / "ergoCub"


def _find_urdf() -> Path:
    """WALKTUNE_ERGOCUB_MODEL (any form walktune accepts) if set, else the shared copy."""
    given = os.environ.get("WALKTUNE_ERGOCUB_MODEL")
    if given:
        try:
            return resolve_urdf_path(load_builtin_profile("ergocub"), given)[0]
        except RobotModelError:
            return Path(given)
    return SHARED_ERGOCUB / "robots" / "ergoCubSN000" / "model.urdf"


URDF = _find_urdf()
URDF_MASS_KG = 56.714  # sum of the <mass> of every link of ergoCubSN000/model.urdf

needs_model = pytest.mark.skipif(
    not URDF.is_file(),
    reason=f"no ergoCub model: {URDF} does not exist (walktune does not ship ergoCub; "
    "put a copy at ../shared/models/ergoCub or set WALKTUNE_ERGOCUB_MODEL)",
)


@pytest.fixture(scope="module")
def ergocub():
    if not URDF.is_file():
        pytest.skip(f"no ergoCub model at {URDF}")
    return load_robot("ergocub", str(URDF))


def _profile():
    return load_builtin_profile("ergocub")


# --- loading ---------------------------------------------------------------------------------


@needs_model
def test_loads_with_a_floating_base_and_the_23_joints(ergocub, icub):
    m = ergocub.model
    assert m.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE
    assert m.body_weldid[ergocub.pelvis_body_id] != 0  # not welded to the world
    assert m.neq == 0 and not np.any(m.body_gravcomp)
    np.testing.assert_allclose(m.opt.gravity, [0, 0, -9.81])
    assert m.nu == ergocub.n_joints == 23
    assert ergocub.joint_names == icub.joint_names  # the same 23 names as iCub
    # Only the 23 controlled joints move: neck, wrists, fingers and camera_tilt are locked.
    assert m.njnt == 1 + 23
    assert np.all(m.actuator_forcelimited[ergocub.actuator_indices])
    np.testing.assert_allclose(ergocub.effort_limit_nm, 100.0)  # the URDF's 50000 is a placeholder
    assert np.all(ergocub.velocity_limit_radps < 100)  # so is its 120 rad/s


@needs_model
def test_mass_matches_the_urdf_and_inertias_are_valid(ergocub):
    assert ergocub.mass_kg == pytest.approx(URDF_MASS_KG, abs=0.05)
    # l_lower_leg's singular inertia was clipped: every body's principal inertia is positive.
    moving = ergocub.model.body_mass > 0
    assert np.all(ergocub.model.body_inertia[moving] > 0)


@needs_model
def test_stance_is_the_documented_one(ergocub):
    data = ergocub.new_data()
    assert data.qpos[2] == pytest.approx(0.739, abs=1e-3)  # root_link height in stance
    np.testing.assert_allclose(data.qpos[3:7], [1, 0, 0, 0], atol=1e-9)  # root_link is x forward
    feet = data.site_xpos[ergocub.foot_site_ids]  # flat, the CoM above them: test_robot_contract.py
    assert feet[0, 1] - feet[1, 1] == pytest.approx(0.16, abs=1e-6)
    assert 0.68 < data.subtree_com[0][2] < 0.72
    # The box is the footprint of the two foot plates: 0.236 x 0.100 m.
    assert ergocub.foot_half_extent_m == pytest.approx((0.118, 0.05))


@needs_model
def test_foot_sensors_see_the_whole_foot(ergocub):
    from walktune.simulation.measurements import foot_wrenches

    data = ergocub.new_data()
    mujoco.mj_step(ergocub.model, data, nstep=500)
    _, forces, _ = foot_wrenches(ergocub, data)
    # The sensor sits on ankle_2, above both foot plates: it sees the weight less ankle_2 and the plates.
    ft_bodies = ergocub.model.site_bodyid[ergocub.ft_site_ids]
    below = ergocub.model.body_subtreemass[ft_bodies]
    assert below == pytest.approx([1.984, 1.984], abs=0.01)
    assert forces[:, 2].sum() == pytest.approx((ergocub.mass_kg - below.sum()) * GRAVITY_MPS2, rel=0.01)
    assert forces[0, 2] == pytest.approx(forces[1, 2], rel=0.05)


@needs_model
@pytest.mark.parametrize("which", ["robot folder", "ergoCub folder", "folder holding ergoCub"])
def test_a_folder_finds_the_urdf(which):
    folder = {"robot folder": URDF.parent, "ergoCub folder": URDF.parents[2], "folder holding ergoCub": URDF.parents[3]}
    urdf, roots = resolve_urdf_path(_profile(), folder[which])
    assert urdf.resolve() == URDF.resolve()
    assert (roots["ergoCub"] / "meshes").is_dir()


@needs_model
def test_the_environment_variable_gives_the_model(monkeypatch):
    monkeypatch.setenv("WALKTUNE_ERGOCUB_MODEL", str(URDF.parents[2]))
    urdf, _ = resolve_urdf_path(_profile(), None)
    assert urdf.resolve() == URDF.resolve()


@needs_model
def test_a_urdf_outside_its_package_folder_needs_rru_additional_paths(tmp_path, monkeypatch):
    copy = tmp_path / "model.urdf"  # a temporary copy, outside any folder named ergoCub
    shutil.copy(URDF, copy)
    monkeypatch.delenv("RRU_ADDITIONAL_PATHS", raising=False)
    with pytest.raises(RobotModelError, match="mesh file .* not found; .*RRU_ADDITIONAL_PATHS"):
        build_robot(_profile(), copy)
    monkeypatch.setenv("RRU_ADDITIONAL_PATHS", str(URDF.parents[3]))
    robot = build_robot(_profile(), copy)
    assert robot.mass_kg == pytest.approx(URDF_MASS_KG, abs=0.05)


# --- standing and walking ---------------------------------------------------------------------


@needs_model
def test_stands_still(ergocub):
    result = simulate(ergocub, Gains.default(), "standing", duration_s=3.0)
    assert result.success, result.failure_detail
    assert result.distance_m < 0.005


@needs_model
def test_default_gains_walk_a_short_forward_trajectory(ergocub):
    result = simulate(ergocub, Gains.default(), "forward", duration_s=6.0, log_signals=True)
    assert result.success, result.failure_detail
    s = result.signals
    t, fz = s["time_s"], s["foot_forces_n"][:, [2, 5]]
    weight = (ergocub.mass_kg - 2 * 1.984) * GRAVITY_MPS2  # what the two ankle sensors can see
    left_swing, right_swing = (t > 1.2) & (t < 1.8), (t > 3.2) & (t < 3.8)
    assert np.all(fz[left_swing, 0] < 15) and fz[left_swing, 1].mean() > 0.9 * weight
    assert np.all(fz[right_swing, 1] < 15) and fz[right_swing, 0].mean() > 0.9 * weight
    left = s["left_foot_m"]
    assert left[int(4.5 / 0.01), 0] - left[0, 0] == pytest.approx(0.05, abs=0.01)  # first half stride
    assert left[:, 2].max() == pytest.approx(0.03, abs=0.01)  # swing height
    assert np.abs(s["com_m"][:, :2] - s["com_ref_m"][:, :2]).max() < 0.03
    assert np.all(np.abs(s["joint_torques_nm"]) <= ergocub.effort_limit_nm + 1e-6)
    assert result.distance_m > 0.05


@needs_model
@pytest.mark.slow
def test_default_gains_walk_the_20_s_forward_trajectory(ergocub):
    result = simulate(ergocub, Gains.default(), "forward")
    assert result.success and result.walked_time_s == 20.0, result.failure_detail
    assert result.distance_m == pytest.approx(0.35, abs=0.03)


# --- errors (no model files needed) -----------------------------------------------------------


def test_the_undisturbed_fast_walk_never_arms_the_step_adapter(ergocub):
    """ergoCub's lower layers lag more than iCub's: its undisturbed walk-0.3 moves the DCM error by 6.35 cm
    within 0.1 s in its first step (at 2.3 s), which a 5.5 cm trigger took for a push, stepped on and fell at
    4.6 s. The trigger is a share of the sole (8.1 cm on ergoCub's 0.118 m half length), so the walk is
    bit-identical with the adapter on and off."""
    from walktune.control.walking_controller import ControllerSettings

    def walk(settings):  # noqa: ANN001, ANN202
        result = simulate(ergocub, Gains.default(), "walk-0.3", 4.0, settings=settings)
        return result.success, result.walked_time_s, result.mean_torque_norm_nm, result.distance_m

    on = walk(ControllerSettings())
    assert on[0] and on == walk(ControllerSettings(step_adapter=None))


def test_the_default_controller_does_not_step_on_ergocub(ergocub):
    """ergoCub's profile switches push stepping off: at the edge of its undisturbed envelope the adapter armed and
    walked 76 of 120 gaits instead of 83 (0.3 s swings, 0.1 s double support, 0.24 m strides: 20 s off, a fall at
    13.1 s on). A walk without settings is the walk with the adapter off; explicit settings still turn it on (a
    300 N push arms it: since the swing moves over 90 % of its time, the undisturbed walk no longer does)."""
    from walktune.control.walking_controller import ControllerSettings
    from walktune.simulation.perturbations import Perturbation

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    from envelope import Gait

    spec = Gait(0.3, 0.1, 0.24).trajectory(load_trajectory("forward"), 17.0)
    push = Perturbation.draw("push=300", ergocub, spec, 14.0, 1)

    def walk(settings):  # noqa: ANN001, ANN202
        result = simulate(ergocub, Gains.default(), spec, 14.0, settings=settings, perturbation=push)
        return result.success, result.walked_time_s, result.mean_torque_norm_nm

    assert ControllerSettings.for_robot(ergocub).step_adapter is None
    default = walk(None)
    assert default == walk(ControllerSettings(step_adapter=None))
    assert walk(ControllerSettings()) != default  # explicitly on: it arms and steps


def test_no_model_given_is_a_clear_error(monkeypatch):
    monkeypatch.delenv("WALKTUNE_ERGOCUB_MODEL", raising=False)
    with pytest.raises(RobotModelError, match="not shipped with walktune.*--robot-model PATH or set WALKTUNE_ERGOCUB_MODEL"):
        build_robot(_profile(), None)


@pytest.mark.parametrize(
    "content, name, message",
    [
        (None, "missing/model.urdf", "does not exist"),
        ("just some text, not XML\n", "model.urdf", "cannot parse URDF"),
        ("<mujoco model='x'/>", "model.urdf", "is not a URDF"),
        ("hello\n", "notes.txt", "is not a .urdf file"),
        ("<mujoco model='x'/>", "muj_model.xml", "MJCF models are not supported"),
        ("<robot name='tiny'><link name='root_link'/></robot>", "model.urdf", "lacks controlled joints"),
        ("", "", "the model path is empty"),
    ],
)
def test_unusable_models_are_clear_errors(tmp_path, content, name, message):
    path = tmp_path / name
    if content is not None and name:
        path.write_text(content)
    with pytest.raises(RobotModelError, match=message):
        build_robot(_profile(), str(path) if name else "")


def test_a_folder_without_a_urdf_is_a_clear_error(tmp_path):
    (tmp_path / "readme.txt").write_text("no robot here\n")
    with pytest.raises(RobotModelError, match="no model.urdf found under"):
        build_robot(_profile(), tmp_path)


def _cli(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    full_env = {k: v for k, v in os.environ.items() if not k.startswith("WALKTUNE_")} | (env or {})
    return subprocess.run([sys.executable, "-m", "walktune", *args], capture_output=True, text=True,
                          timeout=120, env=full_env)


@pytest.mark.parametrize(
    "extra, message",
    [
        ([], "not shipped with walktune"),
        (["--robot-model", "/no/such/ergoCub/model.urdf"], "does not exist"),
    ],
)
def test_cli_exits_2_with_one_line_for_a_missing_model(extra, message):
    proc = _cli("evaluate", "default", "--robot", "ergocub", *extra)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and "Traceback" not in proc.stderr


@needs_model
def test_cli_evaluates_ergocub():
    proc = _cli("evaluate", "--robot", "ergocub", "--robot-model", str(URDF), "--duration", "2", "--json")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["robot"] == "ergocub" and out["success"] is True and out["walked_time_s"] == 2.0
