"""Every file walktune reads or writes goes through here: files from strangers are data, nothing more.

Reading (gains, trajectories, tasks, robot profiles, manifests, URDFs): the path is opened without
blocking (``O_NONBLOCK``: a FIFO or a device cannot hang the reader), must be a regular file
(``fstat`` on the open descriptor, so no race with a swap), at most a size limit (1 MB for the
small files: a gains file is 1 kB; a larger one is a wrong path), and UTF-8.

Writing (best gains, manifests, reports, figures, exports): ``write_file`` never writes through a
link. The bytes go to a fresh temporary file in the target's folder (``O_EXCL | O_NOFOLLOW``, a
random name), which then replaces the target with ``os.replace``: a kill leaves the old file or
the new one, never half, and a symbolic or hard link planted at the target is refused (a link is
never followed; the rename would only replace it). With ``inside``, the target's folder must also
resolve inside that folder (a received campaign's ``report/`` that links elsewhere is refused).

YAML is read by ``parse_yaml``: YAML 1.2 core types only (``1:40``, ``0x1``, ``0o7``, ``yes``,
``1_000`` stay text, so a number field refuses them; ``010`` is ten; ``1e308`` is a float), no
duplicate keys, no anchors or aliases (a 700-byte "billion laughs" is refused at once, before any
value is expanded), no tags that build objects, nesting at most ``MAX_NESTING`` levels (checked on
the text before parsing: 3,000 ``[`` took PyYAML 0.4 s of recursion to refuse). Error messages quote values with ``preview``:
bounded, control characters escaped, never a full ``repr`` of a nested value.
Every failure is the caller's error class with one readable line.
"""

from __future__ import annotations

import os
import re
import stat
import tempfile
from pathlib import Path
from typing import Any

from walktune.errors import WalktuneError

MAX_TEXT_BYTES = 1 << 20
PREVIEW_CHARS = 80
MAX_NESTING = 64  # levels of lists and mappings in a YAML file (ours have at most 4)
_CONTROL = re.compile(r"[\x00-\x1f\x7f-\x9f\u2028\u2029\u200e\u200f\u202a-\u202e\u2066-\u2069]")


# --- printing what a file holds ----------------------------------------------------------------
def escape(text: str) -> str:
    """``text`` with every control character (ESC, BEL, CR, bidi overrides, ...) written as an escape,
    so nothing read from a file can drive the terminal it is printed on."""
    return _CONTROL.sub(lambda m: f"\\x{ord(m.group()):02x}" if ord(m.group()) < 0x100 else f"\\u{ord(m.group()):04x}",
                        str(text))


def preview(value: Any, limit: int = PREVIEW_CHARS) -> str:
    """A bounded, escaped ``repr`` of ``value`` for an error message: it looks at no more of a nested
    value than it prints (a YAML bomb's shared lists are never walked whole)."""
    out: list[str] = []
    budget = [limit]

    def emit(text: str) -> bool:
        out.append(text[: max(budget[0], 0)])
        budget[0] -= len(text)
        return budget[0] > 0

    def walk(item: Any, depth: int) -> bool:
        if depth > 8:
            return emit("...")
        if isinstance(item, (list, tuple, dict, set, frozenset)):
            opening, closing = {list: "[]", tuple: "()", dict: "{}"}.get(type(item), "{}")
            if not emit(opening):
                return False
            entries = item.items() if isinstance(item, dict) else item
            for index, entry in enumerate(entries):
                if index and not emit(", "):
                    return False
                if isinstance(item, dict):
                    if not (walk(entry[0], depth + 1) and emit(": ") and walk(entry[1], depth + 1)):
                        return False
                elif not walk(entry, depth + 1):
                    return False
            return emit(closing)
        if isinstance(item, int) and not isinstance(item, bool) and item.bit_length() > 200:
            return emit(f"<an integer of {item.bit_length()} bits>")
        if isinstance(item, str):
            return emit(repr(item[: limit + 1]))
        if isinstance(item, (bytes, bytearray)):
            return emit(repr(bytes(item[: limit + 1])))
        try:
            return emit(repr(item)[: limit + 1])
        except Exception:  # noqa: BLE001 - a value whose repr fails is still named
            return emit(f"<{type(item).__name__}>")

    complete = walk(value, 0)
    text = escape("".join(out))
    return text if complete and budget[0] >= 0 else text[:limit] + "..."


# --- reading -----------------------------------------------------------------------------------
def read_bytes(path: str | Path, what: str, error: type[WalktuneError], limit: int = MAX_TEXT_BYTES,
               follow: bool = True) -> bytes:
    """The bytes of the regular file ``path`` (at most ``limit``); ``error(...)`` for a folder, a FIFO,
    a device, a socket, a link when ``follow`` is false, a larger file, or any OSError."""
    shown = preview(str(path), 200)
    flags = os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0) | (0 if follow else os.O_NOFOLLOW)
    try:
        fd = os.open(path, flags)
    except OSError as exc:
        if not follow and os.path.islink(path):
            raise error(f"{what} {shown} is a symbolic link; refused (walktune follows no link here)") from None
        if os.path.isdir(path):
            raise error(f"{what} {shown} is a folder, not a file") from None
        raise error(f"cannot read {what} {shown}: {exc.strerror or exc}") from None
    try:
        info = os.fstat(fd)
        if stat.S_ISDIR(info.st_mode):
            raise error(f"{what} {shown} is a folder, not a file")
        if not stat.S_ISREG(info.st_mode):
            raise error(f"{what} {shown} is not a regular file (a FIFO, device or socket); refused")
        if info.st_size > limit:
            raise error(f"{what} {shown} is larger than {_size(limit)}: not a {what}")
        chunks, size = [], 0
        while size <= limit:
            chunk = os.read(fd, min(1 << 20, limit + 1 - size))
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
    except OSError as exc:
        raise error(f"cannot read {what} {shown}: {exc.strerror or exc}") from None
    finally:
        os.close(fd)
    raw = b"".join(chunks)
    if len(raw) > limit:
        raise error(f"{what} {shown} is larger than {_size(limit)}: not a {what}")
    return raw


def read_text_file(path: str | Path, what: str, error: type[WalktuneError], limit: int = MAX_TEXT_BYTES,
                   follow: bool = True) -> str:
    """The UTF-8 text of the regular file ``path`` (see ``read_bytes``)."""
    raw = read_bytes(path, what, error, limit, follow)
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(f"{what} {preview(str(path), 200)} is not UTF-8 text (byte {exc.start} is {raw[exc.start]:#04x})") from None


def regular_file(path: str | Path, what: str, error: type[WalktuneError], limit: int | None = None) -> Path:
    """``path`` if it is a regular file (after links) of at most ``limit`` bytes, for files another
    library opens (MuJoCo's meshes): a FIFO there would block it forever."""
    try:
        info = os.stat(path)
    except OSError as exc:
        raise error(f"{what} {preview(str(path), 200)} cannot be read: {exc.strerror or exc}") from None
    if not stat.S_ISREG(info.st_mode):
        raise error(f"{what} {preview(str(path), 200)} is not a regular file; refused")
    if limit is not None and info.st_size > limit:
        raise error(f"{what} {preview(str(path), 200)} is larger than {_size(limit)}; refused")
    return Path(path)


def regular_files_below(folder: Path, pattern: str) -> list[Path]:
    """Regular files matching ``pattern`` below ``folder``, following no link: neither a linked file
    nor a linked folder leads out of a received folder."""
    found = []
    for root, dirs, names in os.walk(folder, followlinks=False):
        dirs[:] = sorted(d for d in dirs if not os.path.islink(os.path.join(root, d)))
        for name in names:
            path = Path(root) / name
            if path.match(pattern) and stat.S_ISREG(os.lstat(path).st_mode):
                found.append(path)
    return sorted(found)


# --- writing -----------------------------------------------------------------------------------
def check_writable_target(path: str | Path, error: type[WalktuneError], inside: str | Path | None = None) -> Path:
    """``path`` if writing it follows no link: the final component is no symbolic link, no hard link
    to another file and no special file, and its folder resolves inside ``inside`` (when given)."""
    path = Path(path)
    shown = preview(str(path), 200)
    try:
        info = os.lstat(path)
    except FileNotFoundError:
        info = None
    except OSError as exc:
        raise error(f"cannot write {shown}: {exc.strerror or exc}") from None
    if info is not None:
        if stat.S_ISLNK(info.st_mode):
            raise error(f"{shown} is a symbolic link; refused (walktune writes no file through a link)")
        if stat.S_ISDIR(info.st_mode):
            raise error(f"{shown} is a folder, not a file")
        if not stat.S_ISREG(info.st_mode):
            raise error(f"{shown} is not a regular file; refused")
        if info.st_nlink > 1:
            raise error(f"{shown} is a hard link to another file; refused (walktune writes no file through a link)")
    if inside is not None:
        top = Path(inside).resolve()
        if not path.parent.resolve().is_relative_to(top):
            raise error(f"{shown} leads outside {preview(str(inside), 200)} through a link; refused")
    return path


def write_file(path: str | Path, data: bytes | str, error: type[WalktuneError] = WalktuneError,
               inside: str | Path | None = None, mode: int = 0o644) -> Path:
    """Replace ``path`` atomically with ``data``, through no link (see the module docstring); the
    folder must exist. A failed write (a full disk) leaves the old file and no temporary one."""
    path = check_writable_target(path, error, inside)
    raw = data.encode("utf-8") if isinstance(data, str) else bytes(data)
    try:
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    except OSError as exc:
        raise error(f"cannot write {preview(str(path), 200)}: {exc.strerror or exc}") from None
    try:
        try:
            view = memoryview(raw)
            while view:
                view = view[os.write(fd, view):]
            os.fchmod(fd, mode & ~_umask())
        finally:
            os.close(fd)
        os.replace(tmp, path)
    except BaseException as exc:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        if isinstance(exc, OSError):
            raise error(f"cannot write {preview(str(path), 200)}: {exc.strerror or exc}") from None
        raise
    return path


def _umask() -> int:
    """The process umask, read once (reading it means setting it: not while other threads create files)."""
    if not _UMASK:
        mask = os.umask(0o022)
        os.umask(mask)
        _UMASK.append(mask)
    return _UMASK[0]


_UMASK: list[int] = []
_umask()


def _size(limit: int) -> str:
    return f"{limit >> 20} MB" if limit >= 1 << 20 else f"{limit >> 10} kB"


# --- parsing -----------------------------------------------------------------------------------
def _strict_loader() -> type:
    """A SafeLoader that reads YAML 1.2 core types and refuses aliases, anchors and duplicate keys."""
    import yaml
    from yaml.composer import ComposerError
    from yaml.constructor import ConstructorError

    class StrictLoader(yaml.SafeLoader):
        yaml_implicit_resolvers: dict = {}

        depth = 0  # of the node being composed (block nesting: "- - - ..."; flow nesting is checked before)

        def compose_node(self, parent: Any, index: Any) -> Any:
            event = self.peek_event()
            if isinstance(event, yaml.AliasEvent) or getattr(event, "anchor", None) is not None:
                raise ComposerError(None, None, "anchors and aliases (&name, *name) are not accepted",
                                    event.start_mark)
            if self.depth >= MAX_NESTING:
                raise ComposerError(None, None, f"nested deeper than {MAX_NESTING} levels", event.start_mark)
            self.depth += 1
            try:
                return super().compose_node(parent, index)
            finally:
                self.depth -= 1

        def construct_mapping(self, node: Any, deep: bool = False) -> Any:
            if isinstance(node, yaml.MappingNode):
                seen = set()
                for key_node, _ in node.value:
                    key = self.construct_object(key_node, deep=True)
                    try:
                        duplicate = key in seen
                        seen.add(key)
                    except TypeError:
                        raise ConstructorError(None, None, "a mapping key must be a plain value",
                                               key_node.start_mark) from None
                    if duplicate:
                        raise ConstructorError(None, None, f"duplicate key {preview(key)}", key_node.start_mark)
            return super().construct_mapping(node, deep)

        def construct_yaml_int(self, node: Any) -> int:
            value = self.construct_scalar(node)
            if not re.fullmatch(r"[-+]?[0-9]+", value) or len(value) > 1000:
                raise ConstructorError(None, None, f"{preview(value)} is not a decimal integer", node.start_mark)
            return int(value, 10)

        def construct_yaml_float(self, node: Any) -> float:
            value = self.construct_scalar(node)
            special = {".inf": float("inf"), "+.inf": float("inf"), "-.inf": float("-inf"), ".nan": float("nan")}
            if value.lower() in special:
                return special[value.lower()]
            if not re.fullmatch(_FLOAT, value) or len(value) > 1000:
                raise ConstructorError(None, None, f"{preview(value)} is not a number", node.start_mark)
            return float(value)

    StrictLoader.add_constructor("tag:yaml.org,2002:int", StrictLoader.construct_yaml_int)
    StrictLoader.add_constructor("tag:yaml.org,2002:float", StrictLoader.construct_yaml_float)
    for tag in ("timestamp", "binary", "set", "omap", "pairs"):  # YAML 1.1 types: text, or refused when tagged
        StrictLoader.yaml_constructors.pop(f"tag:yaml.org,2002:{tag}", None)
    # The YAML 1.2 core schema (https://yaml.org/spec/1.2.2/#1032-tag-resolution), nothing more.
    StrictLoader.add_implicit_resolver("tag:yaml.org,2002:null", re.compile(r"^(?:~|null|Null|NULL|)$"),
                                       ["~", "n", "N", ""])
    StrictLoader.add_implicit_resolver("tag:yaml.org,2002:bool",
                                       re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$"), list("tTfF"))
    StrictLoader.add_implicit_resolver("tag:yaml.org,2002:int", re.compile(r"^[-+]?[0-9]+$"), list("-+0123456789"))
    StrictLoader.add_implicit_resolver(
        "tag:yaml.org,2002:float",
        re.compile(rf"^(?:{_FLOAT}|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$"), list("-+0123456789."))
    return StrictLoader


_FLOAT = r"[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?"
_LOADER: list[type] = []


def parse_yaml(text: str, origin: str, error: type[WalktuneError]) -> Any:
    """Plain data from YAML text (see the module docstring: YAML 1.2 core, no aliases, no duplicate
    keys), errors as one line."""
    _check_flow_nesting(text, origin, error)
    import yaml

    if not _LOADER:
        _LOADER.append(_strict_loader())
    try:
        return yaml.load(text, Loader=_LOADER[0])  # noqa: S506 - a SafeLoader subclass
    except (yaml.YAMLError, RecursionError) as exc:
        raise error(f"{origin} is not valid YAML: {escape(' '.join(str(exc).split()))[:400]}") from None


def _check_flow_nesting(text: str, origin: str, error: type[WalktuneError]) -> None:
    """Refuse more than ``MAX_NESTING`` open ``[``/``{`` before PyYAML sees them: its scanner and
    composer recurse per level, so 3,000 of them cost 0.4 s (seconds under load) to end in a
    RecursionError. Brackets are counted everywhere, in quoted text too: a wrong refusal would need
    64 unclosed brackets in a string, and no file of ours has one."""
    brackets = _NOT_BRACKETS.sub("", text)
    if len(brackets) <= MAX_NESTING:
        return
    depth = 0
    for char in brackets:
        depth = depth + 1 if char in "[{" else max(depth - 1, 0)
        if depth > MAX_NESTING:
            raise error(f"{origin} is not valid YAML: nested deeper than {MAX_NESTING} levels of [ and {{")


_NOT_BRACKETS = re.compile(r"[^\[\]{}]+")


def parse_json(text: str, origin: str, error: type[WalktuneError]) -> Any:
    """Plain data from JSON text; duplicate keys are refused (JSON keeps the last one silently)."""
    import json

    def no_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
        data = dict(pairs)
        if len(data) != len(pairs):
            seen: set[str] = set()
            duplicate = next(k for k, _ in pairs if k in seen or seen.add(k))  # type: ignore[func-returns-value]
            raise ValueError(f"duplicate key {preview(duplicate)}")
        return data

    try:
        return json.loads(text, object_pairs_hook=no_duplicates)
    except (ValueError, RecursionError) as exc:
        raise error(f"{origin} is not valid JSON: {escape(str(exc))[:400]}") from None


__all__ = ["MAX_NESTING", "MAX_TEXT_BYTES", "check_writable_target", "escape", "parse_json", "parse_yaml", "preview", "read_bytes",
           "read_text_file", "regular_file", "regular_files_below", "write_file"]
