"""Tracking plots like the paper's Fig. 5: reference and measured CoM, ZMP and angular momentum
(and the feet's normal forces), mean +/- std over several runs, the full run and a zoomed window.

Two steps, so the numbers are testable without drawing:

* ``compute_tracking(runs, labels, zoom_s)`` -> ``TrackingData``: every run's logged signals
  (``EpisodeResult.signals`` of ``simulate(..., log_signals=True)``) on one time grid, then the
  mean and std across runs at each instant (NaN-aware: a run that ended early stops counting).
* ``plot_tracking(data, path)`` -> the PNG and SVG files.

The runs are simulated elsewhere (``walktune.validation.collect_runs``): a report only reads.
Measured values are the true state (ideal sensors); under a perturbation the controller read a
delayed/noisy copy, logged separately and not plotted.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

DEFAULT_ZOOM_S = (6.0, 11.0)  # 5 s in the middle of the walk: the paper's Fig. 5(b) is a 5 s zoom


class SeriesSpec(NamedTuple):
    name: str
    panel: str  # series sharing a panel are drawn on one axis
    label: str
    measured: tuple[str, int]  # (signal, column)
    reference: tuple[str, int] | None


SERIES: tuple[SeriesSpec, ...] = (
    SeriesSpec("com_x", "CoM x [m]", "x", ("com_m", 0), ("com_ref_m", 0)),
    SeriesSpec("com_y", "CoM y [m]", "y", ("com_m", 1), ("com_ref_m", 1)),
    SeriesSpec("zmp_x", "ZMP x [m]", "x", ("zmp_m", 0), ("zmp_ref_m", 0)),
    SeriesSpec("zmp_y", "ZMP y [m]", "y", ("zmp_m", 1), ("zmp_ref_m", 1)),
    SeriesSpec("angular_momentum_x", "angular momentum [kg m$^2$/s]", "x", ("angular_momentum", 0), ("angular_momentum_ref", 0)),
    SeriesSpec("angular_momentum_y", "angular momentum [kg m$^2$/s]", "y", ("angular_momentum", 1), ("angular_momentum_ref", 1)),
    SeriesSpec("angular_momentum_z", "angular momentum [kg m$^2$/s]", "z", ("angular_momentum", 2), ("angular_momentum_ref", 2)),
    SeriesSpec("fz_left", "foot normal force [N]", "left", ("foot_forces_n", 2), None),
    SeriesSpec("fz_right", "foot normal force [N]", "right", ("foot_forces_n", 5), None),
)


@dataclass(frozen=True)
class Band:
    """Mean and standard deviation across runs at each instant, and how many runs count."""

    mean: np.ndarray
    std: np.ndarray
    count: np.ndarray

    @classmethod
    def of(cls, stack: np.ndarray) -> Band:
        """``stack``: (runs, T) with NaN where a run has no value."""
        valid = np.isfinite(stack)
        count = valid.sum(axis=0)
        total = np.where(valid, stack, 0.0).sum(axis=0)
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = np.where(count > 0, total / np.maximum(count, 1), np.nan)
            var = np.where(valid, (stack - mean) ** 2, 0.0).sum(axis=0) / np.maximum(count, 1)
        std = np.where(count > 0, np.sqrt(var), np.nan)
        return cls(mean, std, count)


@dataclass(frozen=True)
class TrackedSeries:
    spec: SeriesSpec
    measured: Band
    reference: Band | None

    def tracking_error(self, window: slice | None = None) -> float:
        """RMS over time of (mean measured - mean reference); NaN without a reference."""
        if self.reference is None:
            return float("nan")
        error = (self.measured.mean - self.reference.mean)[window or slice(None)]
        error = error[np.isfinite(error)]
        return float(np.sqrt(np.mean(error**2))) if error.size else float("nan")

    def max_std(self, window: slice | None = None) -> float:
        std = self.measured.std[window or slice(None)]
        std = std[np.isfinite(std)]
        return float(std.max()) if std.size else float("nan")


@dataclass(frozen=True)
class TrackingData:
    """Everything the figure shows. ``series`` is keyed by ``SeriesSpec.name``."""

    time_s: np.ndarray
    series: dict[str, TrackedSeries]
    labels: tuple[str, ...]
    zoom_s: tuple[float, float]
    title: str = ""
    notes: dict[str, Any] = field(default_factory=dict)

    @property
    def n_runs(self) -> int:
        return len(self.labels)

    @property
    def zoom(self) -> slice:
        t = self.time_s
        start, stop = np.searchsorted(t, self.zoom_s[0]), np.searchsorted(t, self.zoom_s[1], side="right")
        return slice(int(start), int(stop))

    def summary(self) -> dict[str, dict[str, float]]:
        """Per series: RMS tracking error of the mean and the largest std, full run and zoom."""
        return {
            name: {
                "rms_error": s.tracking_error(),
                "rms_error_zoom": s.tracking_error(self.zoom),
                "max_std": s.max_std(),
                "max_std_zoom": s.max_std(self.zoom),
            }
            for name, s in self.series.items()
        }


def compute_tracking(runs: Sequence[dict[str, np.ndarray]], labels: Sequence[str] | None = None,
                     zoom_s: tuple[float, float] = DEFAULT_ZOOM_S, title: str = "",
                     notes: dict[str, Any] | None = None) -> TrackingData:
    """Stack the runs' signals on the longest run's time grid and reduce across runs."""
    from walktune.errors import ConfigurationError

    if not runs:
        raise ConfigurationError("tracking plot: no runs to plot")
    if any(r is None or "time_s" not in r for r in runs):
        raise ConfigurationError("tracking plot: every run needs logged signals (simulate(..., log_signals=True))")
    zoom = (float(zoom_s[0]), float(zoom_s[1]))
    if not zoom[1] > zoom[0]:
        raise ConfigurationError(f"zoom window must have end > start, got {zoom_s}")
    labels = tuple(labels) if labels is not None else tuple(f"run {i}" for i in range(len(runs)))
    if len(labels) != len(runs):
        raise ConfigurationError("tracking plot: one label per run")
    longest = max(runs, key=lambda r: len(r["time_s"]))
    time_s = np.asarray(longest["time_s"], dtype=float)
    n = time_s.size

    def stacked(signal: str, column: int) -> np.ndarray:
        out = np.full((len(runs), n), np.nan)
        for i, run in enumerate(runs):
            values = np.asarray(run[signal], dtype=float)
            values = values[:, column] if values.ndim == 2 else values
            out[i, : min(values.size, n)] = values[:n]
        return out

    series = {}
    for spec in SERIES:
        measured = Band.of(stacked(*spec.measured))
        reference = Band.of(stacked(*spec.reference)) if spec.reference is not None else None
        series[spec.name] = TrackedSeries(spec, measured, reference)
    return TrackingData(time_s, series, labels, zoom, title, dict(notes or {}))


# --------------------------------------------------------------------------------------------
# Drawing
# --------------------------------------------------------------------------------------------
_COLOURS = {"x": "#1f77b4", "y": "#d62728", "z": "#2ca02c", "left": "#1f77b4", "right": "#d62728"}


def _panels() -> list[str]:
    seen: list[str] = []
    for s in SERIES:
        if s.panel not in seen:
            seen.append(s.panel)
    return seen


def plot_tracking(data: TrackingData, path: str | Path, formats: Sequence[str] = ("png", "svg"),
                  dpi: int = 110) -> list[Path]:
    """Draw ``data``: one row per panel (CoM x, CoM y, ZMP x, ZMP y, angular momentum, foot
    forces), the full run left and the zoom right. Measured: solid, +/- std shaded; reference:
    dashed (its std shaded lightly). Writes ``path`` with each suffix in ``formats``."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    path = Path(path)
    panels = _panels()
    fig, axes = plt.subplots(len(panels), 2, figsize=(13, 2.1 * len(panels) + 0.8), sharex="col",
                             gridspec_kw={"width_ratios": [2.2, 1]}, squeeze=False)
    t = data.time_s
    # The full run is drawn at most ~1000 points (the zoom at full rate): light SVGs, same picture.
    step = max(1, int(np.ceil(t.size / 1000)))
    windows = (slice(0, None, step), slice(data.zoom.start, data.zoom.stop, 1))
    for row, panel in enumerate(panels):
        for col, window in enumerate(windows):
            ax = axes[row, col]
            tw = t[window]
            for s in data.series.values():
                if s.spec.panel != panel:
                    continue
                colour = _COLOURS.get(s.spec.label, "k")
                m = s.measured
                ax.plot(tw, m.mean[window], color=colour, lw=1.1, label=f"{s.spec.label} measured")
                ax.fill_between(tw, (m.mean - m.std)[window], (m.mean + m.std)[window], color=colour, alpha=0.25, lw=0,
                                rasterized=True)
                if s.reference is not None:
                    r = s.reference
                    ax.plot(tw, r.mean[window], color=colour, lw=1.0, ls="--", alpha=0.9, label=f"{s.spec.label} reference")
                    ax.fill_between(tw, (r.mean - r.std)[window], (r.mean + r.std)[window], color=colour, alpha=0.1,
                                    lw=0, rasterized=True)
            if col == 0:
                ax.set_ylabel(panel, fontsize=8)
                ax.axvspan(*data.zoom_s, color="0.85", alpha=0.5, lw=0)
                ax.legend(fontsize=6.5, ncol=3, loc="upper left", framealpha=0.7)
            ax.grid(alpha=0.3)
            ax.tick_params(labelsize=7)
    axes[-1, 0].set_xlabel("time [s]")
    axes[-1, 1].set_xlabel(f"time [s] (zoom {data.zoom_s[0]:g}-{data.zoom_s[1]:g} s)")
    axes[0, 0].set_title("(a) full run", fontsize=9)
    axes[0, 1].set_title("(b) zoom", fontsize=9)
    title = data.title or "Tracking"
    fig.suptitle(f"{title}: mean $\\pm$ std over {data.n_runs} run{'s' if data.n_runs != 1 else ''}", fontsize=10)
    fig.subplots_adjust(left=0.08, right=0.985, bottom=0.06, top=0.94, wspace=0.14, hspace=0.12)
    from walktune.reports.convergence import save_figure_file

    written = []
    for fmt in formats:
        out = path.with_suffix(f".{fmt}")
        out.parent.mkdir(parents=True, exist_ok=True)
        save_figure_file(fig, out, dpi=dpi)
        written.append(out)
    plt.close(fig)
    return written


__all__ = ["Band", "DEFAULT_ZOOM_S", "SERIES", "SeriesSpec", "TrackedSeries", "TrackingData", "compute_tracking",
           "plot_tracking"]
