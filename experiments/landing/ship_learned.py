"""Ship a learned landing policy (a ``distill``, ``finetune`` or ``residual_rl.py`` run directory) into the package
(``flutter_gym/data/policies/``, or ``--dest``) with a manifest entry that records its row on
the test split (``results/learned_test.json``) and which of the learned row's targets it meets.

    python experiments/landing/ship_learned.py runs/landing_dagger dagger_landing
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from flutter_gym.paths import default_ship_dir
from flutter_gym.training.train import ship_policy

HERE = Path(__file__).resolve().parent


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path)
    ap.add_argument("name")
    ap.add_argument("--results", type=Path, default=HERE / "results" / "learned_test.json")
    ap.add_argument("--dest", type=Path, default=None, help="policy directory (default: the package's)")
    args = ap.parse_args()
    run = json.loads((args.run / "run.json").read_text())
    summary = json.loads(args.results.read_text())["summary"].get(args.run.name)
    if summary is None:
        raise SystemExit(f"ship_learned: {args.run.name!r} has no test row in {args.results}; run learned.py first")
    met = all(summary["checks"].values())
    dest = args.dest if args.dest is not None else default_ship_dir()
    record = {
        "algo": run["algo"],
        "env_id": run["env_id"],
        "env_kwargs": run["env_kwargs"],
        "train_command": run["command"],
        "seed": run["seed"],
        "timesteps": run["timesteps"],
        "wall_seconds": run["wall_seconds"],
        "frame_stack": run["frame_stack"],
        "action_repeat": run["action_repeat"],
        "action_values": run.get("action_values"),
    }
    path = ship_policy(args.run, args.name, record, dest)
    manifest = json.loads((dest / "manifest.json").read_text())
    for e in manifest:
        if e["file"] == f"{args.name}.zip":
            e["method"] = run["method"]
            if run.get("residual"):  # the rule its actions correct (flutter_gym.controllers.residual)
                e["residual"] = run["residual"]
            e["test"] = {k: summary[k] for k in ("landing_fraction", "turn_met_fraction", "worst_bin")} | {
                "checks": summary["checks"]
            }
    (dest / "manifest.json").write_text(json.dumps(manifest, indent=2) + "\n")
    print(f"shipped {path} ({'every target met' if met else 'targets NOT all met: see its manifest entry'})")


if __name__ == "__main__":
    main()
