"""Residual RL on the time-delayed feedback descent: PPO learns a bounded correction to the
rule's load-factor command from stacked sensor frames, on the task's own reward; the result
is flown on the landing task's test episodes and paired with the rule alone.

The rule is :class:`~flutter_gym.controllers.delayed_feedback.DelayedFeedbackDescent` (gain -3,
descent 0.2 per tau, the best of ``sensor_rules.py``'s grid); the residual is
:mod:`flutter_gym.controllers.residual` (``rule + scale * a`` once the feedback descent has
begun), trained through :func:`flutter_gym.training.wrappers.ResidualVecEnv` and flown by the
package's :class:`~flutter_gym.evaluation.landing_learned.LearnedLandingController`, as a
shipped residual policy is.

Training lanes are seeded from 10 000 (the landing task's train split); every ``--chunk``
steps the deterministic policy flies the 64 validation episodes (50 000 ..), and the run
keeps its best (``best_model.zip``, ``best_vecnormalize.pkl``), resumes from ``last.zip`` and
writes ``run.json`` (what ``learned.py --policy`` and ``ship_learned.py`` read).

    NUMBA_NUM_THREADS=1 python experiments/landing/residual_rl.py --out runs/landing_residual_s04 --scale 0.4 \
        --timesteps 8000000
    NUMBA_NUM_THREADS=1 python experiments/landing/residual_rl.py --out runs/landing_residual_s04 --test

A second stage fine-tunes a run's best with a smaller step and larger batches, validating on
all 256 validation episodes (``run.json``'s command then chains the parent's and its own):

    NUMBA_NUM_THREADS=1 python experiments/landing/residual_rl.py --out runs/landing_residual_ft1 \
        --finetune-from runs/landing_residual_s08_seed1 --scale 0.8 --seed 1 --learning-rate 1e-4 \
        --n-steps 512 --batch-size 4096 --validation-episodes 256 --chunk 262144 --timesteps 10750000

``--test`` also flies the run's best on all 256 validation episodes (``validation_landed``):
the runs are compared there, and only the chosen one's test row is the result.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import VecFrameStack, VecNormalize

from flutter_gym.controllers.delayed_feedback import DelayedFeedbackDescent
from flutter_gym.controllers.residual import ResidualCommand, ResidualSpec
from flutter_gym.envs import make_sb3_vec_env
from flutter_gym.envs.landing import PanelFlutterPullUpLandingVectorEnv
from flutter_gym.envs.registration import LANDING_ENV_ID
from flutter_gym.evaluation.landing_learned import LearnedLandingController, bin_fractions, paired_difference
from flutter_gym.evaluation.landing_references import fly_landing
from flutter_gym.evaluation.learned import load_run_model
from flutter_gym.training.wrappers import ResidualVecEnv

HERE = Path(__file__).resolve().parent
TRAIN_SEED, VALIDATION_SEED, TEST_SEED = 10_000, 50_000, 3_000_000
GAIN, RATE = -3.0, 0.2


def spec_of(args: argparse.Namespace) -> ResidualSpec:
    return ResidualSpec("delayed_feedback", GAIN, RATE, args.scale)


def rule_alone() -> DelayedFeedbackDescent:
    """The rule alone, the row every run is paired with."""
    return DelayedFeedbackDescent(PanelFlutterPullUpLandingVectorEnv(1).cfg, GAIN, RATE)


def make_train_env(args: argparse.Namespace, n_envs: int) -> Any:
    lanes = make_sb3_vec_env(n_envs, seed=TRAIN_SEED, env_id=LANDING_ENV_ID)
    command = ResidualCommand(PanelFlutterPullUpLandingVectorEnv(1).cfg, spec_of(args))
    env = VecFrameStack(ResidualVecEnv(lanes, command), args.frames)
    return VecNormalize(env, norm_obs=True, norm_reward=True, gamma=args.gamma)


def fly(controller: Any, seeds: list[int]) -> Any:
    return fly_landing(controller, seeds, venv=PanelFlutterPullUpLandingVectorEnv(len(seeds)))


def write_run(args: argparse.Namespace, steps: int, wall: float, state: dict[str, Any]) -> None:
    method = (
        f"residual PPO on the time-delayed feedback descent (gain {GAIN:g}, rate {RATE:g}), "
        f"correction up to {args.scale:g} in load factor"
    )
    if "finetuned_from" in state:
        f = state["finetuned_from"]
        method += f", fine-tuned from {f['run']} at {f['steps']} steps with learning rate {args.learning_rate:g}"
    command = " ".join(["python", "experiments/landing/residual_rl.py", *sys.argv[1:]])
    if "command" in state.get("finetuned_from", {}):
        command = f"{state['finetuned_from']['command']} && {command}"
    run = {
        "algo": "PPO",
        "env_id": LANDING_ENV_ID,
        "env_kwargs": {},
        "frame_stack": args.frames,
        "action_repeat": 1,
        "action_values": None,
        "seed": args.seed,
        "timesteps": steps,
        "wall_seconds": wall,
        "residual": spec_of(args).as_dict(),
        "method": method,
        "command": command,
    }
    (args.out / "run.json").write_text(json.dumps(run, indent=1))


def train(args: argparse.Namespace) -> None:
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    state_path = out / "state.json"
    state: dict[str, Any] = (
        json.loads(state_path.read_text()) if state_path.exists() else {"evaluations": [], "wall_seconds": 0.0}
    )
    env = make_train_env(args, args.n_envs)
    if args.finetune_from is not None and not (out / "last.zip").exists():
        # a fine-tuning run starts from another run's best, with its own optimizer settings
        shutil.copyfile(args.finetune_from / "best_model.zip", out / "last.zip")
        shutil.copyfile(args.finetune_from / "best_vecnormalize.pkl", out / "last_vecnormalize.pkl")
        parent = json.loads((args.finetune_from / "state.json").read_text())
        state["finetuned_from"] = {"run": args.finetune_from.name, "steps": parent.get("best_steps")}
        state["wall_seconds"] = float(json.loads((args.finetune_from / "run.json").read_text())["wall_seconds"])
    if args.finetune_from is not None and "finetuned_from" in state:  # the recipe: the parent's command first
        state["finetuned_from"]["command"] = json.loads((args.finetune_from / "run.json").read_text())["command"]
    if (out / "last.zip").exists():
        env = VecNormalize.load(str(out / "last_vecnormalize.pkl"), env.venv)
        model = PPO.load(
            out / "last.zip",
            env=env,
            device="cpu",
            learning_rate=args.learning_rate,
            n_steps=args.n_steps,
            batch_size=args.batch_size,
        )
    else:
        model = PPO(
            "MlpPolicy",
            env,
            n_steps=args.n_steps,
            batch_size=args.batch_size,
            n_epochs=10,
            gamma=args.gamma,
            gae_lambda=0.95,
            learning_rate=args.learning_rate,
            clip_range=0.2,
            ent_coef=0.0,
            policy_kwargs={"net_arch": list(args.net_arch), "log_std_init": args.log_std_init},
            seed=args.seed,
            device="cpu",
            verbose=0,
        )
    val = list(range(VALIDATION_SEED, VALIDATION_SEED + args.validation_episodes))
    if "rule_validation" not in state:
        ep = fly(rule_alone(), val)
        state["rule_validation"] = float(np.mean(ep.landed))
    write_run(args, int(model.num_timesteps), state["wall_seconds"], state)
    if args.finetune_from is not None and not state["evaluations"]:
        checkpoint(args, model, env, state, val, time.perf_counter())  # the parent, validated as the first best
    while model.num_timesteps < args.timesteps:
        t0 = time.perf_counter()
        model.learn(args.chunk, reset_num_timesteps=False)
        checkpoint(args, model, env, state, val, t0)


def checkpoint(
    args: argparse.Namespace, model: Any, env: Any, state: dict[str, Any], val: list[int], t0: float
) -> None:
    """Save the model, fly it on the validation episodes, keep it if it is the best so far."""
    out = args.out
    model.save(out / "last.zip")
    env.save(str(out / "last_vecnormalize.pkl"))
    write_run(args, int(model.num_timesteps), state["wall_seconds"] + time.perf_counter() - t0, state)
    # validated as saved and as the package flies a shipped residual policy
    pol = load_run_model(out, out / "last.zip", out / "last_vecnormalize.pkl")
    ep = fly(LearnedLandingController(pol), val)
    landed = float(np.mean(ep.landed))
    best = max([e["landed"] for e in state["evaluations"]], default=-1.0)
    state["evaluations"].append(
        {"steps": int(model.num_timesteps), "landed": landed, "return": float(np.mean(ep.returns))}
    )
    state["wall_seconds"] += time.perf_counter() - t0
    if landed > best:
        shutil.copyfile(out / "last.zip", out / "best_model.zip")
        shutil.copyfile(out / "last_vecnormalize.pkl", out / "best_vecnormalize.pkl")
        state["best_steps"] = int(model.num_timesteps)
    state_path = out / "state.json"
    tmp = state_path.with_suffix(".tmp")
    tmp.write_text(json.dumps(state, indent=1))
    os.replace(tmp, state_path)
    print(
        f"{model.num_timesteps:8d} steps: validation landed {landed:.3f} (rule {state['rule_validation']:.3f}), "
        f"return {np.mean(ep.returns):.1f}, {state['wall_seconds']:.0f} s",
        flush=True,
    )


def test(args: argparse.Namespace) -> None:
    pol = load_run_model(args.out, args.out / "best_model.zip", args.out / "best_vecnormalize.pkl")
    seeds = list(range(TEST_SEED, TEST_SEED + args.test_episodes))
    # runs are compared on the whole validation split (its first 64 episodes chose each run's best)
    validation = fly(LearnedLandingController(pol), list(range(VALIDATION_SEED, VALIDATION_SEED + 256)))
    rule = fly(rule_alone(), seeds)
    res = fly(LearnedLandingController(pol), seeds)
    run = json.loads((args.out / "run.json").read_text())
    state = json.loads((args.out / "state.json").read_text())
    row = {
        "run": args.out.name,
        "residual": run["residual"],
        "best_steps": state.get("best_steps"),
        "finetuned_from": state.get("finetuned_from", {}).get("run"),
        "frame_stack": run["frame_stack"],
        "seed": run["seed"],
        "timesteps": run["timesteps"],
        "wall_seconds": run["wall_seconds"],
        "validation_landed": float(np.mean(validation.landed)),
        "episodes": len(seeds),
        "rule_landed": float(np.mean(rule.landed)),
        "landed_fraction": float(np.mean(res.landed)),
        "worst_bin": min(b["landing_fraction"] for b in bin_fractions(res.lam, res.landed) if b["episodes"]),
        "turn_met_fraction": float(np.mean(res.turn_met)),
        "mean_return": float(np.mean(res.returns)),
        "rule_return": float(np.mean(rule.returns)),
        "minus_rule": paired_difference(res.landed.astype(float), rule.landed.astype(float)),
        "landed": res.landed.astype(bool).tolist(),
    }
    print(json.dumps({k: v for k, v in row.items() if k != "landed"}, indent=1))
    data = json.loads(args.results.read_text()) if args.results.exists() else {}
    data[args.out.name] = row
    args.results.write_text(json.dumps(data, indent=1))


def table(args: argparse.Namespace) -> None:
    """The runs of ``--results`` side by side, and the runs of one configuration (scale,
    frames, first-stage budget, trained or fine-tuned) pooled: landing with its interval over
    runs x episodes, paired with the rule."""
    from flutter_gym.evaluation.statistics import interval_estimates
    from flutter_gym.evaluation.statistics import paired_difference as paired_runs

    data = json.loads(args.results.read_text())
    seeds = list(range(TEST_SEED, TEST_SEED + args.test_episodes))
    rule = fly(rule_alone(), seeds)
    print(
        "| run | scale | frames | seed | steps (best at) | wall | validation, 256 | test landed [95 % CI] "
        "| worst 0.5 % bin | minus the rule [95 % CI] |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    groups: dict[tuple[float, int, float, bool], list[dict[str, Any]]] = {}
    for name, r in data.items():
        d = r["minus_rule"]
        ci = interval_estimates(np.asarray(r["landed"], dtype=float))["mean"]
        parent = r.get("finetuned_from")
        label = f"{name} (from {parent})" if parent else name
        print(
            f"| {label} | {r['residual']['scale']:g} | {r['frame_stack']} | {r['seed']} | {r['timesteps'] / 1e6:.1f} M "
            f"({(r['best_steps'] or 0) / 1e6:.1f} M) | {r['wall_seconds']:.0f} s | {r['validation_landed']:.3f} "
            f"| {r['landed_fraction']:.3f} [{ci.low:.3f}, {ci.high:.3f}] | {r['worst_bin']:.2f} "
            f"| {d['mean']:+.3f} [{d['low']:+.3f}, {d['high']:+.3f}] |"
        )
        first_stage = data[parent]["timesteps"] if parent in data else r["timesteps"]
        key = (r["residual"]["scale"], r["frame_stack"], round(first_stage / 1e6, 1), bool(parent))
        groups.setdefault(key, []).append(r)
    base = np.asarray(rule.landed, dtype=float)[None, :]
    for (scale, frames, first_stage_m, finetuned), rs in groups.items():
        if len(rs) < 2:
            continue
        x = np.array([np.asarray(r["landed"], dtype=float) for r in rs])
        est = interval_estimates(x)["mean"]
        d = paired_runs(x, base)["mean"]
        stage = (
            f"fine-tuned from first stages of {first_stage_m:g} M steps" if finetuned else f"{first_stage_m:g} M steps"
        )
        line = (
            f"\nscale {scale:g}, {frames} frames, {stage}, {len(rs)} runs x "
            f"{x.shape[1]} test episodes: landed {est.point:.3f} [{est.low:.3f}, {est.high:.3f}]; "
            f"minus the rule {d.point:+.3f} [{d.low:+.3f}, {d.high:+.3f}]"
        )
        if finetuned and all(r["finetuned_from"] in data for r in rs):  # each run paired with its parent
            parents = np.array([np.asarray(data[r["finetuned_from"]]["landed"], dtype=float) for r in rs])
            g = paired_runs(x, parents)["mean"]
            line += f"; minus their parents {g.point:+.3f} [{g.low:+.3f}, {g.high:+.3f}]"
        print(line + " (bootstrap over runs and episodes)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=None, help="run directory (resumed if it holds last.zip)")
    ap.add_argument("--timesteps", type=int, default=8_000_000)
    ap.add_argument("--chunk", type=int, default=131_072, help="steps between validation flights")
    ap.add_argument("--n-envs", type=int, default=64)
    ap.add_argument("--n-steps", type=int, default=256)
    ap.add_argument("--batch-size", type=int, default=2048)
    ap.add_argument("--gamma", type=float, default=0.995)
    ap.add_argument("--learning-rate", type=float, default=3e-4)
    ap.add_argument(
        "--finetune-from",
        type=Path,
        default=None,
        help="start from this run's best (its steps and wall time count); --timesteps is the total",
    )
    ap.add_argument("--frames", type=int, default=8)
    ap.add_argument("--scale", type=float, default=0.4, help="largest residual, in load factor")
    ap.add_argument("--log-std-init", type=float, default=-1.0)
    ap.add_argument("--net-arch", type=int, nargs="+", default=[128, 128], help="hidden layers of actor and critic")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--validation-episodes", type=int, default=64)
    ap.add_argument("--test", action="store_true", help="fly the run's best on the test episodes, paired")
    ap.add_argument("--test-episodes", type=int, default=256)
    ap.add_argument("--table", action="store_true", help="print the runs of --results as a Markdown table")
    ap.add_argument("--results", type=Path, default=HERE / "results" / "residual_rl.json")
    args = ap.parse_args()
    torch.set_num_threads(1)
    if args.out is None and not args.table:
        ap.error("--out is needed to train or test a run")
    if args.table:
        table(args)
    elif args.test:
        test(args)
    else:
        train(args)


if __name__ == "__main__":
    main()
