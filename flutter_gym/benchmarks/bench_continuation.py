"""Timings of the periodic-orbit tools.

    flutter-gym bench --only continuation [--quick]   (or python -m flutter_gym.benchmarks.bench_continuation)

Prints, each the best of several runs once compiled:
- one periodic orbit of the base case (lam = 150, Rx = -3 pi^2), from the default state
  (simulated guess + Newton) and Newton alone from a perturbed state, beside the same shooting
  problem (the state on the same section, the period free) solved the plain scipy way from the
  same perturbed state: ``scipy.integrate.solve_ivp`` (DOP853, rtol 1e-10, atol 1e-12) of
  Eq. 20 in numpy (``benchmarks.bench.numpy_rhs``) inside ``scipy.optimize.root`` (hybr, its
  finite-difference Jacobian);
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
import sys
import time

import numpy as np
import scipy.integrate
import scipy.optimize

import flutter_gym as fg
from flutter_gym.analysis import continue_orbits, periodic_orbit
from flutter_gym.analysis.orbits import _System, orbit_at
from flutter_gym.benchmarks.bench import numpy_rhs, numpy_rk4
from flutter_gym.cpu import cpu_description
from flutter_gym.simulate import default_initial_state

BASE = fg.PanelParams(lam=150.0, rx=-3 * math.pi**2)


def best(fn, repeat: int) -> tuple[float, object]:
    out, t_best = None, math.inf
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        t_best = min(t_best, time.perf_counter() - t)
    return t_best, out


def scipy_shooting(params: fg.PanelParams, x0: np.ndarray, period: float) -> tuple[np.ndarray, float, int]:
    """The periodic orbit through the section ``w' = 0`` at the sensor point, the plain scipy
    way (module docstring): its state, period and the function evaluations of the root finder."""
    f = numpy_rhs(fg.coefficients(params), fg.ConstantPullUp(1.0), params.ag_over_v0sq)
    section = _System(params, 1.0).section
    nx = x0.size

    def residual(z: np.ndarray) -> np.ndarray:
        sol = scipy.integrate.solve_ivp(f, (0.0, z[nx]), z[:nx], method="DOP853", rtol=1e-10, atol=1e-12)
        return np.append(sol.y[:, -1] - z[:nx], section @ z[:nx])

    res = scipy.optimize.root(residual, np.append(x0, period), method="hybr", options={"xtol": 1e-10})
    if not res.success:
        raise RuntimeError(f"scipy shooting did not converge: {res.message}")
    return res.x[:nx], float(res.x[nx]), int(res.nfev)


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
    section = _System(BASE, 1.0).section
    x_pert -= (section @ x_pert) / (section @ section) * section  # on the section: the same start for both
    t, orb = best(lambda: orbit_at(BASE, 1.0, x_pert, large.period * 1.001), rep)
    print(f"  Newton alone from a perturbed state (1e-3): {1e3 * t:.1f} ms ({orb.iterations} iterations)")
    t_sp, (x_sp, period_sp, nfev) = best(lambda: scipy_shooting(BASE, x_pert, large.period * 1.001), 2 if quick else 3)
    print(
        f"  scipy (solve_ivp DOP853 in optimize.root) from the same state: {1e3 * t_sp:.0f} ms ({nfev} function "
        f"evaluations): ours {t_sp / t:.0f}x faster; periods {orb.period:.10f} / {period_sp:.10f} "
        f"(relative difference {abs(orb.period - period_sp) / period_sp:.1e})"
    )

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
    print(f"{cpu_description()}; load average at start: {os.getloadavg()[0]:.2f}")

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
