"""Benchmark of PanelFlutterPullUp-v0's rgb_array rendering (runnable alone; ``run(quick)``
like the other ``scripts/bench_*.py`` sections).

Prints the cost of one ``render()`` frame (960 x 360, target <= 10 ms) of the scalar env
stepped along an episode, the first frame (figure and background built), a frame of the
native vector env and of the SB3 adapter, and (without ``--quick``) the wall time of
gymnasium's ``RecordVideo`` over one 300-step episode, mp4 encoding included.
Frame times are the median, best and 90th percentile of single frames' wall time, and
their mean CPU time (on a shared machine the wall time includes waiting for a core).

    flutter-gym bench [--quick]
"""

from __future__ import annotations

import argparse
import tempfile
import time

import gymnasium as gym
import numpy as np

from flutter_gym.envs import PanelFlutterPullUpVectorEnv, make_sb3_vec_env


def _frame_times(env_step, render, n: int, cpu: list[float] | None = None) -> np.ndarray:
    """Wall seconds of each of n render() calls, one env step before each (with ``cpu``:
    append the mean thread CPU seconds per call, which other jobs on the machine do not
    inflate)."""
    out = np.empty(n)
    spent = 0.0
    for i in range(n):
        env_step(i)
        c0 = time.thread_time()
        t0 = time.perf_counter()
        render()
        out[i] = time.perf_counter() - t0
        spent += time.thread_time() - c0
    if cpu is not None:
        cpu.append(spent / n)
    return out


def run(quick: bool = False) -> None:
    n = 60 if quick else 290
    acts = np.random.default_rng(0).uniform(-1.0, 1.0, size=(n, 1)).astype(np.float32)
    print("== PanelFlutterPullUp-v0 rendering (rgb_array, 960 x 360) ==")

    env = gym.make("PanelFlutterPullUp-v0", render_mode="rgb_array").unwrapped
    env.reset(seed=0)
    env.step(acts[0])
    t0 = time.perf_counter()
    frame = env.render()
    t_first = time.perf_counter() - t0
    cpu: list[float] = []
    t = _frame_times(lambda i: env.step(acts[i]), env.render, n - 1, cpu)
    print(
        f"scalar env render()     median {np.median(t) * 1e3:6.2f} ms   best {t.min() * 1e3:6.2f} ms   "
        f"90th pct {np.percentile(t, 90) * 1e3:6.2f} ms wall, {cpu[0] * 1e3:6.2f} ms CPU per frame over "
        f"{t.size} frames (target <= 10 ms)"
    )
    print(f"  first frame (figure, background, glyphs) {t_first * 1e3:.0f} ms; frame {frame.shape} {frame.dtype}")

    k = 4
    venv = PanelFlutterPullUpVectorEnv(k, render_mode="rgb_array")
    venv.reset(seed=0)
    venv.render()
    cpu_v: list[float] = []
    tv = _frame_times(lambda i: venv.step(np.repeat(acts[i][None], k, axis=0)), venv.render, n // 4, cpu_v)
    print(
        f"vector env render()     median {np.median(tv) / k * 1e3:6.2f} ms wall, {cpu_v[0] / k * 1e3:6.2f} ms CPU "
        f"per lane frame ({k} lanes per call)"
    )

    sb = make_sb3_vec_env(k, seed=0, render_mode="rgb_array")
    sb.reset()
    sb.render()
    cpu_s: list[float] = []
    ts = _frame_times(lambda i: sb.step(np.repeat(acts[i][None], k, axis=0)), sb.render, n // 4, cpu_s)
    print(
        f"SB3 adapter render()    median {np.median(ts) * 1e3:6.2f} ms wall, {cpu_s[0] * 1e3:6.2f} ms CPU "
        f"per frame (lane 0)"
    )

    if quick:
        return
    with tempfile.TemporaryDirectory() as folder:
        t0 = time.perf_counter()
        rec = gym.wrappers.RecordVideo(
            gym.make("PanelFlutterPullUp-v0", render_mode="rgb_array"),
            f"{folder}/videos",
            episode_trigger=lambda ep: ep == 0,
            disable_logger=True,
        )
        rec.reset(seed=0)
        steps, done = 0, False
        while not done:
            _, _, term, trunc, _ = rec.step(acts[steps % n])
            steps += 1
            done = term or trunc
        rec.close()
        wall = time.perf_counter() - t0
    print(f"RecordVideo, one episode of {steps} steps: {wall:.1f} s wall (stepping, {steps + 1} frames, mp4 encoding)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="fewer frames, no RecordVideo run")
    run(quick=ap.parse_args().quick)


if __name__ == "__main__":
    main()
