"""Reports: the comparison report of a campaign (convergence, tables, tuned gains) and validation plots.

Submodules are imported on use (matplotlib is loaded only when a plot is drawn).
"""

from __future__ import annotations

# Comparison report (walktune report DIR): walktune.reports.report
from walktune.reports.report import build_report, compute_report  # noqa: E402

__all__ = ["build_report", "compute_report"]
