"""Simulation layer: runs the controller on the MuJoCo robot and reports an EpisodeResult.

The names are imported on first use (PEP 562): ``walktune.simulation.result`` is a plain data
module that storage and reports need, and importing it must not load MuJoCo, the controller and
its numba kernels (a fresh process that finds no usable numba cache compiles them with LLVM, several
hundred MB: a report that refuses a study used to peak at 700 MB for that alone).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from walktune.simulation.episode import FallCriteria, simulate
    from walktune.simulation.result import EpisodeResult, Failure

_LAZY = {
    "simulate": "walktune.simulation.episode", "FallCriteria": "walktune.simulation.episode",
    "EpisodeResult": "walktune.simulation.result", "Failure": "walktune.simulation.result",
}


def __getattr__(name: str):
    if name not in _LAZY:
        raise AttributeError(f"module 'walktune.simulation' has no attribute {name!r}")
    import importlib

    return getattr(importlib.import_module(_LAZY[name]), name)


__all__ = ["simulate", "EpisodeResult", "Failure", "FallCriteria"]
