"""Benchmark of the landing MPC's batched planning (runnable alone; also `bench.py --only planning`).

The landing references plan every episode's candidate plans on every ensemble member in
one call of the compiled rollout (``kernels.planning``). This flies the same episodes of
``PanelFlutterPullUpLanding-v0`` (default window) with the same planner and settings two
ways and prints the seconds per episode side by side:

  * batched: K = 64 episodes in one native vector env, all their plans in one kernel call
    per replan (target: at most 2 s per episode on 2 cores);
  * unbatched: the same planner flying the same K episodes one at a time (a vector env of
    one lane per episode, its 128 plans x 3 members per call).

Both use the numba threads available (set ``NUMBA_NUM_THREADS``). Wall and CPU seconds
(``time.process_time``, all threads) are printed, with the load average: on a shared
machine the wall time follows the load; each side is the best of ``--repeats`` runs.

    python -m flutter_gym.benchmarks.bench_planning [--quick]
"""

from __future__ import annotations

import argparse
import os
import time

import numba
import numpy as np

from flutter_gym.controllers.landing_mpc import adaptive_mpc, robust_mpc
from flutter_gym.envs.landing import PanelFlutterPullUpLandingVectorEnv
from flutter_gym.evaluation.landing_references import fly_landing
from flutter_gym.paths import HELDOUT_SEED_BASE

PLANNERS = {"robust_mpc": robust_mpc, "adaptive_mpc": adaptive_mpc}


def _timed(make, seeds: list[int], venv) -> tuple[float, float, float]:
    """(wall, CPU) seconds per episode of one batch, and its landing fraction."""
    c0 = time.process_time()
    res = fly_landing(make(venv.cfg), seeds, venv=venv)
    return res.seconds / len(seeds), (time.process_time() - c0) / len(seeds), float(np.mean(res.landed))


def _batched(make, seeds: list[int], repeats: int) -> tuple[float, float, float]:
    """Best (wall, CPU) seconds per episode over repeats, and the landing fraction."""
    venv = PanelFlutterPullUpLandingVectorEnv(len(seeds))
    runs = [_timed(make, seeds, venv) for _ in range(repeats)]
    return min(r[0] for r in runs), min(r[1] for r in runs), runs[-1][2]


def _unbatched(make, seeds: list[int], repeats: int) -> tuple[float, float, float]:
    """Means over episodes flown one at a time of the best (wall, CPU) seconds, and the landing fraction."""
    venv = PanelFlutterPullUpLandingVectorEnv(1)
    wall, cpu, landed = [], [], []
    for s in seeds:
        runs = [_timed(make, [s], venv) for _ in range(repeats)]
        wall.append(min(r[0] for r in runs))
        cpu.append(min(r[1] for r in runs))
        landed.append(runs[-1][2])
    return float(np.mean(wall)), float(np.mean(cpu)), float(np.mean(landed))


def run(
    quick: bool = False,
    episodes: int = 64,
    unbatched: int | None = None,
    repeats: int | None = None,
    planners: tuple[str, ...] = ("robust_mpc",),
) -> None:
    episodes = 16 if quick else episodes
    unbatched = episodes if unbatched is None else min(unbatched, episodes)
    repeats = 1 if repeats is None else repeats
    seeds = list(range(HELDOUT_SEED_BASE, HELDOUT_SEED_BASE + episodes))
    venv = PanelFlutterPullUpLandingVectorEnv(1)
    print(
        f"== landing MPC planning (PanelFlutterPullUpLanding-v0, window {venv.cfg.maneuver_window:g} tau, "
        f"numba threads {numba.get_num_threads()}) =="
    )
    make = PLANNERS[planners[0]]
    make(venv.cfg)  # compile the kernels outside the timings
    fly_landing(make(venv.cfg), seeds[:1], venv=venv)
    for name in planners:
        make = PLANNERS[name]
        tb, cb, fb = _batched(make, seeds, repeats)
        tu, cu, fu = _unbatched(make, seeds[:unbatched], repeats)
        same = "the same episodes" if unbatched == episodes else f"the first {unbatched} of them"
        print(
            f"{name:13s} ({same}) batched, {episodes} episodes per call: {tb:6.2f} s/episode wall, {cb:6.2f} s CPU "
            f"(landed {fb:.2f}) | unbatched, 1 at a time ({unbatched} episodes): {tu:6.2f} s/episode wall, "
            f"{cu:6.2f} s CPU (landed {fu:.2f}) | {tu / tb:4.1f}x wall, {cu / cb:4.1f}x CPU; target batched "
            f"<= 2 s/episode wall: {'met' if tb <= 2.0 else 'NOT met'} (load average "
            f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs)",
            flush=True,
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--episodes", type=int, default=64)
    ap.add_argument("--unbatched", type=int, default=None)
    ap.add_argument("--repeats", type=int, default=None)
    ap.add_argument("--planners", nargs="+", choices=sorted(PLANNERS), default=["robust_mpc"])
    a = ap.parse_args()
    run(a.quick, a.episodes, a.unbatched, a.repeats, tuple(a.planners))


if __name__ == "__main__":
    main()
