"""Offscreen rendering of a walk on the CPU: an MP4 or GIF video, or a PNG still.

Rendering never runs inside ``simulate``: the walk is simulated once as usual (on the nominal,
collision-only model, ``log_signals=True``), and its logged ``qpos`` trajectory is replayed on a
separate *render model* -- the same robot built with its visual meshes (``build_spec(...,
visual=True)``) plus a checkered floor and a sky gradient, with shadows off (software OpenGL draws
a shadowed 640x360 frame in about 1.5 s, 0.2 s without). The two models have the same joints, so
a qpos of one is a qpos of the other.

The camera is a free camera that follows the robot: every frame it looks at the CoM, smoothed
over ``Camera.smoothing_s`` so the lateral sway does not shake the picture, from a fixed world
azimuth/elevation/distance. A push (under a perturbation) is drawn as a yellow arrow on the torso
while it acts.

OpenGL: MuJoCo picks its backend from ``MUJOCO_GL`` when it is first imported, which in the
``walktune`` CLI has already happened. ``ensure_offscreen_gl()`` sets ``MUJOCO_GL=egl`` when it is
unset (or keeps the user's ``egl``/``osmesa``) and, if MuJoCo chose another backend already,
reloads MuJoCo's GL-context module so the renderer uses the offscreen one.
"""

from __future__ import annotations

import importlib
import math
import os
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from walktune.errors import ConfigurationError

VIDEO_SUFFIXES = (".mp4", ".gif")
STILL_SUFFIXES = (".png",)
LOG_PERIOD_S = 0.01  # one logged qpos per control tick, the state after that tick


def ensure_offscreen_gl(backend: str | None = None) -> str:
    """Make MuJoCo render offscreen (EGL by default, OSMesa if asked); returns the backend."""
    wanted = (backend or os.environ.get("MUJOCO_GL") or "egl").lower()
    if wanted not in ("egl", "osmesa"):
        wanted = "egl"
    os.environ["MUJOCO_GL"] = wanted
    if wanted == "osmesa":
        os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")
    if "mujoco" in sys.modules:
        from mujoco.rendering.classic import gl_context

        current = getattr(gl_context, "GLContext", None)
        if current is None or not current.__module__.endswith(f".{wanted}"):
            importlib.reload(gl_context)
    return wanted


@dataclass(frozen=True)
class Camera:
    """A tracking camera: fixed world angles and distance, the look-at point follows the CoM."""

    distance_m: float = 1.9
    azimuth_deg: float = 150.0  # MuJoCo's convention; 180 looks at the front of a robot facing +x
    elevation_deg: float = -14.0
    lookat_height_m: float = 0.42
    smoothing_s: float = 1.0


@dataclass(frozen=True)
class RenderInfo:
    path: Path
    frames: int
    fps: int
    width: int
    height: int
    duration_s: float
    bytes: int
    speed: float = 1.0

    def to_dict(self) -> dict[str, Any]:
        return {"path": str(self.path), "frames": self.frames, "fps": self.fps, "width": self.width,
                "height": self.height, "video_duration_s": self.duration_s, "bytes": self.bytes, "speed": self.speed}


def render_model(robot: Any, robot_model: str | Path | None = None, width: int = 640, height: int = 360):  # noqa: ANN201
    """The robot with its visual meshes, a checkered floor and no shadows (a new MjModel)."""
    import mujoco

    from walktune.robot.builder import build_spec

    spec = build_spec(robot.profile, robot_model, visual=True)
    spec.add_texture(name="walktune_grid", type=mujoco.mjtTexture.mjTEXTURE_2D,
                     builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER, width=256, height=256,
                     rgb1=[0.82, 0.84, 0.86], rgb2=[0.64, 0.67, 0.70])
    spec.add_texture(name="walktune_sky", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
                     builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT, width=256, height=256,
                     rgb1=[0.55, 0.68, 0.85], rgb2=[0.95, 0.96, 0.98])
    material = spec.add_material(name="walktune_grid", texrepeat=[2, 2], texuniform=True, reflectance=0.0)
    material.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "walktune_grid"
    for geom in spec.geoms:
        if geom.name == "floor":
            geom.material = "walktune_grid"
            geom.rgba = [1, 1, 1, 1]
    spec.visual.quality.shadowsize = 0
    spec.visual.quality.offsamples = 0
    spec.visual.global_.offwidth = max(int(width), 1)
    spec.visual.global_.offheight = max(int(height), 1)
    model = spec.compile()
    if model.nq != robot.model.nq:
        raise ConfigurationError("the visual model's joints differ from the simulated model's")
    return model


def _smooth(values: np.ndarray, window: int) -> np.ndarray:
    """Centred moving average along axis 0, edges padded with the end values."""
    if window <= 1 or len(values) < 2:
        return values
    pad = window // 2
    padded = np.concatenate([np.repeat(values[:1], pad, 0), values, np.repeat(values[-1:], pad, 0)])
    kernel = np.ones(window) / window
    return np.stack([np.convolve(padded[:, i], kernel, mode="valid")[: len(values)] for i in range(values.shape[1])], 1)


def frame_times(walked_s: float, fps: int, speed: float = 1.0) -> np.ndarray:
    """Simulated time of each frame: ``fps`` frames per second of video, ``speed`` x real time."""
    step = speed / fps
    n = max(int(math.floor(walked_s / step + 1e-9)) + 1, 1)
    return np.arange(n) * step


def _log_index(t: float, n: int) -> int:
    """Log row of the state at time t (row i holds the state at (i + 1) * 10 ms)."""
    return int(min(max(round(t / LOG_PERIOD_S) - 1, 0), n - 1))


def _frames(model: Any, qpos: np.ndarray, com_xy: np.ndarray, times: np.ndarray, width: int, height: int,
            camera: Camera, push: Any = None) -> Iterator[np.ndarray]:
    import mujoco

    data = mujoco.MjData(model)
    lookat = _smooth(com_xy, max(int(round(camera.smoothing_s / LOG_PERIOD_S)), 1))
    option = mujoco.MjvOption()
    option.geomgroup[1] = 0  # collision meshes hidden; visual meshes (group 2), floor and soles shown
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.distance, cam.azimuth, cam.elevation = camera.distance_m, camera.azimuth_deg, camera.elevation_deg
    renderer = mujoco.Renderer(model, height, width)
    push_body = -1
    if push is not None and getattr(push, "push_force_n", None) is not None:
        push_body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, push.push_body)
    try:
        for t in times:
            i = _log_index(float(t), len(qpos))
            data.qpos[:] = qpos[i]
            mujoco.mj_kinematics(model, data)
            mujoco.mj_comPos(model, data)
            mujoco.mj_camlight(model, data)  # the lights follow the kinematics too
            cam.lookat[:] = [lookat[i, 0], lookat[i, 1], camera.lookat_height_m]
            renderer.update_scene(data, cam, option)
            if push_body >= 0 and push.push_active(round(i * LOG_PERIOD_S, 9)):  # row i: after tick i
                _add_arrow(renderer.scene, data.xipos[push_body], push.push_force_n)
            yield renderer.render().copy()
    finally:
        renderer.close()


def _add_arrow(scene: Any, at: np.ndarray, force: np.ndarray) -> None:
    import mujoco

    if scene.ngeom >= scene.maxgeom:
        return
    direction = np.asarray(force, dtype=float)
    norm = float(np.linalg.norm(direction))
    if norm == 0:
        return
    length = 0.25 + 0.005 * norm  # 40 N -> 0.45 m
    start = np.asarray(at) - direction / norm * length
    geom = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_ARROW, np.zeros(3), np.zeros(3), np.zeros(9),
                        np.array([1.0, 0.8, 0.0, 1.0], dtype=np.float32))
    mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_ARROW, 0.02, start, np.asarray(at, dtype=float))
    # This MuJoCo draws an arrow geom over half its size[2] (checked against markers at both ends):
    # double it so the tip touches the pushed body.
    geom.size[2] *= 2.0
    scene.ngeom += 1


def render_signals(robot: Any, signals: dict[str, np.ndarray], out: str | Path, *, fps: int = 30,
                   width: int = 640, height: int = 360, time_s: float | None = None,
                   camera: Camera | None = None, robot_model: str | Path | None = None,
                   perturbation: Any = None, speed: float = 1.0) -> RenderInfo:
    """Replay logged ``signals`` (they need ``qpos``) into ``out``: ``.mp4``/``.gif`` the whole walk,
    ``.png`` the still at ``time_s`` (default: the middle of the walk). ``speed``: playback speed
    (2 plays the walk in half the time, with half the frames: small GIFs)."""
    out = Path(out)
    suffix = out.suffix.lower()
    if suffix not in VIDEO_SUFFIXES + STILL_SUFFIXES:
        raise ConfigurationError(f"--out must end with .mp4, .gif or .png, got {out.name!r}")
    for name, value, low, high in (("fps", fps, 1, 120), ("width", width, 16, 3840), ("height", height, 16, 2160)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not low <= value <= high:
            raise ConfigurationError(f"{name} must be an integer in [{low}, {high}], got {value!r}")
    if isinstance(speed, bool) or not isinstance(speed, (int, float)) or not 0.1 <= speed <= 10:
        raise ConfigurationError(f"speed must be in [0.1, 10], got {speed!r}")
    if suffix == ".mp4" and (width % 2 or height % 2):
        raise ConfigurationError(f"an mp4 needs an even width and height, got {width}x{height}")
    if "qpos" not in signals or len(signals["qpos"]) == 0:
        raise ConfigurationError("nothing to render: the episode logged no qpos")
    ensure_offscreen_gl()
    camera = camera or Camera()
    qpos = np.asarray(signals["qpos"])
    walked_s = len(qpos) * LOG_PERIOD_S
    com_xy = np.asarray(signals["com_m"])[:, :2]
    model = render_model(robot, robot_model, width, height)
    out.parent.mkdir(parents=True, exist_ok=True)
    import imageio.v2 as imageio

    if suffix == ".png":
        t = walked_s / 2 if time_s is None else float(time_s)
        if not 0 <= t <= walked_s + 1e-9:
            raise ConfigurationError(f"--time must be in [0, {walked_s:g}] s (the walked time), got {time_s}")
        frame = next(_frames(model, qpos, com_xy, np.array([t]), width, height, camera, perturbation))
        imageio.imwrite(out, frame)
        return RenderInfo(out, 1, fps, width, height, 0.0, out.stat().st_size)
    times = frame_times(walked_s, fps, float(speed))
    frames = _frames(model, qpos, com_xy, times, width, height, camera, perturbation)
    if suffix == ".mp4":
        writer = imageio.get_writer(out, fps=fps, codec="libx264", quality=None, macro_block_size=8,
                                    pixelformat="yuv420p", ffmpeg_params=["-crf", "24", "-preset", "slow"])
    else:
        writer = imageio.get_writer(out, mode="I", duration=1000.0 / fps, loop=0)
    count = 0
    try:
        for frame in frames:
            writer.append_data(frame)
            count += 1
    finally:
        writer.close()
    return RenderInfo(out, count, fps, width, height, count / fps, out.stat().st_size, float(speed))


def render_walk(robot: Any, gains: Any, out: str | Path, trajectory: Any = "forward", duration_s: float | None = None,
                *, perturbation: Any = None, robot_model: str | Path | None = None, **kwargs: Any) -> tuple[RenderInfo, Any]:
    """Simulate the walk (an ordinary ``simulate`` with its signals logged), then render it."""
    from walktune.simulation.episode import simulate

    result = simulate(robot, gains, trajectory, duration_s, log_signals=True, perturbation=perturbation)
    info = render_signals(robot, result.signals or {}, out, robot_model=robot_model, perturbation=perturbation, **kwargs)
    return info, result


__all__ = ["Camera", "RenderInfo", "ensure_offscreen_gl", "frame_times", "render_model", "render_signals", "render_walk"]
