"""Per-tick signals of an episode (references and measurements), recorded on request only.

``com_m`` is the true CoM and ``com_measured_m`` the leg-odometry CoM the controller reads (see
``simulation.measurements``); ``zmp_m``, ``angular_momentum`` and ``foot_forces_n`` are ideal-sensor values
at the start of the tick; ``joint_references_rad`` is what the servos were sent; under a perturbation,
``com_sensed_m`` and ``zmp_sensed_m`` add what the controller read (delayed, noisy). ``qpos`` (and ``base_m``, the feet, the torques) are the state
after the tick's physics steps, i.e. at ``time_s + 10 ms``: renderers replay ``qpos``.
"""

from __future__ import annotations

import mujoco
import numpy as np

from walktune.control.measurement import Measurement
from walktune.robot.model import Robot

class SignalLog:
    def __init__(self, n_ticks: int) -> None:
        self._n = 0
        self._buffers: dict[str, np.ndarray] = {}
        self._capacity = n_ticks

    def _buffer(self, name: str, width: int) -> np.ndarray:
        if name not in self._buffers:
            self._buffers[name] = np.full((self._capacity, width), np.nan)
        return self._buffers[name]

    def record(self, tick: int, t: float, data: mujoco.MjData, robot: Robot, measurement: Measurement, controller,  # noqa: ANN001
               sensed: Measurement | None = None) -> None:
        refs = controller.references
        values = {
            "time_s": [t],
            "com_m": data.subtree_com[0],
            "com_measured_m": measurement.com_m,
            "com_ref_m": refs.com_m,
            "zmp_m": measurement.zmp_m if measurement.zmp_m is not None else [np.nan, np.nan],
            "zmp_ref_m": refs.zmp_m,
            "angular_momentum": measurement.angular_momentum,
            "angular_momentum_ref": refs.angular_momentum,
            "left_foot_m": data.site_xpos[robot.foot_site_ids[0]],
            "right_foot_m": data.site_xpos[robot.foot_site_ids[1]],
            "left_foot_ref_m": controller.plan.foot(0, t).position_m,
            "right_foot_ref_m": controller.plan.foot(1, t).position_m,
            "foot_forces_n": measurement.foot_forces_n.ravel(),
            "base_m": data.qpos[0:3],
            "joint_torques_nm": data.actuator_force,
            "joint_references_rad": controller.qp.joint_positions_rad,  # what the servos were sent this tick
            "qpos": data.qpos,
        }
        if sensed is not None:
            values["com_sensed_m"] = sensed.com_m
            values["zmp_sensed_m"] = sensed.zmp_m if sensed.zmp_m is not None else [np.nan, np.nan]
        for name, value in values.items():
            value = np.asarray(value, dtype=float).ravel()
            self._buffer(name, value.size)[tick] = value
        self._n = tick + 1

    def arrays(self) -> dict[str, np.ndarray]:
        out = {}
        for name, buffer in self._buffers.items():
            array = buffer[: self._n]
            out[name] = array[:, 0] if array.shape[1] == 1 else array
        return out


__all__ = ["SignalLog"]
