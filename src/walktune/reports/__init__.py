"""Reports: the comparison report of a campaign (convergence, tables, tuned gains) and validation plots.

matplotlib and scipy are imported only when a plot is drawn or a statistic computed.
"""

from __future__ import annotations

# Comparison report (walktune report DIR): walktune.reports.report
from walktune.reports.report import build_report, compute_report  # noqa: E402

__all__ = ["build_report", "compute_report"]
