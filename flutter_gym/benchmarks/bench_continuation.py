"""Timings of the periodic-orbit tools and of the flutter boundary.

    flutter-gym bench --only continuation [--quick]   (or python -m flutter_gym.benchmarks.bench_continuation)

Prints, each the best of several runs once compiled:
- one periodic orbit of the base case (lam = 150, Rx = -3 pi^2), from the default state
  (simulated guess + Newton) and Newton alone from a perturbed state;
- a 200-point branch (``--quick``: 50 points) of the large cycle in lam;
- ``flutter_boundary`` on six cases against two earlier implementations loaded from git:
  ``PREVIOUS_COMMIT`` (the same algorithm with the generated kernels' batched Newton and
  corrector, the rest in numpy/scipy: the values must agree to 1e-6 relative) and
  ``BASELINE_COMMIT`` (``equilibria()`` at every bracket / verification point and
  ``scipy.optimize.root`` as the corrector). All three are warmed up, then called in turn
  ``repeat`` times; each time is the fastest call.
- a calibration: one step of a plain-numpy RK4 of Eq. 20 (``benchmarks.bench.numpy_rk4``,
  numpy-overhead bound like the baseline), to compare machines and load.
"""

from __future__ import annotations

import argparse
import importlib.util
import math
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import scipy.optimize

import flutter_gym as fg
from flutter_gym.analysis import continue_orbits, flutter_boundary, periodic_orbit
from flutter_gym.analysis.orbits import orbit_at
from flutter_gym.benchmarks.bench import numpy_rhs, numpy_rk4
from flutter_gym.paths import source_checkout
from flutter_gym.simulate import default_initial_state

BASE = fg.PanelParams(lam=150.0, rx=-3 * math.pi**2)
#: The commit before flutter_boundary was made fast (the baseline of the ratio).
BASELINE_COMMIT = "18da197"
#: The last implementation before the tracking and the equilibrium checks were compiled
#: whole (kernels.flutter): the values it gives are the reference.
PREVIOUS_COMMIT = "a2e4fd8"
#: Plain-numpy RK4 step of the README's bench run (the machine of the issue's 95-137 ms).
README_NUMPY_STEP_US = 40.8


def best(fn, repeat: int) -> tuple[float, object]:
    out, t_best = None, math.inf
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        t_best = min(t_best, time.perf_counter() - t)
    return t_best, out


def baseline_module(commit: str = BASELINE_COMMIT):
    """flutter.py of ``commit``, imported as a sibling module of flutter_gym.analysis."""
    root = source_checkout()
    if root is None:
        return None
    try:
        src = subprocess.run(
            ["git", "-C", str(root), "show", f"{commit}:flutter_gym/analysis/flutter.py"],
            check=True,
            capture_output=True,
            text=True,
        ).stdout
    except (OSError, subprocess.CalledProcessError):
        return None
    path = Path(os.environ.get("TMPDIR", "/tmp")) / f"flutter_gym_flutter_{commit}.py"
    path.write_text(src)
    spec = importlib.util.spec_from_file_location(f"flutter_gym.analysis._flutter_{commit}", path)
    mod = importlib.util.module_from_spec(spec)
    mod.__package__ = "flutter_gym.analysis"
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


def original_work(mod, params: fg.PanelParams, n: float) -> tuple[int, int, int, int]:
    """``(equilibria() calls, scipy.optimize.root calls, residual evaluations inside
    equilibria(), branches tracked)`` of one call of the original ``flutter_boundary`` (``mod``), counted by
    wrapping them."""
    eq_mod = importlib.import_module("flutter_gym.analysis.equilibria")

    counts = [0, 0, 0, 0]

    def counting(i, fn):
        def wrapped(*a, **k):
            counts[i] += 1
            return fn(*a, **k)

        return wrapped

    saved = (mod.equilibria, scipy.optimize.root, eq_mod._residual, mod._track_branch)
    mod.equilibria = counting(0, saved[0])
    scipy.optimize.root = counting(1, saved[1])
    eq_mod._residual = counting(2, saved[2])
    mod._track_branch = counting(3, saved[3])
    try:
        mod.flutter_boundary(params, n)
    finally:
        mod.equilibria, scipy.optimize.root, eq_mod._residual, mod._track_branch = saved
    return counts[0], counts[1], counts[2], counts[3]


def cpu_model() -> str:
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def orbits(quick: bool, rep: int) -> None:
    """The periodic-orbit timings."""
    large = periodic_orbit(BASE)  # compiles
    t, orb = best(lambda: periodic_orbit(BASE), rep)
    print(
        f"periodic_orbit(base case) from the default state: {1e3 * t:.1f} ms "
        f"(period {orb.period:.4f}, amplitude {orb.amplitude:.4f}, {orb.iterations} Newton iterations)"
    )
    rng = np.random.default_rng(0)
    x_pert = large.x0 + 1e-3 * rng.standard_normal(large.x0.size)
    t, orb = best(lambda: orbit_at(BASE, 1.0, x_pert, large.period * 1.001), rep)
    print(f"  Newton alone from a perturbed state (1e-3): {1e3 * t:.1f} ms ({orb.iterations} iterations)")

    npts = 50 if quick else 200
    t, br = best(lambda: continue_orbits(BASE, large, "lam", None, max_points=npts, ds_max=0.05), 1)
    print(
        f"continue_orbits, {len(br)} points (large cycle in lam, bifurcations located): {t:.2f} s "
        f"({1e3 * t / len(br):.1f} ms per point; {len(br.bifurcations)} bifurcations)"
    )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="50-point branch, fewer repeats")
    ap.add_argument("--boundary-only", action="store_true", help="only the flutter_boundary timings")
    args = ap.parse_args()
    return run(args.quick, boundary_only=args.boundary_only)


def run(quick: bool = False, boundary_only: bool = False) -> int:
    """The section ``flutter-gym bench --only continuation``."""
    rep = 2 if quick else 5
    print(f"{cpu_model()}, {os.cpu_count()} CPUs; load average at start: {os.getloadavg()[0]:.2f}")

    if not boundary_only:
        orbits(quick, rep)

    cases = [
        (fg.PanelParams(), 1.0),
        (fg.PanelParams(), 3.0),
        (fg.PanelParams(pressure=60.0), 2.0),
        (fg.PanelParams(rx=-1.5 * math.pi**2), 2.0),
        (BASE, 1.0),
        (BASE, 1.28),
    ]
    impls = {"ours": flutter_boundary}
    original = None
    for label, commit in (("before", PREVIOUS_COMMIT), ("original", BASELINE_COMMIT)):
        mod = baseline_module(commit)
        if mod is None:
            print(f"  ({label} = {commit} not readable from git: skipped)")
        else:
            impls[label] = mod.flutter_boundary
            original = mod if label == "original" else original
    print(
        f"flutter_boundary, fastest of {rep} warm calls each (before = {PREVIOUS_COMMIT}, "
        f"original = {BASELINE_COMMIT}):"
    )
    worst_t, worst_rel, speedups = 0.0, {k: 0.0 for k in impls}, {k: [] for k in impls}
    for p, n in cases:
        values = {k: f(p, n) for k, f in impls.items()}  # warm-up (compiles ours)
        times = {k: math.inf for k in impls}
        for _ in range(rep):  # in turn: same load for all
            for k, f in impls.items():
                t = time.perf_counter()
                f(p, n)
                times[k] = min(times[k], time.perf_counter() - t)
        worst_t = max(worst_t, times["ours"])
        line = f"  Rx={p.rx / math.pi**2:+.1f} pi^2 P={p.pressure:g} n={n:g}: ours {1e3 * times['ours']:5.1f} ms"
        for k in impls:
            if k == "ours":
                continue
            rel = abs(values["ours"] - values[k]) / abs(values[k])
            worst_rel[k] = max(worst_rel[k], rel)
            speedups[k].append(times[k] / times["ours"])
            line += f" | {k} {1e3 * times[k]:6.1f} ms ({times[k] / times['ours']:5.1f}x, rel. diff {rel:.0e})"
        print(line + f"  lam_c={values['ours']:.9f}")
    print(f"  slowest case {1e3 * worst_t:.1f} ms (target <= 20 ms)")
    for k in impls:
        if k != "ours":
            print(
                f"  vs {k}: {min(speedups[k]):.1f}x .. {max(speedups[k]):.1f}x faster; "
                f"largest relative difference {worst_rel[k]:.1e} (target <= 1e-6)"
            )
    if original is not None:
        for p, n in (cases[0], cases[4]):
            ne, nr, nf, nt = original_work(original, p, n)
            print(
                f"  original's work, Rx={p.rx / math.pi**2:+.1f} pi^2 n={n:g}: {ne} equilibria() calls, "
                f"{nr} scipy.optimize.root calls, {nf} residual evaluations in equilibria(), "
                f"{nt} branches tracked"
            )
    c = fg.coefficients(BASE)
    f = numpy_rhs(c, fg.ConstantPullUp(1.0), BASE.ag_over_v0sq)
    x0 = default_initial_state(BASE.n_modes)
    t_np, _ = best(lambda: numpy_rk4(f, x0, 0.0, 1e-3, 500), 3)
    print(
        f"calibration: plain-numpy RK4 step {1e6 * t_np / 500:.1f} us (the README's bench run, the "
        f"machine of the issue's 95-137 ms: {README_NUMPY_STEP_US} us)"
    )
    print(f"load average at end: {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
