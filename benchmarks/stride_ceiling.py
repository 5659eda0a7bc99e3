"""Why long strides fall: the trailing ankle against its joint limit, with and without toe-off.

    python benchmarks/stride_ceiling.py [--out-dir docs/envelope/stride-ceiling] [--toe-off 0.3]

Walks a few straight gaits (default gains, iCub) with the signal log, once with flat feet (``toe_off_rad=0``)
and once with toe-off, and draws per gait: both ankles' pitch (sent and measured) against the joint limit,
each foot's measured pitch (heel up > 0) and normal force, and the CoM (true, leg odometry, plan). Also
``reach.png``: the ankle pitch that keeps a flat foot at a given distance behind or ahead of the hip, from the
robot's kinematics. Prints one line per walk. Not a timing benchmark; the figures of
``docs/envelope/stride-ceiling.md``.
"""

from __future__ import annotations

import argparse
import dataclasses
import io
import os
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from walktune import Gains, load_robot, load_trajectory, simulate  # noqa: E402
from walktune.control.walking_controller import ControllerSettings  # noqa: E402

GAITS = {  # name: swing, double support, stride
    "stride-0.36": (0.4, 0.1, 0.36),
    "stride-0.36-fast": (0.3, 0.1, 0.36),
    "long-ds": (0.5, 0.6, 0.24),
    "stride-0.30": (0.4, 0.1, 0.30),
}


def gait_spec(swing_s: float, double_support_s: float, stride_m: float, walk_end_s: float = 17.0):
    """The ``forward`` walk at this gait, with as many steps as land by ``walk_end_s`` (as benchmarks/envelope.py)."""
    base = load_trajectory("forward")
    steps = int((walk_end_s - base.initial_double_support_s + double_support_s) // (swing_s + double_support_s))
    return dataclasses.replace(base, name=f"swing {swing_s:g} s, ds {double_support_s:g} s, stride {stride_m:g} m",
                               steps=steps, swing_s=swing_s, double_support_s=double_support_s, stride_m=stride_m)


def _foot_pitches(robot, qpos: np.ndarray) -> np.ndarray:
    """(n, 2) heel-up pitch of each sole, replayed from the logged states."""
    data = mujoco.MjData(robot.model)
    out = np.empty((len(qpos), 2))
    for i, q in enumerate(qpos):
        data.qpos[:] = q
        mujoco.mj_kinematics(robot.model, data)
        for foot, site in enumerate(robot.foot_site_ids):
            out[i, foot] = np.arcsin(np.clip(-data.site_xmat[site][6], -1.0, 1.0))
    return out


def reach_figure(robot, path: Path) -> None:
    """Ankle pitch of a flat foot at a distance behind (-) or ahead (+) of the stance foothold, base upright at
    three heights, from damped least squares on one leg."""
    import matplotlib.pyplot as plt

    model, names = robot.model, list(robot.joint_names)
    leg = [names.index(f"r_{j}") for j in ("hip_pitch", "hip_roll", "hip_yaw", "knee", "ankle_pitch", "ankle_roll")]
    qi, vi, site = robot.qpos_indices[leg], robot.dof_indices[leg], robot.foot_site_ids[1]
    data = robot.new_data()
    home = data.site_xpos[site].copy()
    jacp, jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    offsets = np.arange(-0.16, 0.161, 0.01)
    figure, axis = plt.subplots(figsize=(6.0, 3.4), constrained_layout=True)
    for drop in (0.0, 0.01, 0.02):
        height = robot.stance_qpos[2] - drop
        ankle = []
        for dx in offsets:
            q = robot.stance_qpos.copy()
            q[2] = height
            target = home + np.array([dx, 0.0, 0.0])
            for _ in range(200):
                data.qpos[:] = q
                mujoco.mj_kinematics(model, data)
                m = data.site_xmat[site].reshape(3, 3).T
                error = np.concatenate([target - data.site_xpos[site],
                                        0.5 * np.array([m[2, 1] - m[1, 2], m[0, 2] - m[2, 0], m[1, 0] - m[0, 1]])])
                if np.linalg.norm(error) < 1e-9:
                    break
                mujoco.mj_jacSite(model, data, jacp, jacr, site)
                jac = np.vstack([jacp[:, vi], jacr[:, vi]])
                q[qi] += jac.T @ np.linalg.solve(jac @ jac.T + 1e-6 * np.eye(6), error)
            ankle.append(q[qi[4]] if np.linalg.norm(error) < 1e-6 else np.nan)
        axis.plot(offsets, ankle, label=f"base {height:.2f} m")
    lower = robot.joint_lower_rad[leg[4]]
    axis.axhline(lower, color="k", linestyle="--", label=f"ankle limit {lower:.2f} rad")
    axis.set(xlabel="foot behind (-) / ahead (+) of its stance foothold [m]", ylabel="ankle pitch [rad]",
             title="iCub: ankle pitch that keeps the foot flat (leg IK, base upright)")
    axis.legend(fontsize=7)
    _save(figure, path)


def _save(figure, path: Path) -> None:
    import matplotlib.pyplot as plt
    from PIL import Image

    buffer = io.BytesIO()
    figure.savefig(buffer, dpi=80)
    plt.close(figure)
    Image.open(buffer).convert("RGB").quantize(64).save(path, optimize=True)  # committed figures: keep them small


def walk_figure(robot, name: str, spec, toe_off_rad: float, path: Path) -> list[str]:
    import matplotlib.pyplot as plt

    names = list(robot.joint_names)
    ankles = [names.index("l_ankle_pitch"), names.index("r_ankle_pitch")]
    lower = robot.joint_lower_rad[ankles[0]]
    figure, axes = plt.subplots(4, 2, figsize=(11.0, 9.0), sharex="col", constrained_layout=True)
    lines = []
    for column, toe in enumerate((0.0, toe_off_rad)):
        settings = dataclasses.replace(ControllerSettings.for_robot(robot), toe_off_rad=toe)
        result = simulate(robot, Gains.default(), spec, log_signals=True, settings=settings)
        s = result.signals
        t = s["time_s"]
        end = min(len(t), int(5.0 / 0.01))
        t = t[:end]
        q = s["qpos"][:end][:, robot.qpos_indices]
        refs = s["joint_references_rad"][:end]
        forces = s["foot_forces_n"][:end].reshape(end, 2, 3)[:, :, 2]
        pitch = _foot_pitches(robot, s["qpos"][:end])
        outcome = "walks 20 s" if result.success else f"falls at {result.walked_time_s:.2f} s ({result.failure_detail})"
        lines.append(f"{name} ({spec.name}), toe-off {toe:g} rad: {outcome}")
        ax = axes[:, column]
        for foot, (label, colour) in enumerate((("left", "tab:blue"), ("right", "tab:red"))):
            ax[0].plot(t, refs[:, ankles[foot]], color=colour, linestyle=":", label=f"{label} sent")
            ax[0].plot(t, q[:, ankles[foot]], color=colour, label=f"{label} measured")
            ax[1].plot(t, np.degrees(pitch[:, foot]), color=colour, label=label)
            ax[2].plot(t, forces[:, foot], color=colour, label=label)
        ax[0].axhline(lower, color="k", linestyle="--", linewidth=0.8)
        ax[0].set(ylabel="ankle pitch [rad]", title=f"toe-off {toe:g} rad: {outcome}")
        ax[1].set(ylabel="sole pitch, heel up [deg]")
        ax[2].set(ylabel="normal force [N]")
        com, measured, ref = s["com_m"][:end], s["com_measured_m"][:end], s["com_ref_m"][:end]
        for axis_index, (label, style) in enumerate((("x", "-"), ("y", "--"))):
            ax[3].plot(t, com[:, axis_index], "k" + style, label=f"true {label}")
            ax[3].plot(t, measured[:, axis_index], "tab:orange", linestyle=style, label=f"leg odometry {label}")
            ax[3].plot(t, ref[:, axis_index], "tab:green", linestyle=style, label=f"reference {label}")
        ax[3].set(ylabel="CoM [m]", xlabel="time [s]")
        for axis in ax:
            axis.grid(alpha=0.3)
        ax[0].legend(fontsize=6, ncol=2)
        ax[2].legend(fontsize=6)
        ax[3].legend(fontsize=6, ncol=3)
    figure.suptitle(f"iCub, default gains, {spec.name}: the first 5 s", fontsize=10)
    _save(figure, path)
    return lines


def main() -> None:
    import matplotlib

    matplotlib.use("Agg")
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out-dir", dest="out", type=Path, default=Path("docs/envelope/stride-ceiling"))
    parser.add_argument("--toe-off", type=float, default=0.3, help="the toe-off pitch of the second column [rad]")
    parser.add_argument("--gaits", default=",".join(GAITS), help="comma list of " + ", ".join(GAITS))
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    robot = load_robot("icub")
    reach_figure(robot, args.out / "reach.png")
    for name in args.gaits.split(","):
        for line in walk_figure(robot, name, gait_spec(*GAITS[name]), args.toe_off, args.out / f"{name}.png"):
            print(line, flush=True)


if __name__ == "__main__":
    main()
