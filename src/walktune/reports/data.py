"""What a comparison report reads: the studies of a campaign folder (or any folder of study files).

Only the engine's read API is used (``StudyStore.open(path, readonly=True)``), so a report can be
made while a campaign runs. Evaluations are counted in the order they finished (``tell_index``):
"after n evaluations" means after the first n finished ones, which is what the optimiser had seen.

Streamed: each study is read and checked in chunks (``storage.scan``) and reduced to a
``StudyData`` summary (its curves at a bounded number of evaluations plus every change point,
its best row, its first full walk, the sums the tables need) before the next one is read; the
full walks, which the gain-torque correlation ranks together, go to a temporary file
(``walks.WalkColumns``). The paper's campaign (80 studies, 2.4 M rows) is reported this way;
see ``docs/safety.md`` for the measured time and memory.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from walktune.errors import StudyError
from walktune.optimisers import ALGORITHMS
from walktune.reports.study_summary import StudyData, read_study
from walktune.reports.walks import WalkColumns
from walktune.storage.manifest import CAMPAIGN_FILE
from walktune.storage.study_store import StudyStore


@dataclass
class CampaignData:
    """Every study of a folder, with the campaign manifest when there is one."""

    directory: Path
    studies: list[StudyData]
    manifest: dict[str, Any] | None
    walks: WalkColumns = field(default_factory=WalkColumns)  # every full walk of ``studies``, completion order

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


# Counted on every study before its first row is read. A study is read in chunks and reduced before
# the next one (memory bounded by one study's per-evaluation scalars, about 30 B each, and its curve),
# so the store's own limit (``study_store.MAX_ROWS``) bounds a study; the folder's total bounds the
# full walks the gain-torque correlation ranks together (two float64 columns of them at a time, with
# their ranks). Measured figures: docs/safety.md.
MAX_REPORT_TOTAL = 2_500_000  # evaluations per report: the paper's campaign (80 studies x 30,000 = 2.4 M) fits


def _study_files(directory: Path) -> list[Path]:
    """The study files below ``directory``; no link is followed, so none leads out of a received folder."""
    from walktune.files import regular_files_below

    return regular_files_below(directory, "*.sqlite")


def _check_report_size(paths: list[Path], limit: int = MAX_REPORT_TOTAL) -> None:
    """Refuse, before reading any row, a folder larger than a report reads."""
    total = 0
    for path in paths:
        with StudyStore.open(path, readonly=True) as store:
            total += store.count()
        if total > limit:
            raise StudyError(f"the studies of this folder hold more than {limit:,} evaluations; a report "
                             "reads at most that many (report a smaller folder)")


def load_study(path: Path, run: int | None = None) -> StudyData:
    """One study's summary; the whole file is checked first (a study may come from someone else)."""
    return read_study(path, run)[0]


def load_campaign(directory: str | Path, task: str | None = None) -> CampaignData:
    """Read a campaign folder (its manifest's studies) or any folder of study files, a study at a time.

    Without a manifest, the runs of each (algorithm, objective) are numbered by seed. ``task``: only
    the studies of that task (by name; ``paper`` also takes the studies made before tasks, which
    walked the paper's nominal forward walk). Every study is checked, of that task or not.
    """
    directory = Path(directory)
    if not directory.is_dir():
        raise StudyError(f"{str(directory)!r} is not a folder")
    manifest = None
    manifest_file = directory / CAMPAIGN_FILE
    walks = WalkColumns()

    def wanted(name: str) -> bool:
        return task is None or name == task or (task == "paper" and not name)

    if manifest_file.is_file() or manifest_file.is_symlink():  # a linked manifest is refused by read_manifest
        from walktune.storage.manifest import confined, read_manifest

        manifest = read_manifest(directory)
        entries = []
        for entry in manifest["studies"]:
            path = confined(directory, entry["path"])
            if path.is_file():  # a campaign killed while creating its studies has fewer files
                entries.append((path, entry["run"]))
        _check_report_size([path for path, _ in entries])
        studies = [read_study(path, run, walks, wanted)[0] for path, run in entries]
    else:
        files = _study_files(directory)
        _check_report_size(files)
        studies = [read_study(p, None, walks, wanted)[0] for p in files]
        for key in sorted({(s.algorithm, s.objective) for s in studies}):
            group = sorted((s for s in studies if (s.algorithm, s.objective) == key), key=lambda s: (s.seed, str(s.path)))
            for run, study in enumerate(group):
                study.run = run
    if not studies:
        raise StudyError(f"no study files (*.sqlite) in {str(directory)!r}")
    if task is not None:
        studies = [s for s in studies if wanted(s.task)]
        if not studies:
            raise StudyError(f"no study of task {task!r} in {str(directory)!r}")
    studies = [s for s in studies if s.n_done > 0]  # a study not yet started has nothing to plot
    if not studies:
        raise StudyError(f"no finished evaluation in the studies of {str(directory)!r}: nothing to report yet")
    return CampaignData(directory, studies, manifest, walks)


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


__all__ = ["MAX_REPORT_TOTAL", "CampaignData", "StudyData", "load_campaign", "load_study", "manifest_summary"]
