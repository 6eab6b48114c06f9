#!/usr/bin/env bash
# The main job on a fresh machine: set up .venv if missing, then simulate the paper's base
# case (lambda = 150, Rx = -3 pi^2, level flight) and save time history + phase plane.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$root/scripts/setup_env.sh"
cd "$root"
"$venv/bin/flutter-gym" simulate --lam 150 --rx-over-pi2 -3 --t-end 50 \
  --plot out/base_case.png --out out/base_case.npz "$@"
