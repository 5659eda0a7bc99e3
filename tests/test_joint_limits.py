"""The whole-body QP keeps the joints inside their position limits, and that is what lets long strides walk.

Behind a long stride the stance ankle's reference ran past its -35 deg limit when the QP bounded velocities only
(its state is integrated open loop); the real joint stopped on the limit and the servo pressed the foot onto its
toe edge. Bounded positions keep the reference inside the range, and the gait walks (docs/robust.md)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from walktune import Gains, simulate
from walktune.control.walking_controller import ControllerSettings
from walktune.control.whole_body_qp import JOINT_LIMIT_MARGIN_RAD

GAIT = str(Path(__file__).resolve().parents[1] / "benchmarks" / "walks" / "edge-0.5-0.2-0.40.yaml")


@pytest.mark.slow
def test_bounded_joint_positions_keep_the_stance_ankle_in_range_and_the_long_stride_walks(icub):
    ankles = [icub.joint_names.index(n) for n in ("l_ankle_pitch", "r_ankle_pitch")]
    lower = icub.joint_lower_rad[ankles]
    runs = {}
    for limits in (True, False):
        settings = dataclasses.replace(ControllerSettings.for_robot(icub), qp_position_limits=limits)
        result = simulate(icub, Gains.default(), GAIT, log_signals=True, settings=settings)
        sent = result.signals["joint_references_rad"][:, ankles]
        runs[limits] = (result, float(np.min(sent - lower)))
    bounded, unbounded = runs[True], runs[False]
    assert bounded[0].success, bounded[0].failure_detail
    assert bounded[1] >= JOINT_LIMIT_MARGIN_RAD - 1e-9  # never closer to the limit than the margin
    assert not unbounded[0].success
    assert unbounded[1] < -np.radians(5.0)  # sent more than 5 deg past the limit (8.6 deg measured)
