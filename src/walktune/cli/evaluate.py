"""`walktune evaluate [GAINS]`: score one gain set by simulating one episode."""

from __future__ import annotations

import json

from walktune.cli._options import (
    DurationOption,
    GainBoxOption,
    GainsArgument,
    JsonOption,
    RatesOption,
    RobotModelOption,
    RobotOption,
    TrajectoryOption,
    check_duration,
    check_robot,
    resolve_gains,
)
from walktune.cli.app import app, handles_errors
from walktune.errors import ConfigurationError


@app.command()
@handles_errors
def evaluate(
    gains_arg: GainsArgument = "default",
    robot: RobotOption = "icub",
    robot_model: RobotModelOption = None,
    trajectory: TrajectoryOption = "forward",
    duration: DurationOption = None,
    as_json: JsonOption = False,
    bounds: GainBoxOption = "paper",
    rates: RatesOption = "default",
) -> None:
    """Simulate one walk and print success, walked time, distance, torque, G1 and G2."""
    from walktune import load_robot, load_trajectory, simulate
    from walktune.objectives import g1, g2

    from walktune.control.walking_controller import RATES, ControllerSettings

    if rates not in RATES:
        raise ConfigurationError(f"--rates must be one of {', '.join(RATES)}, got {rates!r}")
    _, gains = resolve_gains(gains_arg, bounds)
    spec = load_trajectory(trajectory)
    duration_s = check_duration(duration, spec)
    check_robot(robot, robot_model)
    model = load_robot(robot, robot_model)
    settings = ControllerSettings.for_robot(model, rates)
    result = simulate(model, gains, spec, duration_s, settings=settings)
    summary = result.to_dict() | {"g1": g1(result), "g2": g2(result), "robot": model.name, "trajectory": spec.name}
    if rates != "default":
        summary |= {"control_period_s": settings.control_period_s, "mpc_period_s": settings.mpc_period_s,
                    "rates_source": model.profile.robot_rates_source}
    if as_json:
        print(json.dumps(summary))
        return
    from rich.console import Console
    from rich.table import Table

    table = Table(title=f"walktune evaluate: {model.name}, {spec.name}, {result.duration_s:g} s")
    table.add_column("quantity")
    table.add_column("value", justify="right")
    for key in ("success", "walked_time_s", "distance_m", "off_plan_m", "mean_torque_norm_Nm", "g1", "g2", "failure",
                "wall_time_s"):
        value = summary[key]
        table.add_row(key, f"{value:.4g}" if isinstance(value, float) else str(value))
    Console().print(table)
