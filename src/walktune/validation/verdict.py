"""The held-out verdict: do the tuned gains walk draws of the error model that no tune saw, and do the
defaults?

A tune ranks gain vectors on its own K draws (``ROBUST_STREAM``); a gain set picked as the best of a
hundred on 8 draws is flattered by them. The verdict walks the best gains and the default gains on
``n`` fresh draws of the same error model from ``VERDICT_STREAM`` (neither the tune's stream nor
``validate``'s), trial j on trajectory j mod n_traj, and reports each success count with its 95 % Wilson
interval. A nominal study is judged on the real robot's error model: that is what it is carried to.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from typing import Any

from walktune.errors import ConfigurationError
from walktune.execution.evaluation import EvaluationSpec, worker_context
from walktune.gains import Gains
from walktune.simulation.error_model import REAL_ROBOT
from walktune.simulation.perturbations import Perturbation, PerturbationSpec, trial_seed
from walktune.validation.run import run_walks
from walktune.validation.summary import wilson_interval

VERDICT_STREAM = 2  # trial_seed's stream: the tune draws from 1 (ROBUST_STREAM), validate from 0
DEFAULT_VERDICT_TRIALS = 20
ROBUST_SHARE = 0.8  # walks at least 16 of 20 held-out draws: robust
MAX_VERDICT_TRIALS = 1000


@dataclass(frozen=True)
class Verdict:
    """The best gains and the defaults on the same ``trials`` held-out draws of ``perturb``."""

    trials: int
    perturb: str
    seed: int
    trajectories: tuple[str, ...]
    best_walked: int
    default_walked: int
    best_walked_time_mean_s: float
    default_walked_time_mean_s: float
    # the gains judged, so that a resumed finished study reuses its verdict (empty: stored before they were kept)
    best_gains: tuple[float, ...] = ()
    reused: bool = dataclasses.field(default=False, compare=False)  # read back from the study, not walked now

    @property
    def robust(self) -> bool:
        return self.best_walked >= math.ceil(ROBUST_SHARE * self.trials)

    def line(self) -> str:
        """One line for a terminal or a report."""
        lo, hi = wilson_interval(self.best_walked, self.trials)
        dlo, dhi = wilson_interval(self.default_walked, self.trials)
        return (f"held-out verdict: best gains walk {self.best_walked}/{self.trials} fresh draws of the error model "
                f"(95 % CI {lo:.0%}-{hi:.0%}); the default gains {self.default_walked}/{self.trials} "
                f"({dlo:.0%}-{dhi:.0%})")

    def warning(self) -> str | None:
        """A plain warning when the best gains are fragile, or walk fewer of the draws than the defaults (the best is
        picked on a few study draws; where few vectors walk them all, that pick can lose to the start point)."""
        lines = []
        if not self.robust:
            lines.append(f"warning: the best gains walk {self.best_walked}/{self.trials} held-out draws of the error "
                         f"model: not robust; do not take them to a robot as they are (a robust tune, without "
                         f"--nominal, with a larger --budget, or a gentler gait)")
        if self.default_walked > self.best_walked:
            lines.append(f"warning: the default gains walk more of the same draws ({self.default_walked}/{self.trials} "
                         f"against {self.best_walked}/{self.trials}): the tune found nothing better than its start")
        return "\n".join(lines) or None

    def to_dict(self) -> dict[str, Any]:
        data = asdict(self)
        data["trajectories"] = list(self.trajectories)
        data["best_gains"] = list(self.best_gains)
        del data["reused"]
        return data

    @classmethod
    def from_dict(cls, data: Any) -> Verdict:
        """A stored verdict, every field of its type (ConfigurationError otherwise: a study file is data)."""
        fields = set(cls.__dataclass_fields__) - {"reused"}
        if not isinstance(data, dict) or set(data) not in (fields, fields - {"best_gains"}):
            raise ConfigurationError("the study's verdict is not a walktune verdict record")
        ints = ("trials", "seed", "best_walked", "default_walked")
        if any(isinstance(data[k], bool) or not isinstance(data[k], int) or data[k] < 0 for k in ints):
            raise ConfigurationError("the study's verdict has counts that are not integers >= 0")
        if not 1 <= data["trials"] <= MAX_VERDICT_TRIALS or max(data["best_walked"], data["default_walked"]) > data["trials"]:
            raise ConfigurationError("the study's verdict counts more walks than trials")
        for key in ("best_walked_time_mean_s", "default_walked_time_mean_s"):
            if isinstance(data[key], bool) or not isinstance(data[key], (int, float)) or not math.isfinite(data[key]):
                raise ConfigurationError("the study's verdict has a walked time that is not a finite number")
        if not isinstance(data["perturb"], str) or len(data["perturb"]) > 1000:
            raise ConfigurationError("the study's verdict names no perturbation")
        try:
            PerturbationSpec.parse(data["perturb"])
        except ConfigurationError as exc:
            raise ConfigurationError(f"the study's verdict has a bad perturbation: {exc}") from None
        trajectories = data["trajectories"]
        if not isinstance(trajectories, list) or not trajectories or not all(
                isinstance(t, str) and 0 < len(t) <= 300 for t in trajectories):
            raise ConfigurationError("the study's verdict names no trajectories")
        gains = data.get("best_gains", [])
        if not isinstance(gains, list) or len(gains) > 100 or not all(
                isinstance(g, (int, float)) and not isinstance(g, bool) and math.isfinite(g) for g in gains):
            raise ConfigurationError("the study's verdict has judged gains that are not finite numbers")
        return cls(**{**data, "trajectories": tuple(trajectories), "best_gains": tuple(map(float, gains)),
                      "best_walked_time_mean_s": float(data["best_walked_time_mean_s"]),
                      "default_walked_time_mean_s": float(data["default_walked_time_mean_s"])})


def verdict_perturbation(trials: int, trials_perturb: str) -> str:
    """What the verdict draws: the study's own perturbation when it had one, else the real robot's error model."""
    return str(PerturbationSpec.parse(trials_perturb if trials else REAL_ROBOT))


def verdict_seeds(trials: int, seed: int) -> list[int]:
    """The held-out draws' seeds (``VERDICT_STREAM``)."""
    return [trial_seed(seed, j, VERDICT_STREAM) for j in range(trials)]


def held_out_verdict(spec: EvaluationSpec, best: Gains, *, trials: int = DEFAULT_VERDICT_TRIALS, seed: int = 0,
                     perturb: str | None = None, executor: Any = "process", workers: int | None = None,
                     progress: Callable[[int, int], None] | None = None,
                     defaults_cache: dict | None = None) -> Verdict:
    """Walk ``best`` and the default gains on ``trials`` held-out draws (see the module docstring).

    ``defaults_cache``: a dict kept across calls (a campaign's runs) so that the defaults walk each set of draws
    once."""
    if isinstance(trials, bool) or not isinstance(trials, int) or not 1 <= trials <= MAX_VERDICT_TRIALS:
        raise ConfigurationError(f"--verdict-trials must be an integer in [1, {MAX_VERDICT_TRIALS}], got {trials!r}")
    perturb = perturb or verdict_perturbation(spec.trials, spec.trials_perturb)
    trajectories = spec.trajectories
    seeds = verdict_seeds(trials, seed)
    counts = {"best": [0, 0.0], "default": [0, 0.0]}
    done = [0]
    for t_index, trajectory in enumerate(trajectories):
        # the study's robot, model, duration, rates and gain box; one trajectory, no tuning draws
        walk_spec = dataclasses.replace(EvaluationSpec(**{f.name: getattr(spec, f.name)
                                                          for f in dataclasses.fields(EvaluationSpec)}),
                                        trajectory=trajectory, extra_trajectories=(), trials=0, log_signals=False)
        context = worker_context(walk_spec)
        draws = [Perturbation.draw(perturb, context.robot, context.trajectory, spec.duration_s, seeds[j])
                 for j in range(trials) if j % len(trajectories) == t_index]
        key = (walk_spec, perturb, trials, int(seed))
        cached = None if defaults_cache is None else defaults_cache.get(key)
        walks: list[tuple[tuple[float, ...], Any]] = []
        for gains in (best,) if cached is not None else (best, Gains.default()):
            vector = tuple(map(float, gains.to_vector()))
            walks.extend((vector, p) for p in draws)

        def on_result(_index: int, _result: Any) -> None:
            done[0] += 1
            if progress is not None:
                progress(done[0], len(walks))

        results = run_walks(walk_spec, walks, executor, workers, on_result, label="held-out verdict")
        defaults = cached if cached is not None else results[len(draws):]
        if defaults_cache is not None:
            defaults_cache[key] = defaults
        for label, chunk in (("best", results[:len(draws)]), ("default", defaults)):
            counts[label][0] += sum(r.success for r in chunk)
            counts[label][1] += sum(r.walked_time_s for r in chunk)
    return Verdict(trials=trials, perturb=perturb, seed=int(seed), trajectories=tuple(trajectories),
                   best_walked=int(counts["best"][0]), default_walked=int(counts["default"][0]),
                   best_walked_time_mean_s=counts["best"][1] / trials,
                   default_walked_time_mean_s=counts["default"][1] / trials,
                   best_gains=tuple(map(float, best.to_vector())))


def judge_study(path: Any, *, trials: int = DEFAULT_VERDICT_TRIALS, executor: Any = "process",
                workers: int | None = None, progress: Callable[[int, int], None] | None = None,
                defaults_cache: dict | None = None) -> Verdict | None:
    """The verdict of a study's best gains, stored in the study (None when it has no best or walks nothing)."""
    from walktune.tuning.study import stored_settings
    from walktune.storage import StudyStore

    with StudyStore.open(path, readonly=True) as store:
        settings = stored_settings(store)
        best = _study_best(store, settings)
    if best is None or settings.problem != "walk":
        return None
    verdict = held_out_verdict(settings.evaluation_spec(), Gains.from_vector(best, "wide"), trials=trials,
                               seed=settings.trials_seed, executor=executor, workers=workers, progress=progress,
                               defaults_cache=defaults_cache)
    with StudyStore.open(path) as store:
        store.record_verdict(verdict.to_dict())
    return verdict


def reusable_verdict(path: Any, trials: int) -> Verdict | None:
    """The study's stored verdict when it judged the study's best gains on the draws a verdict of ``trials`` walks
    now (``Verdict.reused`` set; a resumed finished study need not walk them again); None otherwise."""
    from walktune.tuning.study import stored_settings
    from walktune.storage import StudyStore

    with StudyStore.open(path, readonly=True) as store:
        settings = stored_settings(store)
        best = _study_best(store, settings)
        stored = stored_verdict(store)
    if best is None or stored is None or settings.problem != "walk":
        return None
    same = _judged_the_same(stored, best, trials, settings.trials_seed, settings.evaluation_spec())
    return dataclasses.replace(stored, reused=True) if same else None


def _judged_the_same(verdict: Verdict, best: Sequence[float], trials: int, seed: int, spec: EvaluationSpec) -> bool:
    """Whether ``verdict`` walked ``best`` on the draws a new verdict of ``trials`` would walk now."""
    wide = tuple(map(float, Gains.from_vector(best, "wide").to_vector()))
    return (verdict.best_gains == wide and verdict.trials == trials and verdict.seed == int(seed)
            and verdict.trajectories == tuple(spec.trajectories)
            and verdict.perturb == verdict_perturbation(spec.trials, spec.trials_perturb))


def _study_best(store: Any, settings: Any) -> tuple[float, ...] | None:
    """The gains a study reports as its best: at full fidelity the best stored score; with multi-fidelity the
    best score over all the trials of the highest rung any vector reached (the first told on a tie), as
    ``FidelityStudy`` picks it, not the best first-rung score."""
    from walktune.objectives import get_objective
    from walktune.simulation.result import combine_results
    from walktune.tuning.fidelity import FidelitySpec

    records = {r.eval_id: r for r in store.records()}
    if not records:
        return None
    if FidelitySpec.parse(settings.fidelity).is_full:
        return store.best().gains
    trials = {e: t for e, t in store.trials().items() if e in records and t}
    top = max(len(t) for t in trials.values())
    objective = get_objective(settings.objective)
    scored = [(objective(combine_results([t.walk() for t in sorted(trials[e], key=lambda t: t.trial)])),
               -records[e].tell_index, e)
              for e in trials if len(trials[e]) == top]
    return records[max(scored)[2]].gains


def stored_verdict(store: Any) -> Verdict | None:
    """A study's verdict (None without one); a malformed one is a StudyError."""
    from walktune.errors import StudyError

    data = store.verdict()
    if data is None:
        return None
    try:
        return Verdict.from_dict(data)
    except ConfigurationError as exc:
        raise StudyError(f"study {str(store.path)!r}: {exc}") from None


def verdict_table(rows: Sequence[tuple[str, Verdict]]) -> list[str]:
    """Markdown rows for a report: one per run."""
    out = ["| run | best walks | 95 % CI | defaults walk | robust |", "|---|---|---|---|---|"]
    for name, v in rows:
        lo, hi = wilson_interval(v.best_walked, v.trials)
        out.append(f"| {name} | {v.best_walked}/{v.trials} | {lo:.0%}-{hi:.0%} | {v.default_walked}/{v.trials} | "
                   f"{'yes' if v.robust else 'no'} |")
    return out


__all__ = ["DEFAULT_VERDICT_TRIALS", "ROBUST_SHARE", "VERDICT_STREAM", "Verdict", "held_out_verdict", "judge_study",
           "reusable_verdict",
           "stored_verdict", "verdict_perturbation", "verdict_seeds", "verdict_table"]
