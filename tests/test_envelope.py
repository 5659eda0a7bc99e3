"""The controller's envelope on iCub with the default gains: floors, model errors, pushes, noise, speed.

Each case is a full 20 s walk; the thresholds are the Envelope issue's (README, Envelope).
"""

from __future__ import annotations

import copy

import mujoco
import numpy as np
import pytest

from walktune import Gains, load_trajectory, simulate
from walktune.control.step_adapter import StepAdapterSettings
from walktune.control.walking_controller import ControllerSettings
from walktune.errors import InvalidGainsError
from walktune.gains import tuned_gains_names
from walktune.simulation.perturbations import Perturbation

pytestmark = pytest.mark.slow


class _PlantMassError:
    """The plant's bodies heavier or lighter than the controller's model (which stays nominal)."""

    def __init__(self, body_names: tuple[str, ...], factor: float) -> None:
        self.body_names, self.factor = body_names, factor

    def apply_model(self, robot):  # noqa: ANN001, ANN201
        model = copy.deepcopy(robot.model)
        for name in self.body_names:
            body = model.body(name).id
            model.body_mass[body] *= self.factor
            model.body_inertia[body] *= self.factor
        mujoco.mj_setConst(model, mujoco.MjData(model))
        return model

    def corrupt(self, measurement, t):  # noqa: ANN001, ANN201
        return measurement

    def before_step(self, data, t) -> None:  # noqa: ANN001
        pass


@pytest.mark.parametrize("factor", [0.3, 0.5, 0.7, 1.0, 1.3, 1.6, 2.0])
def test_the_paper_walk_on_floors_from_ice_to_rubber(icub, factor):
    """Every geom's friction scaled, plant and controller alike (the controller never reads friction)."""
    model = icub.model
    nominal = model.geom_friction.copy()
    try:
        model.geom_friction[:] = nominal * factor
        result = simulate(icub, Gains.default(), "forward")
    finally:
        model.geom_friction[:] = nominal
    assert result.success, f"friction x{factor}: {result.failure_detail} at {result.walked_time_s} s"


@pytest.mark.parametrize(("bodies", "factor"), [
    (("torso_1", "torso_2", "chest"), 1.2),
    (("torso_1", "torso_2", "chest"), 0.8),
    (tuple(f"{side}_{part}" for side in "lr" for part in ("shoulder_1", "shoulder_2", "shoulder_3", "upper_arm",
                                                         "elbow_1", "forearm", "wrist_1", "hand")), 1.5),
])
def test_mass_errors_the_controller_does_not_know(icub, bodies, factor):
    result = simulate(icub, Gains.default(), "forward", perturbation=_PlantMassError(bodies, factor))
    assert result.success, result.failure_detail


def test_pushes_of_40_n_on_the_chest_at_random_phases_and_directions(icub):
    """40 N for 0.1 s (0.12 m/s of CoM velocity on 33 kg): at least 8 of 10 walks complete."""
    outcomes = [simulate(icub, Gains.default(), "forward", perturbation=Perturbation.draw("push=40", icub, "forward",
                                                                                             seed=seed)).success
                for seed in range(10)]
    assert sum(outcomes) >= 8, outcomes


@pytest.mark.parametrize("push_n, duration_s, at_least", [(100, 0.1, 8), (150, 0.1, 4)])
def test_the_step_adapter_recovers_from_harder_pushes(icub, push_n, duration_s, at_least):
    """Measured on the 10 draws it was developed on (README, Envelope): 100 N 7/10 without the step adapter,
    9/10 with it (the default); 150 N 1/10 and 5/10. Asserted with one walk of margin."""
    settings = ControllerSettings(step_adapter=StepAdapterSettings())
    outcomes = [simulate(icub, Gains.default(), "forward", settings=settings, perturbation=Perturbation.draw(
        f"push={push_n}", icub, "forward", seed=seed, push_duration_s=duration_s)).success for seed in range(10)]
    assert sum(outcomes) >= at_least, outcomes


@pytest.mark.parametrize("push_n, seed", [(100, 20), (150, 13)])
def test_a_fresh_push_the_stock_controller_falls_under_is_survived_by_stepping(icub, push_n, seed):
    """Draws outside the development seeds 0-9: 100 N (seed 20: 32 % into a right swing, pushed 76 degrees right
    of forward) and 150 N (seed 13: in double support, 61 degrees right of forward) for 0.1 s on the chest."""
    def push():  # noqa: ANN202
        return Perturbation.draw(f"push={push_n}", icub, "forward", seed=seed)

    stock = simulate(icub, Gains.default(), "forward", settings=ControllerSettings(step_adapter=None),
                     perturbation=push())
    stepping = simulate(icub, Gains.default(), "forward", perturbation=push())  # the default: the adapter on
    assert not stock.success and stepping.success, (stock.failure_detail, stepping.failure_detail)


def test_five_millimetres_of_com_noise(icub):
    outcomes = [simulate(icub, Gains.default(), "forward", perturbation=Perturbation.draw("noise=0.005", icub,
                                                                                             "forward", seed=seed)).success
                for seed in range(10)]
    assert sum(outcomes) >= 9, outcomes


@pytest.mark.parametrize(("trajectory", "speed_mps"), [("walk-0.2", 0.2), ("walk-0.35", 0.34)])
def test_the_default_gains_walk_the_fast_rungs(icub, trajectory, speed_mps):
    """20 s complete, at the rung's average forward speed over the walking phase (0.34 m/s: the real iCub's)."""
    spec = load_trajectory(trajectory)
    result = simulate(icub, Gains.default(), spec)
    assert result.success, result.failure_detail
    speed = result.distance_m / (spec.walking_end_s - spec.initial_double_support_s)
    assert speed >= speed_mps, speed
    assert np.isfinite(result.mean_torque_norm_nm)


@pytest.mark.parametrize("name", [n for n in tuned_gains_names() if n.startswith("icub-")])
def test_every_shipped_icub_gain_set_walks_its_rung(icub, name):
    """Shipped tuned gains are named <robot>-<trajectory>; each walks its trajectory 20 s."""
    result = simulate(icub, Gains.named(name), name.split("-", 1)[1])
    assert result.success, f"{name}: {result.failure_detail} at {result.walked_time_s} s"


def test_shipped_gains_are_named_and_unknown_names_are_refused():
    assert {"icub-walk-0.2", "icub-walk-0.3"} <= set(tuned_gains_names())
    with pytest.raises(InvalidGainsError, match="shipped"):
        Gains.named("icub-walk-9")
