"""Data flows one way: a lower layer never imports a higher one, and no module imports itself back
through others (checked on the source: lazy, ``TYPE_CHECKING`` and ``__import__`` imports too)."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "walktune"

# low -> high; the package root is the public facade (robot, planning, simulation, objectives)
LAYERS = ["errors", "files", "gains", "robot", "deploy", "planning", "control", "simulation", "objectives", "tasks",
          "rendering", "optimisers", "storage", "execution", "tuning", "validation", "reports", "cli"]
RANK = {name: i for i, name in enumerate(LAYERS)}
RANK["walktune"] = RANK["objectives"]
DYNAMIC_IMPORTS = ("__import__", "import_module")  # called with a literal module name


def _layer(module: str) -> str | None:
    parts = module.split(".")
    if parts[0] != "walktune":
        return None
    return parts[1] if len(parts) > 1 and parts[1] in RANK else "walktune"


def _imports(path: Path) -> set[str]:
    """Every module name ``path`` imports, and ``from M import x`` as ``M.x`` too (x may be a module)."""
    tree = ast.parse(path.read_text())
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
            names.update(f"{node.module}.{alias.name}" for alias in node.names)
        elif isinstance(node, ast.Call) and getattr(node.func, "id", getattr(node.func, "attr", None)) in DYNAMIC_IMPORTS:
            if node.args and isinstance(node.args[0], (ast.Constant, ast.JoinedStr)):
                names.add(_literal(node.args[0]))
    return {name for name in names if name}


def _literal(node: ast.expr) -> str:
    """A module name given as a string, or the fixed prefix of an f-string (``walktune.cli.``)."""
    if isinstance(node, ast.Constant):
        return str(node.value)
    prefix = "".join(str(part.value) for part in node.values if isinstance(part, ast.Constant))
    return prefix.rstrip(".") + ".*"


def _modules() -> dict[str, Path]:
    """Every module of the package by dotted name (a package by its ``__init__``)."""
    out = {}
    for path in PACKAGE.rglob("*.py"):
        parts = ("walktune", *path.relative_to(PACKAGE).with_suffix("").parts)
        out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return out


def import_graph() -> dict[str, set[str]]:
    """module -> the package's modules it imports (an f-string ``walktune.cli.{x}``: all of ``walktune.cli``)."""
    modules = _modules()
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        targets = set()
        for imported in _imports(path):
            if imported.endswith(".*"):
                stem = imported[:-2]
                targets.update(m for m in modules if m.startswith(stem + "."))
            elif imported in modules:
                targets.add(imported)
        graph[name] = targets - {name}
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for target in graph.get(node, ()):
            if target not in index:
                visit(target)
                low[node] = min(low[node], low[target])
            elif target in on_stack:
                low[node] = min(low[node], index[target])
        if low[node] == index[node]:
            component = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.append(member)
                if member == node:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return found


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
            if layer is not None and RANK[layer] > own_rank:
                violations.append(f"{relative} ({own}) imports {module} ({layer})")
    assert not violations, "\n".join(sorted(violations))


def test_the_package_has_no_import_cycle():
    found = cycles(import_graph())
    assert not found, "import cycles:\n" + "\n".join(" <-> ".join(c) for c in found)


def test_the_cycle_finder_sees_a_circle_through_three_modules_and_a_lazy_import():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert cycles(graph) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []
    assert "walktune.cli.tune" in import_graph()["walktune.cli.main"]  # the commands, registered by import


HEAVY = ("mujoco", "numba", "llvmlite", "scipy", "pandas", "matplotlib", "ray")


def _loaded_by(module: str) -> list[str]:
    import os
    import subprocess
    import sys

    src = str(Path(__file__).resolve().parents[1] / "src")
    code = f"import sys, {module}; print(' '.join(m for m in {HEAVY!r} if m in sys.modules))"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in (src, os.environ.get("PYTHONPATH")) if p)}
    return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                          check=True).stdout.split()


def test_the_command_line_and_the_report_load_no_engine_on_import():
    """Every command's options are registered without MuJoCo, numba or pandas: a refusal, --help or a
    report pays only for what it uses (a report that refused a study peaked at 309 MB when the
    storage layer loaded the controller's kernels; a module-level constant of validation.plan in
    cli/validate.py did the same for every command)."""
    assert _loaded_by("walktune.cli.main") == []
    assert set(_loaded_by("walktune.reports.report")) <= {"pandas"}  # its tables; matplotlib on first figure


def test_a_walks_figures_are_named_in_few_places():
    """A walk's record is built once and passed whole (issue 20): a figure of it is named where the walk
    measures it, where the record holds it, where storage keeps it and where an objective reads it, no more.
    The CoM tracking, which once had 13 mentions in 9 files, is the sentinel."""
    naming = sorted(str(p.relative_to(PACKAGE)) for p in PACKAGE.rglob("*.py")
                    if "com_tracking_rms_m" in p.read_text(encoding="utf-8"))
    assert len(naming) <= 5, naming
