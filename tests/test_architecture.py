"""Data flows one way: a lower layer never imports a higher one (checked on the source, lazy imports too)."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "walktune"

# low -> high; the package root is the public facade (robot, planning, simulation, objectives)
LAYERS = ["errors", "files", "gains", "robot", "planning", "control", "simulation", "objectives", "tasks", "rendering",
          "optimisers", "storage", "execution", "validation", "reports", "cli"]
RANK = {name: i for i, name in enumerate(LAYERS)}
RANK["walktune"] = RANK["objectives"]


def _layer(module: str) -> str | None:
    parts = module.split(".")
    if parts[0] != "walktune":
        return None
    return parts[1] if len(parts) > 1 and parts[1] in RANK else "walktune"


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
            names.update(f"{node.module}.{alias.name}" for alias in node.names if node.module == "walktune")
    return names


def test_lower_layers_never_import_higher_ones():
    violations = []
    for path in PACKAGE.rglob("*.py"):
        relative = path.relative_to(PACKAGE).with_suffix("")
        own = relative.parts[0]
        if own in ("__init__", "__main__"):
            continue
        own_rank = RANK.get(own)
        assert own_rank is not None, f"{relative}: walktune/{own} is not a known layer; add it to LAYERS"
        for module in _imports(path):
            layer = _layer(module)
            if layer is None:
                continue
            layer = _layer(module) if layer != "walktune" else "walktune"
            if RANK[layer] > own_rank:
                violations.append(f"{relative} ({own}) imports {module} ({layer})")
    assert not violations, "\n".join(sorted(violations))
