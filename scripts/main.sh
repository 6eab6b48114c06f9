#!/usr/bin/env bash
# The main job on a fresh machine: set up .venv if missing, then evaluate every scripted
# pull-up family's best member and every shipped learned policy on the test splits of the
# nominal and randomized tasks (tables on stdout, plots under out/evaluate/), the landing
# task's rows on 32 of its test episodes (MPC references and the shipped learned policies
# included), and simulate the paper's base case (time history + phase plane in out/base_case.png).
# Extra arguments go to the first `flutter-gym evaluate` (e.g. --json, --episodes 100).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$root/scripts/setup_env.sh"
cd "$root"
"$venv/bin/flutter-gym" evaluate --plots out/evaluate "$@"
"$venv/bin/flutter-gym" evaluate --task landing --mpc --episodes 32
"$venv/bin/flutter-gym" simulate --lam 150 --rx-over-pi2 -3 --t-end 50 \
  --plot out/base_case.png --out out/base_case.npz >&2  # stdout stays evaluate's (e.g. --json)
