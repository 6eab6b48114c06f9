"""Benchmark of PanelFlutterPullUpLanding-v0 (runnable alone; also `bench.py --only landing`).

Prints:
  * the scalar env's step split into the kernel call and Python overhead (target: overhead
    <= 20 % of the step), beside PanelFlutterPullUp-v0's and the randomized task's;
  * a reset (context draw, coefficients, phase, 20 tau transient, noise table) in ms, beside
    theirs, and the landing judge at an episode's end (30 tau of level flight, one lane);
  * a whole scalar episode (reset, 500 steps, judge) and the share of the judge in it;
  * the native vector env against gymnasium.vector.SyncVectorEnv of 64 scalar landing envs,
    in env-steps/s over whole episodes (resets, transients and judges included), target >= 10x.
Timings are the best of several repeats (the machine is shared).

    python -m flutter_gym.benchmarks.bench_landing [--quick]
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

from flutter_gym.benchmarks.bench_env import _best
from flutter_gym.benchmarks.bench_randomized import RID, _scalar, print_resets, vector_against_sync

LID = "PanelFlutterPullUpLanding-v0"
IDS = ("PanelFlutterPullUp-v0", RID, LID)


def _episode(env: gym.Env, seed: int) -> None:
    env.reset(seed=seed)
    act = np.array([0.2], dtype=np.float32)
    while True:
        _, _, te, tr, _ = env.step(act)
        if te or tr:
            return


def run(quick: bool = False) -> None:
    reps, n = (5, 100) if quick else (15, 300)
    print("== PanelFlutterPullUpLanding-v0 (N = 6, 0.1 tau control steps, 40 + 10 tau episodes) ==")
    for eid in IDS:
        t, k = _scalar(eid, reps, n)
        print(
            f"{eid:34s} env.step {t * 1e6:7.1f} us, kernel {k * 1e6:6.1f} us, overhead "
            f"{100 * (t - k) / t:4.1f} % (target <= 20 %)"
        )
    print_resets(IDS, reps)
    env = gym.make(LID).unwrapped
    env.reset(seed=0)
    lane = np.zeros(1, dtype=np.int64)
    t_judge = _best(lambda: env._judge.amplitude(env._core, lane), 5, max(3, reps // 3))
    print(f"{LID:34s} judge    {t_judge * 1e3:7.2f} ms (30 tau level flight from the final state, one lane)")
    seeds = iter(range(10**6))
    t_ep = _best(lambda: _episode(env, next(seeds)), 1, max(3, reps // 3))
    print(
        f"{LID:34s} episode  {t_ep * 1e3:7.2f} ms (reset, {env.cfg.episode_steps} steps, judge): "
        f"the judge is {100 * t_judge / t_ep:.0f} % of it"
    )
    vector_against_sync(LID, env.cfg.episode_steps, quick, reps)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    run(ap.parse_args().quick)


if __name__ == "__main__":
    main()
