"""Benchmark of PanelFlutterPullUpRandomized-v1 (runnable alone; also `bench.py --only randomized`).

Prints:
  * the scalar env's step split into the kernel call and Python overhead (target: overhead
    <= 20 % of the step), beside PanelFlutterPullUp-v0's;
  * a reset (context draw, coefficients, random start, 30 tau transient, noise table) in ms,
    beside v0's (target: a context costs at most 10 ms);
  * the native vector env against gymnasium.vector.SyncVectorEnv of 64 scalar randomized envs,
    in env-steps/s over whole episodes (autoresets included: each lane's reset pays its
    transient), target >= 10x.
Timings are the best of several repeats (the machine is shared).

    flutter-gym bench [--quick]
"""

from __future__ import annotations

import argparse
import time
import warnings

import gymnasium as gym
import numpy as np

from flutter_gym.benchmarks.bench_env import _best

RID = "PanelFlutterPullUpRandomized-v1"


def _scalar(env_id: str, reps: int, n: int) -> tuple[float, float]:
    """(step, kernel) seconds of the unwrapped scalar env, kernel timed inside the step."""
    env = gym.make(env_id, maneuver_window=1.0e5).unwrapped
    env.reset(seed=0)
    act = np.array([0.2], dtype=np.float32)
    kernel = env._fn
    spent = [0.0]
    clock = time.perf_counter

    def timed(*a):
        t0 = clock()
        kernel(*a)
        spent[0] += clock() - t0

    env._fn = timed
    best = (np.inf, np.inf)
    for _ in range(reps):
        spent[0] = 0.0
        t0 = clock()
        for _ in range(n):
            env.step(act)
        total = (clock() - t0) / n
        if total < best[0]:
            best = (total, spent[0] / n)
    return best


def run(quick: bool = False) -> None:
    reps, n = (5, 100) if quick else (15, 300)
    print("== PanelFlutterPullUpRandomized-v1 (N = 6, 0.1 tau control steps, 30 tau transient per reset) ==")
    for eid in ("PanelFlutterPullUp-v0", RID):
        t, k = _scalar(eid, reps, n)
        print(
            f"{eid:34s} env.step {t * 1e6:7.1f} us, kernel {k * 1e6:6.1f} us, overhead "
            f"{100 * (t - k) / t:4.1f} % (target <= 20 %)"
        )
    print_resets(("PanelFlutterPullUp-v0", RID), reps)
    vector_against_sync(RID, 300, quick, reps)  # whole episodes: the resets and their transients count


def print_resets(env_ids: tuple[str, ...], reps: int) -> None:
    """The best time of a scalar ``reset`` of each task (a new seed each call)."""
    for eid in env_ids:
        env = gym.make(eid).unwrapped
        env.reset(seed=0)
        s = iter(range(10**6))
        t = _best(lambda e=env, s=s: e.reset(seed=next(s)), 10, max(3, reps // 3))
        print(f"{eid:34s} reset    {t * 1e3:7.2f} ms")


def vector_against_sync(env_id: str, episode_steps: int, quick: bool, reps: int) -> None:
    """Env-steps/s of the native vector env of 64 lanes against ``SyncVectorEnv`` of 64
    ``gym.make`` envs, over whole episodes (autoresets included), timed back to back."""
    k = 64
    steps = episode_steps * (1 if quick else 2)
    acts = np.full((k, 1), 0.2, dtype=np.float32)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sync = gym.vector.SyncVectorEnv([lambda: gym.make(env_id) for _ in range(k)])
    native = gym.make_vec(env_id, num_envs=k, vectorization_mode="vector_entry_point")
    for venv in (sync, native):
        venv.reset(seed=0)
        for _ in range(5):
            venv.step(acts)
    best_s, best_n, ratios = np.inf, np.inf, []
    for _ in range(max(2, reps // 5)):
        ts = _best(lambda: sync.step(acts), steps, 1)
        tn = _best(lambda: native.step(acts), steps, 1)
        best_s, best_n = min(best_s, ts), min(best_n, tn)
        ratios.append(ts / tn)
    print(
        f"K = {k}: SyncVectorEnv {k / best_s:9.0f} env-steps/s, native vector env {k / best_n:9.0f} env-steps/s: "
        f"{best_s / best_n:.1f}x (median of back-to-back pairs {np.median(ratios):.1f}x; target >= 10x), over "
        f"{steps} steps = {steps // episode_steps} episode(s) per lane"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    run(ap.parse_args().quick)


if __name__ == "__main__":
    main()
