"""What the limit-cycle character term of PanelFlutterPullUpLanding-v0 does to the return.

On the exact nominal model (lam_range [150, 150], no sensor noise, full-state observation,
default 40 tau window) K seeded episodes per policy, flown by the native vector env: level
flight (n = 1), constant pull-ups, and the phase-timed rule of
flutter_gym.controllers.phase_timed (built for this window). Per policy: landed fraction,
turn met, mean return and the mean return of its landed and its not-landed episodes (the
same maneuver, ending on the small or on the large cycle), and the limit-cycle term. Then the
constant pull-ups' landed fraction at fixed lam from 147 to 153 (same seeds), and the response
class of the panel at those constant load factors at lam 150 (flutter_gym.classify).

    python experiments/landing_env/landing_term.py [--episodes 64] [--seed 0]
Writes experiments/landing_env/results/landing_term.json.
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Callable
from pathlib import Path

import gymnasium as gym
import numpy as np

import flutter_gym as fg
from flutter_gym.controllers.phase_timed import PhaseTimedPullUp
from flutter_gym.envs.config import EnvConfig

OUT = Path(__file__).resolve().parent / "results" / "landing_term.json"
KW = dict(lam_range=[150.0, 150.0], sensor_noise=0.0, observation="full")
LAMS = (147.0, 148.0, 149.0, 150.0, 151.0, 152.0, 153.0)


def fly(policy: Callable[[np.ndarray], np.ndarray], k: int, seed: int, **kw: object) -> dict:
    venv = gym.make_vec("PanelFlutterPullUpLanding-v0", num_envs=k, **{**KW, **kw})
    obs, _ = venv.reset(seed=seed)
    ret, done = np.zeros(k), np.zeros(k, dtype=bool)
    term = np.zeros(k)
    while not done.all():
        obs, r, te, tr, info = venv.step(np.asarray(policy(obs), np.float32).reshape(k, 1))
        ret += np.where(done, 0.0, r)
        term += np.where(done, 0.0, info["reward_terms"]["limit_cycle"])
        if (te | tr).any():
            landed, progress = info["landed"], info["turn_progress"]
        done |= te | tr
    return {
        "landed_fraction": float(landed.mean()),
        "turn_met_fraction": float(np.mean(progress >= 1.0)),
        "mean_return": float(ret.mean()),
        "mean_return_landed": float(ret[landed].mean()) if landed.any() else None,
        "mean_return_not_landed": float(ret[~landed].mean()) if (~landed).any() else None,
        "mean_limit_cycle_term": float(term.mean()),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=64)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    k, seed = args.episodes, args.seed
    cfg = EnvConfig(params=fg.PanelParams(lam=150.0, rx=-3 * np.pi**2), maneuver_window=40.0, observation="full")
    expert = PhaseTimedPullUp(cfg)

    def constant(n: float) -> Callable[[np.ndarray], np.ndarray]:
        a = 2.0 * (n - 1.0) / 5.0 - 1.0
        return lambda obs: np.full(len(obs), a)

    policies = {
        "level flight (n = 1)": constant(1.0),
        "constant n = 2": constant(2.0),
        "constant n = 3": constant(3.0),
        "constant n = 4": constant(4.0),
        "phase-timed (n_peak 2, J 1.05 J_req)": expert.act,
    }
    rows = []
    for name, pol in policies.items():
        t0 = time.perf_counter()
        row = {"policy": name, **fly(pol, k, seed), "seconds": round(time.perf_counter() - t0, 1)}
        rows.append(row)
        print(
            f"{name:38s} landed {row['landed_fraction']:.2f} turn {row['turn_met_fraction']:.2f} "
            f"return {row['mean_return']:8.2f} (landed {row['mean_return_landed']}, not "
            f"{row['mean_return_not_landed']}), limit-cycle term {row['mean_limit_cycle_term']:.1f}"
        )
    sweep = []
    for n in (3.0, 4.0):
        fractions = [fly(constant(n), k, seed, lam_range=[lam, lam])["landed_fraction"] for lam in LAMS]
        sweep.append({"policy": f"constant n = {n:g}", "lam": list(LAMS), "landed_fraction": fractions})
        print(f"constant n = {n:g}, landed at lam {LAMS}: " + " ".join(f"{f:.2f}" for f in fractions))
    classes = []
    for n in (3.0, 4.0):
        r = fg.classify(cfg.params, fg.ConstantPullUp(n))
        classes.append({"load_factor": n, "kind": r.kind, "lle": r.lle, "w_min": r.w_min, "w_max": r.w_max})
        print(f"lam 150, constant n = {n:g}: {r.kind}, largest Lyapunov exponent {r.lle:+.3f} per tau")
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(
        json.dumps(
            {
                "command": "python experiments/landing_env/landing_term.py",
                "env_kwargs": KW,
                "episodes": k,
                "seed": seed,
                "rows": rows,
                "lam_sweep": sweep,
                "classes": classes,
            },
            indent=1,
        )
    )


if __name__ == "__main__":
    main()
