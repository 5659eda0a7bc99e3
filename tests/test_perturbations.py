"""Perturbations really change the plant or the signal, and nothing else (real MuJoCo iCub)."""

import math

import mujoco
import numpy as np
import pytest

from walktune import Gains, simulate
from walktune.control.measurement import Measurement
from walktune.errors import ConfigurationError, WalktuneError
from walktune.simulation.perturbations import (
    KINDS,
    ROBUST_STREAM,
    Perturbation,
    PerturbationSpec,
    combine_results,
    robust_episode,
    trial_seed,
)
from walktune.simulation.result import EpisodeResult, Failure
from walktune.validation import wilson_interval

SPEC = "mass=0.1,friction=0.3,latency=0.01,noise=0.01,push=40"


def test_spec_parses_and_prints():
    spec = PerturbationSpec.parse(SPEC)
    assert spec == PerturbationSpec(mass=0.1, friction=0.3, latency=0.01, noise=0.01, push=40)
    assert spec.kinds == KINDS[:5] and str(spec) == SPEC
    assert PerturbationSpec.parse(" push = 40 , mass=0.05 ").kinds == ("mass", "push")
    assert PerturbationSpec.parse("none").is_nominal and PerturbationSpec.parse("").is_nominal
    assert spec.only("push") == PerturbationSpec(push=40)


@pytest.mark.parametrize(
    "text, message",
    [
        ("mass=-0.1", "must be >= 0"),
        ("gravity=1", "unknown perturbation 'gravity'"),
        ("mass", "KEY=VALUE"),
        ("mass=abc", "must be a number"),
        ("mass=0.1,mass=0.2", "given twice"),
        ("mass=nan", "finite"),
        ("mass=1.5", "too large"),
        ("mass=0.1;push=3", "must be a number"),
        ("push=40,,", "KEY=VALUE"),
    ],
)
def test_bad_specs_raise(text, message):
    with pytest.raises(ConfigurationError, match=message):
        PerturbationSpec.parse(text)
    assert issubclass(ConfigurationError, WalktuneError)  # the CLI turns it into exit 2


def test_draws_are_seeded_and_shared_between_kinds(icub):
    a = Perturbation.draw(SPEC, icub, "curved", None, 3)
    b = Perturbation.draw(SPEC, icub, "curved", None, 3)
    c = Perturbation.draw(SPEC, icub, "curved", None, 4)
    assert a.describe() == b.describe() and a.describe() != c.describe()
    # Common random numbers: a kind alone draws what it draws in the combined spec.
    mass_only = Perturbation.draw("mass=0.1", icub, "curved", None, 3)
    push_only = Perturbation.draw("push=40", icub, "curved", None, 3)
    np.testing.assert_array_equal(mass_only.mass_scale, a.mass_scale)
    np.testing.assert_array_equal(push_only.push_force_n, a.push_force_n)
    assert push_only.push_start_s == a.push_start_s and mass_only.push_force_n is None
    # Sizes are respected: masses within +-10 %, push of exactly 40 N, horizontal, during the walk.
    assert np.all(np.abs(a.mass_scale - 1) <= 0.1) and a.mass_scale[0] == 1
    assert abs(a.friction_scale - 1) <= 0.3 and 0 <= a.latency_s <= 0.01
    assert np.linalg.norm(a.push_force_n) == pytest.approx(40) and a.push_force_n[2] == 0
    assert 1.0 <= a.push_start_s <= 16.0 and a.push_body == "chest"
    assert len({trial_seed(0, 1), trial_seed(0, 2), trial_seed(1, 1), trial_seed(0, 1, ROBUST_STREAM)}) == 4


def test_model_errors_change_a_copy_only(icub):
    nominal_mass = icub.model.body_mass.copy()
    nominal_friction = icub.model.geom_friction.copy()
    p = Perturbation.draw("mass=0.1,friction=0.3", icub, "forward", None, 0)
    plant = p.apply_model(icub)
    assert plant is not icub.model
    np.testing.assert_array_equal(icub.model.body_mass, nominal_mass)  # the nominal model untouched
    np.testing.assert_array_equal(icub.model.geom_friction, nominal_friction)
    np.testing.assert_allclose(plant.body_mass, nominal_mass * p.mass_scale)
    assert np.abs(plant.body_mass - nominal_mass).max() > 0.01
    assert plant.body_subtreemass[0] != pytest.approx(icub.model.body_subtreemass[0], abs=1e-6)  # recomputed
    np.testing.assert_allclose(plant.geom_friction, nominal_friction * p.friction_scale)
    assert p.friction_scale != 1.0
    # Honest physics otherwise: same gravity, same torque limits, base still free.
    np.testing.assert_array_equal(plant.actuator_forcerange, icub.model.actuator_forcerange)
    np.testing.assert_array_equal(plant.opt.gravity, icub.model.opt.gravity)
    assert plant.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE and plant.neq == 0
    # Sensing-only perturbations leave the plant the nominal model itself.
    assert Perturbation.draw("latency=0.01,noise=0.01", icub, "forward", None, 0).apply_model(icub) is icub.model


def _measurement(t: float, x: float) -> Measurement:
    return Measurement(
        time_s=t, com_m=np.array([x, 0.0, 0.5]), com_velocity_mps=np.zeros(3), angular_momentum=np.zeros(3),
        zmp_m=np.array([x, 0.0]), foot_forces_n=np.array([[0, 0, 160.0], [0, 0, 160.0]]),
        torso_rotation=np.eye(3), torso_height_m=0.7, pelvis_rotation=np.eye(3),
    )


@pytest.mark.parametrize("latency", [0.01, 0.015, 0.03])
def test_latency_delays_the_stream_by_the_stated_amount(icub, latency):
    p = Perturbation(spec=PerturbationSpec(latency=latency), seed=0, latency_s=latency)
    p.apply_model(icub)
    out = []
    for tick in range(20):
        t = round(tick * 0.01, 9)
        out.append(p.corrupt(_measurement(t, x=t), t))  # the signal is the time itself
    for tick in range(5, 20):
        t = tick * 0.01
        assert out[tick].time_s == pytest.approx(t)  # the clock is not delayed
        assert out[tick].com_m[0] == pytest.approx(t - latency, abs=1e-12)
        assert out[tick].zmp_m[0] == pytest.approx(t - latency, abs=1e-12)
    assert out[0].com_m[0] == 0.0  # before the history exists, the oldest sample is held


def test_noise_corrupts_the_signal_with_the_stated_std(icub):
    p = Perturbation(spec=PerturbationSpec(noise=0.01), seed=0, noise_std=0.01, noise_seed=5)
    p.apply_model(icub)
    clean = _measurement(1.0, 0.1)
    samples = [p.corrupt(clean, 1.0) for _ in range(2000)]
    com = np.array([s.com_m for s in samples])
    assert np.std(com[:, 0]) == pytest.approx(0.01, rel=0.1) and abs(np.mean(com[:, 0]) - 0.1) < 0.001
    zmp = np.array([s.zmp_m for s in samples])
    assert np.std(zmp[:, 1]) == pytest.approx(0.01, rel=0.1)
    forces = np.array([s.foot_forces_n for s in samples])
    assert np.std(forces[:, 0, 2]) == pytest.approx(0.01 * icub.mass_kg * 9.81, rel=0.1)
    rotation = samples[0].torso_rotation
    np.testing.assert_allclose(rotation @ rotation.T, np.eye(3), atol=1e-12)
    assert not np.allclose(rotation, np.eye(3))
    np.testing.assert_array_equal(clean.com_m, [0.1, 0.0, 0.5])  # the input is not modified
    # Re-starting the episode replays the same noise.
    p.apply_model(icub)
    np.testing.assert_array_equal(p.corrupt(clean, 1.0).com_m, samples[0].com_m)


def test_push_is_applied_only_in_its_window(icub):
    p = Perturbation(spec=PerturbationSpec(push=40), seed=0, push_force_n=np.array([0.0, 40.0, 0.0]),
                     push_start_s=1.0, push_body="chest")
    p.apply_model(icub)
    data = mujoco.MjData(icub.model)
    applied = []
    for tick in range(150):
        p.before_step(data, round(tick * 0.01, 9))
        applied.append(data.xfrc_applied[icub.torso_body_id, 1])
    applied = np.array(applied)
    assert np.all(applied[100:110] == 40.0) and np.all(applied[:100] == 0) and np.all(applied[110:] == 0)
    assert np.count_nonzero(data.xfrc_applied) == 0


def test_a_shorter_push_keeps_its_draw_and_lasts_its_ticks(icub):
    """150 N for 0.05 s: same direction and (window allowing) start as the 0.1 s draw, five ticks of force."""
    short = Perturbation.draw("push=150", icub, "forward", seed=3, push_duration_s=0.05)
    usual = Perturbation.draw("push=150", icub, "forward", seed=3)
    assert usual.push_duration_s == 0.1 and short.push_duration_s == 0.05
    assert np.array_equal(short.push_force_n, usual.push_force_n)
    assert abs(short.push_start_s - usual.push_start_s) <= 0.05 + 1e-9  # the window ends 0.05 s later
    short.apply_model(icub)
    data = mujoco.MjData(icub.model)
    ticks = 0
    for tick in range(2000):
        short.before_step(data, round(tick * 0.01, 9))
        ticks += bool(data.xfrc_applied[icub.torso_body_id, :3].any())
    assert ticks == 5


@pytest.mark.parametrize("duration", [0.0, 0.015, 1.5, -0.1, float("nan"), True, "0.05"])
def test_bad_push_durations_are_refused(icub, duration):
    with pytest.raises(ConfigurationError, match="push duration"):
        Perturbation.draw("push=100", icub, "forward", seed=0, push_duration_s=duration)


def test_a_push_changes_the_trajectory_and_a_nominal_perturbation_changes_nothing(icub):
    gains = Gains.default()
    nominal = simulate(icub, gains, "standing", duration_s=2.5, log_signals=True)
    same = simulate(icub, gains, "standing", duration_s=2.5, log_signals=True,
                    perturbation=Perturbation.draw("none", icub, "standing", 2.5, 0))
    assert same.mean_torque_norm_nm == nominal.mean_torque_norm_nm
    np.testing.assert_array_equal(same.signals["qpos"], nominal.signals["qpos"])
    push = Perturbation(spec=PerturbationSpec(push=40), seed=0, push_force_n=np.array([0.0, 40.0, 0.0]),
                        push_start_s=1.0, push_body="chest")
    pushed = simulate(icub, gains, "standing", duration_s=2.5, log_signals=True, perturbation=push)
    before = slice(0, 99)
    np.testing.assert_array_equal(pushed.signals["base_m"][before], nominal.signals["base_m"][before])
    sway = np.abs(pushed.signals["com_m"][:, 1] - nominal.signals["com_m"][:, 1]).max()
    assert sway > 0.002, sway  # 4 N s on 33 kg: the CoM is knocked sideways
    assert "com_sensed_m" in pushed.signals and "com_sensed_m" not in nominal.signals


def test_robust_episode_is_deterministic_and_averages(icub):
    gains = Gains.default()
    a = robust_episode(icub, gains, "standing", 1.5, "mass=0.1,noise=0.002", trials=2, seed=7)
    b = robust_episode(icub, gains, "standing", 1.5, "mass=0.1,noise=0.002", trials=2, seed=7)
    assert a.to_dict() | {"wall_time_s": 0} == b.to_dict() | {"wall_time_s": 0}
    assert a.success and a.walked_time_s == 1.5
    singles = [simulate(icub, gains, "standing", 1.5,
                        perturbation=Perturbation.draw("mass=0.1,noise=0.002", icub, "standing", 1.5, trial_seed(7, j, ROBUST_STREAM)))
               for j in range(2)]
    assert a.mean_torque_norm_nm == pytest.approx(np.mean([s.mean_torque_norm_nm for s in singles]))
    with pytest.raises(ConfigurationError, match=r"trials \(K\)"):
        robust_episode(icub, gains, "standing", 1.0, "mass=0.1", trials=0)


def _result(success, walked, torque, failure=Failure.NONE):
    return EpisodeResult(success, walked, 20.0, failure, 0.3, torque, 1.0, failure_detail="x" if not success else "")


def test_combine_results_means_and_flags_any_fall():
    combined = combine_results([_result(True, 20.0, 20.0), _result(False, 10.0, 30.0, Failure.TORSO_TILTED)])
    assert not combined.success and combined.walked_time_s == 15.0 and combined.mean_torque_norm_nm == 25.0
    assert combined.failure is Failure.TORSO_TILTED and combined.failure_detail.startswith("1/2")
    assert combine_results([_result(True, 20.0, 20.0)] * 3).success
    low, high = wilson_interval(10, 10)
    assert high == 1.0 and 0.6 < low < 0.75 and math.isclose(sum(wilson_interval(5, 10)), 1.0)
