"""How precise must a student of the landing MPC be? The oracle MPC (the distillation's
teacher, 32 plans) flies the validation episodes with white Gaussian noise of standard
deviation ``sigma`` (Box-action units; 0.1 is 0.25 in load factor) added to every action.
Writes ``results/teacher_noise.json``.

With ``--scored-copies K`` it also flies a noise-aware oracle beside it: every candidate plan
is scored as the mean over K copies of its commands, K - 1 of them with white noise of
``--scored-sigma`` added per control step, so the plan it flies is the one that lands most
often when flown imprecisely (labels a student could follow with its own error). Each
``sigma`` is flown with ``--noise-seeds`` noise draws; the landing per episode is averaged
over them and the two teachers are paired over episodes (95 % BCa bootstrap). Writes
``results/teacher_noise_scored.json``.

    NUMBA_NUM_THREADS=1 python experiments/landing/teacher_noise.py --sigmas 0 0.03 0.1
    NUMBA_NUM_THREADS=1 python experiments/landing/teacher_noise.py --episodes 64 --sigmas 0.03 0.1 \
        --scored-copies 8 --scored-sigma 0.03 --noise-seeds 3
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np

from flutter_gym.controllers.landing_mpc import LandingMPC, MPCSettings, _ramp_path, oracle_mpc
from flutter_gym.envs.landing import PanelFlutterPullUpLandingVectorEnv
from flutter_gym.evaluation.landing_learned import paired_difference
from flutter_gym.evaluation.landing_references import fly_landing
from flutter_gym.paths import EVAL_SEED_BASE

RESULTS = Path(__file__).resolve().parent / "results" / "teacher_noise.json"
SCORED = RESULTS.with_name("teacher_noise_scored.json")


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


class NoiseAwareOracle(LandingMPC):
    """The oracle MPC whose plans are scored over ``copies`` copies of their commands, all but
    the first with white noise of ``sigma`` (Box units) per control step (module docstring)."""

    def __init__(self, cfg: Any, settings: MPCSettings, copies: int, sigma: float) -> None:
        s = dataclasses.replace(settings, ensemble=(1.0,))
        super().__init__(cfg, s, model="context", state="true", name=f"noise_aware_oracle(x{copies}, {sigma:g})")
        self.copies = copies
        self.sigma_n = sigma * (cfg.n_max - cfg.n_min) / 2.0  # in load factor
        self._noisy = False

    def commands(
        self, plans: np.ndarray, active: np.ndarray, k: int, n: np.ndarray, j_now: np.ndarray, h: int = 0
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        cmds, npath, deficit = super().commands(plans, active, k, n, j_now, h)
        if not self._noisy:
            return cmds, npath, deficit
        cfg = self.cfg
        steps_left = cfg.maneuver_steps - k
        a, p = plans.shape[:2]
        noise = self.rng.standard_normal(cmds.shape) * self.sigma_n
        noise.reshape(a, p // self.copies, self.copies, -1)[:, :, 0] = 0.0  # copy 0 of each plan is exact
        noise[:, steps_left:] = 0.0  # after the window the env flies level
        cmds = np.clip(cmds + noise, cfg.n_min, cfg.n_max)
        j_add, npath = _ramp_path(np.repeat(n[active], p), cmds, cfg.rate_per_tau, cfg.control_interval, steps_left)
        deficit = np.maximum(1.0 - (np.repeat(j_now[active], p) + j_add) / cfg.required_turn, 0.0)
        return cmds, npath, deficit

    def score(
        self, plans: np.ndarray, active: np.ndarray, k: int, x: np.ndarray, n: np.ndarray, j_now: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
        a, p = plans.shape[:2]
        self._noisy = True
        try:
            sc, landed, trail, h = super().score(np.repeat(plans, self.copies, axis=1), active, k, x, n, j_now)
        finally:
            self._noisy = False
        # the mean score over the copies; the exact copy decides the latch (landed, trail)
        return sc.reshape(a, p, self.copies).mean(axis=-1), landed[:, :: self.copies], trail[:, :: self.copies], h


def fly_noisy(teacher: Any, sigma: float, seeds: list[int], venv: Any, noise_seeds: int) -> np.ndarray:
    """Landing per episode (mean over the noise draws) of ``teacher`` flown with noise ``sigma``."""
    return np.mean(
        [fly_landing(NoisyActions(teacher, sigma, seed=r), seeds, venv=venv).landed for r in range(noise_seeds)],
        axis=0,
    )


def scored(args: argparse.Namespace, seeds: list[int], venv: Any) -> None:
    """The noise-aware oracle beside the plain one (module docstring)."""
    settings = dataclasses.replace(MPCSettings(), plans=args.plans)
    rows = []
    for sigma in args.sigmas:
        plain = fly_noisy(oracle_mpc(venv.cfg, settings), sigma, seeds, venv, args.noise_seeds)
        aware = NoiseAwareOracle(venv.cfg, settings, args.scored_copies, args.scored_sigma)
        robust = fly_noisy(aware, sigma, seeds, venv, args.noise_seeds)
        d = paired_difference(robust, plain)
        rows.append(
            {
                "sigma": sigma,
                "oracle": float(plain.mean()),
                "noise_aware": float(robust.mean()),
                "difference": d,
                "oracle_landed": plain.tolist(),
                "noise_aware_landed": robust.tolist(),
            }
        )
        print(
            f"sigma {sigma:g}: oracle {plain.mean():.3f}, {aware.name} {robust.mean():.3f}, "
            f"difference {d['mean']:+.3f} [{d['low']:+.3f}, {d['high']:+.3f}]",
            flush=True,
        )
    meta = {"seeds": [seeds[0], seeds[-1]], "plans": args.plans, "noise_seeds": args.noise_seeds}
    meta |= {"scored_copies": args.scored_copies, "scored_sigma": args.scored_sigma}
    SCORED.write_text(json.dumps(meta | {"rows": rows}, indent=1))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sigmas", type=float, nargs="+", default=[0.0, 0.03, 0.1])
    ap.add_argument("--episodes", type=int, default=32)
    ap.add_argument("--plans", type=int, default=32)
    ap.add_argument("--scored-copies", type=int, default=1, help="> 1: also fly the noise-aware oracle")
    ap.add_argument("--scored-sigma", type=float, default=0.03)
    ap.add_argument("--noise-seeds", type=int, default=1)
    args = ap.parse_args()
    if args.episodes > 64:
        ap.error(f"--episodes {args.episodes}: the validation split has 64 episodes (50 000 .. 50 063)")
    seeds = list(range(EVAL_SEED_BASE, EVAL_SEED_BASE + args.episodes))
    venv = PanelFlutterPullUpLandingVectorEnv(len(seeds))
    if args.scored_copies > 1:
        scored(args, seeds, venv)
        return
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
