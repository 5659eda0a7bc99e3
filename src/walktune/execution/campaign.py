"""Campaigns: the paper's experiment (algorithms x objectives x independent runs) as one resumable job.

Every (algorithm, objective, run) is an ordinary study - one SQLite file written by the engine's
``StudyStore``, resumable on its own with ``walktune tune --resume`` - inside one campaign folder::

    DIR/campaign.json                        the manifest: settings, the list of studies, sessions
    DIR/studies/<algo>-<objective>-run<k>.sqlite

All studies are driven together over **one** executor: whenever a worker is free, the study that
is least far through its budget (evaluations done or running / budget) and can be asked a point
supplies the next job, so a generational study waiting for the last members of its generation
never idles a core while the others have work, and many runs at once keep a cluster full.

Scheduling several studies over one executor, composed from the engine's public parts
(``open_study``, ``replay``, ``make_optimiser``, ``StudyStore``) without changing them:

* **One executor for every objective.** An executor is bound to one ``EvaluationSpec``, which names
  the objective. A simulated walk does not depend on the objective, so the executor runs with the
  first objective's spec and the driver re-scores each outcome with its study's objective from the
  outcome's walked time, duration, success and torque (exactly the fields ``g1``/``g2`` read; for
  studies of the executor's own objective the worker's score is used as is). Every other field of
  the spec (robot, model, trajectory, duration, problem) must be the same in all studies.
* **Global job ids.** Jobs carry a campaign-wide id, mapped back to (study, evaluation id).
* **Resume** is the engine's, per study: ``open_study(resume=True)`` then ``replay`` rebuilds each
  optimiser from its file, asked-but-unfinished points are evaluated again under their original
  ids, so a killed campaign continued with ``resume=True`` ends with exactly ``budget`` evaluations
  per study and none repeated.

Per-run seeds are derived from the campaign seed with ``run_seed`` (numpy ``SeedSequence`` keyed by
run index, algorithm and objective): deterministic, and different for every study, so runs are
independent (random search on G1 and on G2 does not evaluate the same points).
"""

from __future__ import annotations

import dataclasses
import json
import os
import socket
import time
import zlib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from walktune.errors import ConfigurationError, StudyError
from walktune.execution import EXECUTORS, make_executor
from walktune.execution.base import Executor, Job
from walktune.execution.evaluation import EvaluationOutcome, EvaluationSpec
from walktune.execution.tuning import StudySettings, evaluation_record, open_study, replay, walktune_version
from walktune.gains import Gains
from walktune.objectives import get_objective
from walktune.optimisers import Candidate, Optimiser, make_optimiser, optimiser_class
from walktune.simulation.result import EpisodeResult, Failure
from walktune.storage.study_store import StudyStore

CAMPAIGN_FILE = "campaign.json"
STUDIES_DIR = "studies"
MANIFEST_KIND = "walktune-campaign"
MANIFEST_VERSION = 1

DEFAULT_ALGORITHMS: tuple[str, ...] = ("ga", "cmaes", "de", "es", "random")
DEFAULT_OBJECTIVES: tuple[str, ...] = ("g1", "g2")

# The paper's algorithm settings that differ from the engine's defaults; the same as
# `walktune tune --preset paper` (cli/tune.py PAPER_OPTIONS): CMA-ES sigma^2 = 10 of the paper's
# code is sigma0 = 0.5 box widths in nevergrad 1.0.12.
PAPER_ALGORITHM_OPTIONS: dict[str, dict[str, Any]] = {"cmaes": {"sigma0": 0.5}}

# Presets: what a campaign uses for every setting not given explicitly.
#   paper:  the paper's experiment - 10 runs of 30 000 evaluations, population 100, 20 s walks.
#   laptop: the same experiment scaled to finish on a 2-core laptop within an hour: 5 algorithms x
#           2 objectives x 5 runs x 40 evaluations = 2 000 twenty-second walks. On an idle 2-core
#           machine a full walk costs ~2.3 s on one core and two workers give ~1.6x, so with ~80 %
#           of the evaluations walking the full 20 s (the rest fall early and return early) that is
#           ~1.2 s per evaluation, ~40 min in all. The population shrinks with the budget (10: four
#           generations) so that the generational methods still make generations; the walk keeps
#           its 20 s so that "a full walk" and the objectives mean what they mean in the paper;
#           5 runs is the fewest for which median and quartiles are order statistics of real runs.
PRESETS: dict[str, dict[str, Any]] = {
    "paper": {"budget": 30000, "popsize": 100, "runs": 10, "duration_s": 20.0,
              "options": PAPER_ALGORITHM_OPTIONS},
    "laptop": {"budget": 40, "popsize": 10, "runs": 5, "duration_s": 20.0,
               "options": PAPER_ALGORITHM_OPTIONS},
}
DEFAULT_PRESET = "laptop"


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
    """Everything that defines a campaign. ``options`` maps an algorithm to its optimiser options."""

    algorithms: tuple[str, ...] = DEFAULT_ALGORITHMS
    objectives: tuple[str, ...] = DEFAULT_OBJECTIVES
    runs: int = PRESETS[DEFAULT_PRESET]["runs"]
    budget: int = PRESETS[DEFAULT_PRESET]["budget"]
    popsize: int | None = PRESETS[DEFAULT_PRESET]["popsize"]
    seed: int = 0
    duration_s: float = PRESETS[DEFAULT_PRESET]["duration_s"]
    robot: str = "icub"
    robot_model: str | None = None
    trajectory: str = "forward"
    options: dict[str, dict[str, Any]] = field(default_factory=dict)
    preset: str | None = None
    problem: str = "walk"
    synthetic_cost_s: float = 0.0
    synthetic_cost: str = "sleep"

    @classmethod
    def from_preset(cls, preset: str | None, **explicit: Any) -> CampaignSettings:
        """The preset's values (default ``laptop``) overridden by every explicit, non-None value."""
        name = DEFAULT_PRESET if preset is None else preset
        if name not in PRESETS:
            raise ConfigurationError(f"unknown preset {name!r}; choose one of {', '.join(PRESETS)}")
        values = {k: v for k, v in PRESETS[name].items()}
        values.update({k: v for k, v in explicit.items() if v is not None})
        if "options" not in explicit:  # the preset's options of the algorithms in the campaign
            chosen = {str(a).strip().lower() for a in _as_tuple(values.get("algorithms", DEFAULT_ALGORITHMS), "algorithms")}
            values["options"] = {a: dict(o) for a, o in values.get("options", {}).items() if a in chosen}
        return cls(preset=name, **values)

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
        unknown = sorted(set(self.options) - set(algorithms))
        if unknown:
            raise ConfigurationError(f"options given for algorithms not in the campaign: {', '.join(unknown)}")
        resolved = dataclasses.replace(
            self, algorithms=algorithms, objectives=objectives, runs=int(self.runs), seed=int(self.seed),
            duration_s=float(self.duration_s),
            options={a: dict(o) for a, o in self.options.items() if o},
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
        return StudySettings(
            algorithm=entry.algorithm, objective=entry.objective, budget=self.budget, popsize=self.popsize,
            seed=entry.seed, robot=self.robot, robot_model=self.robot_model, trajectory=self.trajectory,
            duration_s=self.duration_s, options=dict(self.options.get(entry.algorithm, {})),
            problem=self.problem, synthetic_cost_s=self.synthetic_cost_s, synthetic_cost=self.synthetic_cost,
        )

    @property
    def total_budget(self) -> int:
        return len(self.algorithms) * len(self.objectives) * self.runs * self.budget

    def to_dict(self) -> dict[str, Any]:
        data = dataclasses.asdict(self)
        data["algorithms"], data["objectives"] = list(self.algorithms), list(self.objectives)
        return data

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> CampaignSettings:
        known = {f.name for f in dataclasses.fields(cls)}
        values = {k: v for k, v in data.items() if k in known}
        values["algorithms"], values["objectives"] = tuple(values["algorithms"]), tuple(values["objectives"])
        return cls(**values)

    def mismatches(self, requested: dict[str, Any]) -> list[str]:
        """Requested settings that differ from this (stored) campaign's, as readable phrases."""
        out = []
        for name, value in requested.items():
            stored = getattr(self, name)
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


# --- the manifest ------------------------------------------------------------------------------
def manifest_path(directory: str | Path) -> Path:
    return Path(directory) / CAMPAIGN_FILE


def read_manifest(directory: str | Path) -> dict[str, Any]:
    """The campaign manifest of ``directory`` (StudyError if missing or unreadable)."""
    path = manifest_path(directory)
    if not path.is_file():
        raise StudyError(f"{str(directory)!r} is not a campaign folder: {CAMPAIGN_FILE} is missing")
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise StudyError(f"cannot read {str(path)!r}: {exc}") from None
    if not isinstance(data, dict) or data.get("kind") != MANIFEST_KIND:
        raise StudyError(f"{str(path)!r} is not a walktune campaign manifest")
    if data.get("version") != MANIFEST_VERSION:
        raise StudyError(f"{str(path)!r} has manifest version {data.get('version')}, this walktune reads {MANIFEST_VERSION}")
    return data


def _write_manifest(directory: Path, data: dict[str, Any]) -> None:
    path = manifest_path(directory)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=2, sort_keys=False) + "\n")
    os.replace(tmp, path)


def campaign_settings(directory: str | Path) -> CampaignSettings:
    data = read_manifest(directory)
    try:
        return CampaignSettings.from_dict(data["settings"])
    except (KeyError, TypeError) as exc:
        raise StudyError(f"campaign {str(directory)!r} has unusable settings: {exc}") from None


# --- scoring -----------------------------------------------------------------------------------
def rescore(outcome: EvaluationOutcome, objective: str) -> float:
    """``objective``'s score of an evaluated walk, from the outcome's fields (objective-independent)."""
    try:
        failure = Failure(outcome.failure)
    except ValueError:  # worker_lost, error: not an episode failure
        failure = Failure.NAN
    episode = EpisodeResult(
        success=outcome.success, walked_time_s=outcome.walked_time_s, duration_s=outcome.duration_s,
        failure=failure, distance_m=outcome.distance_m, mean_torque_norm_nm=outcome.mean_torque_norm_nm,
        wall_time_s=outcome.sim_wall_time_s, failure_detail=outcome.failure_detail,
    )
    return float(get_objective(objective)(episode))


# --- progress ----------------------------------------------------------------------------------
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
class StudyStatus:
    entry: StudyEntry
    done: int
    budget: int
    best_score: float | None
    best_success: bool


@dataclass(frozen=True)
class CampaignResult:
    directory: Path
    status: str  # "finished" | "interrupted"
    done: int
    total: int
    new_evaluations: int
    elapsed_s: float
    studies: list[StudyStatus]


class _StudyRun:
    """One study of a running campaign: its store, optimiser and the points it has to evaluate."""

    def __init__(self, index: int, entry: StudyEntry, store: StudyStore, settings: StudySettings,
                 optimiser: Optimiser, rerun: list[Candidate]) -> None:
        self.index = index
        self.entry = entry
        self.store = store
        self.settings = settings
        self.optimiser = optimiser
        self.space = settings.search_space()
        self.budget = settings.budget
        self.queue: list[Candidate] = list(reversed(rerun))  # pop() takes the lowest id first
        self.in_flight: dict[int, Gains] = {}
        self.done = store.count()
        best = store.best()
        self.best_score: float | None = None if best is None else float(best["score"])
        self.walked = bool(self.done and store.evaluations()["success"].any())

    @property
    def finished(self) -> bool:
        return self.done >= self.budget

    def load(self) -> float:
        return (self.done + len(self.in_flight)) / self.budget

    def can_supply(self) -> bool:
        if self.queue:
            return True
        if self.optimiser.n_asked >= self.budget:
            return False
        limit = self.optimiser.ask_limit()
        return limit is None or limit > 0

    def next_candidate(self) -> Candidate:
        if self.queue:
            return self.queue.pop()
        (candidate,) = self.optimiser.ask(1)
        self.store.record_asks([(candidate.id, candidate.generation, self.optimiser.n_told, candidate.unit_vector)])
        return candidate

    def status(self) -> StudyStatus:
        return StudyStatus(self.entry, self.done, self.budget, self.best_score, self.walked)


def _open_runs(directory: Path, settings: CampaignSettings, entries: list[StudyEntry]) -> list[_StudyRun]:
    runs: list[_StudyRun] = []
    try:
        for index, entry in enumerate(entries):
            path = directory / entry.path
            expected = settings.study_settings(entry).resolved()
            if path.exists():
                store, stored = open_study(path, None, resume=True)
                mismatches = stored.mismatches({k: v for k, v in expected.to_dict().items() if k in _CHECKED})
                if mismatches:
                    store.close()
                    raise StudyError(f"study {str(path)!r} does not belong to this campaign: {'; '.join(mismatches)}")
            else:
                store, stored = open_study(path, expected, resume=False)
            optimiser = make_optimiser(stored.optimiser_settings())
            rerun = replay(optimiser, store)
            runs.append(_StudyRun(index, entry, store, stored, optimiser, rerun))
    except BaseException:
        for run in runs:
            run.store.close()
        raise
    return runs


_CHECKED = ("algorithm", "objective", "budget", "popsize", "seed", "robot", "robot_model", "trajectory",
            "duration_s", "lower", "upper", "options", "problem")


def _settings_spec(settings: CampaignSettings) -> EvaluationSpec:
    """The executor's spec: the campaign's walk, scored with its first objective."""
    specs = {settings.study_settings(e).evaluation_spec() for e in settings.studies()}
    if len({dataclasses.replace(s, objective="g1") for s in specs}) != 1:
        raise ConfigurationError("the studies of a campaign must share robot, trajectory, duration and problem")
    return settings.study_settings(settings.studies()[0]).evaluation_spec()


def _check_spec(pool: Executor, runs: list[_StudyRun]) -> None:
    for run in runs:
        if dataclasses.replace(run.settings.evaluation_spec(), objective=pool.spec.objective) != pool.spec:
            raise ConfigurationError(
                f"the executor evaluates {pool.spec}, which study {run.entry.path} does not use (only the "
                "objective may differ)"
            )


def _load_average() -> float | None:
    try:
        return float(os.getloadavg()[0])
    except (OSError, AttributeError):
        return None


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
) -> CampaignResult:
    """Run (or continue) every study of a campaign over one executor until all budgets are spent.

    Args:
        directory: the campaign folder (created; must not hold a campaign unless ``resume``).
        settings: the new campaign's settings (ignored on resume, see ``requested``).
        resume: continue the campaign in ``directory``.
        requested: on resume, settings the caller asked for explicitly; each must match.
        executor: ``process``, ``serial``, ``ray`` or an executor instance (whose spec's objective
            does not matter: outcomes are re-scored per study).
        workers, address: passed to the executor.
        on_progress: called after each finished evaluation.
        on_start: called once with the settings and the evaluations already done.
        should_stop: polled every ``poll_s`` s; True ends the session as "interrupted" (finished
            evaluations are kept, running ones are asked again on resume).
        manifest_every_s: how often the session record in the manifest is refreshed.
    """
    session_start = (time.time(), time.perf_counter())
    directory = Path(directory)
    if isinstance(executor, str) and executor not in EXECUTORS:
        raise ConfigurationError(f"unknown executor {executor!r}; choose one of {', '.join(EXECUTORS)}")
    if workers is not None and workers < 1:
        raise ConfigurationError(f"workers must be >= 1, got {workers}")
    if resume:
        manifest = read_manifest(directory)
        stored = campaign_settings(directory)
        try:
            stored = stored.resolved()
        except ConfigurationError as exc:
            raise StudyError(f"campaign {str(directory)!r} has unusable settings: {exc}") from None
        mismatches = stored.mismatches(requested or {})
        if mismatches:
            raise StudyError(f"cannot resume {str(directory)!r} with different settings: {'; '.join(mismatches)}")
        settings = stored
        entries = [StudyEntry(**e) for e in manifest["studies"]]
        if entries != settings.studies():
            raise StudyError(f"campaign {str(directory)!r} is inconsistent: its study list does not match its settings")
    else:
        settings = (settings or CampaignSettings()).resolved()
        if manifest_path(directory).exists():
            raise StudyError(f"{str(directory)!r} already holds a campaign; continue it with --resume or choose another --out")
        if (directory / STUDIES_DIR).exists() and any((directory / STUDIES_DIR).iterdir()):
            raise StudyError(f"{str(directory / STUDIES_DIR)!r} is not empty; choose another --out")
        entries = settings.studies()
        manifest = {
            "kind": MANIFEST_KIND, "version": MANIFEST_VERSION, "walktune_version": walktune_version(),
            "created_at": time.time(), "status": "created", "settings": settings.to_dict(),
            "studies": [e.to_dict() for e in entries], "sessions": [],
        }

    owned = not isinstance(executor, Executor)
    pool = make_executor(executor, _settings_spec(settings), workers, address) if owned else executor
    try:
        if not resume:
            # Setup errors (robot, model, trajectory) surface here, before anything is written.
            pool.start()
            directory.mkdir(parents=True, exist_ok=True)
            _write_manifest(directory, manifest)
        runs = _open_runs(directory, settings, entries)
        try:
            return _drive(directory, manifest, settings, runs, pool, on_progress, on_start, should_stop, poll_s,
                          manifest_every_s, session_start)
        finally:
            for run in runs:
                run.store.close()
    finally:
        if owned:
            pool.close()


def _drive(
    directory: Path, manifest: dict[str, Any], settings: CampaignSettings, runs: list[_StudyRun], pool: Executor,
    on_progress: Callable[[CampaignProgress], None] | None, on_start: Callable[[CampaignSettings, int], None] | None,
    should_stop: Callable[[], bool], poll_s: float, manifest_every_s: float, session_start: tuple[float, float],
) -> CampaignResult:
    started = session_start[1]
    total = sum(r.budget for r in runs)
    done = sum(r.done for r in runs)
    done_at_start = done
    if on_start is not None:
        on_start(settings, done)

    # Close the record of a session that was killed (it has no end): its last refresh is its end.
    for session in manifest["sessions"]:
        if session.get("status") == "running":
            session["status"] = "killed"
    session: dict[str, Any] = {
        "started_at": session_start[0], "updated_at": time.time(), "wall_s": 0.0, "status": "running",
        "executor": pool.name, "workers": None,
        "host": socket.gethostname(), "cpu_count": os.cpu_count(),
        "evaluations_at_start": done, "evaluations": done, "load_average_1min": [],
    }
    manifest["sessions"].append(session)

    def refresh(status: str | None = None) -> None:
        now = time.time()
        session["updated_at"] = now
        session["wall_s"] = round(now - session["started_at"], 3)
        session["evaluations"] = done
        load = _load_average()
        if load is not None:
            session["load_average_1min"].append(round(load, 2))
        if status is not None:
            session["status"] = status
            manifest["status"] = status
        _write_manifest(directory, manifest)

    if done >= total:
        for run in runs:
            run.store.set_status("finished")
        refresh("finished")
        return CampaignResult(directory, "finished", done, total, 0, 0.0, [r.status() for r in runs])

    _check_spec(pool, runs)
    executor_objective = pool.spec.objective
    jobs: dict[int, tuple[_StudyRun, int]] = {}  # global job id -> (study, evaluation id)
    next_job = 0
    status = "finished"
    manifest["status"] = "running"
    refresh()
    last_refresh = time.perf_counter()

    def submit_one() -> bool:
        nonlocal next_job
        suppliers = [r for r in runs if r.can_supply()]
        if not suppliers:
            return False
        run = min(suppliers, key=lambda r: (r.load(), r.index))
        candidate = run.next_candidate()
        gains = run.space.to_gains(candidate.unit_vector)
        run.in_flight[candidate.id] = gains
        jobs[next_job] = (run, candidate.id)
        pool.submit([Job(next_job, tuple(map(float, gains.to_vector())))])
        next_job += 1
        return True

    try:
        for run in runs:
            run.store.set_status("running" if not run.finished else "finished")
        pool.start()
        session["workers"] = pool.n_workers
        capacity = max(1, pool.n_workers)
        while done < total:
            if should_stop():
                status = "interrupted"
                break
            while pool.n_pending < capacity and submit_one():
                pass
            if pool.n_pending == 0:
                stuck = [r.entry.path for r in runs if not r.finished]
                raise RuntimeError(f"nothing to evaluate with {total - done} evaluations left (studies {stuck})")
            for outcome in pool.wait(timeout=poll_s):
                run, eval_id = jobs.pop(outcome.eval_id)
                outcome = dataclasses.replace(outcome, eval_id=eval_id)
                if outcome.error is not None:
                    raise _evaluation_error(run, outcome)
                objective = run.settings.objective
                score = outcome.score if objective == executor_objective else rescore(outcome, objective)
                outcome = dataclasses.replace(outcome, score=score)
                candidate = run.optimiser.pending[eval_id]
                run.store.add_evaluation(evaluation_record(outcome, candidate, run.in_flight.pop(eval_id), run.optimiser.n_told))
                run.optimiser.tell(candidate, score)
                run.done += 1
                done += 1
                run.walked = run.walked or outcome.success
                if run.best_score is None or score > run.best_score:
                    run.best_score = score
                if run.finished:
                    run.store.set_status("finished")
                if on_progress is not None:
                    elapsed = time.perf_counter() - started
                    on_progress(CampaignProgress(
                        done, total, sum(r.finished for r in runs), len(runs), sum(r.walked for r in runs),
                        (done - done_at_start) / elapsed if elapsed > 0 else 0.0, elapsed,
                    ))
            if time.perf_counter() - last_refresh >= manifest_every_s:
                refresh()
                last_refresh = time.perf_counter()
    except BaseException:
        for run in runs:
            if not run.finished:
                run.store.set_status("interrupted")
        refresh("interrupted")
        raise
    for run in runs:
        if not run.finished:
            run.store.set_status("interrupted")
    refresh(status)
    return CampaignResult(
        directory, status, done, total, done - done_at_start, time.perf_counter() - started, [r.status() for r in runs]
    )


def _evaluation_error(run: _StudyRun, outcome: EvaluationOutcome) -> StudyError:
    log = run.store.path.with_suffix(run.store.path.suffix + ".error.log")
    log.write_text(f"evaluation {outcome.eval_id} in worker {outcome.worker}:\n{outcome.error}")
    last = (outcome.error or "").strip().splitlines()[-1:] or ["unknown error"]
    return StudyError(
        f"evaluation {outcome.eval_id} of {run.entry.path} raised {last[0]} (traceback in {log}); "
        f"the finished evaluations are saved: fix the cause and continue with walktune campaign --resume"
    )


def campaign_wall_time_s(manifest: dict[str, Any]) -> float:
    """Wall time of all sessions of a campaign (a killed session counts up to its last refresh)."""
    return float(sum(s.get("wall_s", 0.0) for s in manifest.get("sessions", [])))


__all__ = [
    "CAMPAIGN_FILE",
    "DEFAULT_ALGORITHMS",
    "DEFAULT_OBJECTIVES",
    "DEFAULT_PRESET",
    "PRESETS",
    "CampaignProgress",
    "CampaignResult",
    "CampaignSettings",
    "StudyEntry",
    "StudyStatus",
    "campaign_settings",
    "campaign_wall_time_s",
    "manifest_path",
    "read_manifest",
    "rescore",
    "run_campaign",
    "run_seed",
]
