"""What a robot stack's config files look like to walktune: which file, group and key hold each of the 14 gains,
for which versions of the stack. One module per stack (``blf_dnn_mpc``, ``blf_centroidal_mpc``,
``walking_controllers``) fills in a ``StackFormat``; ``export``/``load`` in ``walktune.deploy`` use it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from walktune.errors import ConfigurationError


@dataclass(frozen=True)
class GainKey:
    """One key of one file that holds gains: ``gains`` names the walktune gain of each vector component (one
    name: a scalar). ``group`` is the ``[GROUP]`` inside that file ("" for the file's top level). ``primary``
    False: written with the same value, but on import only compared (walking-controllers' stance gains, which
    walktune's one gain cannot tell from the walking ones)."""

    file: str
    group: str
    key: str
    gains: tuple[str, ...]
    primary: bool = True

    @property
    def where(self) -> str:
        return f"{self.file} [{self.group}] {self.key}" if self.group else f"{self.file} {self.key}"


@dataclass(frozen=True)
class StackFormat:
    """A stack's layout. ``keys(version)`` is the table for a known version; ``missing`` what the stack has no
    key for at that version (gain name -> why), which import takes from its ``--base`` gains."""

    name: str
    stack: str  # the repository and commit read
    robots: str
    versions: tuple[str, ...]
    default_version: str
    table: Callable[[str], tuple[GainKey, ...]]
    missing: Callable[[str], dict[str, str]]
    notes: tuple[str, ...] = ()

    def version(self, text: str | None) -> str:
        """A known version, spelled as listed (``0.19``, ``v0.19.0`` and ``0.19.0`` are one); else a one-line error."""
        if text is None:
            return self.default_version
        word = text.strip().lower().removeprefix("v")
        for known in self.versions:
            if word in (known, known.removesuffix(".0")):
                return known
        raise ConfigurationError(f"{self.name} does not know BLF version {text!r}; known: {', '.join(self.versions)} "
                                 "(another version may name its keys differently: check its files, then pick the "
                                 "nearest known one)")

    def keys(self, version: str) -> tuple[GainKey, ...]:
        return self.table(self.version(version))

    def files(self, version: str) -> tuple[str, ...]:
        return tuple(dict.fromkeys(k.file for k in self.keys(version)))


def released(first: str, last: str = "0.22.0") -> tuple[str, ...]:
    """BLF's released versions from ``first`` to ``last`` (the tags read, v0.14.0 ... v0.22.0)."""
    tags = ("0.14.0", "0.14.1", "0.15.0", "0.16.0", "0.16.1", "0.17.0", "0.18.0", "0.19.0", "0.20.0", "0.21.0",
            "0.21.1", "0.22.0")
    return tags[tags.index(first):tags.index(last) + 1]
