"""The documentation site builds with warnings as errors, its results pages match the committed data
they are generated from, and no page says how the work was organised (commits, dates, load)."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
PAGES = sorted((ROOT / "scripts" / "pages").glob("[!_]*.py"))


def _nav_pages() -> list[Path]:
    def walk(items):
        for item in items:
            value = next(iter(item.values())) if isinstance(item, dict) else item
            if isinstance(value, list):
                yield from walk(value)
            else:
                yield ROOT / "docs" / value

    return list(walk(yaml.safe_load((ROOT / "mkdocs.yml").read_text(encoding="utf-8"))["nav"]))


def test_there_is_a_script_per_results_page():
    assert {p.stem for p in PAGES} >= {"envelope", "tasks", "campaigns", "performance"}


@pytest.mark.parametrize("script", PAGES, ids=lambda p: p.name)
def test_a_results_page_is_what_its_data_give(script):
    done = subprocess.run([sys.executable, str(script), "--check"], cwd=ROOT, capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr


def test_the_site_builds_strict(tmp_path):
    done = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(tmp_path / "site")],
                          cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    assert (tmp_path / "site" / "dashboard" / "index.html").is_file()


# a commit hash in backticks, an ISO date, a load figure, a word of the work's own history
ORGANISATION = re.compile(r"`[0-9a-f]{7,40}`|\b20\d\d-\d\d-\d\d\b|load average|\bthis session\b|\bissue \d+\b", re.I)


@pytest.mark.parametrize("page", [ROOT / "README.md", *_nav_pages()], ids=lambda p: p.name)
def test_no_page_says_how_the_work_was_organised(page):
    found = ORGANISATION.findall(page.read_text(encoding="utf-8"))
    assert not found, f"{page.relative_to(ROOT)}: {found}"
