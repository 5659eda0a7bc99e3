"""The tuning loop: optimiser asks, executor evaluates, store records, optimiser is told.

A study is defined by its ``StudySettings``; its file holds everything needed to continue it.
Resume replays the stored history into a fresh optimiser built with the same settings and seed:
for each stored ask (in eval-id order) the scores told before it are told again, in their
original order, then ``ask`` must regenerate the same point (checked); points asked but never
finished come back as pending candidates and are evaluated again under their original ids. So a
resumed study ends with exactly ``budget`` evaluations, none repeated, and - for a deterministic
interleaving (generational optimisers, or the serial executor) - the same points as an
uninterrupted run.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from walktune.errors import ConfigurationError, StudyError
from walktune.execution import EXECUTORS, make_executor
from walktune.execution.base import Executor, Job
from walktune.execution.evaluation import ROBUST_PERTURB_DEFAULT, EvaluationOutcome, EvaluationSpec
from walktune.gains import GAIN_NAMES, LOWER_BOUNDS, UPPER_BOUNDS, Gains
from walktune.optimisers import Candidate, Optimiser, OptimiserSettings, SearchSpace, make_optimiser, optimiser_class
from walktune.storage.study_store import GAIN_COLUMNS, UNIT_COLUMNS, StudyStore

DEFAULT_ALGORITHM = "cma-ipop"
DEFAULT_BUDGET = 300  # ~10 min of 20 s walks on 2 cores; the first full walk comes within the first minute
DEFAULT_OBJECTIVE = "g2"

def walktune_version() -> str:
    try:
        from importlib.metadata import version

        return version("walktune")
    except Exception:  # noqa: BLE001 - not installed (running from a checkout)
        import walktune

        return str(getattr(walktune, "__version__", "0+unknown"))


@dataclass(frozen=True)
class StudySettings:
    """Everything that defines a study (popsize ``None`` = the algorithm's default)."""

    algorithm: str = DEFAULT_ALGORITHM
    objective: str = DEFAULT_OBJECTIVE
    budget: int = DEFAULT_BUDGET
    popsize: int | None = None
    seed: int = 0
    robot: str = "icub"
    robot_model: str | None = None
    trajectory: str = "forward"
    duration_s: float = 20.0
    lower: tuple[float, ...] = tuple(LOWER_BOUNDS)
    upper: tuple[float, ...] = tuple(UPPER_BOUNDS)
    options: dict[str, Any] = field(default_factory=dict)
    problem: str = "walk"
    synthetic_cost_s: float = 0.0
    synthetic_cost: str = "sleep"
    robust_k: int = 0
    robust_perturb: str = ROBUST_PERTURB_DEFAULT

    def resolved(self) -> StudySettings:
        """Validate every setting and fill in the algorithm's default popsize."""
        cls = optimiser_class(self.algorithm)  # unknown algorithm -> ConfigurationError
        space = SearchSpace(self.lower, self.upper)
        self.evaluation_spec()
        resolved = dataclasses.replace(
            self,
            algorithm=cls.name,
            objective=self.objective.lower(),
            popsize=int(self.popsize if self.popsize is not None else cls.default_popsize),
            lower=tuple(map(float, space.lower)),
            upper=tuple(map(float, space.upper)),
            options=dict(self.options),
        )
        make_optimiser(resolved.optimiser_settings())  # checks budget, popsize, seed and options
        return resolved

    def optimiser_settings(self) -> OptimiserSettings:
        return OptimiserSettings(self.algorithm, self.budget, self.popsize, self.seed, dict(self.options))

    def evaluation_spec(self) -> EvaluationSpec:
        return EvaluationSpec(
            robot=self.robot, robot_model=self.robot_model, trajectory=self.trajectory,
            duration_s=self.duration_s, objective=self.objective, problem=self.problem,
            synthetic_cost_s=self.synthetic_cost_s, synthetic_cost=self.synthetic_cost,
            robust_k=self.robust_k, robust_perturb=self.robust_perturb,
        )

    def search_space(self) -> SearchSpace:
        return SearchSpace(self.lower, self.upper)

    def to_dict(self) -> dict[str, Any]:
        data = dataclasses.asdict(self)
        data["lower"], data["upper"] = list(self.lower), list(self.upper)
        return data

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> StudySettings:
        known = {f.name for f in dataclasses.fields(cls)}
        values = {k: v for k, v in data.items() if k in known}
        values["lower"], values["upper"] = tuple(values["lower"]), tuple(values["upper"])
        return cls(**values)

    def mismatches(self, requested: dict[str, Any]) -> list[str]:
        """The requested settings that differ from this (stored) study's, as readable phrases."""
        out = []
        for name, value in requested.items():
            stored = getattr(self, name)
            if name in ("lower", "upper"):
                same = np.allclose(np.asarray(value, dtype=float), np.asarray(stored, dtype=float), rtol=0, atol=1e-12)
            elif name == "algorithm":
                same = optimiser_class(value).name == stored
            elif name == "objective":
                same = str(value).lower() == stored
            else:
                same = value == stored
            if not same:
                out.append(f"{name} {value!r} (the study has {stored!r})")
        return out


@dataclass(frozen=True)
class Progress:
    """Where a running study is, for progress displays."""

    done: int
    budget: int
    best_score: float | None
    best_walked_time_s: float | None
    best_success: bool
    evaluations_per_s: float
    elapsed_s: float


@dataclass(frozen=True)
class StudyResult:
    path: Path
    status: str  # "finished" | "interrupted"
    done: int
    budget: int
    best: dict[str, Any] | None
    new_evaluations: int
    elapsed_s: float

    @property
    def best_gains(self) -> Gains | None:
        return None if self.best is None else Gains.from_dict({n: self.best[n] for n in GAIN_NAMES})


class ReplayDiverged(StudyError):
    """Replaying a study's history did not regenerate one of its stored points."""


def replay(optimiser: Optimiser, store: StudyStore) -> list[Candidate]:
    """Bring the optimiser up to the store's history; returns the asked-but-unfinished candidates.

    A fresh optimiser replays everything; one restored from a snapshot (``n_asked`` asks and
    ``n_told`` tells already in it) replays only the events after the snapshot.
    """
    told = store.scores_in_tell_order()
    next_tell = optimiser.n_told

    def tell_next() -> None:
        nonlocal next_tell
        eval_id, score = told[next_tell]
        candidate = optimiser.pending.get(eval_id)
        if candidate is None:
            raise StudyError(f"study {str(store.path)!r} is inconsistent: evaluation {eval_id} was told before it was asked")
        optimiser.tell(candidate, score)
        next_tell += 1

    for ask in store.asks():
        if ask.eval_id < optimiser.n_asked:
            continue
        while next_tell < min(ask.tells_before, len(told)):
            tell_next()
        (candidate,) = optimiser.ask(1)
        if candidate.id != ask.eval_id or not np.allclose(candidate.unit_vector, ask.unit_vector, rtol=0, atol=1e-12):
            raise ReplayDiverged(
                f"cannot resume {str(store.path)!r}: replaying its history does not reproduce evaluation "
                f"{ask.eval_id} (a different library version?) and no usable optimiser snapshot is stored"
            )
    while next_tell < len(told):
        tell_next()
    return sorted(optimiser.pending.values(), key=lambda c: c.id)


def restore(settings: StudySettings, store: StudyStore) -> tuple[Optimiser, list[Candidate]]:
    """The study's optimiser, up to date: replay of the whole history (preferred: it needs only
    the evaluations), else the latest pickled snapshot plus a replay of what came after it."""
    try:
        optimiser = make_optimiser(settings.optimiser_settings())
        return optimiser, replay(optimiser, store)
    except ReplayDiverged:
        snapshot = store.latest_snapshot()
        if snapshot is None:
            raise
        try:
            optimiser = Optimiser.from_state(snapshot[2])
        except Exception:  # noqa: BLE001 - a snapshot from other library versions may not load
            raise ReplayDiverged(f"cannot resume {str(store.path)!r}: neither its history nor its snapshot restores the optimiser") from None
        return optimiser, replay(optimiser, store)


def save_snapshot(optimiser: Optimiser, store: StudyStore) -> bool:
    """Keep the optimiser's pickled state in the store (only the latest one is kept)."""
    try:
        state = optimiser.state()
    except Exception:  # noqa: BLE001 - some library objects refuse pickling; replay still works
        return False
    store.save_snapshot(optimiser.n_told, optimiser.n_asked, state)
    return True


def evaluation_record(outcome: EvaluationOutcome, candidate: Candidate, gains: Gains, tell_index: int) -> dict[str, Any]:
    """The stored row of one finished evaluation (a study and a campaign write the same rows)."""
    record: dict[str, Any] = {
        "eval_id": candidate.id,
        "tell_index": tell_index,
        "generation": candidate.generation,
        "score": outcome.score,
        "success": int(outcome.success),
        "walked_time_s": outcome.walked_time_s,
        "duration_s": outcome.duration_s,
        "mean_torque_norm_nm": outcome.mean_torque_norm_nm,
        "distance_m": outcome.distance_m,
        "failure": outcome.failure,
        "failure_detail": outcome.failure_detail,
        "worker": outcome.worker,
        "wall_time_s": outcome.eval_wall_time_s,
        "sim_wall_time_s": outcome.sim_wall_time_s,
        "started_at": outcome.started_at,
        "finished_at": outcome.finished_at,
    }
    record.update(zip(UNIT_COLUMNS, map(float, candidate.unit_vector)))
    record.update(zip(GAIN_COLUMNS, map(float, gains.to_vector())))
    return record


def open_study(path: str | Path, settings: StudySettings | None, resume: bool) -> tuple[StudyStore, StudySettings]:
    """Create a study (``resume=False``) or open one to continue, checking requested settings.

    On resume, ``settings`` holds only what the caller asked for explicitly (or None); each must
    match the stored study (StudyError naming the mismatches).
    """
    path = Path(path)
    if not resume:
        resolved = (settings or StudySettings()).resolved()
        return StudyStore.create(path, resolved.to_dict(), walktune_version()), resolved
    store = StudyStore.open(path)
    try:
        stored = StudySettings.from_dict(store.settings()).resolved()
    except (ConfigurationError, KeyError, TypeError) as exc:
        store.close()
        raise StudyError(f"study {str(path)!r} has unusable settings: {exc}") from None
    return store, stored


def run_study(
    path: str | Path,
    settings: StudySettings | None = None,
    *,
    resume: bool = False,
    requested: dict[str, Any] | None = None,
    executor: str | Executor = "process",
    workers: int | None = None,
    address: str | None = None,
    on_progress: Callable[[Progress], None] | None = None,
    on_start: Callable[[StudySettings, int], None] | None = None,
    should_stop: Callable[[], bool] = lambda: False,
    poll_s: float = 0.25,
    snapshot_every: int = 1000,
) -> StudyResult:
    """Run (or continue) a study until its budget is spent or ``should_stop()`` turns true.

    Args:
        path: the study's SQLite file.
        settings: the new study's settings (ignored on resume, see ``requested``).
        resume: continue an existing study instead of creating one.
        requested: on resume, settings the caller asked for explicitly; must match the study.
        executor: an executor name (``process``, ``serial``, ``ray``) or an executor instance.
        workers, address: passed to the executor (``None``: all cores / a local Ray).
        on_progress: called after each finished evaluation.
        on_start: called once with the study's settings and the number of evaluations already done.
        should_stop: polled every ``poll_s`` seconds; True ends the run as "interrupted", keeping
            every finished evaluation (running ones are dropped and re-asked on resume).
        snapshot_every: also pickle the optimiser into the store every this many evaluations and
            at the end (0: never); resume falls back on it if the replay cannot be reproduced.
    """
    if isinstance(executor, str) and executor not in EXECUTORS:
        raise ConfigurationError(f"unknown executor {executor!r}; choose one of {', '.join(EXECUTORS)}")
    if workers is not None and workers < 1:
        raise ConfigurationError(f"workers must be >= 1, got {workers}")
    if resume:
        store, settings = open_study(path, None, resume=True)
        mismatches = settings.mismatches(requested or {})
        if mismatches:
            store.close()
            raise StudyError(f"cannot resume {str(path)!r} with different settings: {'; '.join(mismatches)}")
    else:
        store, settings = open_study(path, settings, resume=False)
    try:
        return _run(store, settings, executor, workers, address, on_progress, on_start, should_stop, poll_s,
                    snapshot_every)
    finally:
        store.close()


def _run(
    store: StudyStore,
    settings: StudySettings,
    executor: str | Executor,
    workers: int | None,
    address: str | None,
    on_progress: Callable[[Progress], None] | None,
    on_start: Callable[[StudySettings, int], None] | None,
    should_stop: Callable[[], bool],
    poll_s: float,
    snapshot_every: int,
) -> StudyResult:
    started = time.perf_counter()
    optimiser, rerun = restore(settings, store)
    space = settings.search_space()
    done = store.count()
    done_at_start = done
    best = store.best()
    budget = settings.budget
    if on_start is not None:
        on_start(settings, done)
    if done >= budget:
        store.set_status("finished")
        return StudyResult(store.path, "finished", done, budget, best, 0, 0.0)

    pool = executor if isinstance(executor, Executor) else make_executor(executor, settings.evaluation_spec(), workers, address)
    gains_of: dict[int, Gains] = {}

    def submit(candidates: list[Candidate]) -> None:
        jobs = []
        for candidate in candidates:
            gains = space.to_gains(candidate.unit_vector)
            gains_of[candidate.id] = gains
            jobs.append(Job(candidate.id, tuple(map(float, gains.to_vector()))))
        pool.submit(jobs)

    status = "finished"
    store.set_status("running")
    try:
        pool.start()
        loop_started = time.perf_counter()  # the rate leaves out replay and worker start-up
        submit(rerun)
        while done < budget:
            if should_stop():
                status = "interrupted"
                break
            left = budget - optimiser.n_asked
            if left > 0:
                limit = optimiser.ask_limit()
                free = max(0, pool.n_workers - pool.n_pending) if limit is None else limit
                n = min(left, free)
                if n > 0:
                    candidates = optimiser.ask(n)
                    store.record_asks((c.id, c.generation, optimiser.n_told, c.unit_vector) for c in candidates)
                    submit(candidates)
            if pool.n_pending == 0:
                raise RuntimeError(f"{optimiser.name}: nothing to evaluate with {budget - done} evaluations left")
            for outcome in pool.wait(timeout=poll_s):
                if outcome.error is not None:
                    raise _evaluation_error(store.path, outcome)
                candidate = optimiser.pending[outcome.eval_id]
                store.add_evaluation(evaluation_record(outcome, candidate, gains_of.pop(candidate.id), optimiser.n_told))
                optimiser.tell(candidate, outcome.score)
                done += 1
                if snapshot_every and done % snapshot_every == 0:
                    save_snapshot(optimiser, store)
                if best is None or outcome.score > best["score"]:
                    best = store.best()
                if on_progress is not None:
                    elapsed = time.perf_counter() - loop_started
                    on_progress(Progress(
                        done, budget,
                        None if best is None else best["score"],
                        None if best is None else best["walked_time_s"],
                        bool(best and best["success"]),
                        (done - done_at_start) / elapsed if elapsed > 0 else 0.0,
                        elapsed,
                    ))
    except KeyboardInterrupt:
        store.set_status("interrupted")
        raise
    except BaseException:
        store.set_status("failed")
        raise
    finally:
        if not isinstance(executor, Executor):
            pool.close()
    if snapshot_every:
        save_snapshot(optimiser, store)
    store.set_status(status)
    return StudyResult(store.path, status, done, budget, best, done - done_at_start, time.perf_counter() - started)


def _evaluation_error(path: Path, outcome: EvaluationOutcome) -> StudyError:
    log = path.with_suffix(path.suffix + ".error.log")
    log.write_text(f"evaluation {outcome.eval_id} in worker {outcome.worker}:\n{outcome.error}")
    last = (outcome.error or "").strip().splitlines()[-1:] or ["unknown error"]
    return StudyError(
        f"evaluation {outcome.eval_id} raised {last[0]} (traceback in {log}); "
        f"the finished evaluations are saved: fix the cause and resume with walktune tune --resume {path}"
    )
