"""Dump the kernels' outputs (env episodes, vector envs, simulate, Lyapunov) to compare two
checkouts bit for bit.

    PYTHONPATH=/path/to/a python scripts/kernel_outputs.py a.npz
    PYTHONPATH=/path/to/b python scripts/kernel_outputs.py b.npz --compare a.npz
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import flutter_gym as fg
from flutter_gym.analysis import flutter_boundary, lyapunov_exponent
from flutter_gym.envs import PanelFlutterPullUpRandomizedVectorEnv


def outputs() -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    for tag, kw in (("env_v0", {}), ("env_sensors", {"observation": "sensors"})):
        env = gym.make("PanelFlutterPullUp-v0", **kw)
        obs, _ = env.reset(seed=3)
        rng = np.random.default_rng(0)
        rows = [obs.astype(float)]
        for k in range(60):
            obs, r, term, trunc, info = env.step(rng.uniform(-1, 1, (1,)).astype(np.float32))
            rows.append(
                np.concatenate(
                    [
                        obs.astype(float),
                        [r, term, trunc, info["w_min"], info["w_max"], info["chaos"], info["turn_progress"]],
                        list(info["reward_terms"].values()),
                    ]
                )
            )
            if term or trunc:
                env.reset(seed=k)
        out[tag] = np.concatenate(rows)
    venv = gym.make_vec("PanelFlutterPullUp-v0", num_envs=40)
    obs, _ = venv.reset(seed=5)
    rng = np.random.default_rng(2)
    vals = [obs.ravel()]
    for _ in range(30):
        obs, rew, _, _, info = venv.step(rng.uniform(-1, 1, (40, 1)).astype(np.float32))
        vals += [obs.ravel(), rew.ravel(), info["w_max"].ravel()]
    out["vector_env"] = np.concatenate(vals).astype(float)
    renv = PanelFlutterPullUpRandomizedVectorEnv(num_envs=20)
    obs, _ = renv.reset(seed=1)
    vals = [obs.ravel()]
    for _ in range(20):
        obs, rew, *_ = renv.step(rng.uniform(-1, 1, (20, 1)).astype(np.float32))
        vals += [obs.ravel(), rew.ravel()]
    out["randomized_vector_env"] = np.concatenate(vals).astype(float)
    for n in (2, 5, 6):
        q = fg.PanelParams(n_modes=n, lam=150.0, rx=-3.0 * np.pi**2)
        tr = fg.simulate(q, fg.SinusoidalPullUp(load_factor=2.0, t_start=1.0, t_end=6.0), 8.0, dt=1e-3)
        out[f"simulate_n{n}"] = np.concatenate((tr.a, tr.adot), axis=1)
        tr = fg.simulate([q, fg.PanelParams(n_modes=n, lam=200.0)], fg.ConstantPullUp(2.0), 3.0, dt=1e-3)
        out[f"simulate_batch_n{n}"] = np.concatenate((tr.a, tr.adot), axis=-1)
    out["lyapunov"] = np.array([lyapunov_exponent(fg.PanelParams(lam=150.0, rx=-3.0 * np.pi**2))])
    out["flutter_boundary"] = np.array(
        [flutter_boundary(fg.PanelParams(rx=rx), n) for rx in (-3.0 * np.pi**2, -1.5 * np.pi**2) for n in (1.0, 3.0)]
    )
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("out", help="npz file to write")
    ap.add_argument("--compare", help="npz of another checkout to compare with")
    args = ap.parse_args()
    res = outputs()
    np.savez(args.out, **res)
    if args.compare:
        ref = np.load(args.compare)
        same = True
        for key, value in res.items():
            if key not in ref:
                print(f"{key:<24}{'(not in the reference)':>11}")
                continue
            other = ref[key]
            equal = other.shape == value.shape and np.array_equal(other, value, equal_nan=True)
            diff = float(np.nanmax(np.abs(other - value))) if other.shape == value.shape else float("nan")
            print(f"{key:<24}{'identical' if equal else 'DIFFERENT':>11}  max |diff| {diff:.3g}")
            same &= equal
        return 0 if same else 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
