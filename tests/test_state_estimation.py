"""The centroidal estimator and the leg-odometry CoM against cases derivable by hand."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from walktune.control.state_estimator import EstimatorSettings, LipmEstimator
from walktune.robot.builder import GRAVITY_MPS2
from walktune.simulation.measurements import leg_odometry_com, measure

DT = 0.01


def test_lipm_transition_is_the_exact_pendulum():
    """c(t) = p + (c0 - p) cosh(wt) + v0/w sinh(wt) for a ZMP p held constant."""
    estimator = LipmEstimator(0.53, GRAVITY_MPS2, DT)
    w = estimator.omega_per_s
    c0, v0, p = 0.01, -0.02, 0.03
    state = np.array([c0, v0, p])
    for _ in range(50):
        state = estimator.transition @ state
    t = 50 * DT
    assert state[0] == pytest.approx(p + (c0 - p) * math.cosh(w * t) + v0 / w * math.sinh(w * t), abs=1e-12)
    assert state[1] == pytest.approx((c0 - p) * w * math.sinh(w * t) + v0 * math.cosh(w * t), abs=1e-12)


def test_exact_lipm_measurements_give_the_true_velocity():
    """Fed a pendulum's exact CoM and ZMP, the filter's velocity (never measured) converges to the truth."""
    estimator = LipmEstimator(0.53, GRAVITY_MPS2, DT)
    w = estimator.omega_per_s
    p = np.array([0.02, -0.01])
    truth = lambda t: (p + np.array([0.0, 0.03]) * math.cosh(w * t) + np.array([0.05, 0.0]) / w * math.sinh(w * t),  # noqa: E731
                       np.array([0.0, 0.03]) * w * math.sinh(w * t) + np.array([0.05, 0.0]) * math.cosh(w * t))
    estimator.reset(np.zeros(2) + p, p)  # wrong initial velocity (zero) and position
    for k in range(1, 80):
        c, v = truth(k * DT)
        estimate = estimator.step(np.array([*c, 0.5]), p)
    c, v = truth(79 * DT)
    np.testing.assert_allclose(estimate.com_velocity_xy_mps, v, atol=2e-3)
    np.testing.assert_allclose(estimate.com_xy_m, c, atol=2e-4)
    np.testing.assert_allclose(estimate.zmp_xy_m, p, atol=2e-3)


def test_static_robot_with_noisy_sensors_converges_to_its_com(icub):
    """iCub standing in MuJoCo, its CoM read with 5 mm and its ZMP with 10 mm of white noise: after 1 s the
    filtered CoM's RMS error (over the next 2 s) is what the filter's stationary covariance predicts (within
    30 %), well below the raw 5 mm; so is its velocity's (the true one is zero)."""
    rng = np.random.default_rng(3)
    data = icub.new_data()
    estimator = LipmEstimator(float(data.subtree_com[0][2]), GRAVITY_MPS2, DT,
                              EstimatorSettings(com_noise_m=0.005, zmp_noise_m=0.01))
    errors, speeds = [], []
    for tick in range(300):
        mujoco.mj_step(icub.model, data, nstep=5)
        m = measure(icub, data, centroidal=False)
        noisy_com = m.com_m + np.array([*rng.normal(0.0, 0.005, 2), 0.0])
        noisy_zmp = m.zmp_m + rng.normal(0.0, 0.01, 2)
        estimate = estimator.step(noisy_com, noisy_zmp)
        if tick >= 100:
            errors.append(np.subtract(estimate.com_xy_m, data.subtree_com[0][:2]))
            speeds.append(estimate.com_velocity_xy_mps)
    rms = float(np.sqrt(np.mean(np.square(errors))))
    predicted = math.sqrt(estimator.posterior_covariance["both"][0, 0])
    assert predicted < 0.004
    assert 0.7 * predicted < rms < 1.3 * predicted
    speed_rms = float(np.sqrt(np.mean(np.square(speeds))))  # the true velocity is ~0
    assert speed_rms < 1.3 * math.sqrt(estimator.posterior_covariance["both"][1, 1])


def test_leg_odometry_does_not_see_a_rigid_tilt_about_the_foot(icub):
    """Rolling the whole standing robot 4 degrees about its left foot's outer edge moves the true CoM by
    about 3.7 cm; leg odometry (encoders, loaded foot assumed flat) reads the untilted CoM."""
    data = icub.new_data()
    flat_com = data.subtree_com[0].copy()
    site = icub.foot_site_ids[0]
    edge = data.site_xpos[site] + np.array([0.0, 0.036, 0.0])
    angle = math.radians(4.0)
    rotation = np.array([[1, 0, 0], [0, math.cos(angle), -math.sin(angle)], [0, math.sin(angle), math.cos(angle)]])
    base = data.qpos[:3].copy()
    data.qpos[:3] = edge + rotation @ (base - edge)
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, rotation.reshape(-1))
    mujoco.mju_mulQuat(data.qpos[3:7], quat, data.qpos[3:7].copy())
    mujoco.mj_kinematics(icub.model, data)
    mujoco.mj_comPos(icub.model, data)
    assert np.linalg.norm(data.subtree_com[0][:2] - flat_com[:2]) > 0.03
    # the tilted foot stands on its edge, so its sole is not at z = 0 any more; odometry puts it back flat
    odometry = leg_odometry_com(icub, data, [300.0, 0.0])
    shift = np.array([*(data.site_xpos[site][:2] - icub.new_data().site_xpos[site][:2]), 0.0])
    np.testing.assert_allclose(odometry[:2], (flat_com + shift)[:2], atol=1e-9)
    assert odometry[2] == pytest.approx(flat_com[2], abs=1e-3)


def test_com_offset_stage_keeps_the_slow_offset_and_drops_the_fast_lag():
    """Measured = commanded + 1 cm (a sag) + a 5 Hz, 5 mm oscillation (a body mode): the fused CoM settles at
    commanded + 1 cm and passes the oscillation attenuated by about 1 / (2 pi f tau) = 1/31 for tau = 1 s."""
    estimator = LipmEstimator(0.53, GRAVITY_MPS2, DT, EstimatorSettings(com_offset_time_s=1.0))
    fused = []
    for k in range(1000):
        t = k * DT
        commanded = np.array([0.1 * t, 0.0])
        measured = commanded + np.array([0.01, 0.0]) + np.array([0.0, 0.005 * math.sin(2 * math.pi * 5 * t)])
        fused.append(estimator.fuse_commanded(measured, commanded) - commanded)
    fused = np.array(fused)
    np.testing.assert_allclose(fused[-100:, 0], 0.01, atol=1e-6)
    assert np.abs(fused[-200:, 1]).max() < 0.005 / 20


def test_anchoring_moves_com_and_zmp_by_the_loaded_feet_offsets():
    """Left foot (300 N) really 4 cm ahead of the model's, right foot (100 N) 2 cm to the left: the CoM and ZMP
    move by -(300 * (4, 0) + 100 * (0, 2)) / 400 = (-3, -0.5) cm."""
    from walktune.control.measurement import Measurement, anchored

    real = np.array([[0.04, 0.07], [0.0, -0.05]])
    model = np.array([[0.0, 0.07], [0.0, -0.07]])
    m = Measurement(0.0, np.array([0.1, 0.0, 0.5]), np.zeros(3), np.zeros(3), np.array([0.05, 0.01]),
                    np.array([[0.0, 0.0, 300.0], [0.0, 0.0, 100.0]]), feet_xy_m=real)
    out = anchored(m, model)
    np.testing.assert_allclose(out.com_m, [0.07, -0.005, 0.5])
    np.testing.assert_allclose(out.zmp_m, [0.02, 0.005])
    np.testing.assert_allclose(out.feet_xy_m, model)


def test_measurement_replaced_is_dataclasses_replace():
    import dataclasses

    from walktune.control.measurement import Measurement

    measurement = Measurement(0.5, np.array([0.1, 0.0, 0.5]), np.zeros(3), np.ones(3), None, np.zeros((2, 3)),
                              torso_height_m=0.7)
    changed = measurement.replaced(com_m=np.array([0.2, 0.0, 0.5]), zmp_m=np.array([0.01, 0.0]))
    expected = dataclasses.replace(measurement, com_m=np.array([0.2, 0.0, 0.5]), zmp_m=np.array([0.01, 0.0]))
    for field in dataclasses.fields(Measurement):
        np.testing.assert_array_equal(getattr(changed, field.name), getattr(expected, field.name))
    assert measurement.com_m[0] == 0.1 and measurement.zmp_m is None  # the original is unchanged
    with pytest.raises(dataclasses.FrozenInstanceError):
        changed.time_s = 1.0  # type: ignore[misc]
