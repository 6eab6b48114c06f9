"""Robustness of learned runs and the grid-searched constants on the randomized task or a variant:
IQM and mean task return, turn met, against a relative perturbation of ``lam`` (the env's
``lam_scale``) and against the sensor noise level (``sensor_noise``), on the same held-out
episodes. At every point the learned runs are compared, paired on the same episodes, with
the grid-searched constants (their per-episode return averaged over the grid-search runs):
mean and IQM differences with 95 % intervals of a bootstrap over runs and episodes, and the
verdict ("beats" only when the interval of the mean difference excludes zero).

Each run directory (``flutter-gym train`` output) flies its ``best_model.zip`` (the model the
EvalCallback chose on the validation episodes); the scripted rows are the constant family's
grid-search results of ``--scripted``.

    python experiments/randomized/randomized_variant_robustness.py --runs runs/sac_s0,runs/sac_s1   # the task itself
    python experiments/randomized/randomized_variant_robustness.py \
        --task '{"lam_range": [140, 230], "rx_over_pi2_range": [-3.6, -1.5], "pressure_range": [0, 40]}' \
        --scripted experiments/randomized/results/randomized_pressurebox_scripted.json
        --runs runs/asym_s0,runs/asym_s1,runs/asym_s2 [--episodes 64] [--out F.json]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from flutter_gym.controllers.scripted import ScriptedPolicy
from flutter_gym.envs.randomized import parse_randomized
from flutter_gym.evaluation.learned import load_run_model
from flutter_gym.evaluation.randomized import (
    LearnedController,
    ScriptedController,
    iqm,
    policy_task_kwargs,
    run_randomized,
)
from flutter_gym.evaluation.robustness import LAM_SCALES, NOISE_LEVELS
from flutter_gym.evaluation.statistics import row_statistics
from flutter_gym.paths import HELDOUT_SEED_BASE, scripted_randomized_file


def _label(row: dict) -> str:
    if row["param"] == "lam":
        return "nominal (`lam` x 1, noise 0.02)" if row["scale"] == 1.0 else f"`lam` x {row['scale']:g}"
    names = {0.0: "no sensor noise", 0.02: "sensor noise 0.02 (training)", 0.1: "sensor noise 0.1 (5x training)"}
    return names.get(row["scale"], f"sensor noise {row['scale']:g}")


def _ci(d: dict) -> str:
    return f"{d['point']:+.2f} [{d['low']:+.2f}, {d['high']:+.2f}]"


def markdown(rows: list[dict]) -> str:
    """The README's table: learned and scripted side by side, and their paired difference."""

    out = [
        "| flown with | learned: IQM / mean / turn met | constants: IQM / mean "
        "| learned minus constants: mean [95 % CI] | IQM [95 % CI] |",
        "|---|---|---|---|---|",
    ]
    for learned, scripted in zip(rows[0::2], rows[1::2], strict=True):
        p = learned["paired_with_constant"]
        out.append(
            f"| {_label(learned)} | {learned['iqm']:.1f} / {learned['mean_return']:.1f} / "
            f"{learned['turn_met_fraction']:.2f} | {scripted['iqm']:.1f} / {scripted['mean_return']:.1f} | "
            f"{_ci(p['mean'])} ({p['verdict']}) | {_ci(p['iqm'])} |"
        )
    return "\n".join(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--task", type=json.loads, default={}, help="env kwargs of a variant, as JSON")
    ap.add_argument(
        "--scripted",
        default=str(scripted_randomized_file()),
        help="grid-search JSON of the task (default the packaged one) or of the variant",
    )
    ap.add_argument("--runs", default=None, help="comma-separated run directories")
    ap.add_argument("--episodes", type=int, default=64)
    ap.add_argument("--seed", type=int, default=HELDOUT_SEED_BASE)
    ap.add_argument("--out", default=None)
    ap.add_argument("--table", default=None, help="instead of flying: print the table of this --out JSON")
    args = ap.parse_args()
    if args.table:
        print(markdown(json.loads(Path(args.table).read_text())["rows"]))
        return
    if not args.runs:
        ap.error("--runs is required (or --table FILE)")
    t0 = time.perf_counter()
    task = dict(args.task)
    _, cfg = parse_randomized(task)
    seeds = [args.seed + i for i in range(args.episodes)]
    searched = json.loads(Path(args.scripted).read_text())
    constants = [ScriptedPolicy.from_dict(res["best"]) for res in searched["constant"]]
    pols = []
    for d in args.runs.split(","):
        vn = Path(d) / "best_vecnormalize.pkl"
        pols.append(load_run_model(d, Path(d) / "best_model.zip", vn if vn.is_file() else None))
    rows = []
    for param, scales in (("lam", LAM_SCALES), ("noise", NOISE_LEVELS)):
        for s in scales:
            kw = {**task, ("lam_scale" if param == "lam" else "sensor_noise"): float(s)}
            point = {}
            for kind, controllers in (
                ("learned", [(p.name, LearnedController(p), policy_task_kwargs(kw, p)) for p in pols]),
                ("scripted", [(c.name, ScriptedController([c], len(seeds), cfg), kw) for c in constants]),
            ):
                eps = [run_randomized(ctrl, seeds, env, classify=False) for _, ctrl, env in controllers]
                r = np.stack([e.returns for e in eps])
                turn = np.mean([np.mean((e.turn_progress >= 1.0) & ~e.terminated) for e in eps])
                row = {
                    "kind": kind,
                    "param": param,
                    "scale": float(s),
                    "runs": [n for n, _, _ in controllers],
                    "iqm": float(np.mean([iqm(x) for x in r])),
                    "mean_return": float(r.mean()),
                    "turn_met_fraction": float(turn),
                }
                rows.append(row)
                point[kind] = (row, r)
                print(
                    f"{param:5s} {s:6g}  {kind:8s} IQM {row['iqm']:6.1f}  mean {row['mean_return']:6.1f}  "
                    f"turn met {row['turn_met_fraction']:.2f}",
                    flush=True,
                )
            (learned_row, learned), (_, constant_returns) = point["learned"], point["scripted"]
            d = row_statistics(learned, constant_returns.mean(axis=0))["paired"]
            learned_row["paired_with_constant"] = d
            print(f"{'':14s} learned minus constants: mean {_ci(d['mean'])} ({d['verdict']}), IQM {_ci(d['iqm'])}")
    print(markdown(rows))
    if args.out:
        Path(args.out).write_text(
            json.dumps(
                {
                    "task": task,
                    "episodes": args.episodes,
                    "seeds": [seeds[0], seeds[-1]],
                    "rows": rows,
                    "seconds": round(time.perf_counter() - t0, 1),
                },
                indent=1,
            )
            + "\n"
        )
        print(f"saved {args.out}")
    print(f"({time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
