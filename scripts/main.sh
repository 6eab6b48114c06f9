#!/usr/bin/env bash
# The main job on a fresh machine: set up .venv if missing, then evaluate every scripted
# pull-up family's best member and every shipped learned policy on 30 held-out episodes
# (table on stdout, profiles and return distributions under out/evaluate/), and simulate
# the paper's base case (time history + phase plane in out/base_case.png).
# Extra arguments go to `flutter-gym evaluate` (e.g. --json, --episodes 100).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$root/scripts/setup_env.sh"
cd "$root"
"$venv/bin/flutter-gym" evaluate --plots out/evaluate "$@"
"$venv/bin/flutter-gym" simulate --lam 150 --rx-over-pi2 -3 --t-end 50 \
  --plot out/base_case.png --out out/base_case.npz >&2  # stdout stays evaluate's (e.g. --json)
