#!/usr/bin/env bash
# Every test: set up what is missing, run the lint gate (ruff, ruff.toml) on the whole tree,
# then the unit tests of each package and the system tests across processes over DDS
# (loopback only, a ROS domain of its own), in two pytest-xdist workers: most system tests wait on
# nodes more than they compute, and each test file stays in one worker (its module fixtures run once); the longest
# files go first (conftest.py), so that the workers end together.
# It prints the 15 slowest tests. Extra arguments go to pytest, e.g. -k recorder, -m 'not slow' (the fast loop)
# or -n 0 (one process).
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$ROOT/scripts/setup.sh"
# shellcheck source=/dev/null
source "$ROOT/scripts/env.sh"
cd "$ROOT"
echo "[tests] ruff check (the lint gate)"
ruff check .
exec python -m pytest -n 2 --dist loadfile --no-loadscope-reorder --durations=15 "$@"
