"""The gains real robots run today (package data ``deployed.yaml``, each with its source) and the range each gain
spans over them: export warns for a value outside it."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from importlib import resources

import yaml

from walktune.gains import GAIN_NAMES


@dataclass(frozen=True)
class Deployed:
    """One robot's gains in one stack: ``gains`` in walktune's names (those the stack has)."""

    robot: str
    stack: str
    source: str
    gains: dict[str, float]


@lru_cache(maxsize=1)
def deployed() -> tuple[Deployed, ...]:
    text = (resources.files("walktune.deploy") / "deployed.yaml").read_text(encoding="utf-8")
    return tuple(Deployed(s["robot"], s["stack"], s["source"], {k: float(v) for k, v in s["gains"].items()})
                 for s in yaml.safe_load(text)["sources"])


def deployed_range(name: str) -> tuple[float, float, list[str]]:
    """(smallest, largest, ["robot (stack) value", ...]) of gain ``name`` over the robots that run it."""
    runs = [(d.gains[name], f"{d.robot} ({d.stack}) {d.gains[name]:g}") for d in deployed() if name in d.gains]
    values = [v for v, _ in runs]
    return min(values), max(values), [w for _, w in runs]


def outside_deployed(gains: dict[str, float]) -> list[str]:
    """One warning per gain whose value no robot runs within: '<name> = v is outside [lo, hi], what ... run'."""
    out = []
    for name in GAIN_NAMES:
        if name not in gains:
            continue
        low, high, who = deployed_range(name)
        if not low <= gains[name] <= high:
            out.append(f"{name} = {gains[name]:g} is outside [{low:g}, {high:g}], what the robots run "
                       f"({', '.join(who)})")
    return out
