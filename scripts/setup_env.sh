#!/usr/bin/env bash
# Create (or refresh) the project's virtual environment in .venv and install flutter_gym
# with every extra. Sourced by scripts/main.sh and scripts/test.sh; safe to run again.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="${FLUTTER_GYM_VENV:-$root/.venv}"
py="${PYTHON:-python3}"
if [ ! -x "$venv/bin/python" ]; then
  echo "[setup] creating $venv"
  "$py" -m venv "$venv"
fi
stamp="$venv/.flutter_gym-installed"
want="$(sha256sum "$root/pyproject.toml" | cut -c1-16)"
if [ "$(cat "$stamp" 2>/dev/null || true)" != "$want" ]; then
  echo "[setup] installing flutter_gym and its dependencies into $venv"
  "$venv/bin/python" -m pip install -q --upgrade pip
  # CPU build of torch first (from this machine's disk); an unpinned torch pulls CUDA.
  "$venv/bin/python" -m pip install -q "torch==2.13.0"
  "$venv/bin/python" -m pip install -q -e "$root[all,test]"
  echo "$want" > "$stamp"
fi
