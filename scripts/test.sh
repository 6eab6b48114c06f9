#!/usr/bin/env bash
# The test suite on a fresh machine: set up .venv if missing, lint (ruff) and type-check (mypy),
# run pytest on 2 workers, then check the main job from a built wheel (scripts/check_wheel.sh; FLUTTER_GYM_SKIP_WHEEL=1 skips it).
# Extra arguments go to pytest (e.g. -m "not slow", -k simulate).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$root/scripts/setup_env.sh"
cd "$root"
export MPLBACKEND=Agg
"$venv/bin/python" -m ruff check .
"$venv/bin/python" -m ruff format --check .
"$venv/bin/python" -m mypy
"$venv/bin/python" -m pytest -n 2 -q "$@"
if [ "${FLUTTER_GYM_SKIP_WHEEL:-0}" != 1 ]; then
  bash "$root/scripts/check_wheel.sh" "$venv/bin/python"
fi
