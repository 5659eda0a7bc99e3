"""Gains to a robot stack's config files (``export_gains``) and back (``import_gains``).

Export writes, for each file of the stack that holds gains, either a fragment with only the gain keys in their
groups (to merge into the robot's copy), or, with ``template``, the robot's own file with only the gain values
replaced (every other byte kept), ready for YARP's user tree. Values are written as the shortest decimal text that
reads back bit for bit. Files are written through a temporary file in the same folder (``O_CREAT | O_EXCL |
O_NOFOLLOW``) and ``os.replace``: a symbolic link where a file or folder of the output would go is refused, never
followed.

Import reads the files a robot runs (a folder laid out as the stack's config folder, or the files themselves) into
a wide-box ``Gains`` (``walktune.gains.WIDE_BOUNDS``): values outside Table I are kept and listed; the gains the
stack has no key for come from ``base`` and are listed too.
"""

from __future__ import annotations

import os
import stat
from dataclasses import dataclass, field
from pathlib import Path

from walktune.deploy.yarp_ini import IniEntry, IniGroup, Value, dump, format_value, parse, read_text, replace_values
from walktune.deploy.blf_centroidal_mpc import FORMAT as CENTROIDAL
from walktune.deploy.blf_dnn_mpc import FORMAT as DNN_MPC
from walktune.deploy.deployed import outside_deployed
from walktune.deploy.stack import GainKey, StackFormat
from walktune.deploy.walking_controllers import FORMAT as WALKING
from walktune.errors import ConfigurationError
from walktune.gains import GAIN_NAMES, Gains

FORMATS: dict[str, StackFormat] = {f.name: f for f in (DNN_MPC, CENTROIDAL, WALKING)}


def stack_format(name: str) -> StackFormat:
    if name not in FORMATS:
        raise ConfigurationError(f"unknown format {name!r}; choose one of {', '.join(FORMATS)}")
    return FORMATS[name]


@dataclass(frozen=True)
class ExportReport:
    files: tuple[Path, ...]
    warnings: tuple[str, ...]
    not_exported: dict[str, str]


@dataclass(frozen=True)
class ImportReport:
    gains: Gains
    files: tuple[Path, ...]
    from_base: dict[str, str]  # gain -> why the stack has no key for it
    outside_table_i: tuple[str, ...]
    notes: tuple[str, ...] = field(default=())


# --- writing -------------------------------------------------------------------------------------------------


def _refuse_link(path: Path) -> None:
    try:
        mode = os.lstat(path).st_mode
    except FileNotFoundError:
        return
    if stat.S_ISLNK(mode):
        raise ConfigurationError(f"{str(path)!r} is a symbolic link: walktune does not write through links")


def _folder(root: Path, relative: Path) -> Path:
    """``root / relative`` as a real folder, made as needed, no component a symbolic link."""
    _refuse_link(root)
    root.mkdir(parents=True, exist_ok=True)
    folder = root
    for part in relative.parts:
        folder = folder / part
        _refuse_link(folder)
        if folder.exists() and not folder.is_dir():
            raise ConfigurationError(f"{str(folder)!r} is a file, not a folder")
        folder.mkdir(exist_ok=True)
    return folder


def write_file(path: Path, text: str) -> Path:
    """Write ``text`` to ``path`` through a new temporary file next to it, then rename over it; a link at
    ``path`` is refused (``_folder`` refuses links in the folders above)."""
    _refuse_link(path)
    if path.is_dir():
        raise ConfigurationError(f"{str(path)!r} is a folder, not a file")
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_CLOEXEC", 0)
    for attempt in range(100):
        temporary = path.with_name(f".{path.name}.walktune-{os.getpid()}-{attempt}.tmp")
        try:
            descriptor = os.open(temporary, flags, 0o644)
        except FileExistsError:
            continue
        try:
            with os.fdopen(descriptor, "w", encoding="utf-8") as handle:
                handle.write(text)
            os.replace(temporary, path)
        except BaseException:
            temporary.unlink(missing_ok=True)
            raise
        return path
    raise ConfigurationError(f"cannot make a temporary file next to {str(path)!r}")


def _values(key: GainKey, gains: Gains) -> float | tuple[float, ...]:
    values = tuple(float(getattr(gains, name)) for name in key.gains)
    return values[0] if len(values) == 1 else values


def _header(label: str, fmt: StackFormat, version: str, file: str, missing: dict[str, str], warnings: list[str],
            template: bool) -> list[str]:
    lines = [f"walktune export of gains {label!r}: format {fmt.name}, BLF {version}, layout of {fmt.stack}",
             f"file {file} ({'the template file with only its gain values replaced' if template else 'only the gain keys, in their groups: merge them into the robot copy of this file'})"]
    if missing:
        lines.append("not exported (the stack has no key for them): " +
                     "; ".join(f"{name} ({why})" for name, why in missing.items()))
    lines += [f"note: {note}" for note in fmt.notes]
    lines += [f"warning: {w}" for w in warnings]
    return lines


def export_gains(gains: Gains, fmt_name: str, out: str | Path, version: str | None = None, label: str = "gains",
                 template: str | Path | None = None) -> ExportReport:
    """Write the files of ``fmt_name`` that hold gains under ``out`` (their paths in the stack's config folder)."""
    fmt = stack_format(fmt_name)
    version = fmt.version(version)
    keys = fmt.keys(version)
    missing = fmt.missing(version)
    exported = {name for k in keys for name in k.gains}
    warnings = outside_deployed({n: getattr(gains, n) for n in GAIN_NAMES if n in exported})
    texts: dict[str, str] = {}
    for file in fmt.files(version):
        file_keys = [k for k in keys if k.file == file]
        header = _header(label, fmt, version, file, missing, warnings, template is not None)
        if template is None:
            top: dict[str, Value] = {}
            groups: dict[str, dict[str, Value]] = {}
            for key in file_keys:
                (groups.setdefault(key.group, {}) if key.group else top)[key.key] = _values(key, gains)
            texts[file] = dump(top, groups, header)
        else:
            path = Path(template) / file
            text = read_text(path)
            tree = parse(text, str(path), follow_includes=False)
            edits = []
            for key in file_keys:
                entry = _entry(tree, key, str(path))
                _check_shape(entry, key, str(path))
                edits.append((entry.span, format_value(_values(key, gains))))
            texts[file] = "".join(f"# {h}\n" for h in header) + replace_values(text, edits)
    out = Path(out)
    written = []
    for file, text in texts.items():
        relative = Path(file)
        written.append(write_file(_folder(out, relative.parent) / relative.name, text))
    return ExportReport(tuple(written), tuple(warnings), dict(missing))


# --- reading -------------------------------------------------------------------------------------------------


def _entry(tree: IniGroup, key: GainKey, origin: str) -> IniEntry:
    group = tree.group(key.group) if key.group else tree
    if group is None:
        found = f"its groups: {', '.join(tree.groups)}" if tree.groups else "it has no groups"
        raise ConfigurationError(f"{origin}: no group [{key.group}] for {key.key} ({found}); wrong file or format?")
    entry = group.entries.get(key.key)
    if entry is None:
        raise ConfigurationError(f"{origin}: missing key {key.key!r}" + (f" in [{key.group}]" if key.group else ""))
    return entry


def _check_shape(entry: IniEntry, key: GainKey, origin: str) -> tuple[float, ...]:
    value = entry.value
    values = value if isinstance(value, tuple) else (value,)
    where = f"{origin}:{entry.line}: {key.key}"
    if len(key.gains) > 1 and not isinstance(value, tuple):
        raise ConfigurationError(f"{where} must be a vector of {len(key.gains)} numbers in parentheses, got {value!r}")
    if len(values) != len(key.gains):
        raise ConfigurationError(f"{where} must have {len(key.gains)} number(s), got {len(values)}")
    if not all(isinstance(v, float) for v in values):
        raise ConfigurationError(f"{where} must be number(s), got {value!r}")
    return values  # type: ignore[return-value]


def _locate(paths: list[Path], fmt: StackFormat, version: str) -> dict[str, Path]:
    """The stack's file -> the path to read: one folder (laid out as the config folder) or the files."""
    files = fmt.files(version)
    if len(paths) == 1 and paths[0].is_dir():
        found = {}
        for file in files:
            path = paths[0] / file
            if not path.is_file():
                raise ConfigurationError(f"{str(paths[0])!r} has no {file} (the {fmt.name} layout)")
            found[file] = path
        return found
    by_name = {Path(f).name: f for f in files}
    found = {}
    for path in paths:
        if path.is_dir():
            raise ConfigurationError(f"give one folder, or files: {str(path)!r} is a folder among files")
        file = by_name.get(path.name)
        if file is None:
            raise ConfigurationError(f"{str(path)!r} is not a file of {fmt.name}; its files: {', '.join(files)}")
        if file in found:
            raise ConfigurationError(f"two files for {file}: {str(found[file])!r} and {str(path)!r}")
        found[file] = path
    absent = [f for f in files if f not in found]
    if absent:
        raise ConfigurationError(f"{fmt.name} reads its gains from {', '.join(files)}: missing {', '.join(absent)}")
    return found


def import_gains(paths: list[str | Path], fmt_name: str, version: str | None = None,
                 base: Gains | None = None) -> ImportReport:
    """The gains the files hold, in the wide box; ``base`` (default: ``Gains.default()``) fills what they lack."""
    fmt = stack_format(fmt_name)
    version = fmt.version(version)
    base = base or Gains.default()
    located = _locate([Path(p) for p in paths], fmt, version)
    trees = {}
    for file, path in located.items():
        trees[file] = parse(read_text(path), str(path), follow_includes=False)
    values: dict[str, tuple[float, str]] = {}
    notes = []
    for key in fmt.keys(version):
        origin = str(located[key.file])
        entry = _entry(trees[key.file], key, origin)
        numbers = _check_shape(entry, key, origin)
        for name, number in zip(key.gains, numbers):
            where = f"{origin}:{entry.line} {key.key}"
            if name not in values:
                values[name] = (number, where)
            elif number != values[name][0]:
                if key.primary:
                    raise ConfigurationError(
                        f"{where} gives {name} = {number:g} where {values[name][1]} gives {values[name][0]:g}: walktune "
                        "has one gain for both (x and y, left and right foot); make them equal")
                notes.append(f"{key.key} = {number:g} ignored: walktune's {name} is one gain, "
                             f"{values[name][0]:g} from {values[name][1]}")
    missing = fmt.missing(version)
    merged = {name: values[name][0] if name in values else getattr(base, name) for name in GAIN_NAMES}
    gains = Gains.from_dict(merged, box="wide")
    return ImportReport(gains, tuple(located.values()), dict(missing), tuple(gains.outside_table_i()), tuple(notes))


def gains_file_text(report: ImportReport, fmt_name: str, version: str, base_label: str) -> str:
    """A walktune gains file (YAML) of an import, with what came from where in its header."""
    import yaml

    lines = [f"# walktune import: format {fmt_name}, BLF {version}, from {', '.join(map(str, report.files))}"]
    for name, why in report.from_base.items():
        lines.append(f"# {name}: from {base_label!r}, not from the stack ({why})")
    if report.outside_table_i:
        lines.append(f"# outside the paper's Table I (kept; use --bounds wide): {', '.join(report.outside_table_i)}")
    lines += [f"# note: {note}" for note in report.notes]
    body = yaml.safe_dump({"box": "wide", "gains": report.gains.to_dict()}, sort_keys=False)
    return "\n".join(lines) + "\n" + body
