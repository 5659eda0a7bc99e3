#!/usr/bin/env bash
# Run the test suite on every core (pytest-xdist). By default the fast set (everything not marked
# slow: a few minutes); `--all`, or CI=true, adds the slow set (full 20 s walks, multi-process runs).
# Other arguments go to pytest. pytest's exit code 5 (no tests collected) is an error here, not a pass.
set -uo pipefail
cd "$(dirname "$0")/.."
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1 MUJOCO_GL="${MUJOCO_GL:-egl}"
select=(-m "not slow")
args=()
for arg in "$@"; do
  if [ "$arg" = "--all" ]; then select=(); else args+=("$arg"); fi
done
if [ "${CI:-}" = "true" ]; then select=(); fi
.venv/bin/python -m pytest -n "${WALKTUNE_TEST_WORKERS:-auto}" --durations=15 "${select[@]}" "${args[@]}"
code=$?
if [ "$code" -eq 5 ]; then
  echo "pytest collected no tests: failing" >&2
  exit 1
fi
exit "$code"
