"""The spread of the tuned gains: each run's best gain set, normalised to the bounds, per algorithm.

One row of panels per objective; for each of the 14 gains, a box and the points of every run, one
colour per algorithm. W_f and K_zmp (which the paper discusses: higher under G2 than under G1) are
shaded.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from walktune.gains import GAIN_NAMES
from walktune.reports.convergence import _pyplot, algorithm_label, objective_label, save_figure

GAIN_TEX = {
    "w_force": r"$W_f$", "w_force_rate_xy": r"$W_{\dot f,xy}$", "w_force_rate_z": r"$W_{\dot f,z}$",
    "w_linear_momentum_xy": r"$W_{h_p,xy}$", "w_linear_momentum_z": r"$W_{h_p,z}$",
    "w_angular_momentum": r"$W_{h_\omega}$", "w_contact_position": r"$W_p$", "k_zmp": r"$K_{zmp}$",
    "k_com": r"$K_{com}$", "k_foot_linear": r"$k_F$", "k_foot_angular": r"$k_{\omega F}$",
    "k_com_qp": r"$K^p_{CoM}$", "k_torso_height": r"$k_{zT}$", "k_torso_angular": r"$k_{\omega T}$",
}
HIGHLIGHT = ("w_force", "k_zmp")


def plot_gain_spread(spread: pd.DataFrame, algorithms: list[str], objectives: list[str], stem: Path) -> list[Path]:
    plt = _pyplot()
    fig, axes = plt.subplots(len(objectives), 1, figsize=(13.5, 3.3 * len(objectives)), squeeze=False, sharex=True)
    cmap = plt.get_cmap("tab10")
    n_alg = max(1, len(algorithms))
    width = 0.8 / n_alg
    for ax, objective in zip(axes[:, 0], objectives):
        sub = spread[spread["objective"] == objective]
        for i, gain in enumerate(GAIN_NAMES):
            if gain in HIGHLIGHT:
                ax.axvspan(i - 0.45, i + 0.45, color="gold", alpha=0.18, lw=0)
        for k, algorithm in enumerate(algorithms):
            colour = cmap(k % 10)
            offset = -0.4 + width * (k + 0.5)
            values = [sub[(sub["algorithm"] == algorithm) & (sub["gain"] == g)]["normalised"].to_numpy(dtype=float)
                      for g in GAIN_NAMES]
            positions = np.arange(len(GAIN_NAMES)) + offset
            present = [(p, v) for p, v in zip(positions, values) if v.size]
            if not present:
                continue
            ax.boxplot([v for _, v in present], positions=[p for p, _ in present], widths=width * 0.8,
                       showfliers=False, patch_artist=True, manage_ticks=False,
                       boxprops={"facecolor": (*colour[:3], 0.25), "edgecolor": colour, "lw": 0.8},
                       medianprops={"color": colour, "lw": 1.4}, whiskerprops={"color": colour, "lw": 0.8},
                       capprops={"color": colour, "lw": 0.8})
            for p, v in present:
                ax.plot(np.full(v.size, p), v, "o", ms=3.0, color=colour, alpha=0.9, zorder=3)
            ax.plot([], [], "s", color=colour, label=algorithm_label(algorithm))
        ax.set_ylim(-0.05, 1.05)
        ax.set_ylabel("normalised value\n(0 = lower, 1 = upper bound)", fontsize=9)
        ax.set_title(f"Best gains of each run, optimising {objective_label(objective)}", fontsize=10)
        ax.grid(True, axis="y", alpha=0.3)
        if objective == objectives[0]:
            ax.legend(fontsize=8, ncol=len(algorithms), loc="lower right", bbox_to_anchor=(1.0, 1.0), frameon=False,
                      borderaxespad=0.2)
    ax = axes[-1, 0]
    ax.set_xticks(np.arange(len(GAIN_NAMES)))
    ax.set_xticklabels([GAIN_TEX.get(g, g) for g in GAIN_NAMES], fontsize=10)
    ax.set_xlim(-0.6, len(GAIN_NAMES) - 0.4)
    fig.tight_layout()
    return save_figure(fig, stem)


__all__ = ["GAIN_TEX", "HIGHLIGHT", "plot_gain_spread"]
