"""`walktune evaluate`: score one gain set by simulating one episode."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Optional

import typer

from walktune.cli.main import app, fail, handles_errors


def resolve_gains(gains_file: Optional[Path], default: bool, random_seed: Optional[int]):  # noqa: ANN201
    from walktune.gains import Gains

    chosen = sum([gains_file is not None, default, random_seed is not None])
    if chosen > 1:
        fail("choose one of --gains FILE, --default or --random SEED")
    if gains_file is not None:
        return Gains.load(gains_file)
    if random_seed is not None:
        if random_seed < 0:
            fail(f"--random SEED must be >= 0, got {random_seed}")
        return Gains.random(random_seed)
    return Gains.default()


@app.command()
@handles_errors
def evaluate(
    gains_file: Optional[Path] = typer.Option(None, "--gains", help="YAML or JSON gains file."),
    default: bool = typer.Option(False, "--default", help="Use the default gains (the default when nothing is given)."),
    random_seed: Optional[int] = typer.Option(None, "--random", help="Uniform random gains from the Table I box."),
    robot: str = typer.Option("icub", "--robot", help="Robot profile name or profile YAML."),
    robot_model: Optional[str] = typer.Option(None, "--robot-model",
                                              help="Model path of a robot not shipped on PyPI (ergoCub: its URDF "
                                                   "or folder; or set WALKTUNE_ERGOCUB_MODEL)."),
    trajectory: str = typer.Option("forward", "--trajectory", help="Trajectory name or YAML file."),
    duration: Optional[float] = typer.Option(None, "--duration", help="Simulated seconds (default: the trajectory's, 20 s)."),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object."),
) -> None:
    """Simulate one walk and print success, walked time, distance, torque, G1 and G2."""
    from walktune import load_robot, load_trajectory, simulate
    from walktune.objectives import g1, g2

    gains = resolve_gains(gains_file, default, random_seed)
    spec = load_trajectory(trajectory)
    if duration is not None and not 0 < duration <= 600:
        fail(f"--duration must be in (0, 600] s, got {duration}")
    model = load_robot(robot, robot_model)
    result = simulate(model, gains, spec, duration)
    summary = result.to_dict() | {"g1": g1(result), "g2": g2(result), "robot": model.name, "trajectory": spec.name}
    if as_json:
        typer.echo(json.dumps(summary))
        return
    from rich.console import Console
    from rich.table import Table

    table = Table(title=f"walktune evaluate: {model.name}, {spec.name}, {result.duration_s:g} s")
    table.add_column("quantity")
    table.add_column("value", justify="right")
    for key in ("success", "walked_time_s", "distance_m", "mean_torque_norm_Nm", "g1", "g2", "failure", "wall_time_s"):
        value = summary[key]
        table.add_row(key, f"{value:.4g}" if isinstance(value, float) else str(value))
    Console().print(table)
