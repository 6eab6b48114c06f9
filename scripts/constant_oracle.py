"""How much a context-aware choice of constant pull-up could gain on the randomized task.

Flies every member of the constant family's grid on the same held-out episodes of
PanelFlutterPullUpRandomized-v0 and prints the best single member's mean return and IQM
beside the per-episode best (an oracle that knows the context and picks its load factor).

    python scripts/constant_oracle.py [--episodes 64] [--seed 1000000]
"""

from __future__ import annotations

import argparse

from flutter_gym.envs.randomized import parse_randomized
from flutter_gym.evaluation.randomized import ScriptedController, iqm, run_randomized
from flutter_gym.evaluation.scripted import family_grid
from flutter_gym.paths import HELDOUT_SEED_BASE


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=64)
    ap.add_argument("--seed", type=int, default=HELDOUT_SEED_BASE)
    args = ap.parse_args()
    _, cfg = parse_randomized({})
    members = family_grid("constant", cfg)
    seeds = [args.seed + i for i in range(args.episodes)]
    ep = run_randomized(ScriptedController(members, args.episodes, cfg), seeds * len(members), classify=False)
    r = ep.returns.reshape(len(members), args.episodes)
    best = int(r.mean(axis=1).argmax())
    oracle = r.max(axis=0)
    print(f"best single member {members[best].name}: mean {r[best].mean():.1f}, IQM {iqm(r[best]):.1f}")
    print(f"per-episode best (context-aware oracle): mean {oracle.mean():.1f}, IQM {iqm(oracle):.1f}")


if __name__ == "__main__":
    main()
