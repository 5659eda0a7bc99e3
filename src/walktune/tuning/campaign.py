"""Campaigns: the paper's experiment (algorithms x objectives x independent runs) as one resumable job.

Every (algorithm, objective, run) is an ordinary study - one SQLite file written by the engine's
``StudyStore``, resumable on its own with ``walktune tune --resume`` - inside one campaign folder::

    DIR/campaign.json                        the manifest: settings, the list of studies, sessions
    DIR/studies/<algo>-<objective>-run<k>.sqlite

The studies are ``tuning.study.Study`` objects driven by the one driver (``tuning.drive``, over the
one ``execution.scheduler`` loop), as ``tune`` drives one: each study scores outcomes with its own objective, so one executor
serves them all (every other part of the walk - robot, model, trajectory, duration, problem - is
the campaign's, shared). Resume is the study's own: a killed campaign continued with
``resume=True`` ends with exactly ``budget`` evaluations per study and none repeated.

Per-run seeds are derived from the campaign seed with ``run_seed`` (numpy ``SeedSequence`` keyed by
run index, algorithm and objective): deterministic, and different for every study, so runs are
independent (random search on G1 and on G2 does not evaluate the same points).
"""

from __future__ import annotations

import contextlib
import os
import socket
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from walktune.errors import ConfigurationError, StudyError
from walktune.execution import check_executor, make_executor
from walktune.execution.base import Executor
from walktune.execution.scheduler import DEFAULT_MAX_ATTEMPTS
from walktune.storage import EvaluationRecord, Lease, StudyStatus
from walktune.storage.manifest import MANIFEST_KIND, MANIFEST_VERSION, confined, manifest_path, read_manifest, write_manifest
from walktune.tuning.campaign_settings import STUDIES_DIR, CampaignSettings, StudyEntry
from walktune.tuning.drive import Session, Tally, Watcher, drive
from walktune.tuning.settings import walktune_version
from walktune.tuning.studies import create_study, resume_study
from walktune.tuning.study import StudyCore


def campaign_settings(directory: str | Path) -> CampaignSettings:
    """A campaign folder's settings, checked like new ones (StudyError if unusable)."""
    data = read_manifest(directory)
    try:
        return CampaignSettings.from_dict(data["settings"]).resolved()
    except (ConfigurationError, KeyError, TypeError, ValueError) as exc:
        raise StudyError(f"campaign {str(directory)!r} has unusable settings: {exc}") from None


# --- results -----------------------------------------------------------------------------------
@dataclass(frozen=True)
class CampaignProgress:
    done: int
    total: int
    studies_finished: int
    n_studies: int
    studies_walked: int  # studies with at least one full walk
    evaluations_per_s: float
    elapsed_s: float


@dataclass(frozen=True)
class StudySummary:
    entry: StudyEntry
    done: int
    budget: int
    best_score: float | None
    best_success: bool
    status: StudyStatus


@dataclass(frozen=True)
class CampaignResult:
    directory: Path
    status: StudyStatus
    done: int
    total: int
    new_evaluations: int
    elapsed_s: float
    studies: list[StudySummary]


# --- running -----------------------------------------------------------------------------------
def _load_average() -> float | None:
    try:
        return float(os.getloadavg()[0])
    except (OSError, AttributeError):
        return None


class _Session:
    """This run's record in the manifest (``sessions``), refreshed as the campaign goes."""

    def __init__(self, directory: Path, manifest: dict[str, Any], executor: str, done: int) -> None:
        self.directory = directory
        self.manifest = manifest
        for session in manifest["sessions"]:  # a killed session has no end: its last refresh is its end
            if session.get("status") == "running":
                session["status"] = "killed"
        self.record: dict[str, Any] = {
            "started_at": time.time(), "updated_at": time.time(), "wall_s": 0.0, "status": "running",
            "executor": executor, "workers": None, "host": socket.gethostname(), "cpu_count": os.cpu_count(),
            "evaluations_at_start": done, "evaluations": done, "load_average_1min": [],
        }
        manifest["sessions"].append(self.record)
        self._last = time.perf_counter()

    def refresh(self, done: int, status: StudyStatus | None = None, every_s: float = 0.0) -> None:
        if status is None and time.perf_counter() - self._last < every_s:
            return
        self._last = time.perf_counter()
        now = time.time()
        self.record.update(updated_at=now, wall_s=round(now - self.record["started_at"], 3), evaluations=done)
        load = _load_average()
        if load is not None:
            self.record["load_average_1min"].append(round(load, 2))
        if status is not None:
            self.record["status"] = self.manifest["status"] = str(status)
        write_manifest(self.directory, self.manifest)


def _new_manifest(directory: Path, settings: CampaignSettings) -> dict[str, Any]:
    if manifest_path(directory).exists():
        raise StudyError(f"{str(directory)!r} already holds a campaign; continue it with --resume or choose another --out-dir")
    if (directory / STUDIES_DIR).exists() and any((directory / STUDIES_DIR).iterdir()):
        raise StudyError(f"{str(directory / STUDIES_DIR)!r} is not empty; choose another --out-dir")
    return {
        "kind": MANIFEST_KIND, "version": MANIFEST_VERSION, "walktune_version": walktune_version(),
        "created_at": time.time(), "status": str(StudyStatus.CREATED), "settings": settings.to_dict(),
        "studies": [e.to_dict() for e in settings.studies()], "sessions": [],
    }


def _stored_campaign(directory: Path, requested: dict[str, Any] | None) -> tuple[dict[str, Any], CampaignSettings]:
    manifest = read_manifest(directory)
    settings = campaign_settings(directory)
    mismatches = settings.mismatches(requested or {})
    if mismatches:
        raise StudyError(f"cannot resume {str(directory)!r} with different settings: {'; '.join(mismatches)}")
    if [StudyEntry(**e) for e in manifest["studies"]] != settings.studies():
        raise StudyError(f"campaign {str(directory)!r} is inconsistent: its study list does not match its settings")
    return manifest, settings


def _open_studies(directory: Path, settings: CampaignSettings) -> list[StudyCore]:
    """Every study of the campaign, created or resumed (each must keep the campaign's settings)."""
    studies: list[StudyCore] = []
    try:
        for entry in settings.studies():
            path = confined(directory, entry.path)
            expected = settings.study_settings(entry).resolved()
            label = entry.path
            if path.exists():
                checked = {k: v for k, v in expected.to_dict().items() if k not in ("synthetic_cost_s", "synthetic_cost")}
                studies.append(resume_study(path, checked, label=label))
            else:
                studies.append(create_study(path, expected, label=label))
    except BaseException:
        for study in studies:
            study.close()
        raise
    return studies


def run_campaign(
    directory: str | Path,
    settings: CampaignSettings | None = None,
    *,
    resume: bool = False,
    requested: dict[str, Any] | None = None,
    executor: str | Executor = "process",
    workers: int | None = None,
    address: str | None = None,
    on_progress: Callable[[CampaignProgress], None] | None = None,
    on_start: Callable[[CampaignSettings, int], None] | None = None,
    should_stop: Callable[[], bool] = lambda: False,
    poll_s: float = 0.25,
    manifest_every_s: float = 30.0,
    max_attempts: int = DEFAULT_MAX_ATTEMPTS,
) -> CampaignResult:
    """Run (or continue) every study of a campaign over one executor until all budgets are spent.

    Args:
        directory: the campaign folder (created; must not hold a campaign unless ``resume``).
        settings: the new campaign's settings (ignored on resume, see ``requested``).
        resume: continue the campaign in ``directory``.
        requested: on resume, settings the caller asked for explicitly; each must match.
        executor: ``process``, ``serial``, ``ray`` or an executor instance (its spec's objective
            does not matter: each study scores with its own).
        workers, address: passed to the executor.
        on_progress: called after each finished evaluation.
        on_start: called once with the settings and the evaluations already done.
        should_stop: polled every ``poll_s`` s; True ends the session as "interrupted" (finished
            evaluations are kept, running ones are asked again on resume).
        manifest_every_s: how often the session record in the manifest is refreshed.
        max_attempts: evaluations of a point whose worker died, in all (see ``execution.scheduler``).
    """
    check_executor(executor, workers)
    directory = Path(directory)
    if resume:
        manifest, settings = _stored_campaign(directory, requested)
    else:
        settings = (settings or CampaignSettings()).resolved()
        manifest = _new_manifest(directory, settings)
    owned = not isinstance(executor, Executor)
    spec = settings.study_settings(settings.studies()[0]).evaluation_spec()
    pool = make_executor(executor, spec, workers, address) if owned else executor
    try:
        with _campaign_lease(directory, manifest, pool, resume):
            studies = _open_studies(directory, settings)
            try:
                watcher = _KeepSession(directory, manifest, settings, studies, on_progress, on_start, pool,
                                       manifest_every_s)
                session = drive(studies, pool, watcher, should_stop=should_stop, poll_s=poll_s,
                                max_attempts=max_attempts)
                return _result(directory, manifest, studies, session)
            finally:
                for study in studies:
                    study.close()
    finally:
        if owned:
            pool.close()


def _result(directory: Path, manifest: dict[str, Any], studies: list[StudyCore], session: Session) -> CampaignResult:
    summaries = [StudySummary(StudyEntry(**e), s.done, s.budget, None if s.best is None else s.best.score, s.walked,
                              s.final_status(session.stopped)) for e, s in zip(manifest["studies"], studies)]
    return CampaignResult(directory, session.status, session.done, session.total, session.new_evaluations,
                          session.elapsed_s, summaries)


@contextlib.contextmanager
def _campaign_lease(directory: Path, manifest: dict[str, Any], pool: Executor, resume: bool) -> Iterator[None]:
    """Hold the campaign's lease; a new campaign starts its workers first (a setup error - robot,
    model, trajectory - comes before anything is written), then writes its manifest."""
    if not resume:
        pool.start()
        directory.mkdir(parents=True, exist_ok=True)
    lease = Lease.acquire(manifest_path(directory), what="campaign")
    try:
        if not resume:
            write_manifest(directory, manifest)
        yield
    finally:
        lease.release()


class _KeepSession(Watcher):
    """``run_campaign``'s callbacks, and its session record in the manifest, refreshed as the campaign goes."""

    def __init__(self, directory: Path, manifest: dict[str, Any], settings: CampaignSettings, studies: list[StudyCore],
                 on_progress: Callable[[CampaignProgress], None] | None,
                 on_start: Callable[[CampaignSettings, int], None] | None, pool: Executor, every_s: float) -> None:
        self.directory, self.manifest, self.settings, self.studies = directory, manifest, settings, studies
        self.on_progress, self.on_start, self.pool_name, self.every_s = on_progress, on_start, pool.name, every_s
        self.session: _Session | None = None

    def starting(self, done: int) -> None:
        if self.on_start is not None:
            self.on_start(self.settings, done)
        self.session = _Session(self.directory, self.manifest, self.pool_name, done)

    def running(self, pool: Executor, done: int, total: int) -> None:
        assert self.session is not None
        if done < total:
            self.session.record["workers"] = pool.n_workers
            self.manifest["status"] = str(StudyStatus.RUNNING)
        self.session.refresh(done)

    def recorded(self, study: StudyCore, record: EvaluationRecord, tally: Tally) -> None:
        assert self.session is not None
        if self.on_progress is not None:
            studies = self.studies
            self.on_progress(CampaignProgress(
                tally.done, tally.total, sum(s.finished for s in studies), len(studies), sum(s.walked for s in studies),
                tally.evaluations_per_s, tally.elapsed_s,
            ))
        self.session.refresh(tally.done, every_s=self.every_s)

    def aborted(self, done: int) -> None:
        if self.session is not None:
            self.session.refresh(done, StudyStatus.INTERRUPTED)

    def ended(self, status: StudyStatus, done: int) -> None:
        assert self.session is not None
        self.session.refresh(done, status)


__all__ = ["CampaignProgress", "CampaignResult", "StudySummary", "campaign_settings", "run_campaign"]
