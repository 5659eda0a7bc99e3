"""Offscreen rendering (CPU OpenGL) of a logged walk: video, GIF and still."""

import os
import subprocess
import sys

import pytest

from walktune import Gains, simulate
from walktune.errors import ConfigurationError
from walktune.rendering import frame_times, render_signals


@pytest.fixture(scope="module")
def walk(icub):
    return simulate(icub, Gains.default(), "curved", duration_s=1.2, log_signals=True)


def test_video_and_gif_are_written(icub, walk, tmp_path):
    import imageio.v3 as iio

    video = render_signals(icub, walk.signals, tmp_path / "walk.mp4", fps=10, width=160, height=96)
    assert video.frames == 13 and video.bytes > 1000
    frames = iio.imread(tmp_path / "walk.mp4")
    assert frames.shape[0] == 13 and frames.shape[1:] == (96, 160, 3)
    gif = render_signals(icub, walk.signals, tmp_path / "walk.gif", fps=5, width=96, height=64, speed=2.0)
    assert gif.frames == len(frame_times(1.2, 5, 2.0)) == 4 and (tmp_path / "walk.gif").stat().st_size > 1000


def test_still_has_the_robot_in_it(icub, walk, tmp_path):
    import imageio.v3 as iio

    info = render_signals(icub, walk.signals, tmp_path / "frame.png", width=160, height=96, time_s=1.0)
    image = iio.imread(info.path)
    assert image.shape == (96, 160, 3)
    assert image.std() > 10  # not a blank frame
    # The robot (red and grey) is in the middle of the picture: the camera follows it.
    centre = image[20:80, 60:100].astype(float)
    assert (centre[..., 0] - centre[..., 2]).max() > 60
    with pytest.raises(ConfigurationError, match="--time"):
        render_signals(icub, walk.signals, tmp_path / "late.png", width=160, height=96, time_s=5.0)
    with pytest.raises(ConfigurationError, match="even width"):
        render_signals(icub, walk.signals, tmp_path / "odd.mp4", width=161, height=96)


def test_normal_evaluations_log_nothing_to_render(icub):
    result = simulate(icub, Gains.default(), "standing", duration_s=0.1)
    assert result.signals is None  # rendering replays a logged run; the hot path records nothing


def test_render_cli_picks_an_offscreen_backend_itself(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    out = tmp_path / "still.png"
    proc = subprocess.run(
        [sys.executable, "-m", "walktune", "render", "default", "--out", str(out), "--trajectory", "standing",
         "--duration", "0.5", "--width", "128", "--height", "96", "--time", "0.4"],
        capture_output=True, text=True, timeout=120, env=env,
    )
    assert proc.returncode == 0, proc.stderr
    import imageio.v3 as iio

    assert iio.imread(out).std() > 10
