"""Benchmark of PanelFlutterPullUp-v0 (called by scripts/bench.py; runnable alone).

Prints, at the default control interval (0.1 tau = 100 RK4 steps of 1e-3):
  * env.step of the unwrapped scalar env split into integration (the one kernel call,
    numba dispatch included) and Python overhead (target: overhead <= 20 % of the step);
  * the native vector env vs gymnasium.vector.SyncVectorEnv of the same K = 64 envs, in
    env-steps/s (target >= 10x);
  * the SB3 adapter (make_sb3_vec_env) in env-steps/s.
Timings are the best of several repeats (the machine is shared).

    flutter-gym bench [--quick]
"""

from __future__ import annotations

import argparse
import time
import warnings

import gymnasium as gym
import numba
import numpy as np

from flutter_gym.envs import PanelFlutterPullUpEnv, make_sb3_vec_env


def _best(fn, n: int, repeats: int) -> float:
    """Best seconds per call of fn over repeats of n calls."""
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        best = min(best, (time.perf_counter() - t0) / n)
    return best


def run(quick: bool = False) -> None:
    reps = 5 if quick else 15
    k = 64
    print("== PanelFlutterPullUp-v0 (control interval 0.1 tau = 100 RK4 steps, N = 6) ==")

    # ---- scalar env: integration vs overhead --------------------------------------------
    env = PanelFlutterPullUpEnv(maneuver_window=1.0e5)  # no episode end inside the timing
    env.reset(seed=0)
    act = np.array([0.2], dtype=np.float32)
    for _ in range(20):
        env.step(act)
    core = env._core
    kernel = core.mod.env_step
    clock = time.perf_counter
    spent = [0.0]

    def timed(*a):  # the kernel call, timed from inside env.step
        t0 = clock()
        kernel(*a)
        spent[0] += clock() - t0

    env._fn = timed
    t_pair = np.inf  # cost of the two clock() calls the timing adds
    for _ in range(reps):
        t0 = clock()
        for _ in range(1000):
            clock()
            clock()
        t_pair = min(t_pair, (clock() - t0) / 1000)
    n = 100 if quick else 300
    fracs, steps, kerns = [], [], []
    for _ in range(reps):  # kernel and overhead measured in the same run: robust to load
        spent[0] = 0.0
        t0 = clock()
        for _ in range(n):
            env.step(act)
        total = (clock() - t0) / n
        k_t = spent[0] / n
        over = max(total - k_t - t_pair, 0.0)
        fracs.append(over / (total - t_pair))
        steps.append(total - t_pair)
        kerns.append(k_t)
    i_best = int(np.argmin(steps))
    t_step, t_kern = steps[i_best], kerns[i_best]
    over = t_step - t_kern
    env._fn = kernel
    wrapped = gym.make("PanelFlutterPullUp-v0", maneuver_window=1.0e5)
    wrapped.reset(seed=0)
    t_wrapped = _best(lambda: wrapped.step(act), n, reps)
    print(
        f"scalar env.step      {t_step * 1e6:8.1f} us   integration {t_kern * 1e6:6.1f} us   "
        f"overhead {over * 1e6:5.1f} us = {100 * over / t_step:4.1f} % of the step (target <= 20 %); "
        f"median over {reps} runs {100 * np.median(fracs):4.1f} %"
    )
    print(f"gym.make(...).step   {t_wrapped * 1e6:8.1f} us   (with Gymnasium's wrappers)")

    # ---- native vector env vs SyncVectorEnv ---------------------------------------------
    kw = dict(maneuver_window=1.0e5)
    acts = np.full((k, 1), 0.2, dtype=np.float32)
    nv = 10 if quick else 40
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sync = gym.vector.SyncVectorEnv([lambda: gym.make("PanelFlutterPullUp-v0", **kw) for _ in range(k)])
    sync.reset(seed=0)
    variants = {}
    for label, par in (
        ("default (parallel='auto')", "auto"),
        ("parallel=False (serial kernel)", False),
        ("parallel=True (numba threads)", True),
    ):
        venv = gym.make_vec(
            "PanelFlutterPullUp-v0", num_envs=k, vectorization_mode="vector_entry_point", parallel=par, **kw
        )
        venv.reset(seed=0)
        for _ in range(8):  # compile / warm up (and let 'auto' time both kernels)
            venv.step(acts)
        variants[label] = venv
    best = {label: np.inf for label in variants}
    t_sync, ratios = np.inf, {label: [] for label in variants}
    for _ in range(reps):  # interleaved: each ratio from back-to-back runs
        ts = _best(lambda: sync.step(acts), max(3, nv // 4), 1)
        t_sync = min(t_sync, ts)
        for label, venv in variants.items():
            tn = _best(lambda v=venv: v.step(acts), nv, 1)
            ratios[label].append(ts / tn)
            best[label] = min(best[label], tn)
    core = variants["parallel=False (serial kernel)"].unwrapped.core
    t_vkern = _best(lambda: core.mod.env_step(*core.args), nv, reps)
    t_vkern_par = _best(lambda: core.mod.env_step_parallel(*core.args), nv, reps)
    auto = variants["default (parallel='auto')"].unwrapped.core.fn

    # ---- SB3 adapter ------------------------------------------------------------------
    sb3 = make_sb3_vec_env(k, seed=0, **kw)
    sb3.reset()

    def sb3_step() -> None:
        sb3.step_async(acts)
        sb3.step_wait()

    t_sb3 = _best(sb3_step, nv, reps)
    print(
        f"K = {k} envs, env-steps/s (best of {reps}; ratio to SyncVectorEnv of {k} gym.make envs, "
        f"best times and median of back-to-back pairs; target >= 10x)"
    )
    print(f"  {'SyncVectorEnv':<34}{k / t_sync:10.0f}")
    for label in variants:
        print(
            f"  {'native vector, ' + label:<50}{k / best[label]:10.0f}{t_sync / best[label]:8.1f}x"
            f"{np.median(ratios[label]):8.1f}x"
        )
    print(f"  {'SB3 adapter (parallel=auto)':<50}{k / t_sb3:10.0f}{t_sync / t_sb3:8.1f}x")
    print(f"  {'scalar env':<50}{1.0 / t_step:10.0f}")
    if hasattr(auto, "cost"):
        print(
            f"  'auto' chose the {('serial', 'threaded')[auto.choice]} kernel "
            f"(timed {auto.cost[0] * 1e6:.0f} us serial, {auto.cost[1] * 1e6:.0f} us threaded per call)"
        )
    print(
        f"  kernel alone: serial {t_vkern * 1e6:.1f} us = {t_vkern / k * 1e6:.2f} us per panel "
        f"(scalar env's batch of one: {t_kern * 1e6:.2f} us); threaded {t_vkern_par * 1e6:.1f} us "
        f"({numba_threads()} threads, {k // 16} blocks of 16)"
    )
    for venv in variants.values():
        venv.close()
    sync.close()


def numba_threads() -> int:
    return numba.get_num_threads()


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="fewer repeats")
    run(parser.parse_args().quick)
