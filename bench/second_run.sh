#!/usr/bin/env bash
# Second-run time of the README's two commands: each runs once to make sure everything is
# installed and built, then again under `time`. Usage: bench/second_run.sh
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
seconds() { local start=$EPOCHREALTIME; "$@" >/dev/null 2>&1; awk -v a="$start" -v b="$EPOCHREALTIME" 'BEGIN { print b - a }'; }
./scripts/run_main.sh >/dev/null 2>&1
printf 'set-up only (scripts/setup.sh), second run:  %6.2f s\n' "$(seconds ./scripts/setup.sh)"
printf 'main job (scripts/run_main.sh), second run:  %6.2f s\n' "$(seconds ./scripts/run_main.sh)"
./scripts/run_tests.sh -q >/dev/null 2>&1 || true
printf 'tests (scripts/run_tests.sh), second run:    %6.2f s\n' "$(seconds ./scripts/run_tests.sh -q)"
