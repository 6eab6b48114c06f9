"""Timings of the periodic-orbit tools and of the flutter boundary (issue 14, item 4).

    python scripts/bench_continuation.py [--quick]

Prints, each the best of several runs once compiled:
- one periodic orbit of the base case (lam = 150, Rx = -3 pi^2), from the default state
  (simulated guess + Newton) and Newton alone from a perturbed state;
- a 200-point branch (``--quick``: 50 points) of the large cycle in lam;
- ``flutter_boundary`` on six cases against the previous implementation (loaded from
  git: the same algorithm with ``equilibria()`` at every bracket / verification point and
  ``scipy.optimize.root`` as the corrector), with the largest difference of the values.
"""

from __future__ import annotations

import argparse
import importlib.util
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

import flutter_gym as fg
from flutter_gym.analysis import continue_orbits, flutter_boundary, periodic_orbit
from flutter_gym.analysis.orbits import orbit_at

ROOT = Path(__file__).resolve().parent.parent
BASE = fg.PanelParams(lam=150.0, rx=-3 * math.pi**2)
#: The commit before flutter_boundary was made fast (the baseline of the ratio).
BASELINE_COMMIT = "18da197"


def best(fn, repeat: int) -> tuple[float, object]:
    out, t_best = None, math.inf
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        t_best = min(t_best, time.perf_counter() - t)
    return t_best, out


def baseline_module():
    """The previous flutter.py, imported as a sibling module of flutter_gym.analysis."""
    try:
        src = subprocess.run(["git", "-C", str(ROOT), "show", f"{BASELINE_COMMIT}:flutter_gym/analysis/flutter.py"],
                             check=True, capture_output=True, text=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return None
    path = Path(os.environ.get("TMPDIR", "/tmp")) / "flutter_gym_flutter_baseline.py"
    path.write_text(src)
    spec = importlib.util.spec_from_file_location("flutter_gym.analysis._flutter_baseline", path)
    mod = importlib.util.module_from_spec(spec)
    mod.__package__ = "flutter_gym.analysis"
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="50-point branch, fewer repeats")
    args = ap.parse_args()
    rep = 2 if args.quick else 5
    print(f"load average at start: {os.getloadavg()[0]:.2f} (2 cores shared)")

    large = periodic_orbit(BASE)                 # compiles
    t, orb = best(lambda: periodic_orbit(BASE), rep)
    print(f"periodic_orbit(base case) from the default state: {1e3 * t:.1f} ms "
          f"(period {orb.period:.4f}, amplitude {orb.amplitude:.4f}, {orb.iterations} Newton iterations)")
    rng = np.random.default_rng(0)
    x_pert = large.x0 + 1e-3 * rng.standard_normal(large.x0.size)
    t, orb = best(lambda: orbit_at(BASE, 1.0, x_pert, large.period * 1.001), rep)
    print(f"  Newton alone from a perturbed state (1e-3): {1e3 * t:.1f} ms ({orb.iterations} iterations)")

    npts = 50 if args.quick else 200
    t, br = best(lambda: continue_orbits(BASE, large, "lam", None, max_points=npts, ds_max=0.05), 1)
    print(f"continue_orbits, {len(br)} points (large cycle in lam, bifurcations located): {t:.2f} s "
          f"({1e3 * t / len(br):.1f} ms per point; {len(br.bifurcations)} bifurcations)")

    cases = [(fg.PanelParams(), 1.0), (fg.PanelParams(), 3.0), (fg.PanelParams(pressure=60.0), 2.0),
             (fg.PanelParams(rx=-1.5 * math.pi**2), 2.0), (BASE, 1.0), (BASE, 1.28)]
    old = baseline_module()
    worst_diff, ratios = 0.0, []
    print("flutter_boundary (best of runs):")
    for p, n in cases:
        flutter_boundary(p, n)
        t_new, v_new = best(lambda: flutter_boundary(p, n), rep)
        line = f"  Rx={p.rx / math.pi**2:+.1f} pi^2 P={p.pressure:g} n={n:g}: {1e3 * t_new:6.1f} ms  lam_c={v_new:.9f}"
        if old is not None:
            old.flutter_boundary(p, n)
            t_old, v_old = best(lambda: old.flutter_boundary(p, n), max(1, rep // 2))
            worst_diff = max(worst_diff, abs(v_new - v_old))
            ratios.append(t_old / t_new)
            line += f"   previous: {1e3 * t_old:6.1f} ms ({t_old / t_new:.1f}x)  |diff| {abs(v_new - v_old):.1e}"
        print(line)
    if ratios:
        print(f"  speed-up {min(ratios):.1f}x .. {max(ratios):.1f}x; largest |difference| {worst_diff:.1e}")
    print(f"load average at end: {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
