"""How much room the randomized task leaves between the best fixed pull-up and any controller,
and what a learner's exploration noise does to the return landscape.

On the same held-out episodes of PanelFlutterPullUpRandomized-v0 it prints:

* every constant load factor of the grid-search family (deterministic), the best one, and the
  per-episode best (an oracle that knows the context and picks its constant);
* the sampled-shooting MPC planned on the nominal model and on the true context (the oracle
  MPC: true context, true state; no policy can have both), and where the oracle gains;
* that oracle planned with a relative error on ``lam`` and noise on the state: how exactly
  an estimator would have to know the flight condition and the panel state;
* the same constant pull-ups flown with Gaussian exploration noise on the command, held for
  ``--hold`` control steps, at two noise levels: the landscape a stochastic policy sees;
* per episode, the standard deviation of the return that the noise alone causes, against the
  return difference between two constants.

    python experiments/randomized/randomized_headroom.py [--episodes 64] [--seed 1000000] [--replicates 4]
        [--task '{"coast_window": 30.0}']   # a task variant: env kwargs as JSON
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from flutter_gym.controllers.mpc import NominalMPC, OracleMPC
from flutter_gym.controllers.scripted import ScriptedPolicy, family_grid
from flutter_gym.envs.randomized import parse_randomized
from flutter_gym.evaluation.randomized import FnController, iqm, member_returns, run_randomized
from flutter_gym.paths import HELDOUT_SEED_BASE


def _noisy_constant(cfg, n: float, sigma: float, hold: int, seed: int) -> FnController:
    """Constant command ``n`` plus N(0, sigma) in action units, redrawn every ``hold`` steps."""
    a0 = ScriptedPolicy("constant", {"n": n}).action(0.0, cfg.n_min, cfg.n_max)

    def make():
        rng = np.random.default_rng(seed)
        held: dict[str, np.ndarray] = {}

        def fn(obs: np.ndarray, k: int, tau: float) -> np.ndarray:
            if k % hold == 0:
                held["a"] = np.clip(a0 + sigma * rng.standard_normal(len(obs)), -1.0, 1.0)
            return held["a"]

        return fn

    return FnController(f"constant({n:g}) + noise {sigma:g}", "scripted", make)


def _row(name: str, r: np.ndarray) -> None:
    print(f"  {name:<58s} mean {r.mean():7.1f}   IQM {iqm(r):7.1f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=64)
    ap.add_argument("--seed", type=int, default=HELDOUT_SEED_BASE)
    ap.add_argument("--replicates", type=int, default=4, help="noise replicates per noisy constant")
    ap.add_argument("--hold", type=int, default=10, help="control steps a noisy command is held")
    ap.add_argument("--task", type=json.loads, default={}, help="env kwargs of a task variant, as JSON")
    args = ap.parse_args()
    t0 = time.perf_counter()
    task = dict(args.task)
    _, cfg = parse_randomized(task)
    seeds = [args.seed + i for i in range(args.episodes)]
    members = family_grid("constant", cfg)
    r, _, _ = member_returns(members, seeds, task)
    best = int(r.mean(axis=1).argmax())
    print(f"{args.episodes} episodes (seeds {seeds[0]}..{seeds[-1]}), task {json.dumps(task)}")
    print("deterministic constant pull-ups:")
    for m, row in zip(members, r):
        _row(m.name, row)
    print("references:")
    _row(f"best single constant: {members[best].name}", r[best])
    _row("per-episode best constant (oracle: knows the context)", r.max(axis=0))
    full = {**task, "observation": "full"}
    for planner_class, horizon in ((NominalMPC, 40), (OracleMPC, 40), (OracleMPC, 100)):
        ctrl = planner_class(cfg, horizon=horizon)
        oracle = run_randomized(ctrl, seeds, full, classify=False).returns
        _row(ctrl.name, oracle)
    gain = oracle - r[best]
    low = r[best] < np.median(r[best])
    print(
        "  gain of the last oracle over the best constant, per episode: quartiles "
        + " / ".join(f"{q:.1f}" for q in np.quantile(gain, [0.25, 0.5, 0.75]))
        + f"; mean {gain[low].mean():.1f} in the half of the episodes with the lower returns, "
        f"{gain[~low].mean():.1f} in the other half"
    )
    print("the oracle MPC (4 tau horizon) planning with the errors an estimator would leave:")
    for lam_error, state_noise in ((0.001, 0.0), (0.01, 0.0), (0.0, 0.02), (0.001, 0.02)):
        ctrl = OracleMPC(cfg, horizon=40, lam_error=lam_error, state_noise=state_noise)
        _row(ctrl.name, run_randomized(ctrl, seeds, full, classify=False).returns)
    print(
        f"constant pull-ups with exploration noise on the command (held {args.hold} steps, "
        f"{args.replicates} replicates):"
    )
    noisy: dict[tuple[float, float], np.ndarray] = {}
    for sigma in (0.08, 0.37):
        for n in (1.75, 2.0, 2.5, 3.0, 3.5):
            reps = np.array(
                [
                    run_randomized(_noisy_constant(cfg, n, sigma, args.hold, s), seeds, task, classify=False).returns
                    for s in range(args.replicates)
                ]
            )
            noisy[(sigma, n)] = reps
            _row(f"constant(n={n:g}), noise sigma {sigma:g} (action units)", reps.ravel())
    c175 = r[[m.params["n"] for m in members].index(1.75)]
    c3 = r[[m.params["n"] for m in members].index(3.0)]
    sd = noisy[(0.37, 1.75)].std(axis=0)
    print(
        "per episode: |return(n=3) - return(n=1.75)| mean "
        f"{np.abs(c3 - c175).mean():.1f}; return sd from noise 0.37 alone mean {sd.mean():.1f}"
    )
    print(f"({time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
