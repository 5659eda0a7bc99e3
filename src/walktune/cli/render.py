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

from walktune.cli._options import (
    DurationOption,
    GainsArgument,
    JsonOption,
    RobotModelOption,
    RobotOption,
    TrajectoryOption,
    check_count,
    check_duration,
    check_output,
    check_robot,
    check_seed,
    parse_perturb,
    resolve_gains,
)
from walktune.cli.app import app, fail, handles_errors


@app.command()
@handles_errors
def render(
    gains_arg: GainsArgument,
    out: Path = typer.Option(..., "--out", help="walk.mp4, walk.gif, or frame.png (a still)."),
    trajectory: TrajectoryOption = "forward",
    duration: DurationOption = None,
    fps: int = typer.Option(30, "--fps", min=1, max=240, help="Frames per second of the video."),
    width: int = typer.Option(640, "--width", min=16, max=4096, help="Frame width in pixels."),
    height: int = typer.Option(360, "--height", min=16, max=4096, help="Frame height in pixels."),
    speed: float = typer.Option(1.0, "--speed", min=0.01, max=100.0, help="Playback speed (2: twice real time, half the frames)."),
    at_time: Optional[float] = typer.Option(None, "--time", help="Time of the still (.png), s; default: mid-walk."),
    perturb: str = typer.Option("none", "--perturb", help="Render a perturbed trial (spec as in validate)."),
    seed: int = typer.Option(0, "--seed", help="Seed of the perturbation (as validate --seed)."),
    trial: int = typer.Option(0, "--trial", help="Which trial of validate's combined group to replay."),
    robot: RobotOption = "icub",
    robot_model: RobotModelOption = None,
    as_json: JsonOption = False,
) -> None:
    """Render a walk: a camera follows the robot; MP4/GIF for the whole walk, PNG for one frame."""
    from walktune.rendering import STILL_SUFFIXES, VIDEO_SUFFIXES, ensure_offscreen_gl

    if out.suffix.lower() not in VIDEO_SUFFIXES + STILL_SUFFIXES:
        fail(f"--out must end with .mp4, .gif or .png, got {out.name!r}")
    check_seed(seed)
    check_count("--trial", trial, 0, 10_000)
    if at_time is not None and out.suffix.lower() != ".png":
        fail("--time is for a still (--out frame.png)")
    from walktune import load_robot, load_trajectory
    from walktune.rendering import render_walk
    from walktune.simulation.perturbations import Perturbation, trial_seed

    spec = parse_perturb(perturb)
    label, gains = resolve_gains(gains_arg)
    traj = load_trajectory(trajectory)
    duration = check_duration(duration, traj, scored=False)
    if at_time is not None and not 0 <= at_time <= duration:
        fail(f"--time must be within the walk, [0, {duration:g}] s, got {at_time:g}")
    check_robot(robot, robot_model)
    check_output(out, "--out")
    ensure_offscreen_gl()
    model = load_robot(robot, robot_model)
    perturbation = None
    if not spec.is_nominal:
        perturbation = Perturbation.draw(spec, model, traj, duration, trial_seed(seed, trial))
    info, result = render_walk(model, gains, out, traj, duration, perturbation=perturbation, robot_model=robot_model,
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
