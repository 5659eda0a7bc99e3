"""The real robot's error model: reproducible draws, and each kind changes what it says it changes (real MuJoCo iCub)."""

import math

import mujoco
import numpy as np
import pytest

from walktune import Gains, simulate
from walktune.simulation.error_model import REAL_ROBOT
from walktune.simulation.measurements import measure
from walktune.simulation.perturbations import KINDS, Perturbation, PerturbationSpec, trial_seed
from walktune.tasks import plan_trials
from walktune.validation.verdict import VERDICT_STREAM, Verdict, verdict_seeds

NEW_KINDS = ("encoder", "ft", "imu", "actuation", "com_offset", "joint_friction", "joint_damping", "stiffness", "tilt")


def _draw(robot, text, seed=3):
    return Perturbation.draw(text, robot, "walk-0.3", 20.0, seed)


def test_the_named_model_is_the_documented_sizes_and_keeps_the_old_streams(icub):
    spec = PerturbationSpec.parse("real")
    assert spec == PerturbationSpec.parse(REAL_ROBOT) and set(spec.kinds) == set(KINDS) - {"noise"}
    assert KINDS[:5] == ("mass", "friction", "latency", "noise", "push")  # stored draws of the first five stand
    old = _draw(icub, "mass=0.1,push=40")
    new = _draw(icub, "mass=0.1,push=40,tilt=0.01,encoder=0.001")
    np.testing.assert_array_equal(old.mass_scale, new.mass_scale)
    np.testing.assert_array_equal(old.push_force_n, new.push_force_n)


def test_draws_are_reproducible_and_each_kind_has_its_own_stream(icub):
    a, b = _draw(icub, "real"), _draw(icub, "real")
    assert a.describe() == b.describe()
    assert _draw(icub, "real", seed=4).describe() != a.describe()
    for kind in NEW_KINDS:
        alone = _draw(icub, PerturbationSpec.parse("real").only(kind))
        assert alone.describe() == {k: v for k, v in alone.describe().items()}  # printable
        for name in ("com_offset_m", "joint_friction_nm", "joint_damping_nms", "stiffness_scale", "tilt_rad",
                     "imu_bias_rad"):
            if getattr(alone, name) is not None:
                np.testing.assert_array_equal(getattr(alone, name), getattr(a, name))
        assert alone.actuation_delay_s == (a.actuation_delay_s if kind == "actuation" else 0.0)


def test_model_kinds_change_their_parameters_of_a_copy_only(icub):
    nominal = icub.model
    before = {n: np.array(getattr(nominal, n)) for n in ("body_ipos", "body_mass", "dof_frictionloss", "dof_damping",
                                                         "actuator_gainprm", "actuator_biasprm")}
    p = _draw(icub, "com_offset=0.01,joint_friction=0.3,joint_damping=0.3,stiffness=0.2,tilt=0.01")
    model = p.apply_model(icub)
    assert model is not nominal
    for name, value in before.items():
        np.testing.assert_array_equal(getattr(nominal, name), value)
    shift = model.body_ipos - nominal.body_ipos
    assert np.all(np.abs(shift) <= 0.01 + 1e-12) and np.abs(shift[1:]).max() > 0.005 and not shift[0].any()
    np.testing.assert_array_equal(model.body_mass, nominal.body_mass)
    dofs = icub.dof_indices
    assert np.all((0.15 <= model.dof_frictionloss[dofs]) & (model.dof_frictionloss[dofs] <= 0.45))
    assert np.all((0.15 <= model.dof_damping[dofs] - nominal.dof_damping[dofs])
                  & (model.dof_damping[dofs] - nominal.dof_damping[dofs] <= 0.45))
    assert not model.dof_frictionloss[:6].any()  # the free base has no joint friction
    act = icub.actuator_indices
    ratio = model.actuator_gainprm[act, 0] / nominal.actuator_gainprm[act, 0]
    assert np.all((0.8 <= ratio) & (ratio <= 1.2)) and ratio.std() > 0.01
    np.testing.assert_allclose(model.actuator_biasprm[act, 1], -model.actuator_gainprm[act, 0])
    g = model.opt.gravity
    assert math.isclose(np.linalg.norm(g), 9.81, rel_tol=1e-9)
    tilt = math.acos(-g[2] / np.linalg.norm(g))
    assert math.isclose(tilt, float(np.linalg.norm(p.tilt_rad)), rel_tol=1e-6) and 0 < tilt <= 0.01


def _standing(robot, text):
    """A drawn perturbation, its plant and the robot standing in it."""
    p = _draw(robot, text)
    model = p.apply_model(robot)
    data = mujoco.MjData(model)
    data.qpos[:] = robot.stance_qpos
    mujoco.mj_forward(model, data)
    return p, model, data


def test_encoder_noise_moves_the_joints_the_sensors_read_and_nothing_else(icub):
    p, model, data = _standing(icub, "encoder=0.002")
    errors = []
    for _ in range(200):
        sensed = p.sensing_data(model, data)
        errors.append(sensed.qpos[icub.qpos_indices] - data.qpos[icub.qpos_indices])
        np.testing.assert_array_equal(sensed.qpos[:7], data.qpos[:7])  # the base is not an encoder
        np.testing.assert_array_equal(sensed.sensordata, data.sensordata)
    assert math.isclose(float(np.std(errors)), 0.002, rel_tol=0.05)
    # the leg odometry's CoM moves with the encoders (a few mm from 2 mrad), not the true state
    com_error = measure(icub, p.sensing_data(model, data)).com_m - measure(icub, data).com_m
    assert 1e-5 < np.linalg.norm(com_error) < 0.02


def test_ft_noise_corrupts_the_foot_wrenches_only(icub):
    p, model, data = _standing(icub, "ft=0.5")
    ft = icub.ft_sensor_indices
    forces = []
    for _ in range(300):
        sensed = p.sensing_data(model, data)
        np.testing.assert_array_equal(sensed.qpos, data.qpos)
        delta = (sensed.sensordata - data.sensordata)[ft].reshape(2, 2, 3)  # foot, force/torque, axis
        forces.append(delta[:, 0])
        assert np.abs(delta[:, 1]).max() < 0.5 * 0.02 * 6
    assert math.isclose(float(np.std(forces)), 0.5, rel_tol=0.06)


def test_imu_error_rotates_the_orientation_by_about_its_size(icub):
    p, model, data = _standing(icub, "imu=0.005")
    true = measure(icub, data)
    angles = []
    for _ in range(100):
        sensed = p.corrupt(true, 0.0)
        np.testing.assert_array_equal(sensed.com_m, true.com_m)
        relative = sensed.torso_rotation @ true.torso_rotation.T
        angles.append(math.acos(min(1.0, (np.trace(relative) - 1) / 2)))
    assert 0.0005 < np.mean(angles) < 0.005 * math.sqrt(3) * 2


def test_actuation_delay_holds_back_the_commands_by_its_draw(icub):
    p = _draw(icub, "actuation=0.03", seed=11)
    p.apply_model(icub)
    d_ticks = p.actuation_delay_s / 0.01
    out = [float(p.command(np.array([float(k)]), k * 0.01)[0]) for k in range(20)]
    # a ramp of one unit per tick arrives d ticks late (the oldest held at the start)
    assert out[0] == 0.0
    np.testing.assert_allclose(out[10:], np.arange(10, 20) - d_ticks, atol=1e-9)


def test_the_error_model_changes_a_walk_and_each_draw_repeats(icub):
    p = _draw(icub, "real", seed=5)
    a = simulate(icub, Gains.default(), "walk-0.3", 2.5, perturbation=p)
    b = simulate(icub, Gains.default(), "walk-0.3", 2.5, perturbation=p)
    nominal = simulate(icub, Gains.default(), "walk-0.3", 2.5)
    assert a.mean_torque_norm_nm == b.mean_torque_norm_nm and a.com_tracking_rms_m == b.com_tracking_rms_m
    assert a.mean_torque_norm_nm != nominal.mean_torque_norm_nm


def test_the_verdict_draws_are_none_a_tune_uses():
    tune_seeds = {t.seed for seed in range(3) for t in plan_trials(["walk-0.4"], 100, seed)}
    validate_seeds = {trial_seed(seed, j) for seed in range(3) for j in range(100)}
    verdict = set(verdict_seeds(100, 0))
    assert len(verdict) == 100 and not verdict & tune_seeds and not verdict & validate_seeds
    assert verdict_seeds(20, 0) == [trial_seed(0, j, VERDICT_STREAM) for j in range(20)]


@pytest.mark.parametrize("field, value", [("trials", 0), ("best_walked", 21), ("perturb", "gravity=1"),
                                          ("trajectories", []), ("default_walked", True), ("best_gains", [1.0, "x"]),
                                          ("best_gains", [float("nan")]), ("reused", True)])
def test_a_stored_verdict_is_checked(field, value):
    good = Verdict(20, str(PerturbationSpec.parse("real")), 0, ("walk-0.4",), 17, 0, 19.1, 3.4, (1.0, 2.5)).to_dict()
    assert Verdict.from_dict(good).robust and Verdict.from_dict(good).best_gains == (1.0, 2.5)
    older = {k: v for k, v in good.items() if k != "best_gains"}  # stored before the judged gains were kept
    assert Verdict.from_dict(older).best_gains == ()
    with pytest.raises(Exception, match="verdict"):
        Verdict.from_dict({**good, field: value})


@pytest.mark.parametrize("best, default, says", [(19, 12, ()), (12, 3, ("not robust",)),
                                                 (17, 19, ("default gains walk more",)),
                                                 (9, 14, ("not robust", "default gains walk more"))])
def test_the_verdict_warns_when_the_best_is_fragile_or_loses_to_the_defaults(best, default, says):
    verdict = Verdict(20, str(PerturbationSpec.parse("real")), 0, ("walk-0.4",), best, default, 19.0, 18.0)
    warning = verdict.warning()
    if not says:
        assert warning is None
        return
    assert all(text in warning for text in says) and warning.count("warning:") == len(says)
    assert f"{best}/20" in warning
