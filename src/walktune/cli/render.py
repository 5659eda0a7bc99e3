"""`walktune render GAINS --out walk.mp4`: simulate a walk, then render it offscreen on the CPU.

The episode is an ordinary ``simulate`` with its signals logged; the video replays the logged
qpos on the visual model (see walktune.rendering). ``--out`` ending in .mp4 or .gif writes the
whole walk, .png a still at ``--time``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Optional

import typer

from walktune.cli.main import app, fail, handles_errors


@app.command()
@handles_errors
def render(
    gains_arg: str = typer.Argument(..., metavar="GAINS", help="Gains YAML/JSON file, or the word 'default'."),
    out: Path = typer.Option(..., "--out", help="walk.mp4, walk.gif, or frame.png (a still)."),
    trajectory: str = typer.Option("forward", "--trajectory", help="Trajectory name or YAML file."),
    duration: Optional[float] = typer.Option(None, "--duration", help="Simulated seconds (default: the trajectory's)."),
    fps: int = typer.Option(30, "--fps", help="Frames per second of the video."),
    width: int = typer.Option(640, "--width", help="Frame width in pixels."),
    height: int = typer.Option(360, "--height", help="Frame height in pixels."),
    speed: float = typer.Option(1.0, "--speed", help="Playback speed (2: twice real time, half the frames)."),
    at_time: Optional[float] = typer.Option(None, "--time", help="Time of the still (.png), s; default: mid-walk."),
    perturb: str = typer.Option("none", "--perturb", help="Render a perturbed trial (spec as in validate)."),
    seed: int = typer.Option(0, "--seed", help="Seed of the perturbation (as validate --seed)."),
    trial: int = typer.Option(0, "--trial", help="Which trial of validate's combined group to replay."),
    robot: str = typer.Option("icub", "--robot", help="Robot profile name or profile YAML."),
    robot_model: Optional[str] = typer.Option(None, "--robot-model", envvar="WALKTUNE_ROBOT_MODEL",
                                              help="Model path for robots not shipped on PyPI (ergoCub)."),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object."),
) -> None:
    """Render a walk: a camera follows the robot; MP4/GIF for the whole walk, PNG for one frame."""
    from walktune.rendering import STILL_SUFFIXES, VIDEO_SUFFIXES, ensure_offscreen_gl

    if out.suffix.lower() not in VIDEO_SUFFIXES + STILL_SUFFIXES:
        fail(f"--out must end with .mp4, .gif or .png, got {out.name!r}")
    if duration is not None and not 0 < duration <= 600:
        fail(f"--duration must be in (0, 600] s, got {duration}")
    if seed < 0 or trial < 0:
        fail("--seed and --trial must be >= 0")
    if at_time is not None and out.suffix.lower() != ".png":
        fail("--time is for a still (--out frame.png)")
    ensure_offscreen_gl()

    from walktune import load_robot, load_trajectory
    from walktune.cli.validate import resolve_gains_arg
    from walktune.rendering import render_walk
    from walktune.simulation.perturbations import Perturbation, PerturbationSpec, trial_seed

    spec = PerturbationSpec.parse(perturb)
    label, gains = resolve_gains_arg(gains_arg)
    traj = load_trajectory(trajectory)
    model = load_robot(robot, robot_model)
    perturbation = None
    if not spec.is_nominal:
        perturbation = Perturbation.draw(spec, model, traj, duration, trial_seed(seed, trial))
    info, result = render_walk(model, gains, out, traj, duration, perturbation=perturbation, model_path=robot_model,
                               fps=fps, width=width, height=height, time_s=at_time, speed=speed)
    summary = info.to_dict() | {"gains": label, "trajectory": traj.name, "robot": model.name,
                                "perturbation": perturbation.describe() if perturbation else None,
                                "episode": result.to_dict()}
    if as_json:
        typer.echo(json.dumps(summary))
        return
    walk = "complete" if result.success else f"fell at {result.walked_time_s:.2f} s ({result.failure.value})"
    typer.echo(f"wrote {info.path} ({info.frames} frame{'s' if info.frames != 1 else ''}, {info.width}x{info.height}, "
               f"{info.bytes / 1e6:.2f} MB); walk {walk}")
