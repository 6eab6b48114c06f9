"""Refit a student on the aggregated DAgger data of a distillation run (no new teacher
labels): a new PPO ``MlpPolicy`` of ``--net-arch`` fitted ``--epochs`` epochs on the run's
``data.npz`` with its frozen observation statistics, then flown on the validation episodes.
Writes a run directory (``best_model.zip``, ``best_vecnormalize.pkl``, ``run.json``) that
``learned.py`` can fly.

    NUMBA_NUM_THREADS=1 python experiments/landing/refit.py runs/landing_dagger runs/landing_refit \
        --net-arch 256 256 256 --epochs 30
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import pickle
import shlex
import shutil
import sys
import time
from pathlib import Path

import numpy as np
import torch

from flutter_gym.training.distill import DistillConfig, fit, new_student, validate


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path)
    ap.add_argument("out", type=Path)
    ap.add_argument("--net-arch", type=int, nargs="+", default=[256, 256, 256])
    ap.add_argument("--epochs", type=int, default=30)
    ap.add_argument("--lr", type=float, default=1e-3)
    args = ap.parse_args()
    torch.set_num_threads(1)
    t0 = time.perf_counter()
    c = json.loads((args.run / "distill_state.json").read_text())["config"]
    conf = DistillConfig(frames=c["frames"], net_arch=tuple(args.net_arch), seed=c["seed"])
    model, vn = new_student(conf)
    with open(args.run / "vecnormalize.pkl", "rb") as fh:
        vn.obs_rms = pickle.load(fh).obs_rms
    with np.load(args.run / "data.npz") as z:
        obs, act = z["obs"], z["act"]
    loss = fit(model, vn, obs, act, args.epochs, args.lr, conf.batch_size, conf.seed)
    val = validate(model, vn, dataclasses.replace(conf, validation_episodes=c["validation_episodes"]))
    args.out.mkdir(parents=True, exist_ok=True)
    model.save(str(args.out / "best_model.zip"))
    vn.save(str(args.out / "best_vecnormalize.pkl"))
    run = json.loads((args.run / "run.json").read_text())
    wall = time.perf_counter() - t0
    cmd = " ".join(shlex.quote(a) for a in ["python", "experiments/landing/refit.py", *sys.argv[1:]])
    run.update(
        {
            "command": cmd,
            "method": run["method"] + f"; refit on its {len(obs)} labels, net {args.net_arch}",
            "refit": {"samples": int(len(obs)), "epochs": args.epochs, "loss": loss, "validation": val},
            "wall_seconds": run["wall_seconds"] + wall,
        }
    )
    (args.out / "run.json").write_text(json.dumps(run, indent=1))
    shutil.copyfile(args.run / "distill_state.json", args.out / "distill_state.json")
    print(f"refit: {len(obs)} samples, loss {loss:.5f}, validation {val} ({wall:.0f} s)")


if __name__ == "__main__":
    main()
