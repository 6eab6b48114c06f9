"""The env's threaded kernel on a loaded machine: native vector env (K = 64) with the serial
and the threaded kernel, on idle cores and with busy processes competing for them.

    python -m flutter_gym.benchmarks.bench_threads_under_load [--busy 1]

Why ``parallel="auto"`` (flutter_gym/envs/kernel_chooser.py) is the default rather than
``parallel=True``: threads that wait for a descheduled partner lose to the serial kernel.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import time

import numba
import numpy as np

from flutter_gym.envs.vector_env import PanelFlutterPullUpVectorEnv


def _spin() -> None:  # a busy process (terminated by the caller)
    while True:
        pass


def env_steps_per_s(parallel: bool, k: int = 64, reps: int = 5, n: int = 20) -> float:
    v = PanelFlutterPullUpVectorEnv(num_envs=k, parallel=parallel, maneuver_window=1e5)
    v.reset(seed=0)
    a = np.full((k, 1), 0.2, dtype=np.float32)
    for _ in range(5):
        v.step(a)
    best = np.inf
    for _ in range(reps):
        t0 = time.perf_counter()
        for _ in range(n):
            v.step(a)
        best = min(best, (time.perf_counter() - t0) / n)
    return k / best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--busy", type=int, default=1, help="busy processes in the loaded run (default 1)")
    args = ap.parse_args()
    run(busy=args.busy)


def run(quick: bool = False, busy: int = 1) -> None:
    """The section ``flutter-gym bench --only threads``: the vector env's serial and threaded
    kernels, idle and beside ``busy`` spinning processes."""
    env_steps_per_s(False), env_steps_per_s(True)  # compile / warm up
    for spinning in (0, busy):
        procs = [mp.Process(target=_spin, daemon=True) for _ in range(spinning)]
        for p in procs:
            p.start()
        time.sleep(0.5)
        try:
            s, t = env_steps_per_s(False), env_steps_per_s(True)
        finally:
            for p in procs:
                p.terminate()
                p.join()
        print(
            f"{spinning} busy process(es), {numba.get_num_threads()} numba threads ({numba.threading_layer()}): "
            f"serial {s:9.0f} env-steps/s, threaded {t:9.0f}: threaded / serial = {t / s:4.2f}"
        )


if __name__ == "__main__":
    main()
