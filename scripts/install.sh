#!/usr/bin/env bash
# Create .venv and install walktune with every dependency at the exact versions of constraints.txt
# (from PyPI only), then check that what is installed is exactly that set.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON="${PYTHON:-python3}"
"$PYTHON" -m venv .venv
.venv/bin/python -m pip install --quiet --disable-pip-version-check -c constraints.txt pip
.venv/bin/python -m pip install --quiet -c constraints.txt -e ".[dev]"
# Every installed package must be pinned, at its pin: a pin missing from constraints.txt would float.
.venv/bin/python - <<'PY'
import re, subprocess, sys
def norm(line):
    name, _, version = line.partition("==")
    return re.sub(r"[-_.]+", "-", name).lower(), version.strip()
pins = dict(norm(l) for l in open("constraints.txt") if "==" in l and not l.startswith("#"))
frozen = subprocess.run([sys.executable, "-m", "pip", "freeze", "--exclude-editable"],
                        capture_output=True, text=True, check=True).stdout.split()
wrong = [f"{n}=={v} (pinned: {pins.get(n, 'none')})" for n, v in map(norm, frozen) if pins.get(n) != v]
if wrong:
    sys.exit("install.sh: installed packages differ from constraints.txt: " + ", ".join(wrong))
PY
.venv/bin/walktune --version
