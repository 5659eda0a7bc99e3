#!/usr/bin/env bash
# Re-resolve walktune's dependencies to the newest versions pyproject.toml allows, in a fresh
# virtual environment, and write them to constraints.txt. Then rerun the full suite
# (scripts/test.sh --all): the shipped gains must still walk bit-identically (tests/test_envelope.py).
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON="${PYTHON:-python3}"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
"$PYTHON" -m venv "$tmp/venv"
"$tmp/venv/bin/python" -m pip install --quiet --upgrade pip
"$tmp/venv/bin/python" -m pip install --quiet -e ".[dev]"
{
  sed -n '1,/^pip==/p' constraints.txt | sed '$d'
  echo "pip==$("$tmp/venv/bin/python" -m pip --version | cut -d' ' -f2)"
  "$tmp/venv/bin/python" -m pip freeze --all --exclude-editable | grep -v '^pip==' | LC_ALL=C sort -f
} > "$tmp/constraints.txt"
mv "$tmp/constraints.txt" constraints.txt
git --no-pager diff --stat -- constraints.txt || true
