"""The live view: a study file or a campaign folder mirrored into an optuna storage for optuna-dashboard.

The study file stays ours and is only read. A follower copies each finished evaluation as an optuna
trial (its 14 gains as parameters, its score as the value, the walk as user attributes) through
optuna's public API into an in-memory optuna storage, which optuna-dashboard serves live. The mirror
is rebuilt from the study file at each start, so nothing is written beside a study (a received,
read-only campaign folder can be viewed as it is); the best walk's video, where one was rendered, is
attached from a temporary artifact folder. A campaign folder gives one optuna study per walktune
study, named ``algorithm/objective/run-N`` and created in algorithm order, so the dashboard's list
groups them by algorithm; a study's held-out verdict becomes its attributes.
"""

from __future__ import annotations

import threading
import time
from datetime import datetime
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from walktune.errors import StudyError, WalktuneError
from walktune.gains import GAIN_SPECS
from walktune.storage import EvaluationRecord, StudyStore, TrialRecord
from walktune.storage.manifest import confined, manifest_path, read_manifest

VIDEO_SUFFIXES = (".mp4", ".gif", ".webm")


@dataclass(frozen=True)
class Source:
    """One walktune study to follow, and the optuna study it is mirrored into."""

    path: Path
    name: str
    attrs: tuple[tuple[str, Any], ...] = ()


def sources(path: Path) -> list[Source]:
    """The studies to follow in a study file or a campaign folder (StudyError if it is neither)."""
    if path.is_dir():
        if not manifest_path(path).is_file():
            raise StudyError(f"{str(path)!r} is neither a study file nor a campaign folder (no campaign.json)")
        manifest = read_manifest(path)
        entries = sorted(manifest["studies"], key=lambda e: (e["algorithm"], e["objective"], e["run"]))
        found = [
            Source(confined(path, e["path"]), f"{e['algorithm']}/{e['objective']}/run-{e['run']}",
                   (("algorithm", e["algorithm"]), ("objective", e["objective"]), ("run", e["run"]), ("seed", e["seed"])))
            for e in entries
        ]
        return found
    with StudyStore.open(path, readonly=True) as store:  # refuses a missing or foreign file now
        row = store.study_row()
    return [Source(path, path.stem, (("algorithm", row.algorithm), ("objective", row.objective)))]


def speed_m_s(record: EvaluationRecord) -> float:
    """Mean forward speed over the time walked (0 for a walk that fell at once)."""
    return record.distance_m / record.walked_time_s if record.walked_time_s > 0 else 0.0


def trial_attrs(record: EvaluationRecord, trials: tuple[TrialRecord, ...]) -> dict[str, Any]:
    """What a dashboard user filters and sorts by: the walk's outcome, as plain JSON values."""
    attrs: dict[str, Any] = {
        "walked_time_s": round(record.walked_time_s, 4),
        "mean_torque_norm_nm": round(record.mean_torque_norm_nm, 4),
        "failure": record.failure,
        "speed_m_s": round(speed_m_s(record), 4),
        "distance_m": round(record.distance_m, 4),
        "success": record.success,
        "generation": record.generation,
        "eval_id": record.eval_id,
        "wall_time_s": round(record.wall_time_s, 3),
    }
    if trials:
        attrs["trials_walked"] = f"{sum(t.success for t in trials)}/{len(trials)}"
    return attrs


class Mirror:
    """Follows studies into an optuna storage: ``step()`` copies what is new, ``follow()`` keeps at it."""

    def __init__(self, path: Path, interval_s: float = 1.0) -> None:
        import tempfile

        import optuna
        from optuna.artifacts import FileSystemArtifactStore

        self.path = Path(path)
        self.sources = sources(self.path)
        self.interval_s = interval_s
        self.storage = optuna.storages.InMemoryStorage()
        self._artifacts = tempfile.TemporaryDirectory(prefix="walktune-dashboard-")
        self.artifact_store = FileSystemArtifactStore(self._artifacts.name)
        self._optuna = optuna
        self._studies: dict[str, Any] = {}
        self._done: dict[str, int] = {}
        self._videos: dict[str, set[str]] = {}
        self._verdicts: set[str] = set()
        self._stop = threading.Event()
        optuna.logging.set_verbosity(optuna.logging.WARNING)
        for source in self.sources:  # every study now, in algorithm order, so the list stays grouped
            self._study(source)

    @property
    def count(self) -> int:
        """Evaluations mirrored so far, over every study."""
        return sum(self._done.values())

    def _study(self, source: Source) -> Any:
        if source.name not in self._studies:
            study = self._optuna.create_study(storage=self.storage, study_name=source.name, direction="maximize")
            for key, value in source.attrs:
                study.set_user_attr(key, value)
            self._studies[source.name] = study
            self._done[source.name] = 0
        return self._studies[source.name]

    def step(self) -> int:
        """Mirror the evaluations finished since the last step; returns how many were new."""
        new = 0
        for source in self.sources:
            if not source.path.is_file():
                continue  # a campaign's study that has not started yet
            study = self._study(source)
            with StudyStore.open(source.path, readonly=True) as store:
                records = store.records(since=self._done[source.name])
                if records:
                    trials = store.trials(from_eval_id=min(r.eval_id for r in records))
                    row = store.study_row()
                    study.add_trials([self._trial(r, trials.get(r.eval_id, ()), row.lower, row.upper) for r in records])
                    self._done[source.name] += len(records)
                    new += len(records)
                self._attach_verdict(source, store.verdict(), study)
            self._attach_videos(source, study)
        return new

    def _attach_verdict(self, source: Source, stored: dict[str, Any] | None, study: Any) -> None:
        """The held-out verdict a tune stores at its end, once, as the study's attributes (the best
        trial is finished when it comes, and optuna keeps a finished trial as it was)."""
        if stored is None or source.name in self._verdicts:
            return
        from walktune.validation.verdict import Verdict

        verdict = Verdict.from_dict(stored)
        for key, value in (("held_out_verdict", verdict.line()),
                           ("held_out_best_walked", f"{verdict.best_walked}/{verdict.trials}"),
                           ("held_out_default_walked", f"{verdict.default_walked}/{verdict.trials}"),
                           ("held_out_robust", verdict.robust), ("held_out_perturb", verdict.perturb)):
            study.set_user_attr(key, value)
        self._verdicts.add(source.name)

    def _trial(self, record: EvaluationRecord, trials: tuple[TrialRecord, ...], lower: tuple[float, ...],
               upper: tuple[float, ...]) -> Any:
        from optuna.distributions import FloatDistribution

        distributions = {spec.name: FloatDistribution(min(spec.lower, lo), max(spec.upper, hi))
                         for spec, lo, hi in zip(GAIN_SPECS, lower, upper)}
        trial = self._optuna.trial.create_trial(
            params=dict(zip((s.name for s in GAIN_SPECS), record.gains)),
            distributions=distributions,
            value=record.score,
            user_attrs=trial_attrs(record, trials),
        )
        trial.datetime_start = datetime.fromtimestamp(record.started_at)  # when the walk ran, not the copy
        trial.datetime_complete = datetime.fromtimestamp(max(record.finished_at, record.started_at))
        return trial

    def _attach_videos(self, source: Source, study: Any) -> None:
        """The best walk's video (``<study>.best.mp4``, ``.gif`` or ``.webm``), once, as a study artifact."""
        from optuna.artifacts import upload_artifact

        seen = self._videos.setdefault(source.name, set())
        for suffix in VIDEO_SUFFIXES:
            video = Path(str(source.path) + ".best" + suffix)
            if video.is_file() and video.name not in seen:
                upload_artifact(artifact_store=self.artifact_store, file_path=str(video), study_or_trial=study)
                seen.add(video.name)

    def follow(self, on_error: Callable[[Exception], None] | None = None) -> None:
        """Step now, then every ``interval_s`` until ``stop()``; a study that cannot be read is
        retried next time (the server is up meanwhile: a long study appears as it is copied)."""
        while True:
            try:
                self.step()
            except WalktuneError as exc:  # a writer mid-migration, a file replaced: say it, keep following
                if on_error is not None:
                    on_error(exc)
            if self._stop.wait(self.interval_s):
                return

    def stop(self) -> None:
        self._stop.set()

    def close(self) -> None:
        """Stop following and remove the temporary artifact folder."""
        self.stop()
        self._artifacts.cleanup()


def bind(port: int, host: str = "127.0.0.1") -> Any:
    """A WSGI server bound to ``host:port`` (OSError if the port is taken); the app is set by ``serve``."""
    from socketserver import ThreadingMixIn
    from wsgiref.simple_server import WSGIRequestHandler, WSGIServer, make_server

    class _Server(ThreadingMixIn, WSGIServer):
        daemon_threads = True

    class _Quiet(WSGIRequestHandler):
        def log_message(self, *args: Any) -> None:  # one line per request would drown the progress lines
            pass

    return make_server(host, port, lambda environ, start: [], server_class=_Server, handler_class=_Quiet)


def serve(mirror: Mirror, server: Any, stopped: Callable[[], bool],
          on_error: Callable[[Exception], None] | None = None) -> None:
    """Serve optuna-dashboard over the mirror on ``server`` while following the studies, until
    ``stopped()`` says so (``on_error``: told of a study that could not be read, retried)."""
    from optuna_dashboard import wsgi

    server.set_app(wsgi(mirror.storage, artifact_store=mirror.artifact_store))
    follower = threading.Thread(target=mirror.follow, args=(on_error,), name="walktune-dashboard-follower",
                                daemon=True)
    web = threading.Thread(target=server.serve_forever, kwargs={"poll_interval": 0.2}, daemon=True)
    follower.start()
    web.start()
    try:
        while web.is_alive() and not stopped():
            time.sleep(0.2)
    finally:
        mirror.close()
        server.shutdown()
        server.server_close()


__all__ = ["Mirror", "Source", "bind", "serve", "sources", "speed_m_s", "trial_attrs"]
