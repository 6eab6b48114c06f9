"""How far is a distilled student from its teacher on the states it visits itself? The
student of a distillation run flies the validation episodes alone while its teacher (the
run's) labels every state (``mixed_rollout`` with beta 0); prints the RMS difference of the
actions (Box units, both clipped to [-1, 1]) per 5-tau block of the maneuver window and
writes ``results/student_error.json``.

    NUMBA_NUM_THREADS=1 python experiments/landing/student_error.py runs/landing_dagger --episodes 16
"""

from __future__ import annotations

import argparse
import json
import pickle
from pathlib import Path

import numpy as np
from stable_baselines3 import PPO

from flutter_gym.envs.landing import PanelFlutterPullUpLandingVectorEnv
from flutter_gym.paths import EVAL_SEED_BASE
from flutter_gym.training.distill import DistillConfig, _teacher, mixed_rollout, student_fn

RESULTS = Path(__file__).resolve().parent / "results" / "student_error.json"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path)
    ap.add_argument("--episodes", type=int, default=16)
    args = ap.parse_args()
    state = json.loads((args.run / "distill_state.json").read_text())
    c = state["config"]
    conf = DistillConfig(
        teacher=c["teacher"],
        teacher_plans=c["teacher_plans"],
        teacher_replan=c.get("teacher_replan", 1.0),
        frames=c["frames"],
    )
    model = PPO.load(str(args.run / "best_model.zip"), device="cpu")
    with open(args.run / "best_vecnormalize.pkl", "rb") as fh:
        vn = pickle.load(fh)
    fn = student_fn(model, vn)
    seeds = list(range(EVAL_SEED_BASE, EVAL_SEED_BASE + args.episodes))
    venv = PanelFlutterPullUpLandingVectorEnv(len(seeds))
    roll = mixed_rollout(
        _teacher(venv.cfg, conf), fn, seeds, conf.frames, 0.0, c["label_margin"], np.random.default_rng(0), venv=venv
    )
    err = np.clip(fn(roll["obs"]), -1, 1) - np.clip(roll["act"][:, 0], -1, 1)
    d = roll["obs"].shape[1] // conf.frames
    k = np.rint((1.0 - roll["obs"][:, -d + 8]) * venv.cfg.maneuver_steps).astype(int)  # newest frame's window left
    blocks = []
    for lo in range(0, venv.cfg.maneuver_steps, 50):
        m = (k >= lo) & (k < lo + 50)
        blocks.append(
            {
                "tau": [lo * venv.cfg.control_interval, (lo + 50) * venv.cfg.control_interval],
                "rms": float(np.sqrt(np.mean(err[m] ** 2))) if m.any() else None,
            }
        )
    out = {
        "run": str(args.run),
        "seeds": [seeds[0], seeds[-1]],
        "landed": float(roll["landed"].mean()),
        "rms": float(np.sqrt(np.mean(err**2))),
        "blocks": blocks,
    }
    print(json.dumps(out, indent=1))
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
