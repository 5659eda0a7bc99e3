"""The validation experiment: a gain set on a held-out walk under drawn perturbations, on the executors.

``validate(...)`` -> ``ValidationReport`` (success rate overall and per kind, with 95 % intervals);
``collect_runs(...)`` gives the logged walks of a tracking plot (``reports.tracking``).
"""

from __future__ import annotations

from walktune.validation.plan import validation_plan
from walktune.validation.run import FixedWalks, Run, collect_runs, run_walks, validate
from walktune.validation.summary import GroupSummary, Trial, ValidationReport, wilson_interval

__all__ = [
    "FixedWalks", "GroupSummary", "Run", "Trial", "ValidationReport", "collect_runs", "run_walks", "validate",
    "validation_plan", "wilson_interval",
]
