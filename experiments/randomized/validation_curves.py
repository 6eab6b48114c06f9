"""The EvalCallback's validation curve of training runs: for each run directory (``flutter-gym
train`` output) the mean task return on its validation episodes at the first, worst, best and
last evaluation, where the best was, the decisions trained and the wall time (``run.json``).

    python experiments/randomized/validation_curves.py runs/pb_ppo runs/pb_sac [--out F.json]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np


def curve(run_dir: Path) -> dict:
    """One run's validation curve (mean return per evaluation) and its training record."""
    path = run_dir / "eval" / "evaluations.npz"
    if not path.is_file():
        raise SystemExit(f"validation_curves: {path} not found (is {run_dir} a finished `flutter-gym train` run?)")
    with np.load(path) as d:
        steps = np.asarray(d["timesteps"]).tolist()
        means = np.asarray(d["results"]).mean(axis=1).tolist()
    rec = json.loads((run_dir / "run.json").read_text())
    return {
        "run": str(run_dir),
        "hyperparams": rec.get("hyperparams"),
        "timesteps": rec.get("timesteps"),
        "wall_seconds": rec.get("wall_seconds"),
        "eval_timesteps": steps,
        "eval_mean_return": means,
        "first": means[0],
        "min": min(means),
        "max": max(means),
        "best_at": steps[int(np.argmax(means))],
        "last": means[-1],
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", help="run directories")
    ap.add_argument("--out", default=None, help="JSON of every curve")
    args = ap.parse_args()
    curves = [curve(Path(d)) for d in args.runs]
    print(
        "| run | decisions | wall (s) | validation return: first / min .. max / last | best at |\n|---|---|---|---|---|"
    )
    for c in curves:
        print(
            f"| {c['run']} | {c['timesteps']} | {c['wall_seconds']:.0f} | "
            f"{c['first']:.1f} / {c['min']:.1f} .. {c['max']:.1f} / {c['last']:.1f} | {c['best_at']} |"
        )
    if args.out:
        Path(args.out).write_text(json.dumps({"runs": curves}, indent=1) + "\n")
        print(f"saved {args.out}")


if __name__ == "__main__":
    main()
