"""What a worker does with one gain set: simulate the walk (or the synthetic test problem).

Workers return the walk, not a score: each study scores it with its own objective, so one
executor serves studies of every objective.

``EvaluationSpec`` is the small, picklable description every worker receives once; the heavy
context (robot model, trajectory) is built lazily in the worker and cached for its lifetime.
"""

from __future__ import annotations

import dataclasses
import math
import os
import socket
import time
import traceback
from dataclasses import asdict, dataclass
from typing import Any

from walktune.errors import ConfigurationError
from walktune.execution.synthetic import SyntheticProblem
from walktune.gains import Gains
from walktune.planning.trajectory import MAX_DURATION_S
from walktune.simulation.result import EpisodeResult, combine_results
from walktune.tasks.robust_default import TRIALS_PERTURB_DEFAULT
from walktune.tasks.task import MAX_TRIALS

PROBLEMS = ("walk", "synthetic")
SYNTHETIC_COSTS = ("sleep", "cpu")
WORKER_LOST = "worker_lost"


@dataclass(frozen=True)
class EvaluationSpec:
    """What to walk for a gain set; identical in every worker of an executor.

    Attributes:
        robot: robot profile name for ``walktune.load_robot``.
        robot_model: optional model file overriding the profile's.
        trajectory: trajectory name for ``walktune.planning.load_trajectory``.
        duration_s: simulated time of one episode, in [s].
        problem: ``walk`` (the real simulation) or ``synthetic`` (a cheap deterministic test
            fixture with the same 14 bounds, for optimiser and executor mechanics only).
        synthetic_cost_s: wall time one *complete* synthetic walk costs, in [s]; a synthetic
            fall costs in proportion to its walked time, as a real falling walk returns early.
        synthetic_cost: ``sleep`` (frees the core) or ``cpu`` (busy loop, occupies the core).
        extra_trajectories: further trajectories of a task, walked after ``trajectory`` with the
            same draws (``walktune.tasks.plan_trials``).
        trials: K, the number of error-model draws each gain vector walks per trajectory: 0 scores
            the nominal walk; K > 0 scores K perturbed walks per trajectory (a task's trials; the same
            K perturbations for every gain set of the study); the study's objective scores them
            (G1/G2: their mean walk, as ``robust_episode``).
        trials_perturb: the perturbation sizes the K draws come from (default: the real robot's
            error model, expanded, ``tasks.robust_default.TRIALS_PERTURB_DEFAULT``).
        trials_seed: the seed the K perturbations are drawn from (a task's ``seed``).
        log_signals: return each walk's logged signals (CoM, ZMP, forces...) with its outcome.
        rates: the controller's rates, ``default`` (100 Hz / 10 Hz) or ``robot`` (the profile's real robot's).
        gains_box: the box the workers check each gain vector against, ``paper`` (Table I) or ``wide`` (gains a
            robot runs, ``walktune import``; the optimisers still search Table I).
    """

    robot: str = "icub"
    robot_model: str | None = None
    trajectory: str = "forward"
    extra_trajectories: tuple[str, ...] = ()
    duration_s: float = 20.0
    problem: str = "walk"
    synthetic_cost_s: float = 0.0
    synthetic_cost: str = "sleep"
    trials: int = 0
    trials_perturb: str = TRIALS_PERTURB_DEFAULT
    trials_seed: int = 0
    log_signals: bool = False
    rates: str = "default"
    gains_box: str = "paper"

    def __post_init__(self) -> None:
        if self.problem not in PROBLEMS:
            raise ConfigurationError(f"unknown problem {self.problem!r}; choose one of {', '.join(PROBLEMS)}")
        if not (isinstance(self.duration_s, (int, float)) and math.isfinite(self.duration_s) and self.duration_s > 0):
            raise ConfigurationError(f"duration must be a positive number of seconds, got {self.duration_s!r}")
        if self.duration_s > MAX_DURATION_S:  # refused here, not at evaluation 0 of a study
            raise ConfigurationError(f"duration must be at most {MAX_DURATION_S:g} s, got {self.duration_s:g}")
        if self.synthetic_cost not in SYNTHETIC_COSTS:
            raise ConfigurationError(f"synthetic_cost must be one of {', '.join(SYNTHETIC_COSTS)}, got {self.synthetic_cost!r}")
        if not self.synthetic_cost_s >= 0:
            raise ConfigurationError(f"synthetic_cost_s must be >= 0, got {self.synthetic_cost_s!r}")
        if self.rates not in ("default", "robot"):
            raise ConfigurationError(f"rates must be default or robot, got {self.rates!r}")
        if self.gains_box not in ("paper", "wide"):
            raise ConfigurationError(f"the gain box must be paper or wide, got {self.gains_box!r}")
        if not isinstance(self.log_signals, bool):
            raise ConfigurationError(f"log_signals must be true or false, got {self.log_signals!r}")
        if isinstance(self.trials, bool) or not isinstance(self.trials, int) or not 0 <= self.trials <= MAX_TRIALS:
            raise ConfigurationError(f"--trials K must be an integer in [0, {MAX_TRIALS}], got {self.trials!r}")
        if isinstance(self.trials_seed, bool) or not isinstance(self.trials_seed, int) or not 0 <= self.trials_seed < 2**32:
            raise ConfigurationError(f"the trials' seed must be an integer in [0, 2**32), got {self.trials_seed!r}")
        if not isinstance(self.extra_trajectories, tuple) or not all(isinstance(t, str) for t in self.extra_trajectories):
            raise ConfigurationError(f"extra_trajectories must be a tuple of trajectory names, got {self.extra_trajectories!r}")
        if self.trials:
            from walktune.simulation.perturbations import PerturbationSpec

            PerturbationSpec.parse(self.trials_perturb)  # a bad spec is a ConfigurationError here

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @property
    def trajectories(self) -> tuple[str, ...]:
        return (self.trajectory, *self.extra_trajectories)

    @property
    def walks_per_vector(self) -> int:
        """``len(trial_plan())`` without drawing the plan: K draws (one nominal walk when K = 0) of every
        trajectory, as ``tasks.plan_trials`` lays them out."""
        return max(self.trials, 1) * len(self.trajectories)

    def trial_plan(self) -> tuple[Any, ...]:
        """The walks that score a gain vector (``walktune.tasks.Trial``, in their fixed order)."""
        from walktune.tasks import plan_trials

        return plan_trials(self.trajectories, self.trials, self.trials_seed)


@dataclass(frozen=True)
class EvaluationOutcome:
    """One finished job, as a worker returns it: the walk itself (``episode``, the frozen
    ``EpisodeResult`` that ``simulate`` or ``combine_results`` built, passed on whole) plus where and
    when it ran; no score (each study scores the walk with its own objective)."""

    eval_id: int
    episode: EpisodeResult | None  # None: there is no walk (``lost_reason`` says why)
    worker: str
    started_at: float
    finished_at: float
    lost_reason: str = ""  # WORKER_LOST (the worker died) or "error" (the job raised); "" for a walk
    detail: str = ""  # what happened to a job with no walk, in words
    error: str | None = None  # traceback of an unexpected exception
    first_trial: int = 0  # the task's index of the walk's first trial (``evaluate_trials`` of a later range)

    @property
    def wall_time_s(self) -> float:
        """The whole evaluation's wall time, in [s] (the walk's own is ``episode.wall_time_s``)."""
        return self.finished_at - self.started_at

    @property
    def is_lost(self) -> bool:
        """The worker died with this evaluation (an infrastructure failure, not a walk)."""
        return self.lost_reason == WORKER_LOST

    @property
    def walk(self) -> EpisodeResult:
        """The walk (ValueError for a job with none: it is never scored)."""
        if self.episode is None:
            raise ValueError(f"evaluation {self.eval_id} has no walk ({self.lost_reason}: {self.detail})")
        return self.episode

    @classmethod
    def lost(cls, eval_id: int, worker: str, reason: str, detail: str) -> EvaluationOutcome:
        """A job with no walk: its worker died (``WORKER_LOST``), or it raised (``"error"``)."""
        now = time.time()
        return cls(eval_id, None, worker, now, now, lost_reason=reason, detail=detail)


@dataclass(frozen=True)
class RobustTrial:
    """A job's perturbation given by index: trial ``index`` of the task's plan (``EvaluationSpec.trial_plan``,
    drawn by the worker), walked alone; multi-fidelity studies walk a vector's trials one by one."""

    index: int


@dataclass(frozen=True)
class Job:
    """One evaluation to run: its id, the 14 gain values (paper order) and, for a validation
    trial, the drawn perturbation to walk under (``simulation.perturbations.Perturbation``)."""

    eval_id: int
    gains: tuple[float, ...]
    perturbation: Any = None


# --- the worker side -------------------------------------------------------------------------
class EvaluationContext:
    """What one worker keeps for its lifetime: the spec, its robot and trajectory, its name."""

    def __init__(self, spec: EvaluationSpec) -> None:
        self.spec = spec
        self.worker = f"{socket.gethostname()}:{os.getpid()}"
        self.robot: Any = None
        self.trajectory: Any = None
        if spec.problem == "walk":
            import walktune  # noqa: PLC0415 - the simulator is heavy and may not be installed yet
            from walktune.planning import load_trajectory

            self.robot = walktune.load_robot(spec.robot, robot_model=spec.robot_model)
            self.trajectories = {name: load_trajectory(name) for name in spec.trajectories}
            self.trajectory = self.trajectories[spec.trajectory]
            self._simulate = walktune.simulate
        self.trial_plan = spec.trial_plan()
        self.synthetic = SyntheticProblem(spec.duration_s, spec.trials, spec.synthetic_cost_s, spec.synthetic_cost)

    def episode(self, gains: Gains, perturbation: Any = None) -> EpisodeResult:
        """The walk that scores ``gains``: a single walk, or the mean of the task's trials (each kept
        in ``trials``); ``perturbation`` (a validation trial) walks ``trajectory`` under it alone."""
        if self.spec.problem == "synthetic":
            return self.synthetic.episode(gains, perturbation.index if isinstance(perturbation, RobustTrial) else None)
        if isinstance(perturbation, RobustTrial):  # one trial of the task (a multi-fidelity job)
            return self.walk_trials(gains, perturbation.index, perturbation.index + 1)[0]
        if perturbation is None and (len(self.trial_plan) > 1 or self.trial_plan[0].seed is not None):
            return combine_results(self.walk_trials(gains))
        return self._simulate(self.robot, gains, trajectory=self.trajectory, duration_s=self.spec.duration_s,
                              log_signals=self.spec.log_signals, perturbation=perturbation, rates=self.spec.rates)

    def walk_trials(self, gains: Gains, start: int = 0, stop: int | None = None) -> list[EpisodeResult]:
        """Walk trials ``[start, stop)`` of the spec's task (multi-fidelity scores a prefix)."""
        from walktune.tasks import walk_trials

        return walk_trials(self.robot, gains, self.trial_plan, self.spec.trials_perturb, self.spec.duration_s,
                           self.trajectories, start, stop, log_signals=self.spec.log_signals, rates=self.spec.rates)

    def run(self, job: Job) -> EvaluationOutcome:
        return self.evaluate(job.eval_id, job.gains, job.perturbation)

    def evaluate(self, eval_id: int, gains_vector: Any, perturbation: Any = None) -> EvaluationOutcome:
        """Simulate; an unexpected exception comes back as ``error`` (never raised)."""
        started = time.time()
        try:
            episode = self.episode(Gains.from_vector(gains_vector, self.spec.gains_box), perturbation)
            return EvaluationOutcome(eval_id, episode, self.worker, started, time.time())
        except Exception:  # noqa: BLE001 - reported to the driver, which stops the study cleanly
            return dataclasses.replace(EvaluationOutcome.lost(eval_id, self.worker, "error", ""),
                                       error=traceback.format_exc())


_CONTEXTS: dict[EvaluationSpec, EvaluationContext] = {}


def worker_context(spec: EvaluationSpec) -> EvaluationContext:
    """This process's context for ``spec``, built on first use and then reused."""
    context = _CONTEXTS.get(spec)
    if context is None:
        context = _CONTEXTS[spec] = EvaluationContext(spec)
    return context


def evaluate(spec: EvaluationSpec, eval_id: int, gains_vector: Any) -> EvaluationOutcome:
    """Worker entry point: walk one gain vector (14 gain values, paper order) under ``spec``."""
    return worker_context(spec).evaluate(eval_id, gains_vector)


def evaluate_trials(spec: EvaluationSpec, eval_id: int, gains_vector: Any, start: int = 0,
                    stop: int | None = None) -> EvaluationOutcome:
    """Walk trials ``[start, stop)`` of ``spec``'s task for one gain vector: an outcome whose fields
    are those trials' mean walk and whose ``trials`` are each of them (a multi-fidelity rung)."""
    context = worker_context(spec)
    started = time.time()
    episode = combine_results(context.walk_trials(Gains.from_vector(gains_vector, spec.gains_box), start, stop))
    return EvaluationOutcome(eval_id, episode, context.worker, started, time.time(), first_trial=int(start))


__all__ = [
    "EvaluationContext",
    "EvaluationOutcome",
    "EvaluationSpec",
    "Job",
    "RobustTrial",
    "evaluate",
    "evaluate_trials",
    "worker_context",
]
