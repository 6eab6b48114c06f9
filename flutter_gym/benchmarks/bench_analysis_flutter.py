"""Benchmark: flutter boundary by eigenvalue tracking vs scanning lam and bisecting.

Both use the same stability oracle (:func:`flutter_gym.analysis.equilibria`: every static
equilibrium and its eigenvalues). The baseline scans ``lam = 0.5, 1.0, 1.5, ...`` until the
first grid point with no stable equilibrium (it stops there, which favours it over a scan to a
fixed ``lam_max``), then bisects that 0.5-wide interval with ``scipy.optimize.bisect`` to
``xtol = 1e-6``. :func:`flutter_gym.flutter_boundary` brackets with a few compiled
equilibrium searches (the starts of :func:`equilibria`), tracks the stable branch by
continuation and root-finds on the largest real part of its eigenvalues (Brent's method),
all compiled.

Run ``flutter-gym bench [--quick]``; ``scripts/bench.py`` calls
:func:`run`.
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import replace

import scipy.optimize

import flutter_gym as fg
from flutter_gym.analysis import equilibria

CASES = [
    ("flat plate, P=0, Rx=0, n=1", fg.PanelParams(), 1.0),
    ("maneuver, P=0, Rx=0, n=3", fg.PanelParams(), 3.0),
    ("buckling, Rx=-1.5 pi^2, n=2", fg.PanelParams(rx=-1.5 * math.pi**2), 2.0),
]


def _has_stable(params: fg.PanelParams, lam: float, load_factor: float) -> bool:
    return any(e.stable for e in equilibria(replace(params, lam=lam), load_factor))


def scan_and_bisect(
    params: fg.PanelParams, load_factor: float, step: float = 0.5, lam_max: float = 5000.0, xtol: float = 1e-6
) -> float:
    """The baseline: scan on a ``step`` grid up to the first unstable point, then bisect."""
    lam, seen_stable = step, False
    while lam <= lam_max:
        stable = _has_stable(params, lam, load_factor)
        if stable:
            seen_stable = True
        elif seen_stable:
            break
        lam += step
    else:
        return math.inf
    return float(
        scipy.optimize.bisect(
            lambda x: 1.0 if _has_stable(params, x, load_factor) else -1.0, lam - step, lam, xtol=xtol
        )
    )


def run(quick: bool = False) -> None:
    """Print one line per case: both times, the ratio, and the two boundaries."""
    cases = CASES[:1] if quick else CASES
    equilibria(fg.PanelParams(), 1.0)  # warm-up (imports, caches)
    fg.flutter_boundary(fg.PanelParams(), 1.0)
    for name, params, n in cases:
        t_track = math.inf
        for _ in range(3):
            t0 = time.perf_counter()
            lam_track = fg.flutter_boundary(params, n)
            t_track = min(t_track, time.perf_counter() - t0)
        t0 = time.perf_counter()
        lam_scan = scan_and_bisect(params, n)
        t_scan = time.perf_counter() - t0
        print(
            f"flutter boundary [{name}]: tracking {t_track * 1e3:.1f} ms, "
            f"scan+bisect {t_scan * 1e3:.0f} ms, ratio {t_scan / t_track:.0f}x "
            f"(lam_c {lam_track:.6f} vs {lam_scan:.6f})",
            flush=True,
        )


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="one case only")
    run(quick=ap.parse_args().quick)
