"""The randomized-task benchmark: learned algorithms over training seeds against the scripted
families over grid-search runs, with rliable's IQM and 95 % stratified-bootstrap CIs.

Each learned run directory (``flutter-gym train`` output: ``best_model.zip`` +
``best_vecnormalize.pkl`` + ``run.json``) is one run of its algorithm; each of the three
grid-search runs of a scripted family (``flutter_gym/data/scripted/randomized.json``, disjoint training
contexts) is one run of that family. Every run flies the same held-out episodes (seeds
``--seed + i``, contexts never seen in training). Scores: task returns (unshaped), a
(runs x episodes) matrix per algorithm; rliable's ``get_interval_estimates`` with
``aggregate_iqm`` (stratified bootstrap over runs within each episode). Every learned
algorithm is also compared, paired on the same episodes, with the grid-searched constants
(their per-episode return averaged over the grid-search runs): the mean and IQM differences
with 95 % intervals of a bootstrap over runs and episodes
(:func:`flutter_gym.evaluation.statistics.row_statistics`) and the verdict, "beats" only
when the interval of the mean difference excludes zero. Also prints mean return, turn met,
final-class fractions, chaotic time, max |w/h|, fatigue vs level flight.

    python experiments/randomized/randomized_benchmark.py --runs sac=runs/sac_s0,runs/sac_s1 \
        --episodes 64 --out F.json --plot F.png

A task variant (``--task``, env kwargs as JSON) needs its own grid search
(``experiments/scripted_grid/grid_search_randomized.py --task ... --out F``, then ``--scripted F``), and runs
trained on that variant. The task itself has the benchmark protocol (``flutter-gym
benchmark``: its test split, model selection on the validation split).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from flutter_gym.controllers.scripted import FAMILIES, ScriptedPolicy
from flutter_gym.envs.randomized import parse_randomized
from flutter_gym.evaluation.learned import load_run_model
from flutter_gym.evaluation.randomized import (
    LearnedController,
    ScriptedController,
    policy_task_kwargs,
    run_randomized,
    same_task,
    summarize_randomized,
)
from flutter_gym.evaluation.statistics import row_statistics
from flutter_gym.paths import EVAL_SEED_BASE, HELDOUT_SEED_BASE, scripted_randomized_file


def _candidates(run_dir: Path) -> list[tuple[Path, Path | None]]:
    """The run's saved models: checkpoints, the final model and the EvalCallback's best."""
    out = []
    for zp in sorted((run_dir / "checkpoints").glob("model_*_steps.zip")):
        vn = zp.with_name(zp.name.replace("model_", "model_vecnormalize_").replace(".zip", ".pkl"))
        out.append((zp, vn if vn.is_file() else None))
    for zp, vn in (
        (run_dir / "model.zip", run_dir / "vecnormalize.pkl"),
        (run_dir / "best_model.zip", run_dir / "best_vecnormalize.pkl"),
    ):
        if zp.is_file():
            out.append((zp, vn if vn.is_file() else None))
    return out


def _learned(run_dir: Path, validation: list[int] | None, task: dict):
    """The run's policy: its EvalCallback's best model, or with ``validation`` seeds the saved
    model with the best mean task return on them (model selection on validation episodes,
    never on the held-out ones)."""
    rec = json.loads((run_dir / "run.json").read_text())
    cands = _candidates(run_dir)
    if not validation:
        zp, vn = cands[-1]
        return load_run_model(run_dir, zp, vn), rec, None
    scored = []
    for zp, vn in cands:
        pol = load_run_model(run_dir, zp, vn)
        ep = run_randomized(LearnedController(pol), validation, policy_task_kwargs(task, pol), classify=False)
        scored.append((float(np.mean(ep.returns)), str(zp.relative_to(run_dir)), pol))
        print(f"  {run_dir.name}: {zp.relative_to(run_dir)} validation return {scored[-1][0]:.2f}", flush=True)
    best = max(scored, key=lambda t: t[0])
    return best[2], rec, {"chosen": best[1], "validation": {name: r for r, name, _ in scored}}


def _paired_with_constant(scores: dict[str, np.ndarray], learned: list[str], reps: int) -> dict[str, dict]:
    """Each learned algorithm (runs x episodes) minus the grid-searched constants' per-episode
    mean return, resampled on the same runs and episodes."""
    if "constant" not in scores:
        return {}
    base = scores["constant"].mean(axis=0)
    return {name: row_statistics(scores[name], base, reps=reps)["paired"] for name in learned}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--runs",
        action="append",
        default=[],
        metavar="NAME=DIR[,DIR...]",
        help="an algorithm and its run directories (one per training seed); repeatable",
    )
    ap.add_argument("--episodes", type=int, default=64)
    ap.add_argument("--seed", type=int, default=HELDOUT_SEED_BASE)
    ap.add_argument("--scripted", default=str(scripted_randomized_file()))
    ap.add_argument("--reps", type=int, default=5000, help="bootstrap replications")
    ap.add_argument("--out", default=None, help="JSON of every row and the interval estimates")
    ap.add_argument("--plot", default=None, help="performance-profile PNG (rliable)")
    ap.add_argument(
        "--validation-episodes",
        type=int,
        default=0,
        help="choose each run's model among its checkpoints by the mean task return on this many "
        "validation episodes (EvalCallback seeds 50000 + i; default: the EvalCallback's best)",
    )
    ap.add_argument(
        "--task",
        type=json.loads,
        default={},
        help="env kwargs of a task variant, as JSON (with --scripted from its grid search)",
    )
    args = ap.parse_args()
    from rliable import library as rly
    from rliable import metrics

    task = dict(args.task)
    _, cfg = parse_randomized(task)
    seeds = [args.seed + i for i in range(args.episodes)]
    t0 = time.perf_counter()
    level = run_randomized(
        ScriptedController([ScriptedPolicy("constant", {"n": 1.0})], args.episodes, cfg), seeds, task
    )
    scores: dict[str, np.ndarray] = {}
    rows: dict[str, list[dict]] = {}
    data = json.loads(Path(args.scripted).read_text())
    searched = data.get("task", [{}])[0]
    if not same_task(searched, task):
        raise SystemExit(
            f"randomized_benchmark: {args.scripted} was searched on the task {searched}, not on --task {task}"
        )
    for fam in FAMILIES:
        runs = []
        for res in data.get(fam, []):
            pol = ScriptedPolicy.from_dict(res["best"])
            ep = run_randomized(ScriptedController([pol], args.episodes, cfg), seeds, task)
            runs.append(ep.returns)
            rows.setdefault(fam, []).append(
                summarize_randomized(pol.name, "scripted", ep, level, {"training_seeds": res["seeds"]})
            )
        if runs:
            scores[fam] = np.stack(runs)
    for spec in args.runs:
        name, _, dirs = spec.partition("=")
        runs = []
        validation = [EVAL_SEED_BASE + i for i in range(args.validation_episodes)]
        for d in dirs.split(","):
            pol, rec, chosen = _learned(Path(d), validation, task)
            if not same_task(pol.env_kwargs, task):
                raise SystemExit(f"randomized_benchmark: run {d} trained on {pol.env_kwargs}, not on --task {task}")
            ep = run_randomized(LearnedController(pol), seeds, policy_task_kwargs(task, pol))
            runs.append(ep.returns)
            rows.setdefault(name, []).append(
                summarize_randomized(
                    pol.name,
                    "learned",
                    ep,
                    level,
                    {
                        "algo": rec["algo"],
                        "seed": rec["seed"],
                        "timesteps": rec["timesteps"],
                        "wall_seconds": rec["wall_seconds"],
                        "train_command": rec["train_command"],
                        "selection": chosen,
                    },
                )
            )
        scores[name] = np.stack(runs)
    agg, ci = rly.get_interval_estimates(scores, lambda x: np.array([metrics.aggregate_iqm(x)]), reps=args.reps)
    paired = _paired_with_constant(scores, [spec.partition("=")[0] for spec in args.runs], args.reps)
    out = {
        "task": task,
        "episodes": args.episodes,
        "seeds": [seeds[0], seeds[-1]],
        "reps": args.reps,
        "iqm": {k: float(agg[k][0]) for k in scores},
        "iqm_ci95": {k: [float(ci[k][0, 0]), float(ci[k][1, 0])] for k in scores},
        "runs": {k: int(v.shape[0]) for k, v in scores.items()},
        "paired_with_constant": paired,
        "rows": rows,
        "seconds": round(time.perf_counter() - t0, 1),
    }
    print(
        "| algorithm | runs | IQM return [95 % CI] | mean return | turn met | small LCO | chaotic time | "
        "fatigue vs level |\n|---|---|---|---|---|---|---|---|"
    )
    for k in scores:
        rs = rows[k]
        print(
            f"| {k} | {scores[k].shape[0]} | {agg[k][0]:.1f} [{ci[k][0, 0]:.1f}, {ci[k][1, 0]:.1f}] | "
            f"{np.mean([r['mean_return'] for r in rs]):.1f} | {np.mean([r['turn_met_fraction'] for r in rs]):.2f} | "
            f"{np.mean([r['small_lco_fraction'] for r in rs]):.2f} | "
            f"{np.mean([r['chaotic_time_fraction'] for r in rs]):.3f} | "
            f"{np.nanmean([np.nan if r['fatigue_vs_level'] is None else r['fatigue_vs_level'] for r in rs]):.2f} |"
        )
    for k, d in paired.items():
        print(
            f"{k} minus the grid-searched constants, paired on the {args.episodes} episodes: mean "
            f"{d['mean']['point']:+.2f} [{d['mean']['low']:+.2f}, {d['mean']['high']:+.2f}] ({d['verdict']}), IQM "
            f"{d['iqm']['point']:+.2f} [{d['iqm']['low']:+.2f}, {d['iqm']['high']:+.2f}] ({d['verdict_iqm']})"
        )
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(json.dumps(out, indent=1) + "\n")
        print(f"saved {args.out}")
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        allr = np.concatenate([v.ravel() for v in scores.values()])
        taus = np.linspace(np.percentile(allr, 1), np.percentile(allr, 99.5), 101)
        prof, prof_ci = rly.create_performance_profile(scores, taus, reps=min(args.reps, 2000))
        fig, ax = plt.subplots(figsize=(7.5, 4.5))
        for k in scores:
            ax.plot(taus, prof[k], label=k, ls="--" if k in FAMILIES else "-")
            ax.fill_between(taus, prof_ci[k][0], prof_ci[k][1], alpha=0.2)
        ax.set(
            xlabel="task return threshold",
            ylabel="fraction of episodes > threshold",
            title=f"Randomized task, {args.episodes} held-out contexts (95 % CIs over runs)",
        )
        ax.legend(fontsize=8)
        fig.tight_layout()
        Path(args.plot).parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(args.plot, dpi=110)
        print(f"saved {args.plot}")


if __name__ == "__main__":
    main()
