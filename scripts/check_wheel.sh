#!/usr/bin/env bash
# The main job from a wheel: build flutter_gym's wheel from the checkout's files, install it
# into a fresh virtual environment, and from an empty temporary directory run
# `flutter-gym evaluate --episodes 2 --task nominal --json`; fail unless it lists >= 3 scripted
# and >= 1 learned policies and flutter_gym was imported from the fresh environment (the
# randomized task's shipped data is loaded, not flown: that would double the time).
#
# The fresh environment gets the wheel with --no-deps; its dependencies (numpy ... torch,
# stable-baselines3) are the project venv's, reached through a .pth line that adds the project
# venv's site-packages *after* the fresh one (the .pth files there, the editable install among
# them, are not run). `pip check` then verifies the wheel's declared requirements against them.
# Usage: scripts/check_wheel.sh [PYTHON]   (default: $venv/bin/python of setup_env.sh, or python3)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
py="${1:-${venv:+$venv/bin/python}}"
py="${py:-python3}"
t_start=$SECONDS
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT

# 1. the wheel, built from a copy of the tracked (and untracked, not ignored) files, so that a
#    stale build/ or a file outside git cannot slip into it
mkdir "$tmp/src"
if git -C "$root" rev-parse --git-dir >/dev/null 2>&1; then
  (cd "$root" && git ls-files -z --cached --others --exclude-standard \
     | xargs -0 -I{} sh -c 'test -e "{}" && printf "%s\0" "{}"' | tar --null -T - -cf -) | tar -xf - -C "$tmp/src"
else
  (cd "$root" && tar --exclude=./.venv --exclude=./build --exclude=./dist -cf - .) | tar -xf - -C "$tmp/src"
fi
"$py" -c 'import setuptools' 2>/dev/null || { echo "check_wheel: $py lacks setuptools (the test extra)" >&2; exit 1; }
"$py" -m pip wheel -q --no-deps --no-build-isolation "$tmp/src" -w "$tmp/dist" >&2
wheel="$(ls "$tmp"/dist/flutter_gym-*.whl)"
t_built=$SECONDS

# 2. a fresh venv holding only the wheel; dependencies from the project venv
"$py" -m venv --without-pip "$tmp/venv"
deps="$("$py" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')"
fresh="$("$tmp/venv/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')"
echo "$deps" > "$fresh/zz_project_deps.pth"
"$py" -m pip --python "$tmp/venv/bin/python" install -q --no-deps "$wheel" >&2
"$py" -m pip --python "$tmp/venv/bin/python" check >&2 || { echo "check_wheel: pip check failed" >&2; exit 1; }

t_installed=$SECONDS

# 3. the main job from an empty directory
mkdir "$tmp/cwd"
cd "$tmp/cwd"
"$tmp/venv/bin/flutter-gym" --version >&2
"$tmp/venv/bin/flutter-gym" evaluate --episodes 2 --task nominal --json --plots "" > "$tmp/evaluate.json"
"$tmp/venv/bin/python" - "$tmp/evaluate.json" "$fresh" <<'EOF'
import json, sys
from pathlib import Path

import flutter_gym

doc = json.loads(Path(sys.argv[1]).read_text())
kinds = [row["kind"] for row in doc["policies"]]
where = Path(flutter_gym.__file__).resolve()
assert where.is_relative_to(Path(sys.argv[2]).resolve()), f"flutter_gym imported from {where}"
assert kinds.count("scripted") >= 3 and kinds.count("learned") >= 1, kinds
from flutter_gym import paths  # the installed package: its data, and never a default output

assert paths.is_installed() and paths.source_checkout() is None
assert all(paths.hyperparams_file(a).is_file() for a in ("ppo", "sac", "td3", "ppo_expert"))
from flutter_gym.evaluation.randomized import load_randomized_scripted  # the randomized task's data

assert load_randomized_scripted(), "no randomized scripted policy shipped"
for refused in (paths.default_ship_dir, paths.paper_report_dir):
    try:
        refused()
    except ValueError:
        pass
    else:
        raise AssertionError(f"{refused.__name__} accepted the installed package")
print(f"check_wheel: {kinds.count('scripted')} scripted + {kinds.count('learned')} learned rows "
      f"from {where.parent}", file=sys.stderr)
EOF
# 4. the benchmarks ship too: one quick section from the installed package
"$tmp/venv/bin/flutter-gym" bench --only render --quick --json > "$tmp/bench.json"
"$tmp/venv/bin/python" -c "import json, sys; d = json.load(open(sys.argv[1])); assert d['returncode'] == 0, d" \
  "$tmp/bench.json"
test -z "$(ls -A "$tmp/cwd")" || { echo "check_wheel: evaluate or bench wrote into the working directory" >&2; exit 1; }
echo "check_wheel: ok in $((SECONDS - t_start)) s (build $((t_built - t_start)) s, install" \
  "$((t_installed - t_built)) s, evaluate $((SECONDS - t_installed)) s; $(basename "$wheel"))" >&2
