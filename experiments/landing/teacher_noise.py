"""How precise must a student of the landing MPC be? The oracle MPC (the distillation's
teacher, 32 plans) flies the validation episodes with white Gaussian noise of standard
deviation ``sigma`` (Box-action units; 0.1 is 0.25 in load factor) added to every action.
Writes ``results/teacher_noise.json``.

    NUMBA_NUM_THREADS=1 python experiments/landing/teacher_noise.py --sigmas 0 0.03 0.1
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np

from flutter_gym.controllers.landing_mpc import MPCSettings, oracle_mpc
from flutter_gym.envs.landing import PanelFlutterPullUpLandingVectorEnv
from flutter_gym.evaluation.landing_references import fly_landing
from flutter_gym.paths import EVAL_SEED_BASE

RESULTS = Path(__file__).resolve().parent / "results" / "teacher_noise.json"


class NoisyActions:
    """A controller's actions plus white Gaussian noise (seeded per batch)."""

    def __init__(self, ctrl: Any, sigma: float, seed: int = 0) -> None:
        self.ctrl, self.sigma, self.seed = ctrl, float(sigma), seed
        self.name, self.kind, self.observes = f"{ctrl.name}+noise {sigma:g}", "reference", ctrl.observes

    def reset(self, venv: Any) -> None:
        self.ctrl.reset(venv)
        self.rng = np.random.default_rng(self.seed)

    def act(self, obs: np.ndarray, k: int, tau: float) -> np.ndarray:
        a = np.asarray(self.ctrl.act(obs, k, tau), dtype=float)
        return a + self.sigma * self.rng.standard_normal(a.shape)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sigmas", type=float, nargs="+", default=[0.0, 0.03, 0.1])
    ap.add_argument("--episodes", type=int, default=32)
    ap.add_argument("--plans", type=int, default=32)
    args = ap.parse_args()
    seeds = list(range(EVAL_SEED_BASE, EVAL_SEED_BASE + args.episodes))
    venv = PanelFlutterPullUpLandingVectorEnv(len(seeds))
    rows = []
    for sigma in args.sigmas:
        teacher = oracle_mpc(venv.cfg, dataclasses.replace(MPCSettings(), plans=args.plans))
        ep = fly_landing(NoisyActions(teacher, sigma), seeds, venv=venv)
        rows.append(
            {
                "sigma": sigma,
                "landing_fraction": float(np.mean(ep.landed)),
                "turn_met_fraction": float(np.mean(ep.turn_met)),
                "episodes": len(seeds),
            }
        )
        print(rows[-1], flush=True)
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps({"seeds": [seeds[0], seeds[-1]], "plans": args.plans, "rows": rows}, indent=1))


if __name__ == "__main__":
    main()
