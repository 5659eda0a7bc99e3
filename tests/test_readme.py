"""The README is a page a newcomer reads in five minutes, and every command in it runs as shown.

Each `walktune` line of its bash blocks is parsed by the real command-line interface (an unknown
option or a value of the wrong type fails here, as it would for the reader) and its command's
`--help` runs; the cheap ones run for real. Script lines name scripts that exist; the Python block
names functions that exist.
"""

from __future__ import annotations

import ast
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import click
import pytest
import typer
from typer.testing import CliRunner

import walktune as wt
from walktune.cli.main import app

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
MAX_LINES = 300
# Commands cheap enough to run for real (one 20 s walk).
RUN_FOR_REAL = {"walktune evaluate default --trajectory short-ds-0.50"}


def _blocks(language: str) -> list[str]:
    return re.findall(rf"```{language}\n(.*?)```", README.read_text(encoding="utf-8"), flags=re.S)


def _bash_lines() -> list[str]:
    lines = []
    for block in _blocks("bash"):
        for line in block.replace("\\\n", " ").splitlines():
            line = re.split(r"\s+#\s", line, maxsplit=1)[0].strip()
            if line:
                lines.append(line)
    return lines


def _walktune_lines() -> list[str]:
    return [line for line in _bash_lines() if line.startswith("walktune")]


def test_the_readme_is_a_short_page():
    lines = README.read_text(encoding="utf-8").splitlines()
    assert len(lines) <= MAX_LINES, f"README.md has {len(lines)} lines; at most {MAX_LINES}"
    text = "\n".join(lines)
    assert "<!-- tour-output -->" in text and "<!-- /tour-output -->" in text
    for section in ("## Set up", "## A five-minute tour", "## Commands", "## Python API", "## Safety"):
        assert section in text


def test_the_readme_has_commands_to_check():
    commands = _walktune_lines()
    assert any(c.startswith("walktune tune ") for c in commands) and any("--resume" in c for c in commands)
    for name in ("report", "validate", "dashboard"):
        assert any(c.startswith(f"walktune {name} ") for c in commands), name


@pytest.mark.parametrize("line", _walktune_lines())
def test_every_walktune_command_parses_and_has_help(line):
    args = shlex.split(line)[1:]
    group = typer.main.get_command(app)
    command = group.get_command(click.Context(group), args[0])
    assert command is not None, f"{line}: no command {args[0]!r}"
    with command.make_context(args[0], list(args[1:]), parent=click.Context(group, info_name="walktune")):
        pass  # parsed: every option exists and every value has its type
    result = CliRunner().invoke(app, [args[0], "--help"])
    assert result.exit_code == 0 and "Usage" in result.output


@pytest.mark.parametrize("line", sorted(RUN_FOR_REAL))
def test_cheap_commands_run_as_shown(line, tmp_path):
    assert line in _walktune_lines(), f"{line!r} is no longer in the README: update RUN_FOR_REAL"
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    done = subprocess.run([sys.executable, "-m", "walktune", *shlex.split(line)[1:]], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip()


def test_other_commands_name_what_exists():
    for line in _bash_lines():
        words = shlex.split(line)
        if words[0] == "bash":
            assert (ROOT / words[1]).is_file(), line
            assert os.access(ROOT / words[1], os.X_OK), f"{words[1]} is not executable"
        elif words[0] == "mkdocs":
            assert (ROOT / "mkdocs.yml").is_file()
        elif words[0] == ".":
            assert words[1] == ".venv/bin/activate"  # made by scripts/install.sh
        else:
            assert words[0] == "walktune", f"a README command the test does not know how to check: {line}"


def test_the_python_example_names_what_exists():
    (block,) = _blocks("python")
    tree = ast.parse(block)
    names = {node.attr for node in ast.walk(tree) if isinstance(node, ast.Attribute)
             and isinstance(node.value, ast.Name) and node.value.id == "wt"}
    assert names >= {"load_robot", "simulate", "tune", "campaign", "validate"}
    for name in names:
        assert hasattr(wt, name), f"walktune.{name} is used in the README but does not exist"
    assert callable(wt.objectives.g2) and callable(wt.Gains.default)


def test_the_readme_links_to_pages_of_the_docs():
    text = README.read_text(encoding="utf-8")
    links = re.findall(r"\]\((docs/[^)#]+)", text)
    assert links
    missing = [link for link in links if not (ROOT / link).is_file()]
    assert not missing, missing
