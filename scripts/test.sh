#!/usr/bin/env bash
# The test suite on a fresh machine: set up .venv if missing, then run pytest on 2 workers.
# Extra arguments go to pytest (e.g. -m "not slow", -k simulate).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$root/scripts/setup_env.sh"
cd "$root"
export MPLBACKEND=Agg
"$venv/bin/python" -m pytest -n 2 -q "$@"
