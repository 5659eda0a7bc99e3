"""A small reader and writer of YARP's ``.ini`` configuration files, the format all three robot stacks read.

What it reads: ``key value`` lines; ``#`` and ``//`` comments (outside quotes); groups ``[NAME]``; vectors in
parentheses ``(a, b, c)`` (commas and/or spaces, possibly over several lines); quoted strings; and
``[include NAME "path"]``, which reads another file as group NAME (its own groups become NAME's subgroups; the path
is relative to the including file and must stay inside the folder the read started from). Everything is data: a
value is a number, a bool (``true``/``false``), a string, or a tuple of those; nothing in a file can run code.

Stricter than YARP where YARP would guess: a key appearing twice in one group, a group named twice, an unclosed
parenthesis or quote, a line that is not ``key value`` (a JSON or YAML file) is an ``IniError`` naming the file and
line. Each value records where its text lies in its file (``IniEntry.span``), so a writer can replace a value in a
real file and leave every other byte as it was (``replace_values``).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

from walktune.errors import ConfigurationError

MAX_FILE_BYTES = 1_000_000
MAX_INCLUDE_DEPTH = 8
_KEY = re.compile(r"[A-Za-z_][A-Za-z0-9_.\-]*\Z")
_GROUP = re.compile(r"\[\s*([A-Za-z_][A-Za-z0-9_.\-]*)\s*\]\Z")
_INCLUDE = re.compile(r"\[\s*include\s+([A-Za-z_][A-Za-z0-9_.\-]*)\s+(\"[^\"]*\"|[^\s\]]+)\s*\]\Z")
_NUMBER = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?\Z")

Value = float | bool | str | tuple


class IniError(ConfigurationError):
    """A file that is not a YARP ini file walktune can read (bad input: one line, exit 2)."""


@dataclass(frozen=True)
class IniEntry:
    """One ``key value`` line: the parsed value, where it came from, and the character span of its text."""

    key: str
    value: Value
    path: str
    line: int
    span: tuple[int, int]


@dataclass
class IniGroup:
    """A group: its keys (in file order) and its subgroups (``[NAME]`` of a file, or an included file)."""

    name: str
    path: str
    entries: dict[str, IniEntry] = field(default_factory=dict)
    groups: dict[str, IniGroup] = field(default_factory=dict)

    def group(self, *names: str) -> IniGroup | None:
        node: IniGroup | None = self
        for name in names:
            node = node.groups.get(name) if node is not None else None
        return node

    def walk(self, prefix: tuple[str, ...] = ()) -> list[tuple[tuple[str, ...], IniEntry]]:
        """Every (group path, entry) below this group."""
        out = [(prefix, e) for e in self.entries.values()]
        for name, sub in self.groups.items():
            out += sub.walk(prefix + (name,))
        return out


def _strip_comment(line: str) -> str:
    quoted = False
    for i, char in enumerate(line):
        if char == '"':
            quoted = not quoted
        elif not quoted and (char == "#" or line.startswith("//", i)):
            return line[:i]
    return line


def _token(text: str, where: str) -> Value:
    if text.startswith('"'):
        if len(text) < 2 or not text.endswith('"'):
            raise IniError(f"{where}: unclosed quote in {text!r}")
        return text[1:-1]
    if text in ("true", "false"):
        return text == "true"
    if _NUMBER.match(text):
        value = float(text)
        if not math.isfinite(value):
            raise IniError(f"{where}: {text!r} is not a finite number")
        return value
    return text


def _tokens(text: str, where: str) -> list[str]:
    out, i = [], 0
    while i < len(text):
        char = text[i]
        if char in " \t,":
            i += 1
        elif char == '"':
            end = text.find('"', i + 1)
            if end < 0:
                raise IniError(f"{where}: unclosed quote")
            out.append(text[i:end + 1])
            i = end + 1
        else:
            j = i
            while j < len(text) and text[j] not in " \t,":
                j += 1
            out.append(text[i:j])
            i = j
    return out


def parse_value(text: str, where: str) -> Value:
    """``(a, b c)`` -> a tuple; one token -> that token; several -> a tuple (YARP reads ``key a b`` as a list)."""
    text = text.strip()
    if text.startswith("("):
        if not text.endswith(")") or text.count("(") != 1 or text.count(")") != 1:
            raise IniError(f"{where}: a vector must be one pair of parentheses, got {text!r}")
        return tuple(_token(t, where) for t in _tokens(text[1:-1], where))
    if "(" in text or ")" in text:
        raise IniError(f"{where}: stray parenthesis in {text!r}")
    parts = [_token(t, where) for t in _tokens(text, where)]
    if not parts:
        return ""
    return parts[0] if len(parts) == 1 else tuple(parts)


def read_text(path: Path) -> str:
    """A file's text, refused in one line when it is missing, too large, binary or not UTF-8."""
    try:
        size = path.stat().st_size
    except OSError as exc:
        raise IniError(f"cannot read {str(path)!r}: {exc.strerror or exc}") from None
    if not path.is_file():
        raise IniError(f"{str(path)!r} is not a file")
    if size > MAX_FILE_BYTES:
        raise IniError(f"{str(path)!r} is {size} bytes, over the {MAX_FILE_BYTES} bytes of a config file")
    data = path.read_bytes()
    if b"\0" in data:
        raise IniError(f"{str(path)!r} is not a YARP ini file (binary data)")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        raise IniError(f"{str(path)!r} is not a YARP ini file (not UTF-8 text)") from None


def parse(text: str, path: str = "<text>", *, root: Path | None = None, folder: Path | None = None,
          depth: int = 0, name: str = "", follow_includes: bool = True) -> IniGroup:
    """The group tree of one file's ``text``. Includes are read from ``folder`` (the file's own) and must stay
    below ``root``; without a root, an include is an error (a file read alone). ``follow_includes`` False skips
    them (each file read on its own)."""
    top = IniGroup(name, path)
    current = top
    lines = text.splitlines(keepends=True)
    offsets, position = [], 0
    for raw in lines:
        offsets.append(position)
        position += len(raw)
    index = 0
    while index < len(lines):
        number = index + 1
        where = f"{path}:{number}"
        start = offsets[index]
        body = _strip_comment(lines[index].rstrip("\r\n"))
        index += 1
        stripped = body.strip()
        if not stripped:
            continue
        if stripped.startswith("["):
            include = _INCLUDE.match(stripped)
            header = _GROUP.match(stripped)
            if include and not follow_includes:
                current = top
            elif include:
                group_name, target = include.group(1), include.group(2).strip('"')
                sub = _include(target, where, root, folder, depth, group_name)
                _add_group(top, sub, where)
                current = top
            elif header:
                current = IniGroup(header.group(1), path)
                _add_group(top, current, where)
            else:
                raise IniError(f"{where}: {stripped[:60]!r} is neither a [GROUP] nor an [include GROUP \"file\"] line")
            continue
        parts = stripped.split(None, 1)
        key = parts[0]
        if not _KEY.match(key):
            raise IniError(f"{where}: {key[:40]!r} is not a key: not a YARP ini file")
        rest = parts[1] if len(parts) > 1 else ""
        lead = len(body) - len(body.lstrip())
        after = body[lead + len(key):]
        value_start = start + lead + len(key) + len(after) - len(after.lstrip())
        value_text, value_end = rest, start + len(body.rstrip())
        depth_open = rest.count("(") - rest.count(")")
        while depth_open > 0:  # a vector over several lines
            if index >= len(lines):
                raise IniError(f"{where}: unclosed parenthesis")
            more = _strip_comment(lines[index].rstrip("\r\n"))
            value_end = offsets[index] + len(more.rstrip())
            value_text += " " + more.strip()
            depth_open += more.count("(") - more.count(")")
            index += 1
        if depth_open < 0:
            raise IniError(f"{where}: unbalanced parenthesis")
        if key in current.entries:
            raise IniError(f"{where}: key {key!r} appears twice in group {current.name or '(top)'!r} "
                           f"(also line {current.entries[key].line}): which one the stack reads is ambiguous")
        current.entries[key] = IniEntry(key, parse_value(value_text, where), path, number, (value_start, value_end))
    return top


def _add_group(parent: IniGroup, group: IniGroup, where: str) -> None:
    if group.name in parent.groups:
        raise IniError(f"{where}: group [{group.name}] appears twice")
    parent.groups[group.name] = group


def _include(target: str, where: str, root: Path | None, folder: Path | None, depth: int, name: str) -> IniGroup:
    if root is None or folder is None:
        raise IniError(f"{where}: [include {name} {target}] needs the file's folder (read it from a folder)")
    if depth >= MAX_INCLUDE_DEPTH:
        raise IniError(f"{where}: includes nested deeper than {MAX_INCLUDE_DEPTH}")
    candidate = (folder / target)
    resolved, base = candidate.resolve(), root.resolve()
    if Path(target).is_absolute() or (resolved != base and base not in resolved.parents):
        raise IniError(f"{where}: include {target!r} leaves the folder {str(root)!r}")
    return parse(read_text(candidate), str(candidate), root=root, folder=candidate.parent, depth=depth + 1, name=name)


def read(path: str | Path, root: str | Path | None = None) -> IniGroup:
    """Read one file (and the files it includes, which must lie below ``root``, default its folder)."""
    path = Path(path)
    base = Path(root) if root is not None else path.parent
    return parse(read_text(path), str(path), root=base, folder=path.parent)


def format_value(value: Value) -> str:
    """The text the stacks read back as ``value``: floats as the shortest text that round-trips bit for bit."""
    if isinstance(value, tuple):
        return "(" + ", ".join(format_value(v) for v in value) + ")"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        text = repr(float(value))
        if not math.isfinite(float(value)):
            raise ConfigurationError(f"{value!r} cannot be written to a config file")
        return text
    return f'"{value}"'


def dump(values: dict[str, Value], groups: dict[str, dict[str, Value]], header: list[str] | None = None) -> str:
    """A file's text: ``header`` lines as ``#`` comments, the top-level keys, then each ``[GROUP]``."""
    lines = [f"# {h}".rstrip() for h in (header or [])]
    width = max([len(k) for k in values] + [len(k) for g in groups.values() for k in g] + [24]) + 4
    if lines:
        lines.append("")
    lines += [f"{k.ljust(width)}{format_value(v)}" for k, v in values.items()]
    for name, entries in groups.items():
        if lines and lines[-1] != "":
            lines.append("")
        lines.append(f"[{name}]")
        lines += [f"{k.ljust(width)}{format_value(v)}" for k, v in entries.items()]
    return "\n".join(lines) + "\n"


def replace_values(text: str, edits: list[tuple[tuple[int, int], str]]) -> str:
    """``text`` with each (span, new text) replaced; every other character kept."""
    out, last = [], 0
    for (start, end), new in sorted(edits):
        if start < last:
            raise ConfigurationError("overlapping edits of one config file")
        out += [text[last:start], new]
        last = end
    return "".join(out) + text[last:]
