"""A campaign folder's manifest, ``campaign.json``: its settings, its studies, its sessions.

A campaign folder may come from someone else, so the manifest is checked as data when read: every
field has its type, and every study path stays inside the folder (relative, no ``..``, and no
symbolic link leading out), so neither ``campaign --resume`` nor ``report`` touches a file elsewhere.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from walktune.errors import StudyError
from walktune.files import parse_json, preview, read_text_file, write_file

CAMPAIGN_FILE = "campaign.json"
MANIFEST_KIND = "walktune-campaign"
MANIFEST_VERSION = 1
MAX_MANIFEST_BYTES = 8 << 20  # 50,000 studies; a larger manifest is no campaign of ours
_ENTRY_TYPES = {"algorithm": str, "objective": str, "run": int, "seed": int, "path": str}
_SESSION_NUMBERS = ("started_at", "updated_at", "wall_s", "evaluations_at_start", "evaluations")


def manifest_path(directory: str | Path) -> Path:
    return Path(directory) / CAMPAIGN_FILE


def confined(directory: Path, relative: str) -> Path:
    """``directory / relative`` if it stays inside ``directory`` (StudyError otherwise)."""
    candidate = Path(relative)
    inside = directory.resolve()
    resolved = (directory / candidate).resolve()
    if candidate.is_absolute() or ".." in candidate.parts or not resolved.is_relative_to(inside):
        raise StudyError(f"campaign {str(directory)!r} names a study outside its folder ({relative!r}); refused")
    return directory / candidate


def read_manifest(directory: str | Path) -> dict[str, Any]:
    """The checked manifest of ``directory`` (StudyError if missing, unreadable or malformed)."""
    directory = Path(directory)
    path = manifest_path(directory)
    if not path.is_file() and not path.is_symlink():
        raise StudyError(f"{str(directory)!r} is not a campaign folder: {CAMPAIGN_FILE} is missing")
    data = parse_json(read_text_file(path, "campaign manifest", StudyError, limit=MAX_MANIFEST_BYTES, follow=False),
                      f"campaign manifest {str(path)!r}", StudyError)
    if not isinstance(data, dict) or data.get("kind") != MANIFEST_KIND:
        raise StudyError(f"{str(path)!r} is not a walktune campaign manifest")
    if data.get("version") != MANIFEST_VERSION:
        raise StudyError(f"{str(path)!r} has manifest version {data.get('version')}, this walktune reads {MANIFEST_VERSION}")
    try:
        _check(directory, data)
    except (TypeError, ValueError) as exc:
        raise StudyError(f"{str(path)!r} is malformed: {exc}") from None
    return data


def _check(directory: Path, data: dict[str, Any]) -> None:
    if not isinstance(data.get("settings"), dict):
        raise TypeError("settings must be an object")
    studies, sessions = data.get("studies"), data.get("sessions", [])
    if not isinstance(studies, list) or not isinstance(sessions, list):
        raise TypeError("studies and sessions must be lists")
    for entry in studies:
        if not isinstance(entry, dict) or set(entry) != set(_ENTRY_TYPES):
            raise TypeError(f"a study entry must have exactly the keys {', '.join(_ENTRY_TYPES)}")
        for key, kind in _ENTRY_TYPES.items():
            if not isinstance(entry[key], kind) or isinstance(entry[key], bool):
                raise TypeError(f"study entry {key} must be {kind.__name__}, got {preview(entry[key])}")
        confined(directory, entry["path"])
    for session in sessions:
        if not isinstance(session, dict):
            raise TypeError("a session must be an object")
        for key in _SESSION_NUMBERS:
            _number(session, key)
        loads = session.get("load_average_1min", [])
        if not isinstance(loads, list) or not all(_is_number(x) for x in loads):
            raise TypeError("load_average_1min must be a list of numbers")


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _number(session: dict[str, Any], key: str) -> None:
    if key in session and not _is_number(session[key]):
        raise TypeError(f"session {key} must be a number, got {preview(session[key])}")


def write_manifest(directory: Path, data: dict[str, Any]) -> None:
    """Replace the manifest atomically (a kill leaves the old or the new one, never half), through no link."""
    path = manifest_path(directory)
    write_file(path, json.dumps(data, indent=2, sort_keys=False) + "\n", StudyError, inside=directory)


def campaign_wall_time_s(manifest: dict[str, Any]) -> float:
    """Wall time of all sessions of a campaign (a killed session counts up to its last refresh)."""
    return float(sum(s.get("wall_s", 0.0) for s in manifest.get("sessions", [])))


__all__ = ["CAMPAIGN_FILE", "campaign_wall_time_s", "confined", "manifest_path", "read_manifest", "write_manifest"]
