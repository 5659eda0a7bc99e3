"""Reading the small text files a user gives walktune (gains, trajectories, robot profiles).

Each is read whole, at most MAX_TEXT_BYTES (a gains file is 1 kB; a larger one is a wrong path,
such as a device or a data file, and reading it would only eat memory), and must be UTF-8.
Every failure is the caller's error class with one readable line.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from walktune.errors import WalktuneError

MAX_TEXT_BYTES = 1 << 20


def read_text_file(path: str | Path, what: str, error: type[WalktuneError]) -> str:
    """The text of ``path``; ``error(...)`` if it cannot be read, is too large or is not UTF-8."""
    path = Path(path)
    try:
        if path.is_dir():
            raise error(f"{what} {str(path)!r} is a folder, not a file")
        with path.open("rb") as stream:
            raw = stream.read(MAX_TEXT_BYTES + 1)
    except OSError as exc:
        raise error(f"cannot read {what} {str(path)!r}: {exc.strerror or exc}") from None
    if len(raw) > MAX_TEXT_BYTES:
        raise error(f"{what} {str(path)!r} is larger than {MAX_TEXT_BYTES >> 20} MB: not a {what}")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(f"{what} {str(path)!r} is not UTF-8 text (byte {exc.start} is {raw[exc.start]:#04x})") from None


def parse_yaml(text: str, origin: str, error: type[WalktuneError]) -> Any:
    """``yaml.safe_load`` (plain data only: no tags that build objects), errors as one line."""
    import yaml

    try:
        return yaml.safe_load(text)
    except (yaml.YAMLError, RecursionError) as exc:
        raise error(f"{origin} is not valid YAML: {' '.join(str(exc).split())}") from None


def parse_json(text: str, origin: str, error: type[WalktuneError]) -> Any:
    import json

    try:
        return json.loads(text)
    except (ValueError, RecursionError) as exc:
        raise error(f"{origin} is not valid JSON: {exc}") from None
