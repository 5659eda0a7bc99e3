"""Which kind of study a settings record asks for: ``Study`` (full fidelity) or ``FidelityStudy`` (rungs).

The two are siblings over one ``StudyCore`` (``tuning.study``); the choice lives here, above both, so
that neither imports the other to pick (``run_study`` and
``run_campaign`` open every study through these two functions).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from walktune.tuning.fidelity_study import FidelityStudy
from walktune.tuning.settings import StudySettings
from walktune.tuning.study import Study, StudyCore, open_stored


def study_class(settings: StudySettings) -> type[StudyCore]:
    """The study kind of ``settings``: multi-fidelity rungs of the robust trials, or every trial at once."""
    return Study if settings.fidelity == "full" else FidelityStudy


def create_study(path: str | Path, settings: StudySettings, label: str = "") -> StudyCore:
    """A new study file at ``path`` (StudyError if one is there)."""
    resolved = settings.resolved()
    return study_class(resolved).create(path, resolved, label)


def resume_study(path: str | Path, requested: dict[str, Any] | None = None, label: str = "") -> StudyCore:
    """Continue the study at ``path``; each ``requested`` setting must match the stored one (StudyError)."""
    store, settings = open_stored(path, requested)
    return study_class(settings).from_store(store, settings, label)


__all__ = ["create_study", "resume_study", "study_class"]
