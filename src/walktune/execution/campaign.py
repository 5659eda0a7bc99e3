"""Campaigns: the paper's experiment (algorithms x objectives x independent runs) as one resumable job.

Every (algorithm, objective, run) is an ordinary study - one SQLite file written by the engine's
``StudyStore``, resumable on its own with ``walktune tune --resume`` - inside one campaign folder::

    DIR/campaign.json                        the manifest: settings, the list of studies, sessions
    DIR/studies/<algo>-<objective>-run<k>.sqlite

The studies are ``execution.study.Study`` objects driven by the one ``execution.scheduler``
loop, as ``tune`` drives one: each study scores outcomes with its own objective, so one executor
serves them all (every other part of the walk - robot, model, trajectory, duration, problem - is
the campaign's, shared). Resume is the study's own: a killed campaign continued with
``resume=True`` ends with exactly ``budget`` evaluations per study and none repeated.

Per-run seeds are derived from the campaign seed with ``run_seed`` (numpy ``SeedSequence`` keyed by
run index, algorithm and objective): deterministic, and different for every study, so runs are
independent (random search on G1 and on G2 does not evaluate the same points).
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import socket
import time
import zlib
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from walktune.errors import ConfigurationError, StudyError
from walktune.execution import make_executor
from walktune.execution.base import Executor
from walktune.execution.evaluation import EvaluationOutcome, score_outcome
from walktune.storage.manifest import (
    CAMPAIGN_FILE,
    MANIFEST_KIND,
    MANIFEST_VERSION,
    campaign_wall_time_s,
    confined,
    manifest_path,
    read_manifest,
    write_manifest,
)
from walktune.execution.presets import CAMPAIGN_PRESET, PAPER_ALGORITHM_OPTIONS, PRESETS, preset
from walktune.execution.scheduler import DEFAULT_MAX_ATTEMPTS, Scheduler
from walktune.execution.settings import StudySettings, walktune_version
from walktune.execution.study import Study
from walktune.execution.tuning import check_executor
from walktune.objectives import get_objective
from walktune.optimisers import optimiser_class
from walktune.storage import EvaluationRecord, Lease, StudyStatus

STUDIES_DIR = "studies"
DEFAULT_ALGORITHMS: tuple[str, ...] = ("ga", "cmaes", "de", "es", "random")
DEFAULT_OBJECTIVES: tuple[str, ...] = ("g1", "g2")
DEFAULT_PRESET = CAMPAIGN_PRESET
# Set per study from the grid; every other StudySettings field is shared through the template.
_PER_STUDY = ("algorithm", "objective", "seed", "options")
_SHARED = tuple(f.name for f in dataclasses.fields(StudySettings) if f.name not in _PER_STUDY)
_DEFAULT_TEMPLATE = StudySettings(**{k: v for k, v in PRESETS[CAMPAIGN_PRESET].items() if k in _SHARED})


def run_seed(campaign_seed: int, algorithm: str, objective: str, run: int) -> int:
    """The optimiser seed of run ``run`` (0-based) of ``algorithm`` on ``objective``: a 32-bit integer."""
    key = (int(run), zlib.crc32(algorithm.encode()), zlib.crc32(objective.encode()))
    return int(np.random.SeedSequence(int(campaign_seed), spawn_key=key).generate_state(1, np.uint32)[0])


def study_filename(algorithm: str, objective: str, run: int) -> str:
    return f"{algorithm}-{objective}-run{run:02d}.sqlite"


@dataclass(frozen=True)
class StudyEntry:
    """One study of a campaign; ``path`` is relative to the campaign folder."""

    algorithm: str
    objective: str
    run: int
    seed: int
    path: str

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class CampaignSettings:
    """A grid of studies: algorithms x objectives x runs, each made from the ``study`` template.

    ``study`` holds what the studies share (budget, popsize, the walk, bounds, robust scoring); its
    algorithm, objective, seed and options are set per study: the seed derived from the campaign
    ``seed`` (``run_seed``), the options from ``options`` (algorithm -> optimiser options).
    """

    algorithms: tuple[str, ...] = DEFAULT_ALGORITHMS
    objectives: tuple[str, ...] = DEFAULT_OBJECTIVES
    runs: int = PRESETS[CAMPAIGN_PRESET]["runs"]
    seed: int = 0
    options: dict[str, dict[str, Any]] = field(default_factory=dict)
    preset: str | None = None
    study: StudySettings = _DEFAULT_TEMPLATE

    @classmethod
    def build(cls, **values: Any) -> CampaignSettings:
        """From flat settings: grid fields, and shared study fields (budget, popsize, duration_s...)."""
        shared = {k: values.pop(k) for k in list(values) if k in _SHARED}
        unknown = sorted(set(values) - {f.name for f in dataclasses.fields(cls)} - {"study"})
        if unknown:
            raise ConfigurationError(f"unknown campaign setting(s): {', '.join(unknown)}")
        template = dataclasses.replace(values.pop("study", _DEFAULT_TEMPLATE), **shared)
        return cls(**values, study=template)

    @classmethod
    def from_preset(cls, name: str | None, **explicit: Any) -> CampaignSettings:
        """The preset's values (default ``laptop``) overridden by every explicit, non-None value."""
        name = DEFAULT_PRESET if name is None else name
        values = preset(name, campaign=True)
        values.pop("algorithm", None)  # a campaign compares algorithms: its grid names them
        values.update({k: v for k, v in explicit.items() if v is not None})
        if "options" not in explicit:  # the preset's options of the algorithms in the campaign
            chosen = {str(a).strip().lower() for a in _as_tuple(values.get("algorithms", DEFAULT_ALGORITHMS), "algorithms")}
            values["options"] = {a: dict(o) for a, o in values.get("options", {}).items() if a in chosen}
        return cls.build(preset=name, **values)

    @property
    def budget(self) -> int:
        return self.study.budget

    @property
    def popsize(self) -> int | None:
        return self.study.popsize

    @property
    def duration_s(self) -> float:
        return self.study.duration_s

    def resolved(self) -> CampaignSettings:
        """Validate every setting; algorithm names become the registry's canonical ones."""
        algorithms = tuple(optimiser_class(a).name for a in _as_tuple(self.algorithms, "algorithms"))
        objectives = tuple(str(o).lower() for o in _as_tuple(self.objectives, "objectives"))
        for name, values in (("algorithm", algorithms), ("objective", objectives)):
            duplicates = sorted({v for v in values if values.count(v) > 1})
            if duplicates:
                raise ConfigurationError(f"{name} listed twice: {', '.join(duplicates)}")
        for objective in objectives:
            get_objective(objective)
        if isinstance(self.runs, bool) or not isinstance(self.runs, (int, np.integer)) or self.runs < 1:
            raise ConfigurationError(f"runs must be an integer >= 1, got {self.runs!r}")
        if not isinstance(self.seed, (int, np.integer)) or isinstance(self.seed, bool) or not 0 <= self.seed < 2**32:
            raise ConfigurationError(f"seed must be an integer in [0, 2**32), got {self.seed!r}")
        if not isinstance(self.options, dict) or not all(isinstance(o, dict) for o in self.options.values()):
            raise ConfigurationError("options must map an algorithm to its options")
        unknown = sorted(set(self.options) - set(algorithms))
        if unknown:
            raise ConfigurationError(f"options given for algorithms not in the campaign: {', '.join(unknown)}")
        resolved = dataclasses.replace(
            self, algorithms=algorithms, objectives=objectives, runs=int(self.runs), seed=int(self.seed),
            options={a: dict(o) for a, o in self.options.items() if o},
            study=dataclasses.replace(self.study, duration_s=float(self.study.duration_s)),
        )
        for entry in resolved.studies():  # budget, popsize, duration, robot name, options...
            resolved.study_settings(entry).resolved()
        return resolved

    def studies(self) -> list[StudyEntry]:
        """Every study, algorithm-major (algorithm, objective, run)."""
        return [
            StudyEntry(a, o, r, run_seed(self.seed, a, o, r), f"{STUDIES_DIR}/{study_filename(a, o, r)}")
            for a in self.algorithms for o in self.objectives for r in range(self.runs)
        ]

    def study_settings(self, entry: StudyEntry) -> StudySettings:
        return dataclasses.replace(self.study, algorithm=entry.algorithm, objective=entry.objective,
                                   seed=entry.seed, options=dict(self.options.get(entry.algorithm, {})))

    @property
    def total_budget(self) -> int:
        return len(self.algorithms) * len(self.objectives) * self.runs * self.budget

    def to_dict(self) -> dict[str, Any]:
        """Flat, as in the manifest: the grid's fields and the shared study fields."""
        shared = {k: v for k, v in self.study.to_dict().items() if k in _SHARED}
        return {"algorithms": list(self.algorithms), "objectives": list(self.objectives), "runs": self.runs,
                "seed": self.seed, "options": self.options, "preset": self.preset, **shared}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> CampaignSettings:
        """From a manifest's settings; each value is type-checked (ConfigurationError)."""
        template = StudySettings.from_dict({k: v for k, v in data.items() if k in _SHARED})
        grid = {k: data[k] for k in ("algorithms", "objectives", "runs", "seed", "options", "preset") if k in data}
        for name in ("algorithms", "objectives"):
            if not isinstance(grid.get(name), list) or not all(isinstance(v, str) for v in grid[name]):
                raise ConfigurationError(f"setting {name!r} must be a list of names")
            grid[name] = tuple(grid[name])
        if grid.get("preset") is not None and not isinstance(grid["preset"], str):
            raise ConfigurationError("setting 'preset' must be a text")
        return cls(**grid, study=template)

    def mismatches(self, requested: dict[str, Any]) -> list[str]:
        """Requested settings that differ from this (stored) campaign's, as readable phrases."""
        out = []
        for name, value in requested.items():
            stored = getattr(self.study if name in _SHARED else self, name)
            if name == "algorithms":
                value = tuple(optimiser_class(a).name for a in _as_tuple(value, name))
            elif name == "objectives":
                value = tuple(str(o).lower() for o in _as_tuple(value, name))
            elif name == "duration_s":
                value = float(value)
            elif name == "options":
                value = {a: dict(o) for a, o in value.items() if o}
            if value != stored:
                out.append(f"{name} {_show(value)} (the campaign has {_show(stored)})")
        return out


def _as_tuple(values: Any, name: str) -> tuple[str, ...]:
    if isinstance(values, str):
        values = [v for v in values.split(",")]
    values = tuple(str(v).strip() for v in values)
    if not values or any(not v for v in values):
        raise ConfigurationError(f"{name} must be a non-empty comma-separated list, got {','.join(values)!r}")
    return values


def _show(value: Any) -> str:
    if isinstance(value, tuple):
        return ",".join(map(str, value))
    return repr(value)


def campaign_settings(directory: str | Path) -> CampaignSettings:
    """A campaign folder's settings, checked like new ones (StudyError if unusable)."""
    data = read_manifest(directory)
    try:
        return CampaignSettings.from_dict(data["settings"]).resolved()
    except (ConfigurationError, KeyError, TypeError, ValueError) as exc:
        raise StudyError(f"campaign {str(directory)!r} has unusable settings: {exc}") from None


def rescore(outcome: EvaluationOutcome, objective: str) -> float:
    """``objective``'s score of an evaluated walk (what each study of a campaign records)."""
    return score_outcome(outcome, objective)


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
        raise StudyError(f"{str(directory)!r} already holds a campaign; continue it with --resume or choose another --out")
    if (directory / STUDIES_DIR).exists() and any((directory / STUDIES_DIR).iterdir()):
        raise StudyError(f"{str(directory / STUDIES_DIR)!r} is not empty; choose another --out")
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


def _open_studies(directory: Path, settings: CampaignSettings) -> list[Study]:
    """Every study of the campaign, created or resumed (each must keep the campaign's settings)."""
    studies: list[Study] = []
    try:
        for entry in settings.studies():
            path = confined(directory, entry.path)
            expected = settings.study_settings(entry).resolved()
            label = entry.path
            if path.exists():
                checked = {k: v for k, v in expected.to_dict().items() if k not in ("synthetic_cost_s", "synthetic_cost")}
                studies.append(Study.resume(path, checked, label=label))
            else:
                studies.append(Study.create(path, expected, label=label))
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
                return _drive(directory, manifest, settings, studies, pool, on_progress, on_start, should_stop,
                              poll_s, manifest_every_s, max_attempts)
            finally:
                for study in studies:
                    study.close()
    finally:
        if owned:
            pool.close()


@contextlib.contextmanager
def _campaign_lease(directory: Path, manifest: dict[str, Any], pool: Executor, resume: bool) -> Iterator[None]:
    """Hold the campaign's lease; a new campaign starts its workers first (a setup error - robot,
    model, trajectory - comes before anything is written), then writes its manifest."""
    if not resume:
        pool.start()
        directory.mkdir(parents=True, exist_ok=True)
    lease = Lease.acquire(manifest_path(directory))
    try:
        if not resume:
            write_manifest(directory, manifest)
        yield
    finally:
        lease.release()


def _drive(
    directory: Path, manifest: dict[str, Any], settings: CampaignSettings, studies: list[Study], pool: Executor,
    on_progress: Callable[[CampaignProgress], None] | None, on_start: Callable[[CampaignSettings, int], None] | None,
    should_stop: Callable[[], bool], poll_s: float, manifest_every_s: float, max_attempts: int,
) -> CampaignResult:
    started = time.perf_counter()
    total = sum(s.budget for s in studies)
    done_at_start = sum(s.done for s in studies)
    if on_start is not None:
        on_start(settings, done_at_start)
    session = _Session(directory, manifest, pool.name, done_at_start)
    if done_at_start < total:
        pool.start()
        session.record["workers"] = pool.n_workers
        manifest["status"] = str(StudyStatus.RUNNING)
    session.refresh(done_at_start)

    def report(study: Study, record: EvaluationRecord) -> None:
        done = sum(s.done for s in studies)
        if on_progress is not None:
            elapsed = time.perf_counter() - started
            on_progress(CampaignProgress(
                done, total, sum(s.finished for s in studies), len(studies), sum(s.walked for s in studies),
                (done - done_at_start) / elapsed if elapsed > 0 else 0.0, elapsed,
            ))
        session.refresh(done, every_s=manifest_every_s)

    scheduler = Scheduler(pool, studies, on_record=report, should_stop=should_stop, poll_s=poll_s,
                          max_attempts=max_attempts)
    try:
        stopped = scheduler.run()
    except BaseException:
        session.refresh(sum(s.done for s in studies), StudyStatus.INTERRUPTED)
        raise
    status = _campaign_status(studies, stopped)
    done = sum(s.done for s in studies)
    session.refresh(done, status)
    summaries = [StudySummary(StudyEntry(**e), s.done, s.budget, None if s.best is None else s.best.score, s.walked,
                              s.final_status(stopped)) for e, s in zip(manifest["studies"], studies)]
    return CampaignResult(directory, status, done, total, done - done_at_start, time.perf_counter() - started, summaries)


def _campaign_status(studies: list[Study], stopped: bool) -> StudyStatus:
    if all(s.finished for s in studies):
        return StudyStatus.FINISHED
    if stopped:
        return StudyStatus.INTERRUPTED
    return StudyStatus.FAILED


__all__ = [
    "CAMPAIGN_FILE",
    "DEFAULT_ALGORITHMS",
    "DEFAULT_OBJECTIVES",
    "DEFAULT_PRESET",
    "PAPER_ALGORITHM_OPTIONS",
    "PRESETS",
    "CampaignProgress",
    "CampaignResult",
    "CampaignSettings",
    "StudyEntry",
    "StudySummary",
    "campaign_settings",
    "campaign_wall_time_s",
    "manifest_path",
    "read_manifest",
    "rescore",
    "run_campaign",
    "run_seed",
]
