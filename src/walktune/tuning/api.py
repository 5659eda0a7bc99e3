"""The product's Python API for studies: ``walktune.tune`` (one study) and ``walktune.campaign``.

Keyword settings are ``StudySettings`` / ``CampaignSettings`` fields, e.g.
``walktune.tune("s.sqlite", algorithm="ga", budget=600, popsize=20)``; on ``resume=True`` the
given settings must match the stored ones (StudyError otherwise).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from walktune.execution.base import Executor
from walktune.tuning.campaign import CampaignResult, run_campaign
from walktune.tuning.campaign_settings import CampaignSettings
from walktune.tuning.presets import study_preset
from walktune.tuning.run import StudyResult, run_study
from walktune.tuning.settings import StudySettings, check_setting_names


def tune(study: str | Path, *, resume: bool = False, preset: str | None = None,
         executor: str | Executor = "process", workers: int | None = None, address: str | None = None,
         **settings: Any) -> StudyResult:
    """Run a new study (or ``resume`` one) to its budget; returns its result (best record, status)."""
    check_setting_names(settings)
    values = study_preset(preset, settings)
    common = {"executor": executor, "workers": workers, "address": address}
    if resume:
        return run_study(study, resume=True, requested=values, **common)
    return run_study(study, StudySettings(**values), **common)


def campaign(directory: str | Path, *, resume: bool = False, preset: str | None = None,
             executor: str | Executor = "process", workers: int | None = None, address: str | None = None,
             **settings: Any) -> CampaignResult:
    """Run a new campaign in ``directory`` (or ``resume`` it): every algorithm x objective x run."""
    check_setting_names(settings)
    common = {"executor": executor, "workers": workers, "address": address}
    if resume:
        return run_campaign(directory, resume=True, requested=settings, **common)
    return run_campaign(directory, CampaignSettings.from_preset(preset, **settings), **common)


__all__ = ["campaign", "tune"]
