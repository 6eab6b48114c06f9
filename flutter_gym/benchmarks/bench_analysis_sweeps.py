"""Benchmark: a basin-of-attraction map in the compiled reduction kernel vs one by one.

The map: lam = 150, Rx = -3 pi^2, level flight (two coexisting limit cycles), initial
states on a grid over (a_1, a_1') (other components 0), tau = 200 per point (150 transient
+ 50 measured), dt = 1e-3. :func:`flutter_gym.analysis.basin_map` runs every point as a
lane of the ``batch_stats`` kernel (min/max/mean of w reduced in the kernel, nothing
stored), ``executor=None`` (the default: a local pool over the cores for work this size).

The one-by-one side runs the same points through the single-trajectory kernel
(``fg.simulate`` of one point, recording every step, min/max/mean over the last 50 tau in
numpy) -- what one would write without the batched reductions. It is timed on a subset of
points and extrapolated linearly to the whole map (printed as such).

Peak memory: ``tracemalloc`` peak of Python-side allocations during the map, and the
``ru_maxrss`` of this process and of its worker processes (``resource.getrusage``).

Run ``flutter-gym bench [--quick]``; ``scripts/bench.py`` calls
:func:`run`.
"""

from __future__ import annotations

import argparse
import os
import resource
import time
import tracemalloc

import numpy as np

import flutter_gym as fg
from flutter_gym.analysis import basin_map

CASE = fg.PanelParams(lam=150.0, rx=-3.0 * np.pi**2)
T_TRANSIENT, T_MEASURE, DT = 150.0, 50.0, 1e-3


def _one_by_one(x0s: np.ndarray) -> float:
    """Seconds for running x0s one at a time through the single-trajectory kernel."""
    fg.simulate(CASE, None, 1.0, x0=x0s[0])  # warm
    t0 = time.perf_counter()
    for x0 in x0s:
        tr = fg.simulate(CASE, None, T_TRANSIENT + T_MEASURE, dt=DT, x0=x0)
        w = tr.w[tr.t > T_TRANSIENT]
        _ = (w.min(), w.max(), w.mean())
    return time.perf_counter() - t0


def run(quick: bool = False) -> None:
    side = 40 if quick else 200
    n_subset = 4 if quick else 8
    xs = np.linspace(-1.5, 1.5, side)
    ys = np.linspace(-3.0, 3.0, side)
    npts = side * side
    print(
        f"[sweeps] basin map {side}x{side} over (a1, a1'), lam=150, Rx=-3pi^2, n=1, "
        f"tau={T_TRANSIENT + T_MEASURE:g} per point (dt={DT:g}), {os.cpu_count()} cores, "
        f"load average {os.getloadavg()[0]:.2f} at start"
    )
    basin_map(CASE, None, "a1", "adot1", xs[:2], ys[:2], t_transient=1.0, t_measure=1.0, progress=False)  # warm
    tracemalloc.start()
    t0 = time.perf_counter()
    bm = basin_map(
        CASE, None, "a1", "adot1", xs, ys, t_transient=T_TRANSIENT, t_measure=T_MEASURE, dt=DT, progress=False
    )
    wall = time.perf_counter() - t0
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    rss_self = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    rss_kids = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0
    rng = np.random.default_rng(0)
    gx, gy = np.meshgrid(xs, ys)
    pick = rng.choice(npts, n_subset, replace=False)
    x0s = np.zeros((n_subset, 2 * CASE.n_modes))
    x0s[:, 0] = gx.ravel()[pick]
    x0s[:, CASE.n_modes] = gy.ravel()[pick]
    t_sub = _one_by_one(x0s)
    t_single = t_sub / n_subset * npts
    print(f"  batched basin_map     : {wall:9.1f} s   {npts / wall:10.1f} points/s   ({bm.run.n_chunks} chunks)")
    print(
        f"  one by one (single)   : {t_single:9.1f} s   {npts / t_single:10.1f} points/s   "
        f"(extrapolated from {n_subset} timed points, {t_sub:.2f} s)"
    )
    print(f"  speed-up              : {t_single / wall:9.1f}x")
    print(
        f"  peak memory           : tracemalloc {peak / 2**20:.1f} MiB; maxrss main {rss_self:.0f} MiB, "
        f"largest worker {rss_kids:.0f} MiB"
    )
    share = ", ".join(f"{c / npts:.1%} |w|max={a[1]:.3f}" for a, c in zip(bm.attractors[:4], bm.counts[:4]))
    print(f"  load average at end   : {os.getloadavg()[0]:.2f} (other jobs share the cores)")
    print(f"  attractors            : {bm.attractors.shape[0]} ({share})")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true")
    run(quick=ap.parse_args().quick)
