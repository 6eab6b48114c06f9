"""Benchmark of PanelFlutterPullUp-v0 (called by scripts/bench.py; runnable alone).

Prints, at the default control interval (0.1 tau = 100 RK4 steps of 1e-3):
  * env.step of the unwrapped scalar env split into integration (the one kernel call,
    numba dispatch included) and Python overhead (target: overhead <= 20 % of the step);
  * the native vector env vs gymnasium.vector.SyncVectorEnv of the same K = 64 envs, in
    env-steps/s (target >= 10x);
  * the SB3 adapter (make_sb3_vec_env) in env-steps/s.
Timings are the best of several repeats (the machine is shared).

    python scripts/bench_env.py [--quick]
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np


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
    import gymnasium as gym

    import flutter_gym  # noqa: F401  (registers the env)
    from flutter_gym.envs import PanelFlutterPullUpEnv, make_sb3_vec_env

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
    fn, args = core.mod.env_step, core.args
    n = 100 if quick else 300
    t_step = np.inf
    t_kern = np.inf
    for _ in range(reps):  # interleaved, so both see the same machine load
        t_step = min(t_step, _best(lambda: env.step(act), n, 1))
        t_kern = min(t_kern, _best(lambda: fn(*args), n, 1))
    over = t_step - t_kern
    wrapped = gym.make("PanelFlutterPullUp-v0", maneuver_window=1.0e5, max_episode_steps=10**9)
    wrapped.reset(seed=0)
    t_wrapped = _best(lambda: wrapped.step(act), n, reps)
    print(f"scalar env.step      {t_step * 1e6:8.1f} us   integration {t_kern * 1e6:6.1f} us   "
          f"overhead {over * 1e6:5.1f} us = {100 * over / t_step:4.1f} % of the step (target <= 20 %)")
    print(f"gym.make(...).step   {t_wrapped * 1e6:8.1f} us   (with Gymnasium's wrappers)")

    # ---- native vector env vs SyncVectorEnv ---------------------------------------------
    kw = dict(maneuver_window=1.0e5, max_episode_steps=10**9)
    venv = gym.make_vec("PanelFlutterPullUp-v0", num_envs=k, vectorization_mode="vector_entry_point", **kw)
    venv.reset(seed=0)
    acts = np.full((k, 1), 0.2, dtype=np.float32)
    nv = 10 if quick else 40
    t_native = _best(lambda: venv.step(acts), nv, reps)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sync = gym.vector.SyncVectorEnv([lambda: gym.make("PanelFlutterPullUp-v0", **kw) for _ in range(k)])
    sync.reset(seed=0)
    t_sync = _best(lambda: sync.step(acts), max(3, nv // 4), reps)
    # the native env's kernel alone
    vfn, vargs = venv.unwrapped.core.fn, venv.unwrapped.core.args
    t_vkern = _best(lambda: vfn(*vargs), nv, reps)

    # ---- SB3 adapter ------------------------------------------------------------------
    sb3 = make_sb3_vec_env(k, seed=0, **kw)
    sb3.reset()

    def sb3_step() -> None:
        sb3.step_async(acts)
        sb3.step_wait()

    t_sb3 = _best(sb3_step, nv, reps)
    sps = {name: k / t for name, t in (("native", t_native), ("sync", t_sync), ("sb3", t_sb3))}
    print(f"K = {k}: env-steps/s   native vector {sps['native']:9.0f}   SyncVectorEnv {sps['sync']:9.0f}   "
          f"SB3 adapter {sps['sb3']:9.0f}   scalar env {1.0 / t_step:9.0f}")
    print(f"ratios: native / Sync = {sps['native'] / sps['sync']:5.1f}x (target >= 10x)   "
          f"SB3 adapter / Sync = {sps['sb3'] / sps['sync']:5.1f}x   native / scalar = {sps['native'] * t_step:5.1f}x")
    print(f"native vector step {t_native * 1e6:8.1f} us, of which its kernel {t_vkern * 1e6:8.1f} us "
          f"(serial kernel); per panel {t_vkern / k * 1e6:5.2f} us "
          f"vs {t_kern * 1e6:5.2f} us for the scalar env's batch of one")
    venv.close()
    sync.close()


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="fewer repeats")
    run(parser.parse_args().quick)
