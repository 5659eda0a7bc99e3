"""The full walks of a folder, column by column in a temporary folder: what the gain-torque rank
correlation (``tables.gain_torque_table``) ranks together across every study.

A paper-scale campaign holds millions of full walks (14 normalised gains and a torque each, 120 B
as float64): held in memory they alone would pass the report's 500 MB. Each study appends its walks
(completion order, studies in report order) to one raw float64 file per column, and the
correlation reads two columns at a time. The files live in the system's temporary folder (never in
the folder reported) and are removed with this object.
"""

from __future__ import annotations

import tempfile
import weakref
from pathlib import Path

import numpy as np

from walktune.gains import GAIN_NAMES

TORQUE = "mean_torque_norm_nm"


class WalkColumns:
    """Append-only float64 columns: ``TORQUE`` and ``_n_<gain>`` (the gain normalised to its study's bounds)."""

    def __init__(self) -> None:
        self._folder = tempfile.TemporaryDirectory(prefix="walktune-report-")
        self._cleanup = weakref.finalize(self, self._folder.cleanup)
        self.count = 0

    @staticmethod
    def names() -> tuple[str, ...]:
        return (TORQUE, *(f"_n_{g}" for g in GAIN_NAMES))

    def _file(self, name: str) -> Path:
        return Path(self._folder.name) / f"{name}.f64"

    def add(self, torque: np.ndarray, normalised: np.ndarray) -> None:
        """One study's walks: ``torque`` (m,) and ``normalised`` (m, 14), in completion order."""
        if not torque.size:
            return
        columns = [torque, *normalised.T]
        for name, values in zip(self.names(), columns):
            with self._file(name).open("ab") as out:
                out.write(np.ascontiguousarray(values, dtype="<f8").tobytes())
        self.count += int(torque.size)

    def column(self, name: str) -> np.ndarray:
        """One column of every walk added (empty before the first)."""
        path = self._file(name)
        return np.fromfile(path, dtype="<f8") if path.exists() else np.empty(0)

    def close(self) -> None:
        self._cleanup()


__all__ = ["TORQUE", "WalkColumns"]
