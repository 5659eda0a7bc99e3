"""What a comparison report reads: the studies of a campaign folder (or any folder of study files).

Only the engine's read API is used (``StudyStore.open(path, readonly=True)``), so a report can be
made while a campaign runs. Evaluations are counted in the order they finished (``tell_index``):
"after n evaluations" means after the first n finished ones, which is what the optimiser had seen.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from walktune.errors import StudyError
from walktune.gains import GAIN_NAMES
from walktune.optimisers import ALGORITHMS
from walktune.storage.manifest import CAMPAIGN_FILE
from walktune.storage.study_store import StudyStore



@dataclass
class StudyData:
    """One study's settings and finished evaluations (sorted by completion order)."""

    path: Path
    algorithm: str
    objective: str
    run: int
    seed: int
    budget: int
    popsize: int
    duration_s: float
    lower: np.ndarray
    upper: np.ndarray
    status: str
    evaluations: pd.DataFrame = field(repr=False)
    task: str = ""  # the name of the study's task ("" for a study made without --task)
    verdict: Any = None  # the held-out verdict (validation.verdict.Verdict) stored at the end of its run, or None

    @property
    def n_done(self) -> int:
        return int(len(self.evaluations))

    @property
    def complete(self) -> bool:
        return self.n_done >= self.budget

    @property
    def scores(self) -> np.ndarray:
        """Scores in completion order."""
        return self.evaluations["score"].to_numpy(dtype=float)

    @property
    def best_so_far(self) -> np.ndarray:
        """Best score after 1, 2, ... finished evaluations."""
        return np.maximum.accumulate(self.scores) if self.n_done else np.array([], dtype=float)

    @property
    def best_score(self) -> float:
        return float(self.scores.max()) if self.n_done else float("nan")

    @property
    def best_row(self) -> pd.Series | None:
        """The first finished evaluation that reached the best score (the store's ``best()`` rule)."""
        if not self.n_done:
            return None
        return self.evaluations.iloc[int(np.argmax(self.scores))]

    @property
    def first_walk(self) -> int | None:
        """How many evaluations had finished when the first full walk finished (1-based), or None."""
        hits = np.flatnonzero(self.evaluations["success"].to_numpy(dtype=bool))
        return int(hits[0]) + 1 if hits.size else None

    def best_gains_normalised(self) -> np.ndarray | None:
        """The best gain set, normalised to the study's bounds: 0 = lower, 1 = upper bound."""
        row = self.best_row
        if row is None:
            return None
        values = row[list(GAIN_NAMES)].to_numpy(dtype=float)
        return (values - self.lower) / (self.upper - self.lower)

    @property
    def label(self) -> str:
        return f"{self.algorithm}-{self.objective}-run{self.run:02d}"


@dataclass
class CampaignData:
    """Every study of a folder, with the campaign manifest when there is one."""

    directory: Path
    studies: list[StudyData]
    manifest: dict[str, Any] | None

    @property
    def algorithms(self) -> list[str]:
        present = {s.algorithm for s in self.studies}
        if self.manifest is not None:
            order = [a for a in self.manifest["settings"]["algorithms"] if a in present]
        else:
            order = [a for a in ALGORITHMS if a in present]
        return order + sorted(present - set(order))

    @property
    def objectives(self) -> list[str]:
        present = {s.objective for s in self.studies}
        return sorted(present)

    def group(self, algorithm: str, objective: str) -> list[StudyData]:
        return sorted((s for s in self.studies if s.algorithm == algorithm and s.objective == objective),
                      key=lambda s: (s.run, s.seed, str(s.path)))


MAX_REPORT_EVALUATIONS = 100_000  # per study: a report of one takes 12-13 s and 640 MB (measured, issue 21)
MAX_REPORT_TOTAL = 400_000  # per report


def _study_files(directory: Path) -> list[Path]:
    """The study files below ``directory``; no link is followed, so none leads out of a received folder."""
    from walktune.files import regular_files_below

    return regular_files_below(directory, "*.sqlite")


def _check_report_size(paths: list[Path]) -> None:
    """Refuse, before reading any row, a folder larger than a report reads (its tables are built
    in memory: about 1 kB per evaluation)."""
    total = 0
    for path in paths:
        with StudyStore.open(path, readonly=True) as store:
            count = store.count()
        if count > MAX_REPORT_EVALUATIONS:
            raise StudyError(f"study {str(path)!r} has {count:,} evaluations; a report reads at most "
                             f"{MAX_REPORT_EVALUATIONS:,} per study (export it with walktune.storage.export_study)")
        total += count
        if total > MAX_REPORT_TOTAL:
            raise StudyError(f"the studies of this folder hold more than {MAX_REPORT_TOTAL:,} evaluations; a report "
                             "reads at most that many (report a smaller folder)")


def load_study(path: Path, run: int | None = None) -> StudyData:
    """One study's data; the whole file is checked first (a study may come from someone else)."""
    from walktune.tuning.study import stored_settings
    from walktune.validation.verdict import stored_verdict

    with StudyStore.open(path, readonly=True) as store:
        records = store.records()
        store.check(records)
        row = store.study_row()
        frame = store.evaluations(records)
        del records
        trials = store.trials()
        settings = stored_settings(store)
        task = settings.task
        verdict = stored_verdict(store)
    # share of the task's K trials walked to the end (a single walk: its success; older files have no
    # trial rows, so a robust study's evaluation counts as walked only if all its walks did). The
    # denominator is K, not the trials walked: a multi-fidelity vector stopped at a low rung has walked
    # only some, and its 1 of 1 is not a success rate of 100 %.
    k = max(int(settings.robust_k), 1)
    frame["trial_share"] = [
        float(sum(t.success for t in trials[e]) / max(k, len(trials[e]))) if e in trials else float(s)
        for e, s in zip(frame["eval_id"], frame["success"])
    ]
    if settings.fidelity != "full":
        _full_fidelity_scores(frame, trials, k, row.objective)
    frame = frame.sort_values("tell_index", kind="stable").reset_index(drop=True)
    return StudyData(
        path=path, algorithm=row.algorithm, objective=row.objective.lower(),
        run=int(run) if run is not None else -1, seed=row.seed, budget=row.budget, popsize=row.popsize,
        duration_s=row.duration_s, lower=np.asarray(row.lower, dtype=float), upper=np.asarray(row.upper, dtype=float),
        status=row.status.value, evaluations=frame, task=str(task["name"]) if task else "", verdict=verdict,
    )


def _full_fidelity_scores(frame: pd.DataFrame, trials: dict, k: int, objective: str) -> None:
    """A multi-fidelity study's rows on the scale of its K-trial scores, in place.

    Its evaluation rows hold what the optimiser was told: the first rung's score (one trial by
    default), not comparable with a K-trial score. Each vector is scored here on the lower bound of
    its K-trial walk (``fidelity_study.k_trial_lower_bound``: the trials it did not walk count as
    falls), exact for the vectors promoted to the top rung, so the best and the curves compare with
    a full-fidelity study's. Its ``success`` is then "walked all K".
    """
    from walktune.tuning.fidelity_study import k_trial_lower_bound
    from walktune.objectives import get_objective

    score = get_objective(objective)
    episodes = {e: k_trial_lower_bound(walked, k) for e, walked in trials.items() if walked}
    frame["score"] = [float(score(episodes[e])) if e in episodes else float(s)
                      for e, s in zip(frame["eval_id"], frame["score"])]
    frame["success"] = [bool(episodes[e].success) if e in episodes else bool(s)
                        for e, s in zip(frame["eval_id"], frame["success"])]


def load_campaign(directory: str | Path, task: str | None = None) -> CampaignData:
    """Read a campaign folder (its manifest's studies) or any folder of study files.

    Without a manifest, the runs of each (algorithm, objective) are numbered by seed. ``task``: only
    the studies of that task (by name; ``paper`` also takes the studies made before tasks, which
    walked the paper's nominal forward walk).
    """
    directory = Path(directory)
    if not directory.is_dir():
        raise StudyError(f"{str(directory)!r} is not a folder")
    manifest = None
    manifest_file = directory / CAMPAIGN_FILE
    studies: list[StudyData] = []
    if manifest_file.is_file() or manifest_file.is_symlink():  # a linked manifest is refused by read_manifest
        from walktune.storage.manifest import confined, read_manifest

        manifest = read_manifest(directory)
        for entry in manifest["studies"]:
            path = confined(directory, entry["path"])
            if path.is_file():  # a campaign killed while creating its studies has fewer files
                studies.append((path, entry["run"]))
        _check_report_size([path for path, _ in studies])
        studies = [load_study(path, run) for path, run in studies]
    else:
        files = _study_files(directory)
        _check_report_size(files)
        loaded = [load_study(p) for p in files]
        for key in sorted({(s.algorithm, s.objective) for s in loaded}):
            group = sorted((s for s in loaded if (s.algorithm, s.objective) == key), key=lambda s: (s.seed, str(s.path)))
            for run, study in enumerate(group):
                study.run = run
        studies = loaded
    if not studies:
        raise StudyError(f"no study files (*.sqlite) in {str(directory)!r}")
    if task is not None:
        studies = [s for s in studies if s.task == task or (task == "paper" and not s.task)]
        if not studies:
            raise StudyError(f"no study of task {task!r} in {str(directory)!r}")
    studies = [s for s in studies if s.n_done > 0]  # a study not yet started has nothing to plot
    if not studies:
        raise StudyError(f"no finished evaluation in the studies of {str(directory)!r}: nothing to report yet")
    return CampaignData(directory, studies, manifest)


def manifest_summary(manifest: dict[str, Any] | None) -> dict[str, Any]:
    """Wall time and load figures of a campaign's sessions (empty without a manifest)."""
    if manifest is None:
        return {}
    sessions = manifest.get("sessions", [])
    loads = [x for s in sessions for x in s.get("load_average_1min", [])]
    return {
        "sessions": len(sessions),
        "wall_s": float(sum(s.get("wall_s", 0.0) for s in sessions)),
        "executor": sorted({str(s.get("executor")) for s in sessions}),
        "workers": sorted({s.get("workers") for s in sessions if s.get("workers") is not None}),
        "cpu_count": sorted({s.get("cpu_count") for s in sessions if s.get("cpu_count") is not None}),
        "load_average_mean": float(np.mean(loads)) if loads else None,
        "load_average_max": float(np.max(loads)) if loads else None,
        "status": manifest.get("status"),
        "settings": manifest.get("settings", {}),
    }


__all__ = ["CampaignData", "StudyData", "load_campaign", "load_study", "manifest_summary"]
