"""Timings of the periodic-orbit tools.

    flutter-gym bench --only continuation [--quick]   (or python -m flutter_gym.benchmarks.bench_continuation)

Prints, each the best of several runs once compiled:
- one periodic orbit of the base case (lam = 150, Rx = -3 pi^2), from the default state
  (simulated guess + Newton) and Newton alone from a perturbed state;
- a 200-point branch (``--quick``: 50 points) of the large cycle in lam;
- a calibration: one step of a plain-numpy RK4 of Eq. 20 (``benchmarks.bench.numpy_rk4``),
  to compare machines and load.

The flutter boundary against a scan of ``lam`` and a bisection is
:mod:`~flutter_gym.benchmarks.bench_analysis_flutter` (``flutter-gym bench --only flutter``).
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import sys
import time

import numpy as np

import flutter_gym as fg
from flutter_gym.analysis import continue_orbits, periodic_orbit
from flutter_gym.analysis.orbits import orbit_at
from flutter_gym.benchmarks.bench import numpy_rhs, numpy_rk4
from flutter_gym.simulate import default_initial_state

BASE = fg.PanelParams(lam=150.0, rx=-3 * math.pi**2)


def best(fn, repeat: int) -> tuple[float, object]:
    out, t_best = None, math.inf
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        t_best = min(t_best, time.perf_counter() - t)
    return t_best, out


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
    args = ap.parse_args()
    return run(args.quick)


def run(quick: bool = False) -> int:
    """The section ``flutter-gym bench --only continuation``."""
    rep = 2 if quick else 5
    print(f"{cpu_model()}, {os.cpu_count()} CPUs; load average at start: {os.getloadavg()[0]:.2f}")

    orbits(quick, rep)
    c = fg.coefficients(BASE)
    f = numpy_rhs(c, fg.ConstantPullUp(1.0), BASE.ag_over_v0sq)
    x0 = default_initial_state(BASE.n_modes)
    t_np, _ = best(lambda: numpy_rk4(f, x0, 0.0, 1e-3, 500), 3)
    print(f"calibration: plain-numpy RK4 step {1e6 * t_np / 500:.1f} us")
    print(f"load average at end: {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
