"""Robustness of the landing policies and MPC references beyond training: landing fraction against
``delta = lam / 150 - 1`` out to +-4 % (every episode's lam fixed at ``150 (1 + delta)``;
training saw +-2 %) and against the sensor noise 0 .. 0.1 (training saw 0.01; only for
the rows that read the sensors).

Every point flies the same episodes (seeds ``TEST_SEED_BASE + i``, the landing task's test
split). Rows ``{policy, param, scale, landing_fraction, turn_met_fraction, mean_return}``
(``param`` "delta" or "noise") go to ``results/robustness.json`` after every point; a rerun
skips the points already there.

    NUMBA_NUM_THREADS=1 python experiments/landing/robustness.py --policy runs/landing_dagger --episodes 64
    NUMBA_NUM_THREADS=1 python experiments/landing/robustness.py --policy runs/landing_sac_reward --episodes 64
    NUMBA_NUM_THREADS=1 python experiments/landing/robustness.py --delayed-feedback -3 0.2 --episodes 64
    NUMBA_NUM_THREADS=1 python experiments/landing/robustness.py --mpc oracle_mpc robust_mpc adaptive_mpc \
        sensor_mpc --episodes 32
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
from typing import Any

from learned import TEST_SEED_BASE, load_run

from flutter_gym.controllers import landing_mpc
from flutter_gym.controllers.delayed_feedback import DelayedFeedbackDescent
from flutter_gym.envs.landing import PanelFlutterPullUpLandingVectorEnv
from flutter_gym.evaluation.landing_learned import DELTAS, NOISES, LearnedLandingController, landing_robustness
from flutter_gym.evaluation.learned import observation_kwargs

RESULTS = Path(__file__).resolve().parent / "results" / "robustness.json"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--policy", type=Path, nargs="*", default=[], help="run directories (distillation or flutter-gym train)"
    )
    ap.add_argument("--mpc", nargs="*", default=[], choices=["robust_mpc", "sensor_mpc", "adaptive_mpc", "oracle_mpc"])
    ap.add_argument(
        "--delayed-feedback",
        nargs=2,
        type=float,
        metavar=("GAIN", "RATE"),
        help="also sweep the time-delayed feedback descent (sensor_rules.py's best: -3 0.2)",
    )
    ap.add_argument("--episodes", type=int, default=64)
    ap.add_argument("--out", type=Path, default=RESULTS)
    args = ap.parse_args()
    seeds = list(range(TEST_SEED_BASE, TEST_SEED_BASE + args.episodes))
    data: dict[str, Any] = json.loads(args.out.read_text()) if args.out.exists() else {"rows": []}
    data.pop("seeds", None)  # rows may differ in their episode count: each row names it
    data["first_seed"] = TEST_SEED_BASE  # a row of k episodes flew TEST_SEED_BASE .. + k - 1

    def save(row: dict[str, Any]) -> None:
        data["rows"].append(row)
        args.out.parent.mkdir(parents=True, exist_ok=True)
        tmp = args.out.with_suffix(".tmp")
        tmp.write_text(json.dumps(data, indent=1))
        os.replace(tmp, args.out)
        print(
            f"{row['policy']:24s} {row['param']:5s} {row['scale']:+.3f}  landed {row['landing_fraction']:.3f}  "
            f"turn {row['turn_met_fraction']:.3f}  return {row['mean_return']:.1f}",
            flush=True,
        )

    # a learned policy flies in lanes of its own observation layout (frames, context), on the
    # task's own reward: none of its training run's reward weights reach the rows
    makers: list[tuple[str, Any, dict[str, Any]]] = []
    for p in args.policy:
        pol = load_run(p)
        layout = observation_kwargs(pol.env_kwargs)
        makers.append((pol.name, lambda cfg, pol=pol: LearnedLandingController(pol), layout))
    for name in args.mpc:
        makers.append((name, lambda cfg, name=name: getattr(landing_mpc, name)(cfg), {}))
    if args.delayed_feedback is not None:
        gain, rate = args.delayed_feedback
        rule = DelayedFeedbackDescent(PanelFlutterPullUpLandingVectorEnv(1).cfg, gain, rate)
        makers.append((rule.name, lambda cfg: DelayedFeedbackDescent(cfg, gain, rate), {}))
    for name, make, layout in makers:
        have = {(r["param"], r["scale"]) for r in data["rows"] if r["policy"] == name and r["episodes"] == len(seeds)}
        deltas = [d for d in DELTAS if ("delta", float(d)) not in have]
        noises = [s for s in NOISES if ("noise", float(s)) not in have]
        landing_robustness(make, name, seeds, env_kwargs=layout, deltas=deltas, noises=noises, done=save)


if __name__ == "__main__":
    main()
